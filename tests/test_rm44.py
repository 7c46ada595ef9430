"""The 24 real RM44 recordings: the exact model of the estimate explains the measured error to
the noise floor, and the harmonic calibration removes most of it, also on unseen data."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from quaderr import exact_error, fit_harmonic, read_recording, wrap
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.recording import Recording

DATA = Path(__file__).parent / "data" / "rm44"
FILES = sorted(p.name for p in DATA.glob("*.csv"))
XS = [name for name in FILES if name.startswith("xs_")]


@pytest.fixture(scope="module")
def recordings() -> dict[str, Recording]:
    return {name: read_recording(DATA / name, preset="rm44") for name in FILES}


def test_all_24_files_are_present():
    assert len(FILES) == 24
    assert len(XS) == 19


@pytest.mark.parametrize("name", FILES)
def test_predicted_error_matches_measured_to_the_noise_floor(recordings, name):
    rec = recordings[name]
    fit = fit_harmonic(rec.sin, rec.cos, rec.reference)
    assert fit.direction == -1  # the README: atan2 decreases as the reference increases
    theta = fit.true_angle(rec.reference)
    measured = wrap(np.arctan2(rec.sin, rec.cos) - theta)
    predicted = exact_error(theta, fit.distortion)
    deviation = float(np.sqrt(np.mean(wrap(measured - predicted) ** 2)))
    # the bar: within 1.2 times the inferred noise floor (rms)
    assert deviation <= 1.2 * fit.angle_noise_rms
    # and the floor itself is the README's ~0.1 deg
    assert 0.07 < np.degrees(fit.angle_noise_rms) < 0.14


@pytest.mark.parametrize("name", XS)
def test_harmonic_calibration_reduces_rms_at_least_2_5_fold(recordings, name):
    rec = recordings[name]
    cal = Calibration.fit(rec, model="harmonic")
    assert cal.assess(rec.sin, rec.cos, rec.reference).improvement >= 2.5


@pytest.mark.parametrize("name", XS)
def test_calibration_holds_on_held_out_samples_of_the_same_recording(recordings, name):
    rec = recordings[name]
    train = Recording(sin=rec.sin[::2], cos=rec.cos[::2], reference=rec.reference[::2])
    cal = Calibration.fit(train, model="harmonic")
    held_out = cal.assess(rec.sin[1::2], rec.cos[1::2], rec.reference[1::2])
    assert held_out.improvement >= 2.5


@pytest.mark.parametrize(("fit_on", "apply_to"), list(itertools.pairwise(XS)))
def test_calibration_transfers_to_the_neighbouring_setting(recordings, fit_on, apply_to):
    # one recording per setting: the nearest other recording is 25 um further along x
    cal = Calibration.fit(recordings[fit_on], model="harmonic")
    other = recordings[apply_to]
    assert cal.assess(other.sin, other.cos, other.reference).improvement >= 2.5
