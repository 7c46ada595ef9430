"""The noise floor of a coarse ADC: the rounding stated, not counted twice (issue 13, item 7)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.sensor import fit_harmonic
from quaderr.sensor.analysis import analyze_recording, angle_noise, rounding_noise
from quaderr.sensor.frontend import angle_quantisation_noise
from quaderr.sensor.recording import Recording

TRUTH = Distortion(cos_offset=0.02, sin_offset=-0.01, sin_amplitude=0.97, sin_phase=0.05,
                   cos_harmonics={3: (0.01, 0.3)})
FULL_SCALE = 5.0  # volts over the ADC's range; the signals' amplitude is about 1 V


def _adc(bits: int, noise_lsb: float, *, seed: int, n: int = 4000,
         reference: bool = True) -> tuple[Recording, np.ndarray, float, float]:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0.0, 2 * math.pi, n)
    s, c = TRUTH.signals(theta)
    step = FULL_SCALE / 2**bits
    sigma = noise_lsb * step
    s = np.round((np.asarray(s) + sigma * rng.standard_normal(n)) / step) * step + 2.5
    c = np.round((np.asarray(c) + sigma * rng.standard_normal(n)) / step) * step + 2.5
    rec = Recording(sin=s - 2.5, cos=c - 2.5, reference=theta if reference else None,
                    source=f"adc{bits}")
    return rec, theta, step, sigma


def _analyze(rec: Recording, **options: object):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return analyze_recording(rec, **options)  # type: ignore[arg-type]


@pytest.mark.parametrize("bits", [6, 8])
@pytest.mark.parametrize("noise_lsb", [0.2, 2.0])
def test_the_floor_holds_the_rounding_once_and_predicts_the_corrected_error(bits, noise_lsb):
    rec, theta, step, sigma = _adc(bits, noise_lsb, seed=bits * 10 + int(noise_lsb * 10))
    a = _analyze(rec)
    noise = a.noise
    assert noise.adc_steps == pytest.approx((step, step), rel=1e-9)
    # the rounding component, projected on the fitted curve, is Delta^2/12 per channel
    rounding = rounding_noise(TRUTH, theta, step, step)
    assert noise.quantisation_rms == pytest.approx(rounding, rel=0.02)
    assert noise.quantisation_rms == pytest.approx(
        angle_quantisation_noise(step, step, TRUTH.sin_amplitude, TRUTH.cos_amplitude), rel=0.03)
    # the floor is analogue + rounding in quadrature: the rounding is in the residuals once
    analogue = rounding_noise(TRUTH, theta, math.sqrt(12) * sigma, math.sqrt(12) * sigma)
    expected = math.hypot(analogue, rounding)
    assert a.noise_floor == pytest.approx(expected, rel=0.06)
    if noise_lsb < 1:  # adding Delta^2/12 again would be 30 % too high here
        assert a.noise_floor < 0.85 * math.hypot(expected, rounding)
    assert not noise.raised_to_quantisation
    assert noise.analog_rms == pytest.approx(analogue, rel=0.25, abs=0.1 * rounding)
    assert "not added again" in noise.method
    # the stated floor predicts the measured error: measured - predicted, and after correction
    assert a.prediction_ratio == pytest.approx(1.0, abs=0.08)
    cv = a.out_of_sample
    p = 2 * cv.in_sample_harmonics + 1
    expected_out = a.noise_floor * math.sqrt(1 + p / (cv.n_samples * (cv.folds - 1) / cv.folds))
    assert cv.rms_out_of_sample == pytest.approx(expected_out, rel=0.08)


def test_without_a_reference_the_ellipse_floor_also_holds_the_rounding():
    rec, theta, step, sigma = _adc(6, 0.2, seed=3, reference=False)
    a = _analyze(rec)
    rounding = rounding_noise(TRUTH, theta, step, step)
    assert a.noise.quantisation_rms == pytest.approx(rounding, rel=0.05)
    analogue = rounding_noise(TRUTH, theta, math.sqrt(12) * sigma, math.sqrt(12) * sigma)
    assert a.noise_floor == pytest.approx(math.hypot(analogue, rounding), rel=0.1)


def test_residuals_below_the_rounding_raise_the_floor_to_it():
    rng = np.random.default_rng(5)
    theta = rng.uniform(0.0, 2 * math.pi, 2000)
    s, c = TRUTH.signals(theta)
    rec = Recording(sin=np.asarray(s) + 1e-6 * rng.standard_normal(2000),
                    cos=np.asarray(c) + 1e-6 * rng.standard_normal(2000), reference=theta)
    assert _analyze(rec).noise.quantisation_rms is None  # continuous values: no ADC grid
    a = _analyze(rec, adc_steps=(0.01, 0.02))
    assert a.noise.raised_to_quantisation
    assert a.noise_floor == a.noise.quantisation_rms
    assert a.noise_floor == pytest.approx(rounding_noise(TRUTH, theta, 0.01, 0.02), rel=0.01)
    assert a.noise.residual_rms == pytest.approx(1e-6, rel=0.1)
    assert "the floor is the rounding noise" in a.noise.method
    assert _analyze(rec, adc_steps=None).noise_floor == a.noise.residual_rms


@pytest.mark.parametrize("bad", ["coarse", (0.1,), (0.1, -1.0), (math.nan, 0.1), 3.0])
def test_bad_adc_steps_are_named(bad):
    rec, *_ = _adc(8, 1.0, seed=1, n=200)
    with pytest.raises(InputError, match="adc_steps"):
        analyze_recording(rec, adc_steps=bad)


@pytest.mark.parametrize(("bits", "noise_lsb"), [(6, 0.2), (8, 2.0)])
def test_the_floor_covers_analogue_plus_rounding_over_seeds(bits, noise_lsb):
    """The residual floor (what analyze's floor is unless raised) over seeds, K = 3."""
    z, doubled = [], []
    for seed in range(20):
        rec, theta, step, sigma = _adc(bits, noise_lsb, seed=100 + seed, n=2000)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            noise = angle_noise(fit_harmonic(rec.sin, rec.cos, theta, harmonics=3), theta)
        rounding = rounding_noise(TRUTH, theta, step, step)
        analogue = rounding_noise(TRUTH, theta, math.sqrt(12) * sigma, math.sqrt(12) * sigma)
        expected = math.hypot(analogue, rounding)
        stderr = expected / math.sqrt(2 * noise.degrees_of_freedom)  # of an rms estimate
        z.append((noise.angle_rms - expected) / stderr)
        doubled.append((noise.angle_rms - math.hypot(expected, rounding)) / stderr)
    assert np.mean(np.abs(z) <= 3.0) >= 0.95
    if noise_lsb < 1:  # the rounding added twice would be tens of standard errors off
        assert np.all(np.abs(doubled) > 10)


@pytest.mark.parametrize(("noise_lsb", "undithered"), [(0.05, True), (0.3, True), (1.0, False),
                                                        (2.0, False)])
def test_undithered_rounding_is_flagged(noise_lsb, undithered):
    """Analogue noise below half a step leaves the rounding deterministic: flagged, since the
    standard errors assume random noise (half a step = sqrt(12)/2 rounding rms)."""
    rec, _, _, _ = _adc(8, noise_lsb, seed=7, n=20_000)
    a = _analyze(rec)
    assert a.noise.rounding_undithered is undithered
    from quaderr.sensor.report import _rounding_text
    assert ("too little to dither" in _rounding_text(a)) is undithered
