"""The calibration file, version 2: kinds, the migration from version 1, loading any kind."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quaderr._errors import InputError
from quaderr.sensor import Calibration, load_calibration
from quaderr.sensor.calibration_schema import CALIBRATION_VERSION, upgrade

V1 = Path(__file__).parent / "data" / "calibration"


def test_a_version_1_file_still_loads_and_corrects_as_it_did():
    # written by the version-1 code (tests/data/calibration/make_v1.py), with its own output
    text = (V1 / "calibration_v1.json").read_text()
    assert json.loads(text)["version"] == 1
    assert "kind" not in json.loads(text)
    table = np.loadtxt(V1 / "calibration_v1_angles.csv", delimiter=",", skiprows=1)
    for loaded in (Calibration.from_json(text), load_calibration(text)):
        assert isinstance(loaded, Calibration)
        assert loaded.model == "harmonic"
        assert loaded.harmonics == 3
        # the same table is rebuilt from the stored model: the same angles, to rounding
        np.testing.assert_allclose(loaded.correct(table[:, 0], table[:, 1]), table[:, 2],
                                   rtol=0, atol=1e-13)
        record = loaded.to_dict()
        assert (record["version"], record["kind"]) == (CALIBRATION_VERSION, "static")
        assert CALIBRATION_VERSION == 2


def test_migration_adds_the_kind_and_keeps_every_field():
    old = json.loads((V1 / "calibration_v1.json").read_text())
    new = upgrade(old)
    assert new == {**old, "version": 2, "kind": "static"}
    assert old["version"] == 1  # the input is not modified


@pytest.mark.parametrize(("change", "message"), [
    ({"kind": "spline"}, "kind must be one of"),
    ({"kind": None}, "kind must be one of"),
    ({"version": 3}, "newer than this quaderr"),
])
def test_bad_kinds_and_versions_are_named(change, message):
    record = {**json.loads((V1 / "calibration_v1.json").read_text()), "version": 2,
              "kind": "static", **change}
    with pytest.raises(InputError, match=message):
        load_calibration(json.dumps(record))
