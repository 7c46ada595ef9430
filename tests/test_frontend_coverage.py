"""Rail-referenced signals with known truth: the centre and the centred distortion are
recovered inside their standard errors over seeds (the coverage rule of the diagnosis issue),
and a coarse ADC's step and levels exactly."""

from __future__ import annotations

import math
import warnings

import numpy as np

from quaderr import Distortion
from quaderr.sensor import detect_bias, detect_quantisation, fit_harmonic, remove_bias
from quaderr.sensor.recording import Recording

RAIL = (2.5, 2.45)  # (cos, sin) volts: a mid-supply front end
TRUTH = Distortion(cos_offset=RAIL[0], sin_offset=RAIL[1], cos_amplitude=1.1,
                   sin_amplitude=1.06, sin_phase=math.radians(9.0),
                   sin_harmonics={3: (0.01, 0.2)})


def test_centre_and_centred_parameters_cover_the_truth_over_seeds():
    z: dict[str, list[float]] = {}
    for seed in range(40):
        rng = np.random.default_rng(seed)
        theta = rng.uniform(-math.pi, math.pi, 1000)
        s, c = TRUTH.signals(theta)
        s = s + 2e-3 * rng.standard_normal(theta.size)
        c = c + 2e-3 * rng.standard_normal(theta.size)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            bias = detect_bias(s, c, reference=theta, harmonics=3)
            rec = remove_bias(Recording(sin=s, cos=c, reference=theta), bias)
            fit = fit_harmonic(rec.sin, rec.cos, rec.reference, harmonics=3)
        assert bias.is_bias
        assert not bias.origin_inside
        z.setdefault("cos_centre", []).append((bias.cos_centre - RAIL[0]) / bias.cos_centre_stderr)
        z.setdefault("sin_centre", []).append((bias.sin_centre - RAIL[1]) / bias.sin_centre_stderr)
        for name, true in (("amplitude_ratio", 1.06 / 1.1),
                           ("phase_difference", math.radians(9.0))):
            z.setdefault(name, []).append((fit.parameter(name) - true) / fit.stderr[name])
        amplitude, _ = fit.distortion.sin_harmonics[3]
        z.setdefault("sin_harmonic_3", []).append(
            (amplitude - 0.01) / fit.stderr["sin_harmonic_3_amplitude"])
        # the centred signals have no offset left in the model
        assert abs(fit.distortion.cos_offset) < 1e-12
        assert abs(fit.distortion.sin_offset) < 1e-12
    for name, values in z.items():
        values_a = np.abs(np.asarray(values))
        assert np.mean(values_a <= 3.0) >= 0.95, (name, values_a.max())
        assert 0.5 < float(np.sqrt(np.mean(np.square(values)))) < 1.6, name  # stderr not inflated


def test_coarse_adc_step_and_levels_are_exact():
    rng = np.random.default_rng(3)
    for bits in (6, 8, 10, 12):
        step = 5.0 / 2**bits
        theta = rng.uniform(-math.pi, math.pi, 5000)
        s, _ = TRUTH.signals(theta)
        codes = np.round((s + 0.3 * step * rng.standard_normal(theta.size)) / step)
        q = detect_quantisation(codes * step)
        assert q.coarse
        assert math.isclose(q.step, step, rel_tol=1e-9)
        assert q.levels_spanned == int(codes.max() - codes.min()) + 1
        assert q.levels_used == np.unique(codes).size
        assert math.isclose(q.noise_rms, step / math.sqrt(12), rel_tol=1e-9)
