"""Front ends: rail-referenced (biased) signals, differential pairs, coarse ADCs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion, wrap
from quaderr._errors import InputError
from quaderr.sensor import read_recording
from quaderr.sensor.analysis import analyze_recording
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.frontend import (
    angle_quantisation_noise,
    detect_bias,
    detect_quantisation,
    differential,
    read_differential,
    remove_bias,
    shift_calibration,
)
from quaderr.sensor.recording import Recording

DATA = Path(__file__).parent / "data" / "rm44"
RAIL = 2.5  # volts added to the RM44 channels, as a mid-supply front end would


def _railed(rec: Recording, volts: float = RAIL) -> Recording:
    return dataclasses.replace(rec, sin=rec.sin + volts, cos=rec.cos + volts)


@pytest.mark.parametrize("name", ["xs_000u.csv", "xd_999u.csv"])
def test_rm44_plus_rail_is_a_bias_and_the_attribution_no_longer_blames_the_offsets(name):
    rec = read_recording(DATA / name, preset="rm44")
    raw = _railed(rec)
    bias = detect_bias(raw.sin, raw.cos, reference=raw.reference)
    assert bias.is_bias
    assert not bias.origin_inside
    assert "outside the Lissajous curve" in bias.reason
    # the centre found is the 2.5 V added plus the file's own small offset, to its stderr
    own = detect_bias(rec.sin, rec.cos, reference=rec.reference)
    assert not own.is_bias
    assert own.origin_inside
    assert bias.cos_centre - RAIL == pytest.approx(own.cos_centre, abs=1e-9)
    assert bias.sin_centre - RAIL == pytest.approx(own.sin_centre, abs=1e-9)
    naive = analyze_recording(raw)
    assert naive.attribution.ranked()[0].name == "offsets"
    centred = analyze_recording(remove_bias(raw, bias))
    names = [item.name for item in centred.attribution.contributions]
    assert "offsets" not in names or centred.attribution["offsets"].share < 1e-6
    assert centred.attribution.ranked()[0].name != "offsets"
    # the calibration includes the centre: raw signals give the centred input's angle
    calibration = shift_calibration(centred.calibration, bias)
    direct = calibration.correct(raw.sin, raw.cos)
    reference = centred.calibration.correct(raw.sin - bias.sin_centre, raw.cos - bias.cos_centre)
    assert np.max(np.abs(wrap(direct - reference))) < 1e-9
    # and equals the calibration of the recording as it was (the rail changes nothing)
    plain = Calibration.fit(rec).correct(rec.sin, rec.cos)
    assert np.max(np.abs(wrap(direct - plain))) < 1e-9


def _adc(x: np.ndarray, bits: int, full_scale: float = 5.0) -> np.ndarray:
    step = full_scale / 2**bits
    return np.clip(np.round(x / step), 0, 2**bits - 1) * step


def test_synthetic_0_to_5_volt_12_bit_pair_recovers_the_quadrature_error():
    rng = np.random.default_rng(7)
    truth = Distortion(cos_amplitude=1.1, sin_amplitude=1.1, sin_phase=np.radians(9.0))
    n = 20_000
    theta = np.sort(rng.uniform(-np.pi, np.pi, n))
    s, c = truth.signals(theta)
    noise = 2e-3  # analogue noise, about 1.6 LSB: dithers the ADC
    sin = _adc(2.4 + s + noise * rng.standard_normal(n), 12)
    cos = _adc(2.4 + c + noise * rng.standard_normal(n), 12)
    q = detect_quantisation(sin)
    assert q.coarse
    assert q.step == pytest.approx(5.0 / 4096, rel=1e-9)
    assert q.levels_spanned == pytest.approx(2.2 / q.step + 1, abs=20)
    bias = detect_bias(sin, cos)
    assert bias.is_bias
    assert abs(bias.cos_centre - 2.4) < 3 * bias.cos_centre_stderr + q.step  # ellipse centre
    raw = Recording(sin=sin, cos=cos, reference=theta)
    naive = analyze_recording(raw)
    assert naive.attribution["offsets"].share > 0.9  # the complaint of the issue
    centred = analyze_recording(remove_bias(raw, bias))
    fit = centred.harmonic
    assert fit is not None
    top = centred.attribution.ranked()[0]
    assert top.name == "phase"
    assert top.share > 0.95
    z = (fit.parameter("phase_difference") - np.radians(9.0)) / fit.stderr["phase_difference"]
    assert abs(z) < 3.0
    calibration = shift_calibration(centred.calibration, bias)
    raw_angle = calibration.correct(sin, cos)
    centred_angle = centred.calibration.correct(sin - bias.sin_centre, cos - bias.cos_centre)
    assert np.max(np.abs(wrap(raw_angle - centred_angle))) < 1e-9


def test_small_offsets_stay_sensor_offsets():
    theta = np.linspace(0, 2 * np.pi, 500, endpoint=False)
    s, c = Distortion(cos_offset=0.1, sin_offset=-0.2).signals(theta)
    bias = detect_bias(s, c)
    assert not bias.is_bias
    assert bias.origin_inside
    assert bias.offset_ratio == pytest.approx(0.2, abs=1e-9)
    assert "kept as a sensor offset" in bias.reason
    # inside the curve but above the threshold: a bias all the same
    s, c = Distortion(cos_offset=0.6).signals(theta)
    bias = detect_bias(s, c)
    assert bias.origin_inside
    assert bias.is_bias
    assert "above 0.5" in bias.reason


def _pairs(rng, n, ripple_sin, ripple_cos, sigma=1e-3):
    theta = rng.uniform(-np.pi, np.pi, n)
    s, c = Distortion(sin_amplitude=0.5, cos_amplitude=0.5).signals(theta)
    cm_s = 2.5 + ripple_sin * np.cos(2 * theta + 0.3)
    cm_c = 2.5 + ripple_cos * np.sin(theta)
    members = [cm_s + s / 2, cm_s - s / 2, cm_c + c / 2, cm_c - c / 2]
    members = [m + sigma * rng.standard_normal(n) for m in members]
    return theta, members


def test_differential_ripple_is_recovered_within_its_stderr_over_seeds():
    z_sin, z_cos, z_mean = [], [], []
    for seed in range(100):
        rng = np.random.default_rng(seed)
        theta, members = _pairs(rng, 2000, 0.01, 0.004)
        out = differential(*members, reference=theta, n_harmonics=3)
        z_sin.append((out.sin_common.ripple[1] - 0.01) / out.sin_common.ripple_stderr[1])
        z_cos.append((out.cos_common.ripple[0] - 0.004) / out.cos_common.ripple_stderr[0])
        z_mean.append((out.sin_common.mean - 2.5) / out.sin_common.mean_stderr)
    for z in (z_sin, z_cos, z_mean):
        assert np.mean(np.abs(z) <= 3) >= 0.95
        assert 0.8 < np.std(z) < 1.25


def test_differential_differences_and_diagnosis():
    rng = np.random.default_rng(3)
    _theta, members = _pairs(rng, 4000, 0.01, 0.0)
    out = differential(*members)  # no reference: against the ellipse-corrected angle
    assert out.angle_source == "ellipse"
    np.testing.assert_allclose(out.sin, members[0] - members[1])
    assert out.sin_common.significant() == (2,)
    assert out.cos_common.significant() == ()
    assert "sin pair ripples at harmonic(s) 2" in out.diagnosis()
    _theta, members = _pairs(rng, 4000, 0.0, 0.0)
    assert "common mode flat" in differential(*members).diagnosis()


def test_read_differential_from_a_csv(tmp_path):
    rng = np.random.default_rng(5)
    theta, members = _pairs(rng, 500, 0.02, 0.0)
    path = tmp_path / "pairs.csv"
    table = np.column_stack([*members, theta])
    np.savetxt(path, table, delimiter=",", header="a,b,c,d,ref", comments="")
    cols = {"sin_p": "a", "sin_n": "b", "cos_p": "c", "cos_n": "d", "reference": "ref"}
    rec, out = read_differential(path, columns=cols, reference_unit="rad")
    np.testing.assert_allclose(rec.sin, members[0] - members[1], atol=1e-12)
    assert rec.metadata["differential"]["cos_n"] == "d"
    assert out.angle_source == "reference"
    assert 2 in out.sin_common.significant()
    with pytest.raises(InputError, match="missing"):
        read_differential(path, columns={"sin_p": "a", "sin_n": "b", "cos_p": "c"})


def test_angle_quantisation_noise_matches_rounding():
    rng = np.random.default_rng(11)
    n = 200_000
    theta = rng.uniform(-np.pi, np.pi, n)
    a1, b1 = 0.9, 1.1
    c = a1 * np.cos(theta) + 0.02 * rng.standard_normal(n)  # dither: rounding is uniform
    s = b1 * np.sin(theta) + 0.02 * rng.standard_normal(n)
    step = 2.0 / 2**8
    sq, cq = np.round(s / step) * step, np.round(c / step) * step
    measured = np.sqrt(np.mean(wrap(np.arctan2(sq, cq) - np.arctan2(s, c)) ** 2))
    predicted = angle_quantisation_noise(step, step, b1, a1)
    assert measured == pytest.approx(predicted, rel=0.02)  # 2e5 samples: ~0.3 % sampling spread
    q = detect_quantisation(sq)
    assert q.coarse
    assert q.step == pytest.approx(step, rel=1e-9)
    assert q.noise_rms == pytest.approx(step / np.sqrt(12), rel=1e-12)


def test_continuous_values_are_not_coarse_and_bad_input_is_named():
    rng = np.random.default_rng(0)
    q = detect_quantisation(rng.standard_normal(1000))
    assert not q.coarse
    assert np.isnan(q.step)
    q = detect_quantisation(np.round(rng.standard_normal(1000) * 2**15))  # 16-bit-ish
    assert not q.coarse
    assert q.step == 1.0
    with pytest.raises(InputError, match="constant"):
        detect_quantisation(np.ones(100))
    with pytest.raises(InputError, match="threshold"):
        detect_bias(np.ones(100), np.ones(100), threshold=-1)
    with pytest.raises(InputError, match="equal lengths"):
        differential(np.ones(100), np.ones(100), np.ones(100), np.ones(99))
    with pytest.raises(InputError, match="sin_step"):
        angle_quantisation_noise(float("nan"), 1.0, 1.0, 1.0)
