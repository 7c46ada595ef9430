"""`quaderr calibrate` / `quaderr correct` with the periodic and windowed calibration kinds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.cli import calibrate_cmd, main
from quaderr.sensor import PeriodicCalibration, WindowedCalibration, load_calibration

N = 8
#: The CSV holds 12 significant digits: |angle| < pi is written to within 5e-12 rad.
CSV_DIGITS = 5e-12 + 1e-15  # (+ the float64 differences of two evaluations)


def _write(path: Path, header: str, columns: list[np.ndarray]) -> Path:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt="%.17g")
    return path


def _one_line_error(capsys, code: int, *needles: str) -> None:
    err = capsys.readouterr().err
    assert code == 2
    assert err.startswith("quaderr: error:"), err
    assert err.count("\n") == 1, err
    for needle in needles:
        assert needle in err, err


@pytest.fixture(scope="module")
def ring(tmp_path_factory) -> tuple[Path, Path, np.ndarray]:
    """A ring of N periods, two turns, eccentric: with and without the reference column."""
    rng = np.random.default_rng(0)
    n = 12_000
    r = np.linspace(0, 4 * np.pi, n, endpoint=False) + 0.1
    e = 3e-4 * np.cos(r) + 2e-4 * np.sin(r) + 1.5e-4 * np.sin(3 * r)
    s, c = Distortion(cos_offset=0.02, sin_amplitude=1.05).signals(N * (r + e))
    s, c = s + 1e-3 * rng.standard_normal(n), c + 1e-3 * rng.standard_normal(n)
    folder = tmp_path_factory.mktemp("ring")
    with_ref = _write(folder / "ring.csv", "sin,cos,reference", [s, c, r])
    without = _write(folder / "ring_signals.csv", "sin,cos", [s, c])
    return with_ref, without, r


def _table(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def test_periodic_per_turn_calibrate_and_correct(tmp_path, capsys, ring, monkeypatch):
    with_ref, without, r = ring
    cal = tmp_path / "ring.json"
    assert main(["calibrate", str(with_ref), "--periods-per-turn", str(N), "--per-turn",
                 "--reference-unit", "rad", "-o", str(cal)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "kind: periodic, 8 periods per turn, calibrated per turn" in printed
    assert "eccentricity (order 1)" in printed
    loaded = load_calibration(cal.read_text())
    assert isinstance(loaded, PeriodicCalibration)
    assert loaded.mode == "turn"
    recording = np.loadtxt(with_ref, delimiter=",", skiprows=1)
    s, c = recording[:, 0], recording[:, 1]
    expected = loaded.correct(s, c, reference=r)
    # read in chunks of 1000 rows: the period count is carried from chunk to chunk
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 1000)
    out = tmp_path / "angle.csv"
    assert main(["correct", str(with_ref), "--calibration", str(cal), "--reference-unit", "rad",
                 "--unit", "rad", "-o", str(out)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "periodic (turn) calibration" in printed
    assert "Against the reference" in printed
    table = _table(out)
    np.testing.assert_allclose(table[:, 0], expected, rtol=0, atol=CSV_DIGITS)
    assert np.std(np.angle(np.exp(1j * (table[:, 0] - r)))) < 1.1e-3 / N
    # without a reference: the start period must be given, never guessed
    code = main(["correct", str(without), "--calibration", str(cal), "-o",
                 str(tmp_path / "x.csv")])
    _one_line_error(capsys, code, "--start-period", "0..7")
    assert not (tmp_path / "x.csv").exists()
    k0 = int(np.round((N * r[0] - loaded.correct_electrical(s[:1], c[:1])[0]) / (2 * np.pi))) % N
    out2 = tmp_path / "angle2.csv"
    assert main(["correct", str(without), "--calibration", str(cal), "--start-period", str(k0),
                 "--unit", "rad", "-o", str(out2)]) == 0
    np.testing.assert_allclose(_table(out2)[:, 0], expected, rtol=0, atol=CSV_DIGITS)
    capsys.readouterr()
    code = main(["correct", str(without), "--calibration", str(cal), "--start-period", "8",
                 "-o", str(tmp_path / "y.csv")])
    _one_line_error(capsys, code, "--start-period must be an integer in 0..7")
    code = main(["correct", str(with_ref), "--calibration", str(cal), "--periods-per-turn", "4",
                 "--reference-unit", "rad", "-o", str(tmp_path / "z.csv")])
    _one_line_error(capsys, code, "disagrees with the calibration")


def test_periodic_per_period_without_index_writes_the_electrical_angle(tmp_path, capsys, ring):
    with_ref, without, _ = ring
    cal = tmp_path / "ring.json"
    assert main(["calibrate", str(with_ref), "--periods-per-turn", str(N), "--reference-unit",
                 "rad", "-o", str(cal)]) == 0
    capsys.readouterr()
    out = tmp_path / "angle.csv"
    assert main(["correct", str(without), "--calibration", str(cal), "--unit", "rad", "-o",
                 str(out)]) == 0
    assert "the electrical angle" in " ".join(capsys.readouterr().out.split())
    loaded = load_calibration(cal.read_text())
    data = np.loadtxt(without, delimiter=",", skiprows=1)
    np.testing.assert_allclose(_table(out)[:, 0],
                               loaded.correct_electrical(data[:, 0], data[:, 1]),  # type: ignore[union-attr]
                               rtol=0, atol=CSV_DIGITS)


@pytest.fixture(scope="module")
def drifting(tmp_path_factory) -> Path:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 60.0, 20_000)
    ref = 2 * np.pi * 30 * t / 60
    cos = 0.02 + 0.03 * t / 60 + (1 + 0.05 * t / 60) * np.cos(ref)
    sin = -0.01 + 1.02 * np.sin(ref + np.radians(3) * t / 60)
    folder = tmp_path_factory.mktemp("drift")
    return _write(folder / "drift.csv", "sin,cos,reference,time",
                  [sin + 1e-3 * rng.standard_normal(t.size),
                   cos + 1e-3 * rng.standard_normal(t.size), ref, t])


COLUMNS = ["--columns", "sin=sin,cos=cos,reference=reference,time=time", "--reference-unit",
           "rad"]


def test_windowed_calibrate_and_correct_streamed(tmp_path, capsys, drifting, monkeypatch):
    cal = tmp_path / "drift.json"
    assert main(["calibrate", str(drifting), "--window", "3", *COLUMNS, "-o", str(cal)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "kind: windowed, 10 windows of 3 periods, model harmonic" in printed
    assert "cos_offset" in printed
    assert "drift beyond their standard errors" in printed
    loaded = load_calibration(cal.read_text())
    assert isinstance(loaded, WindowedCalibration)
    assert loaded.axis == "time"
    data = np.loadtxt(drifting, delimiter=",", skiprows=1)
    expected = loaded.correct(data[:, 0], data[:, 1], data[:, 3])
    monkeypatch.setattr(calibrate_cmd, "_STREAM_BYTES", 0)
    monkeypatch.setattr(calibrate_cmd, "_CHUNK_SAMPLES", 3000)
    out = tmp_path / "angle.csv"
    assert main(["correct", str(drifting), "--calibration", str(cal), *COLUMNS, "--unit", "rad",
                 "-o", str(out)]) == 0
    assert "windowed (10 windows)" in capsys.readouterr().out  # (and the progress, stderr)
    np.testing.assert_allclose(_table(out)[:, 0], expected, rtol=0, atol=CSV_DIGITS)
    # the centres are times: a recording without its time column cannot be corrected
    code = main(["correct", str(drifting), "--calibration", str(cal), "--columns",
                 "sin=sin,cos=cos", "-o", str(tmp_path / "x.csv")])
    _one_line_error(capsys, code, "time column")


def test_window_options_and_their_errors(tmp_path, capsys, drifting):
    out = str(tmp_path / "c.json")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--window", "100", *COLUMNS,
                                  "-o", out]), "--window 100", "larger than the recording")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--window", "25", *COLUMNS,
                                  "-o", out]), "too few windows")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--window", "0", *COLUMNS,
                                  "-o", out]), "--window must be an integer >= 1")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--keep-windows", *COLUMNS,
                                  "-o", out]), "--keep-windows needs --window")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--window", "3", "--c-header",
                                  str(tmp_path / "c.h"), *COLUMNS, "-o", out]),
                    "--c-header", "windowed kind")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--periods-per-turn", "4",
                                  "--window", "3", *COLUMNS, "-o", out]), "cannot be combined")
    _one_line_error(capsys, main(["calibrate", str(drifting), "--per-turn", *COLUMNS, "-o",
                                  out]), "--per-turn needs --periods-per-turn")
    assert not Path(out).exists()


def test_no_drift_writes_the_static_calibration_unless_asked(tmp_path, capsys):
    rng = np.random.default_rng(2)
    t = np.linspace(0.0, 10.0, 8000)
    ref = 2 * np.pi * 20 * t / 10
    s, c = Distortion(cos_offset=0.02, sin_phase=0.02).signals(ref)
    path = _write(tmp_path / "steady.csv", "sin,cos,reference,time",
                  [s + 1e-3 * rng.standard_normal(t.size), c + 1e-3 * rng.standard_normal(t.size),
                   ref, t])
    cal = tmp_path / "steady.json"
    assert main(["calibrate", str(path), "--window", "4", *COLUMNS, "-o", str(cal)]) == 0
    assert "one calibration serves" in " ".join(capsys.readouterr().out.split())
    assert json.loads(cal.read_text())["kind"] == "static"
    assert main(["calibrate", str(path), "--window", "4", "--keep-windows", *COLUMNS, "-o",
                 str(cal), "--force"]) == 0
    assert json.loads(cal.read_text())["kind"] == "windowed"


def test_periodic_calibrate_names_a_rail_bias(tmp_path, capsys, ring):
    """Signals around 2.5 V: the periodic kind says so in one line, as the static kind does,
    and reports the raw atan2 error of the centred signals against N times the reference."""
    with_ref, _, _ = ring
    data = np.loadtxt(with_ref, delimiter=",", skiprows=1)
    rail = _write(tmp_path / "rail.csv", "sin,cos,reference",
                  [data[:, 0] + 2.5, data[:, 1] + 2.5, data[:, 2]])
    assert main(["calibrate", str(with_ref), "--periods-per-turn", str(N),
                 "--reference-unit", "rad", "-o", str(tmp_path / "centred.json")]) == 0
    assert "front end:" not in capsys.readouterr().out
    assert main(["calibrate", str(rail), "--periods-per-turn", str(N), "--reference-unit",
                 "rad", "--unit", "deg", "-o", str(tmp_path / "rail.json")]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    assert "front end:" in printed
    assert "the calibration includes it" in printed
    # the centred raw atan2 error: that of the offset/amplitude distortion alone (~1.5 deg
    # rms electrical), not the 360 deg jumps of the raw rail signals
    row = printed.split("centred signals, raw atan2")[1].split("rms")[0]
    rms_deg = float(row.replace("│", " ").split()[0])
    assert 0.5 < rms_deg < 3.0, printed


def test_windowed_table_shows_phases_in_the_unit(tmp_path, capsys, drifting):
    # the fixture's Sin phase drifts 0 -> 3 deg: the last window's phase difference is ~2.85
    # deg, which the table must print in degrees (it printed 0.0497, the radians, unlabelled)
    import re

    cal = tmp_path / "drift.json"
    assert main(["calibrate", str(drifting), "--window", "3", *COLUMNS, "-o", str(cal)]) == 0
    printed = " ".join(capsys.readouterr().out.split())
    found = re.search(r"phase_difference\s*│?\s*(\S+) deg -> (\S+) deg \(\+- (\S+) deg;", printed)
    assert found, printed
    first, last, stderr = (float(x) for x in found.groups())
    assert abs(abs(first) - 0.15) < 0.1
    assert abs(abs(last) - 2.85) < 0.1
    assert 0 < stderr < 0.05
