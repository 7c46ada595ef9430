"""Drifting parameters: windows of W periods, drift test, time-varying calibration, displacement."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, wrap
from quaderr._errors import InputError
from quaderr.sensor.drift import displacement, fit_windows

SIGMA = 2e-3
PERIODS = 120


def _interferometer(rng, *, drift=0.05, n=24_000):
    """A homodyne capture: the phase runs over 120 periods while sin's offset drifts."""
    time = np.linspace(0.0, 10.0, n)
    phase = 2 * np.pi * PERIODS * (time / 10.0) ** 1.2  # the mirror speeds up a little
    sin_offset = drift * time / 10.0
    truth = Distortion(cos_amplitude=1.1, sin_amplitude=1.0, sin_phase=np.radians(9.0))
    s, c = truth.signals(phase)
    s = s + sin_offset + SIGMA * rng.standard_normal(n)
    c = c + SIGMA * rng.standard_normal(n)
    return time, phase, s, c, sin_offset


def test_window_values_cover_the_truth_and_only_the_drift_is_flagged():
    z, flagged = [], {}
    for seed in range(15):
        time, _, s, c, offset = _interferometer(np.random.default_rng(seed))
        fits = fit_windows(s, c, periods_per_window=10, time=time)
        lo, hi = fits.bounds[:, 0], fits.bounds[:, 1]
        true = np.array([offset[a:b].mean() for a, b in zip(lo, hi, strict=True)])
        z.extend((fits.values["sin_offset"] - true) / fits.stderr["sin_offset"])
        for name in fits.drifting:
            flagged[name] = flagged.get(name, 0) + 1
    assert np.mean(np.abs(z) <= 3) >= 0.95
    assert flagged.get("sin_offset") == 15
    # the constant parameters are flagged at about the test's 1e-3 rate (15 x 5 tests)
    assert sum(v for k, v in flagged.items() if k != "sin_offset") <= 1, flagged
    assert "sin_offset drift" in fits.sentence()
    assert fits.time.size == 12


def test_time_varying_calibration_beats_the_static_one():
    time, phase, s, c, _ = _interferometer(np.random.default_rng(1))
    fits = fit_windows(s, c, periods_per_window=10, time=time)

    def rms(angle):
        e = np.asarray(wrap(angle - phase))
        e = np.asarray(wrap(e - np.angle(np.mean(np.exp(1j * e)))))
        return float(np.sqrt(np.mean(e**2)))

    varying = rms(fits.calibration.correct(s, c, time))
    static = rms(fits.static.correct(s, c))
    assert varying < static / 3
    assert varying < 1.5 * SIGMA  # the angle noise is about SIGMA / amplitude


def test_no_drift_is_reported_as_such():
    time, _, s, c, _ = _interferometer(np.random.default_rng(2), drift=0.0)
    fits = fit_windows(s, c, periods_per_window=20, time=time)
    assert fits.drifting == ()
    assert "one calibration serves" in fits.sentence()


@pytest.mark.parametrize(("passes", "per_radian"), [(2, 4 * np.pi), (1, 2 * np.pi)])
def test_displacement_from_the_phase(passes, per_radian):
    phase = np.linspace(0, 40 * np.pi, 5000)
    out = displacement(np.asarray(wrap(phase)), wavelength=632.8e-9, passes=passes)
    np.testing.assert_allclose(out, phase * 632.8e-9 / per_radian, atol=1e-18)


def test_bad_input_is_named():
    _time, _, s, c, _ = _interferometer(np.random.default_rng(0), n=2000)
    with pytest.raises(InputError, match="periods_per_window"):
        fit_windows(s, c, periods_per_window=0)
    with pytest.raises(InputError, match="larger than the recording"):
        fit_windows(s, c, periods_per_window=500)
    with pytest.raises(InputError, match="too few windows"):
        fit_windows(s, c, periods_per_window=100)
    with pytest.raises(InputError, match="needs a reference"):
        fit_windows(s, c, periods_per_window=10, model="harmonic")
    with pytest.raises(InputError, match="wavelength"):
        displacement(s, wavelength=-1.0)
    with pytest.raises(InputError, match="passes"):
        displacement(s, wavelength=1.0, passes=3)  # type: ignore[arg-type]
