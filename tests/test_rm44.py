"""The 24 real RM44 recordings: the exact model of the estimate explains the measured error to
the noise floor, and the harmonic calibration removes most of it, also on unseen data."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

from quaderr import exact_error, fit_harmonic, read_recording, wrap
from quaderr.sensor.analysis import angle_noise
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
    # The noise floor is the fit's residuals projected onto the angle (analyze's floor).  What
    # the exact model leaves of the measured error is that same noise, in sample: expected
    # sqrt((N - p)/N) = 0.99 of the floor; measured 0.984 .. 0.993 over the 24 files.  (The
    # per-channel noise over the amplitude overstates the floor: there the ratio is 0.81-0.91.)
    floor = angle_noise(fit, rec.reference).angle_rms
    assert 0.95 * floor <= deviation <= 1.02 * floor
    # and the floor itself is the README's 0.08 .. 0.12 deg
    assert 0.07 < np.degrees(floor) < 0.13


@pytest.mark.parametrize("name", XS)
def test_harmonic_calibration_reduces_rms_at_least_2_5_fold(recordings, name):
    rec = recordings[name]
    cal = Calibration.fit(rec, model="harmonic")
    assert cal.assess(rec.sin, rec.cos, rec.reference).improvement >= 2.5
    # the README: the table's own error is 3e-8 .. 7e-8 rad on these recordings
    assert 2e-8 < cal.table_error < 8e-8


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
