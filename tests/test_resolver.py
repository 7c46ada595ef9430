"""Resolver demodulation: synthetic windings on a 5-20 kHz carrier with a known distortion."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.sensor.harmonic import fit_harmonic
from quaderr.sensor.resolver import demodulate

TRUTH = Distortion(cos_offset=0.01, sin_amplitude=0.98, sin_phase=0.02,
                   cos_harmonics={3: (0.005, 0.4)})
KNOWN = {"amplitude_ratio": 0.98, "phase_difference": 0.02, "cos_offset": 0.01,
         "cos_harmonic_3_amplitude": 0.005}


def _resolver(carrier, rate, *, phase, ratio=1.0, seconds=0.2, noise=0.0, rng=None):
    t = np.arange(round(seconds * rate)) / rate
    theta = 2 * np.pi * 15 * t + 0.1
    s, c = TRUTH.signals(theta)
    rng = np.random.default_rng(rng)
    wave = np.cos(2 * np.pi * carrier * t + phase)
    us = ratio * s * wave + noise * rng.standard_normal(t.size)
    uc = ratio * c * wave + noise * rng.standard_normal(t.size)
    excitation = 1.7 * np.cos(2 * np.pi * carrier * t) + 0.2  # any amplitude and offset
    return theta, s, c, us, uc, excitation


@pytest.mark.parametrize(("carrier", "per_period", "phase_deg"),
                         [(5_000, 10, -40.0), (10_000, 15, 25.0), (20_000, 20, 80.0)])
def test_noise_free_resolver_gives_the_envelopes_and_the_phase_shift(carrier, per_period,
                                                                     phase_deg):
    rate = carrier * per_period
    _theta, s, c, us, uc, exc = _resolver(carrier, rate, phase=np.radians(phase_deg), ratio=0.5)
    out = demodulate(us, uc, exc, sample_rate=rate)
    assert out.carrier_frequency == pytest.approx(carrier, rel=1e-8)
    assert np.degrees(out.phase_shift) == pytest.approx(phase_deg, abs=1e-3)
    assert out.quadrature_rms < 1e-4
    # the baseband is k S(theta), k C(theta): to 1e-4 of the amplitude (filter and edges)
    assert np.max(np.abs(out.sin - 0.5 * s[out.index])) < 5e-5
    assert np.max(np.abs(out.cos - 0.5 * c[out.index])) < 5e-5
    assert "Butterworth" in out.filter
    np.testing.assert_allclose(out.time, out.index / rate)


def test_demodulated_distortion_is_recovered_within_its_stderr_over_seeds():
    z: dict[str, list[float]] = {}
    for seed in range(30):
        theta, _, _, us, uc, exc = _resolver(10_000, 150_000, phase=0.4, noise=3e-3, rng=seed)
        out = demodulate(us, uc, exc, sample_rate=150_000)
        fit = fit_harmonic(out.sin, out.cos, theta[out.index], harmonics=3)
        for name, value in KNOWN.items():
            z.setdefault(name, []).append((fit.parameter(name) - value) / fit.stderr[name])
    for name, values in z.items():
        assert np.mean(np.abs(values) <= 3) >= 0.9, name
        assert 0.7 < np.std(values) < 1.35, (name, np.std(values))


def test_a_winding_with_its_own_phase_shows_in_the_quadrature_residual():
    _theta, _s, c, us, _, exc = _resolver(10_000, 150_000, phase=0.3)
    t = np.arange(us.size) / 150_000
    uc = c * np.cos(2 * np.pi * 10_000 * t + 0.5)  # 11 deg more than the sin winding
    out = demodulate(us, uc, exc, sample_rate=150_000)
    assert out.quadrature_rms > 0.05


def test_bad_input_is_named():
    _, _, _, us, uc, exc = _resolver(10_000, 150_000, phase=0.0, seconds=0.02)
    with pytest.raises(InputError, match="sample_rate"):
        demodulate(us, uc, exc, sample_rate=0)
    with pytest.raises(InputError, match="equal lengths"):
        demodulate(us, uc[:-1], exc, sample_rate=150_000)
    with pytest.raises(InputError, match="constant"):
        demodulate(us, uc, np.ones_like(exc), sample_rate=150_000)
    with pytest.raises(InputError, match="cutoff"):
        demodulate(us, uc, exc, sample_rate=150_000, cutoff=20_000)
    with pytest.raises(InputError, match="at least 4"):
        demodulate(*_resolver(10_000, 30_000, phase=0.0, seconds=0.02)[3:],
                   sample_rate=30_000)  # 3 samples per period
