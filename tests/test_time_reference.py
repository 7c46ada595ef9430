"""Time as the reference: speed and periodic error separate over several turns."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion, error_spectrum
from quaderr._errors import InputError
from quaderr.sensor import read_recording
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.time_reference import fit_time_reference

DATA = Path(__file__).parent / "data" / "rm44"
TRUTH = Distortion(cos_offset=0.01, sin_offset=-0.005, sin_amplitude=1.02, sin_phase=0.01,
                   cos_harmonics={3: (0.004, 0.3)})
SIGMA = 1e-3


def _spin(rng, theta, distortion=TRUTH):
    s, c = distortion.signals(theta)
    return s + SIGMA * rng.standard_normal(theta.size), c + SIGMA * rng.standard_normal(theta.size)


def _rms_vs_truth(psi, theta):
    """rms of the corrected angle against the truth, direction and zero removed."""
    out = []
    for sign in (1, -1):
        e = np.unwrap(psi - sign * theta)
        out.append(np.sqrt(np.mean((e - e.mean()) ** 2)))
    return min(out)


def test_error_harmonics_are_recovered_within_their_stderr_over_seeds():
    # cubic angle (linear acceleration changing): exactly the polynomial model of order 3
    amplitudes = np.asarray(error_spectrum(TRUTH, 4).amplitude)
    t = np.linspace(0.0, 2.0, 3000)
    theta = 0.3 + 2 * np.pi * 2.5 * t + 0.4 * t**2 - 0.05 * t**3
    z = []
    for seed in range(40):
        s, c = _spin(np.random.default_rng(seed), theta)
        fit = fit_time_reference(s, c, t, order=3, n_harmonics=6, ellipse_first=False)
        z.append((fit.error_amplitude[:4] - amplitudes) / fit.error_amplitude_stderr[:4])
    z = np.asarray(z)
    coverage = np.mean(np.abs(z) <= 3.0, axis=0)
    assert np.all(coverage >= 0.95), coverage
    spread = np.std(z, axis=0)
    assert np.all((spread > 0.75) & (spread < 1.3)), spread
    assert fit.min_separation > 0.9  # five turns
    assert "separated well" in fit.sentence()


def test_speed_ripple_is_followed_by_a_spline_and_the_calibration_reaches_the_noise():
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 3.0, 6000)
    w = 2 * np.pi * 2.0
    ripple = 0.05 * w / (2 * np.pi * 1.3 / 3.0)  # 5 % speed ripple, 1.3 cycles per record
    theta = w * t + ripple * np.sin(2 * np.pi * 1.3 * t / 3.0)
    s, c = _spin(rng, theta)
    raw = _rms_vs_truth(np.arctan2(s, c), theta)
    good = fit_time_reference(s, c, t, basis="spline", order=8)
    after = _rms_vs_truth(good.calibration(s, c).correct(s, c), theta)
    assert good.residual_rms < 1.3 * good.noise_floor
    # the noise floor from second differences is the noise put in (1e-3 per channel)
    assert good.noise_floor == pytest.approx(SIGMA, rel=0.1)
    assert after < 1.5 * SIGMA
    assert after < raw / 5
    # a model too simple for the ripple says so, and calibrates badly
    poor = fit_time_reference(s, c, t, order=1)
    assert "too simple" in poor.sentence()
    assert _rms_vs_truth(poor.calibration(s, c).correct(s, c), theta) > 10 * after


def test_one_turn_with_a_cubic_is_reported_as_poorly_separated():
    t = np.linspace(0.0, 1.0, 1000, endpoint=False)
    s, c = _spin(np.random.default_rng(2), 2 * np.pi * t)
    fit = fit_time_reference(s, c, t, order=3)
    assert fit.min_separation < 0.2
    assert "poorly" in fit.sentence()
    linear = fit_time_reference(s, c, t, order=1)
    assert linear.min_separation > fit.min_separation


@pytest.mark.parametrize("name", ["xs_000u.csv", "xs_325u.csv", "xd_999u.csv"])
def test_rm44_time_based_calibration_is_limited_by_the_motor(name):
    rec = read_recording(DATA / name, preset="rm44")
    ref = np.unwrap(rec.reference)
    motor = np.std(ref - np.polyval(np.polyfit(rec.time, ref, 1), rec.time))  # ~0.21 deg
    fit = fit_time_reference(rec.sin, rec.cos, rec.time, order=1)
    timed = _rms_vs_truth(fit.calibration(rec.sin, rec.cos).correct(rec.sin, rec.cos), ref)
    referenced = _rms_vs_truth(Calibration.fit(rec).correct(rec.sin, rec.cos), ref)
    assert referenced < timed
    # a constant-speed time reference leaves the motor's own deviation and little more
    assert timed < 1.25 * np.hypot(motor, referenced)
    assert fit.turns == pytest.approx(1.0, abs=0.01)


def test_bad_input_is_named():
    t = np.linspace(0, 1, 200)
    s, c = np.sin(2 * np.pi * 3 * t), np.cos(2 * np.pi * 3 * t)
    with pytest.raises(InputError, match="basis"):
        fit_time_reference(s, c, t, basis="fourier")  # type: ignore[arg-type]
    with pytest.raises(InputError, match="order"):
        fit_time_reference(s, c, t, order=0)
    with pytest.raises(InputError, match="increasing"):
        fit_time_reference(s, c, t[::-1])
    with pytest.raises(InputError, match="turn"):
        fit_time_reference(np.sin(t), np.cos(t), t)
