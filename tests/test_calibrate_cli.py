"""`quaderr calibrate` and `quaderr correct` through the CLI entry point."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from quaderr.cli import main
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.recording import read_recording

DATA = Path(__file__).parent / "data" / "rm44"
FIT = DATA / "xs_250u.csv"
OTHER = DATA / "xs_275u.csv"
SIGNALS_ONLY = "sin=y0003,cos=y0004"


def _one_line_error(capsys: pytest.CaptureFixture[str], code: int, *needles: str) -> None:
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("quaderr: error:"), err
    assert err.count("\n") == 1, err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, err


def test_calibrate_chooses_harmonic_with_reference_and_states_it(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.json"
    header = tmp_path / "cal.h"
    code = main(
        ["calibrate", str(FIT), "--preset", "rm44", "-o", str(out), "--c-header", str(header)]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "model: harmonic, K = " in text
    assert "(chosen automatically: the recording has a reference angle" in text
    cal = Calibration.from_json(out.read_text())
    assert cal.model == "harmonic"
    assert cal.direction == -1
    assert f"K = {cal.harmonics}" in text
    assert "fold lower" in text
    assert "lookup table" in text
    assert "quaderr_correct" in header.read_text()
    # Atomic writes leave no temporary files behind.
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.h", "cal.json"]
    # The printed improvement is computed, and matches the API.
    check = cal.assess(*_signals(FIT))
    assert f"{check.improvement:.2f}-fold" in text


def _signals(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rec = read_recording(path, preset="rm44")
    assert rec.reference is not None
    return rec.sin, rec.cos, rec.reference


def test_calibrate_without_reference_uses_ellipse_and_model_overrides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "e.json"
    assert main(["calibrate", str(FIT), "--columns", SIGNALS_ONLY, "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "model: ellipse (chosen automatically: the recording has no reference angle" in text
    assert json.loads(out.read_text())["model"] == "ellipse"
    out2 = tmp_path / "e2.json"
    assert (
        main(["calibrate", str(FIT), "--preset", "rm44", "--model", "ellipse", "-o", str(out2)])
        == 0
    )
    assert "model: ellipse (requested)" in capsys.readouterr().out
    out3 = tmp_path / "h3.json"
    code = main(
        [
            "calibrate",
            str(FIT),
            "--preset",
            "rm44",
            "--model",
            "harmonic",
            "--harmonics",
            "3",
            "-o",
            str(out3),
        ]
    )
    assert code == 0
    assert "K = 3" in capsys.readouterr().out
    assert Calibration.from_json(out3.read_text()).harmonics == 3


def test_calibrate_refuses_overwrite_and_bad_options(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "cal.json"
    out.write_text("keep me")
    _one_line_error(
        capsys,
        main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(out)]),
        "exists",
        "--force",
    )
    assert out.read_text() == "keep me"
    assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(out), "--force"]) == 0
    capsys.readouterr()
    assert json.loads(out.read_text())["format"] == "quaderr-calibration"
    _one_line_error(
        capsys,
        main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(FIT)]),
        "overwrite the input",
    )
    _one_line_error(
        capsys,
        main(
            [
                "calibrate",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--model",
                "harmonic",
                "-o",
                str(tmp_path / "x.json"),
            ]
        ),
        "needs a reference angle",
    )
    _one_line_error(
        capsys,
        main(
            [
                "calibrate",
                str(FIT),
                "--preset",
                "rm44",
                "--model",
                "best",
                "-o",
                str(tmp_path / "x.json"),
            ]
        ),
        "--model",
    )
    _one_line_error(
        capsys,
        main(
            [
                "calibrate",
                str(FIT),
                "--preset",
                "rm44",
                "--harmonics",
                "two",
                "-o",
                str(tmp_path / "x.json"),
            ]
        ),
        "--harmonics",
    )
    _one_line_error(
        capsys,
        main(["calibrate", str(tmp_path / "missing.csv"), "-o", str(tmp_path / "x.json")]),
        "does not exist",
    )
    _one_line_error(
        capsys,
        main(["calibrate", str(FIT), "--preset", "nope", "-o", str(tmp_path / "x.json")]),
        "--preset",
    )
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("unit", ["deg", "rad"])
def test_correct_writes_one_row_per_sample(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], unit: str
) -> None:
    cal_path = tmp_path / "cal.json"
    assert main(["calibrate", str(FIT), "--preset", "rm44", "-o", str(cal_path)]) == 0
    out = tmp_path / "out.csv"
    code = main(
        [
            "correct",
            str(OTHER),
            "--preset",
            "rm44",
            "--calibration",
            str(cal_path),
            "-o",
            str(out),
            "--unit",
            unit,
        ]
    )
    text = capsys.readouterr().out
    assert code == 0
    assert "corrected 1000 samples" in text
    assert "Against the reference" in text
    lines = out.read_text().splitlines()
    assert lines[0] == "corrected_angle,reference_angle"
    values = np.loadtxt(out, delimiter=",", skiprows=1)
    sin, cos, reference = _signals(OTHER)
    assert values.shape == (sin.size, 2)
    factor = 180 / math.pi if unit == "deg" else 1.0
    expected = Calibration.from_json(cal_path.read_text()).correct(sin, cos) * factor
    np.testing.assert_allclose(values[:, 0], expected, rtol=1e-11, atol=1e-11 * factor)
    np.testing.assert_allclose(values[:, 1], reference * factor, rtol=1e-11, atol=1e-11 * factor)
    assert np.all(np.abs(values[:, 0]) <= math.pi * factor)


def test_correct_without_reference_and_error_paths(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cal_path = tmp_path / "cal.json"
    assert main(["calibrate", str(FIT), "--columns", SIGNALS_ONLY, "-o", str(cal_path)]) == 0
    out = tmp_path / "out.csv"
    assert (
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(cal_path),
                "-o",
                str(out),
            ]
        )
        == 0
    )
    capsys.readouterr()
    lines = out.read_text().splitlines()
    assert lines[0] == "corrected_angle"
    assert len(lines) == 1001
    # Never overwrite without --force, never overwrite an input.
    _one_line_error(
        capsys,
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(cal_path),
                "-o",
                str(out),
            ]
        ),
        "exists",
    )
    _one_line_error(
        capsys,
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(cal_path),
                "-o",
                str(cal_path),
                "--force",
            ]
        ),
        "overwrite the input",
    )
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "quaderr-calibration", "version": 7}')
    _one_line_error(
        capsys,
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(bad),
                "-o",
                str(tmp_path / "o.csv"),
            ]
        ),
        "version 7 is newer",
    )
    _one_line_error(
        capsys,
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(tmp_path / "none.json"),
                "-o",
                str(tmp_path / "o.csv"),
            ]
        ),
        "does not exist",
    )
    _one_line_error(
        capsys,
        main(
            [
                "correct",
                str(FIT),
                "--columns",
                SIGNALS_ONLY,
                "--calibration",
                str(cal_path),
                "-o",
                str(tmp_path / "o.csv"),
                "--unit",
                "grad",
            ]
        ),
        "--unit",
    )
    assert not (tmp_path / "o.csv").exists()
