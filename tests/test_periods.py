"""Many periods per turn: electrical error at multiples of N, eccentricity, pitch spread."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, error_spectrum
from quaderr._errors import InputError
from quaderr.sensor.periods import analyze_periods

N = 16
TRUTH = Distortion(cos_offset=0.01, sin_amplitude=1.02, sin_harmonics={3: (0.005, 0.2)})
ECC = 2e-4  # rad: eccentricity over the scale radius


def _scale(rng, *, eccentricity=0.0, pitch=None, n=4000, sigma=1e-3):
    m = rng.uniform(0, 2 * np.pi, n)
    read = m + eccentricity * np.sin(m + 0.7)
    if pitch is not None:
        read = read + pitch[np.floor(N * m / (2 * np.pi)).astype(int) % N]
    s, c = TRUTH.signals(N * read)
    return m, s + sigma * rng.standard_normal(n), c + sigma * rng.standard_normal(n)


def test_electrical_harmonics_and_eccentricity_inside_their_stderr_over_seeds():
    # vendor tables: offset at N, gain mismatch at 2N, 3rd-harmonic distortion at 4N
    electrical = np.asarray(error_spectrum(TRUTH, 4).amplitude) / N  # mechanical radians
    z = []
    for seed in range(20):
        m, s, c = _scale(np.random.default_rng(seed), eccentricity=ECC)
        out = analyze_periods(s, c, m, periods_per_turn=N)
        row = [(out.eccentricity - ECC) / out.eccentricity_stderr]
        row += [(out.amplitude[k * N - 1] - electrical[k - 1]) / out.amplitude_stderr[k * N - 1]
                for k in (1, 2, 4)]
        z.append(row)
    z = np.asarray(z)
    assert np.all(np.mean(np.abs(z) <= 3, axis=0) >= 0.95)
    assert np.all((np.std(z, axis=0) > 0.7) & (np.std(z, axis=0) < 1.3))
    assert out.at_multiple[N - 1]
    assert not out.at_multiple[0]
    assert dict(out.marked())[4 * N] == "3rd-harmonic distortion"
    # the per-turn calibration removes the eccentricity the per-period one cannot: it is
    # left with the angle noise, 1e-3 / N rad per sample
    assert out.after_turn < 1.1e-3 / N < out.after_period / 2


def test_period_to_period_spread_is_measured():
    ratios = []
    for seed in range(12):
        rng = np.random.default_rng(100 + seed)
        pitch = rng.normal(0, 5e-5, N)
        pitch -= pitch.mean()
        m, s, c = _scale(rng, pitch=pitch)
        out = analyze_periods(s, c, m, periods_per_turn=N)
        ratios.append(out.spread_rms / np.std(pitch))
    # order 1 is removed before the spread (2 of the 16 period means' degrees of freedom)
    assert 0.85 < np.mean(ratios) < 1.3
    m, s, c = _scale(np.random.default_rng(1))
    assert analyze_periods(s, c, m, periods_per_turn=N).spread_rms < 1e-5


def test_calibration_per_period_and_per_turn_give_the_mechanical_angle():
    m, s, c = _scale(np.random.default_rng(3), eccentricity=ECC, sigma=1e-4)
    out = analyze_periods(s, c, m, periods_per_turn=N)
    coarse = m + np.random.default_rng(4).uniform(-0.4, 0.4, m.size) * np.pi / N
    for mode, bound in (("period", 1.5 * ECC), ("turn", 2e-5)):
        angle = out.calibration(mode).correct_coarse(s, c, coarse)  # type: ignore[arg-type]
        error = angle - m
        assert np.sqrt(np.mean((error - error.mean()) ** 2)) < bound, mode
    with pytest.raises(InputError, match="mode"):
        out.calibration("mechanical")  # type: ignore[arg-type]


def test_bad_input_is_named():
    m, s, c = _scale(np.random.default_rng(0), n=500)
    with pytest.raises(InputError, match="periods_per_turn"):
        analyze_periods(s, c, m, periods_per_turn=0)
    with pytest.raises(InputError, match="equal length"):
        analyze_periods(s, c[:-1], m, periods_per_turn=N)
    with pytest.raises(InputError, match="max_order"):
        analyze_periods(s, c, m, periods_per_turn=N, max_order=0)
