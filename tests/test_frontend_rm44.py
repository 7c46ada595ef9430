"""All 24 RM44 files with 2.5 V added (issue 13: "What must be shown").

The centre is found as a front-end bias, the attribution of the centred signals no longer
blames the offsets, and the calibration (centre included) corrects the raw signals to the
angle of the centred input, and of the file as recorded, to 1e-9 rad.
"""

from __future__ import annotations

import dataclasses
import warnings
from pathlib import Path

import numpy as np
import pytest

from quaderr import wrap
from quaderr.sensor import (
    Calibration,
    attribute,
    detect_bias,
    fit_harmonic,
    read_recording,
    remove_bias,
    shift_calibration,
)

DATA = Path(__file__).parent / "data" / "rm44"
FILES = sorted(p.name for p in DATA.glob("*.csv"))
RAIL = 2.5


def test_there_are_the_24_files():
    assert len(FILES) == 24


@pytest.mark.parametrize("name", FILES)
def test_rm44_plus_rail(name):
    rec = read_recording(DATA / name, preset="rm44")
    raw = dataclasses.replace(rec, sin=rec.sin + RAIL, cos=rec.cos + RAIL)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        bias = detect_bias(raw.sin, raw.cos, reference=raw.reference)
        naive = fit_harmonic(raw.sin, raw.cos, raw.reference)
        centred_rec = remove_bias(raw, bias)
        centred = fit_harmonic(centred_rec.sin, centred_rec.cos, centred_rec.reference)
        plain = Calibration.fit(rec)
    assert bias.is_bias
    assert not bias.origin_inside
    assert "outside the Lissajous curve" in bias.reason
    # the complaint: as recorded, the offsets take (almost) all of the mean-square error
    assert attribute(naive.distortion).ranked()[0].name == "offsets"
    shares = attribute(centred.distortion)
    assert shares.ranked()[0].name != "offsets"
    names = [c.name for c in shares.contributions]
    assert "offsets" not in names or shares["offsets"].share < 1e-6
    # the calibration of the raw signals includes the centre
    calibration = shift_calibration(Calibration.from_fit(centred, n_samples=rec.n_samples),
                                    bias)
    direct = calibration.correct(raw.sin, raw.cos)
    via_centred = Calibration.from_fit(centred, n_samples=rec.n_samples).correct(
        raw.sin - bias.sin_centre, raw.cos - bias.cos_centre)
    assert float(np.max(np.abs(wrap(direct - via_centred)))) < 1e-9
    assert float(np.max(np.abs(wrap(direct - plain.correct(rec.sin, rec.cos))))) < 1e-9
