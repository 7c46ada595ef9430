"""Rail-referenced units in a fleet: centred, judged like centred units, the bias reported.

Issue 13: ``fleet`` treats a centre outside the Lissajous curve (or offsets above half the
amplitude) as a front-end bias, judges the centred signals and says so in one line.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fleet_data import good_distortions
from quaderr.cli import main
from quaderr.fleet import run, simulate_recordings
from quaderr.model import wrap
from quaderr.sensor import Calibration, read_recording

RAIL = 2.5  # volts: a mid-supply front end
N_UNITS = 8
RAILED = (0, 2, 3, 5, 6)  # units whose signals sit around the rail
SAME_UNDER_CENTRING = ("cos_amplitude", "sin_amplitude", "cos_phase_deg", "sin_phase_deg",
                       "amplitude_ratio", "phase_difference_deg", "reference_offset_deg",
                       "noise_rms", "angle_noise_rms_deg", "harmonics", "direction")


def _write(path: Path, reference: np.ndarray, sin: np.ndarray, cos: np.ndarray) -> None:
    with path.open("w") as handle:
        handle.write("reference,sin,cos\n")
        np.savetxt(handle, np.column_stack([reference, sin, cos]), fmt="%.17g", delimiter=",")


def _columns(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return data[:, 0], data[:, 1], data[:, 2]


@pytest.fixture(scope="module")
def lots(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    root = tmp_path_factory.mktemp("bias")
    original = root / "original"
    units = simulate_recordings(good_distortions(N_UNITS, seed=11), original, samples=400,
                                noise=2e-4, rng=11)
    rail = root / "rail"
    rail.mkdir()
    for i, path in enumerate(units):
        ref, s, c = _columns(path)
        shift = RAIL if i in RAILED else 0.0
        _write(rail / path.name, ref, s + shift, c + shift)
    tables = {"original": run([original], out=root / "out-original", workers=1),
              "rail": run([rail], out=root / "out-rail", workers=1)}
    rail_rows = tables["rail"].to_pylist()
    # the centred lot: each rail unit minus the centre the fleet found (an AC-coupled capture)
    centred = root / "centred"
    centred.mkdir()
    for row, path in zip(rail_rows, units, strict=True):
        ref, s, c = _columns(rail / path.name)
        if row["bias_detected"]:
            s, c = s - row["bias_sin_centre"], c - row["bias_cos_centre"]
        _write(centred / path.name, ref, s, c)
    tables["centred"] = run([centred], out=root / "out-centred", workers=1)
    tables["kept"] = run([rail], out=root / "out-kept", workers=1, centre=False)
    return {"root": root, "rail_dir": rail, "units": units,
            **{k: v.to_pylist() for k, v in tables.items()}}


def _close(a: object, b: object, rel: float = 1e-9, abs_: float = 1e-12) -> bool:
    return bool(np.isclose(float(a), float(b), rtol=rel, atol=abs_))  # type: ignore[arg-type]


def test_rail_units_are_detected_and_the_centre_is_reported(lots):
    rail, original = lots["rail"], lots["original"]
    for i, (r, o) in enumerate(zip(rail, original, strict=True)):
        assert r["status"] == o["status"] == "ok"
        assert r["bias_detected"] is (i in RAILED)
        assert r["bias_removed"] is (i in RAILED)
        assert o["bias_detected"] is False
        assert o["bias_removed"] is False
        # the centre found: the rail plus the unit's own offset, to rounding
        shift = RAIL if i in RAILED else 0.0
        assert r["bias_cos_centre"] == pytest.approx(o["cos_offset"] + shift, abs=1e-9)
        assert r["bias_sin_centre"] == pytest.approx(o["sin_offset"] + shift, abs=1e-9)
        assert o["bias_cos_centre"] == o["cos_offset"]  # reported for every unit
        if i in RAILED:
            assert "outside the Lissajous curve" in r["bias_reason"]
            assert not r["bias_origin_inside"]
            assert r["bias_offset_ratio"] > 2
        else:
            assert "kept as a sensor offset" in r["bias_reason"]


def test_rail_fleet_gives_the_centred_fleets_parameters_and_errors(lots):
    rail, original, centred = lots["rail"], lots["original"], lots["centred"]
    figures = [k for k, v in rail[0].items()
               if isinstance(v, float) and k not in ("seconds",) and not k.startswith("bias_")]
    assert "error_after_rms_deg" in figures
    assert "cos_harmonic_3_amplitude" in figures
    for r, o, c in zip(rail, original, centred, strict=True):
        # against the centred lot: every figure, to 1e-9 relative (offsets ~0: 1e-12 absolute)
        for key in figures:
            assert _close(r[key], c[key]), (r["name"], key, r[key], c[key])
        # against the lot as simulated: all but the offsets (now part of the centre) and the
        # raw-atan2 error (of the centred signals, without the unit's own offset)
        for key in figures:
            if key.startswith(("cos_offset", "sin_offset", "error_before")) and r["bias_removed"]:
                continue
            if key.startswith("cos_offset") or key.startswith("sin_offset"):
                assert _close(r[key], o[key], abs_=1e-9), (r["name"], key)
                continue
            assert _close(r[key], o[key]), (r["name"], key, r[key], o[key])
        for key in SAME_UNDER_CENTRING:
            assert _close(r[key], o[key])
        if r["bias_removed"]:
            assert abs(r["cos_offset"]) < 1e-9
            assert abs(r["sin_offset"]) < 1e-9
        # out-of-sample error after calibration: unchanged by the rail
        assert _close(r["error_after_rms_deg"], o["error_after_rms_deg"])


def test_the_calibration_of_a_rail_unit_corrects_its_raw_signals(lots):
    root, rail = lots["root"], lots["rail_dir"]
    row = lots["rail"][RAILED[0]]
    text = (root / "out-rail" / "calibrations" / row["calibration"]).read_text()
    calibration = Calibration.from_json(text)
    raw = read_recording(rail / row["name"])
    centred_row = lots["centred"][RAILED[0]]
    centred_cal = Calibration.from_json(
        (root / "out-centred" / "calibrations" / centred_row["calibration"]).read_text())
    direct = calibration.correct(raw.sin, raw.cos)
    shifted = centred_cal.correct(raw.sin - row["bias_sin_centre"],
                                  raw.cos - row["bias_cos_centre"])
    assert float(np.max(np.abs(wrap(direct - shifted)))) < 1e-9
    assert calibration.info["front_end_bias"]["cos"] == row["bias_cos_centre"]


def test_no_centre_keeps_the_bias_in_the_figures(lots):
    for i, (k, r) in enumerate(zip(lots["kept"], lots["rail"], strict=True)):
        assert k["bias_detected"] is (i in RAILED)
        assert k["bias_removed"] is False
        if i in RAILED:
            assert k["cos_offset"] == pytest.approx(r["bias_cos_centre"], abs=1e-9)
            assert k["error_before_peak_deg"] > 90  # the raw atan2 of an off-centre curve
        # the corrected error does not depend on where the centre is handled
        assert _close(k["error_after_rms_deg"], r["error_after_rms_deg"], rel=1e-7)


def test_cli_says_so_in_one_line_and_writes_the_columns(lots, tmp_path, capsys):
    out = tmp_path / "cli"
    code = main(["fleet", str(lots["rail_dir"]), "--out", str(out), "--workers", "1",
                 "--worst", "1"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    text = " ".join(captured.out.split())
    cos_c = float(np.median([lots["rail"][i]["bias_cos_centre"] for i in RAILED]))
    assert f"{len(RAILED)} of {N_UNITS} units rail-referenced: centre ~ ({cos_c:.4g}," in text
    assert "centred signals" in text
    summary = json.loads((out / "summary.json").read_text())["front_end_bias"]
    assert summary["units"] == len(RAILED)
    assert summary["removed"] == len(RAILED)
    assert summary["cos_centre_median"] == pytest.approx(cos_c, rel=1e-12)
    assert math.isclose(summary["sin_centre_median"], RAIL, abs_tol=0.05)
    assert "rail-referenced" in (out / "report.html").read_text()
    columns = pq.read_schema(out / "units.parquet").names
    for name in ("bias_detected", "bias_removed", "bias_cos_centre", "bias_sin_centre",
                 "bias_offset_ratio", "bias_origin_inside", "bias_reason"):
        assert name in columns
    code = main(["fleet", str(lots["rail_dir"]), "--out", str(tmp_path / "kept"),
                 "--workers", "1", "--worst", "0", "--no-centre"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "kept in their figures" in " ".join(captured.out.split())


def test_report_curves_and_the_ellipse_model_use_the_centred_signals(lots, tmp_path):
    from quaderr.fleet.unit import UnitOptions, unit_curves

    path = lots["rail_dir"] / lots["rail"][RAILED[0]]["name"]
    centred = unit_curves(str(path), UnitOptions())
    kept = unit_curves(str(path), UnitOptions(centre=False))
    assert abs(float(np.mean(centred.cos))) < 0.05
    assert float(np.mean(kept.cos)) == pytest.approx(RAIL, abs=0.05)
    np.testing.assert_allclose(centred.after, kept.after, atol=1e-7)
    # without a reference angle (the ellipse model) the rule is the same
    rows = run([lots["rail_dir"]], workers=1, model="ellipse").to_pylist()
    for i, row in enumerate(rows):
        assert row["model"] == "ellipse"
        assert row["bias_detected"] is (i in RAILED)
        if i in RAILED:
            assert abs(row["cos_offset"]) < 1e-9
            assert row["bias_cos_centre"] == pytest.approx(RAIL, abs=0.05)
