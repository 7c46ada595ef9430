"""quaderr.fleet without a cluster: units, faults, limits, summary, resume, the CLI, agreement."""

from __future__ import annotations

import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from fleet_data import FAULTS, make_fleet
from quaderr.cli import main
from quaderr.fleet import (
    FleetProgress,
    Limits,
    clopper_pearson,
    load_limits,
    parse_limits,
    process_unit,
    run,
    summarize,
)
from quaderr.fleet.unit import UnitOptions
from quaderr.sensor import cross_validate, read_recording

RM44 = Path(__file__).parent / "data" / "rm44"
LIMITS = """
[limits]
error_after_peak_deg = { max = 0.05 }
amplitude_ratio = { min = 0.97, max = 1.03 }
phase_difference_deg = { min = -0.8, max = 0.8 }
"""


@pytest.fixture(scope="module")
def fleet(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[Path], dict[Path, str]]:
    folder = tmp_path_factory.mktemp("fleet")
    good, bad = make_fleet(folder, 9)
    return folder, good, bad


@pytest.fixture(scope="module")
def serial(fleet, tmp_path_factory):  # type: ignore[no-untyped-def]
    """The whole fleet, serial, with limits, written to a folder."""
    folder, _, _ = fleet
    out = tmp_path_factory.mktemp("serial-out")
    table = run([folder], out=out, workers=1, limits=parse_limits(LIMITS), batch_size=4)
    return out, table


# ----------------------------------------------------------------------------- limits
def test_limits_parse_and_judge() -> None:
    limits = parse_limits(LIMITS)
    assert limits.names == ("error_after_peak_deg", "amplitude_ratio", "phase_difference_deg")
    assert limits.items[1].passes(0.97)
    assert limits.items[1].passes(1.03)
    assert not limits.items[1].passes(0.9699)
    assert not limits.items[1].passes(1.0301)
    assert not limits.items[0].passes(math.nan)
    assert not limits.items[0].passes(None)
    assert parse_limits("[limits]\ncos_harmonic_3_amplitude = { max = 0.01 }").names
    assert parse_limits("[limits]\namplitude_ratio_stderr = { max = 0.01 }").names


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("[limits]\nerror_peak = { max = 1 }", "unknown figure 'error_peak'"),
        ("[limits]\namplitude_ratio = { min = 2, max = 1 }", "min 2 > max 1"),
        ("[limits]\namplitude_ratio = { maximum = 1 }", "unknown key 'maximum'"),
        ("[limits]\namplitude_ratio = { max = 'x' }", "limits.amplitude_ratio.max"),
        ("[limits]\namplitude_ratio = {}", "needs min and/or max"),
        ("[limit]\namplitude_ratio = { max = 1 }", "'limit'"),
        ("[limits\n", "not valid TOML"),
        ("[limits]\ncos_harmonic_1_amplitude = { max = 1 }", "unknown figure"),
    ],
)
def test_limits_errors(text: str, words: str) -> None:
    with pytest.raises(ValueError, match=re.escape(words)):
        parse_limits(text)


def test_unknown_limit_lists_valid_names_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    file = tmp_path / "limits.toml"
    file.write_text("[limits]\nerror_after_peak = { max = 0.2 }\n")
    code = main(["fleet", str(RM44 / "xs_000u.csv"), "--out", str(tmp_path / "o"),
                 "--limits", str(file), "--preset", "rm44", "--workers", "1"])
    err = capsys.readouterr().err
    assert code == 2
    assert "unknown figure 'error_after_peak'" in err
    assert "error_after_peak_deg" in err
    assert "amplitude_ratio" in err
    assert len(err.strip().splitlines()) == 1
    assert not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- units
def test_faults_are_failed_rows_and_the_rest_is_right(serial, fleet) -> None:  # type: ignore[no-untyped-def]
    _, table = serial
    folder, good, bad = fleet
    rows = {Path(r["path"]).name: r for r in table.to_pylist()}
    assert len(rows) == len(good) + len(bad) == table.num_rows
    for path, reason in bad.items():
        row = rows[path.name]
        assert row["status"] == "failed", path.name
        assert reason in row["error"], (path.name, row["error"])
        assert row["verdict"] is None
        assert row["error_after_peak_deg"] is None
    truth = json.loads((folder / "truth.json").read_text())["units"]
    for unit in truth:
        row = rows[unit["name"]]
        assert row["status"] == "ok", row["error"]
        assert row["verdict"] in ("pass", "fail")
        # parameters recovered within 6 standard errors of the fit (noise 2e-4, 400 samples)
        for name in ("cos_offset", "sin_offset", "sin_amplitude"):
            assert abs(row[name] - unit["distortion"][name]) < 6 * row[f"{name}_stderr"], name
        # phases are fitted in the reference's frame: their difference is the invariant
        phase = math.degrees(unit["distortion"]["sin_phase"] - unit["distortion"]["cos_phase"])
        assert abs(row["phase_difference_deg"] - phase) < 6 * row["phase_difference_deg_stderr"]
        assert row["cos_harmonic_3_amplitude"] == pytest.approx(
            unit["distortion"]["cos_harmonics"]["3"][0], abs=6 * row[
                "cos_harmonic_3_amplitude_stderr"])
    # the duplicate names the unit it duplicates, which is itself ok
    assert good[0].name in rows["w-duplicate.csv"]["error"]


def test_verdicts_follow_the_limits(serial) -> None:  # type: ignore[no-untyped-def]
    out, table = serial
    limits = parse_limits(LIMITS)
    for row in table.to_pylist():
        if row["status"] != "ok":
            continue
        expected = [lim.figure for lim in limits.items if not lim.passes(row[lim.figure])]
        assert row["verdict"] == ("fail" if expected else "pass")
        assert (row["failed_limits"] or "") == ", ".join(expected)
        for lim in limits.items:
            assert row[f"limit_{lim.figure}"] is (lim.figure not in expected)
    on_disk = pq.read_table(out / "units.parquet")
    assert on_disk.equals(table)
    assert not (out / "parts").exists()
    calibrations = sorted((out / "calibrations").iterdir())
    assert len(calibrations) == sum(r["status"] == "ok" for r in table.to_pylist())


def test_summary_counts_yield_and_quantiles(serial) -> None:  # type: ignore[no-untyped-def]
    _, table = serial
    limits = parse_limits(LIMITS)
    summary = summarize(table, limits)
    rows = table.to_pylist()
    ok = [r for r in rows if r["status"] == "ok"]
    passing = sum(r["verdict"] == "pass" for r in ok)
    assert summary["counts"] == {"units": len(rows), "ok": len(ok), "failed": len(FAULTS),
                                 "pass": passing, "fail": len(ok) - passing}
    assert summary["yield"] == passing / len(ok)
    lo, hi = summary["yield_ci95"]
    assert lo <= summary["yield"] <= hi
    fails = {lim["figure"]: lim["failing"] for lim in summary["limits"]}
    assert fails == {lim.figure: sum(r[f"limit_{lim.figure}"] is False for r in ok)
                     for lim in limits.items}
    assert summary["most_failing"] == max(fails, key=fails.get)
    values = np.array([r["amplitude_ratio"] for r in ok])
    assert summary["quantiles"]["amplitude_ratio"]["0.5"] == pytest.approx(np.median(values))


def test_clopper_pearson_edges() -> None:
    assert clopper_pearson(0, 10)[0] == 0.0
    assert clopper_pearson(10, 10)[1] == 1.0
    # the textbook value: 0 of 10 -> upper bound 1 - 0.025^(1/10) = 0.3085
    assert clopper_pearson(0, 10)[1] == pytest.approx(1 - 0.025 ** 0.1, rel=1e-9)
    lo, hi = clopper_pearson(50, 100)
    assert lo == pytest.approx(0.3983, abs=1e-4)
    assert hi == pytest.approx(0.6017, abs=1e-4)


def test_interrupted_run_resumed_equals_uninterrupted(fleet, serial, tmp_path) -> None:  # type: ignore[no-untyped-def]
    folder, _, _ = fleet
    _, table = serial
    out = tmp_path / "broken"
    calls = []

    def crash(state: FleetProgress) -> None:
        calls.append(state)
        if len(calls) == 3:  # after two batches of 4 units (and the decided rows)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run([folder], out=out, workers=1, limits=parse_limits(LIMITS), batch_size=4,
            progress=crash)
    assert not (out / "units.parquet").exists()
    parts = sorted((out / "parts").glob("part-*.parquet"))
    assert len(parts) == 3  # the decided rows, then two batches; nothing half-written
    assert not list((out / "parts").glob(".*"))
    with pytest.raises(ValueError, match="resume"):
        run([folder], out=out, workers=1)
    saved = [row for part in parts for row in pq.read_table(part).to_pylist()]
    assert len(saved) == 9  # 8 units and the duplicate
    kept = sum(row["status"] == "ok" for row in saved)
    assert 0 < kept < len(saved)
    seen = []
    resumed = run([folder], out=out, workers=1, limits=parse_limits(LIMITS), batch_size=4,
                  resume=True, progress=seen.append)
    # the ok units are kept; the failed ones run again (duplicates are decided at once)
    duplicates = sum(str(r["error"]).startswith("duplicate") for r in table.to_pylist())
    assert seen[0].remaining == table.num_rows - kept - duplicates
    assert resumed.drop_columns(["seconds"]).equals(table.drop_columns(["seconds"]))
    # resuming a complete run does nothing and changes nothing
    again = run([folder], out=out, workers=1, limits=parse_limits(LIMITS), resume=True)
    assert again.equals(resumed)


def test_process_unit_never_raises_for_bad_files(tmp_path: Path) -> None:
    missing = tmp_path / "gone.csv"
    missing.write_text("x")
    row, text = process_unit(str(missing), UnitOptions(), sha256="0" * 64)
    assert row["status"] == "failed"
    assert text is None
    assert "line break" in row["error"]


# ----------------------------------------------------------------------------- agreement
def test_ok_rows_agree_with_calibrate_and_analyze(tmp_path: Path) -> None:
    file = RM44 / "xs_250u.csv"
    table = run([file], out=tmp_path / "fleet", preset="rm44", workers=1)
    row = table.to_pylist()[0]
    assert row["status"] == "ok"
    assert main(["calibrate", str(file), "--preset", "rm44", "-o", str(tmp_path / "c.json")]) == 0
    calibration = json.loads((tmp_path / "c.json").read_text())
    assert row["harmonics"] == calibration["harmonics"]
    d = calibration["distortion"]
    for name in ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude"):
        assert row[name] == pytest.approx(d[name], rel=1e-9, abs=1e-12)
    for name in ("cos_phase", "sin_phase"):
        assert row[f"{name}_deg"] == pytest.approx(math.degrees(d[name]), abs=1e-9)
    for k, (amplitude, phase) in d["sin_harmonics"].items():
        assert row[f"sin_harmonic_{k}_amplitude"] == pytest.approx(amplitude, rel=1e-8)
        assert row[f"sin_harmonic_{k}_phase_deg"] == pytest.approx(math.degrees(phase),
                                                                   abs=1e-7)
    stderr = calibration["info"]["stderr"]
    assert row["amplitude_ratio_stderr"] == pytest.approx(stderr["amplitude_ratio"], rel=1e-6)
    assert row["noise_rms"] == pytest.approx(calibration["info"]["noise_rms"], rel=1e-9)
    # the fleet's own calibration file is the same calibration
    own = json.loads((tmp_path / "fleet" / "calibrations" / row["calibration"]).read_text())
    assert own["distortion"]["sin_amplitude"] == pytest.approx(d["sin_amplitude"], rel=1e-9)

    assert main(["analyze", str(file), "--preset", "rm44", "--out", str(tmp_path / "a")]) == 0
    results = json.loads((tmp_path / "a" / "results.json").read_text())
    deg = math.degrees
    assert row["error_before_rms_deg"] == pytest.approx(deg(results["error_before_rad"]["rms"]),
                                                        rel=1e-9)
    assert row["error_before_peak_to_peak_deg"] == pytest.approx(
        deg(results["error_before_rad"]["peak_to_peak"]), rel=1e-9)
    out_of_sample = results.get("error_after_out_of_sample_rad")
    if out_of_sample is not None:  # analyze reports the corrected error out of sample
        assert row["error_after_rms_deg"] == pytest.approx(deg(out_of_sample["rms"]), rel=1e-9)
        assert row["error_after_peak_deg"] == pytest.approx(deg(out_of_sample["peak"]),
                                                            rel=1e-9)
        in_sample = results["error_after_in_sample_rad"]
    else:  # this branch's analyze: in sample only; out of sample as analyze will compute it
        in_sample = results["error_after_rad"]
        check = cross_validate(read_recording(file, preset="rm44"))
        assert row["error_after_rms_deg"] == pytest.approx(deg(check.rms_out_of_sample),
                                                           rel=1e-9)
        assert row["error_after_peak_deg"] == pytest.approx(deg(check.peak_out_of_sample),
                                                            rel=1e-9)
    assert row["error_after_in_sample_rms_deg"] == pytest.approx(deg(in_sample["rms"]),
                                                                 rel=1e-9)
    assert row["error_after_rms_deg"] > row["error_after_in_sample_rms_deg"]


# ----------------------------------------------------------------------------- CLI
def test_cli_fleet_writes_everything_exit_0(fleet, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    folder, good, bad = fleet
    limits = tmp_path / "limits.toml"
    limits.write_text(LIMITS)
    out = tmp_path / "out"
    code = main(["fleet", str(folder / "unit-*.csv"), str(folder / "f-*.csv"), "--out",
                 str(out), "--limits", str(limits), "--workers", "1", "--worst", "3"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "yield" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["counts"]["units"] == len(good) + len(bad) - 1  # no w-duplicate.csv
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 3
    assert "src=\"http" not in html
    assert "Most failing limit" in html
    assert "Worst units" in html
    assert "href='#unit-" in html
    assert "id='unit-" in html
    assert (out / "figures" / "histograms.png").stat().st_size > 1000
    # a second run into the same folder needs --resume (exit 2), and with it does nothing new
    code = main(["fleet", str(folder / "unit-*.csv"), "--out", str(out), "--workers", "1"])
    assert code == 2
    assert "--resume" in capsys.readouterr().err
    code = main(["fleet", str(folder / "unit-*.csv"), "--out", str(out), "--workers", "1",
                 "--resume", "--limits", str(limits), "--worst", "0"])
    assert code == 0


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--model", "spline"], "--model"),
        (["--harmonics", "0"], "--harmonics"),
        (["--workers", "0"], "--workers"),
        (["--preset", "nope"], "--preset"),
        (["--columns", "sine=a"], "--columns"),
        (["--workers", "2", "--scheduler", "tcp://127.0.0.1:1"], "not both"),
    ],
)
def test_cli_bad_options_exit_2(args: list[str], words: str, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["fleet", str(RM44 / "xs_000u.csv"), "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert code == 2
    assert words in err
    assert "Traceback" not in err


def test_cli_missing_input_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["fleet", str(tmp_path / "nothing-*.csv"), "--out", str(tmp_path / "o")])
    assert code == 2
    assert "matches no file" in capsys.readouterr().err


def test_cli_unreachable_scheduler_exit_1(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    code = main(["fleet", str(RM44 / "xs_000u.csv"), "--out", str(tmp_path / "o"),
                 "--preset", "rm44", "--scheduler", "tcp://127.0.0.1:9"])
    err = capsys.readouterr().err
    assert code == 1
    assert "scheduler" in err
    assert "Traceback" not in err


def test_limits_file_errors(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="does not exist"):
        load_limits(tmp_path / "none.toml")
    assert isinstance(load_limits(_write(tmp_path / "l.toml", LIMITS)), Limits)


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_outputs_never_overwrite_inputs(tmp_path: Path) -> None:
    shutil.copyfile(RM44 / "xs_000u.csv", tmp_path / "units.parquet.csv")
    with pytest.raises(ValueError, match="not a folder"):
        run([tmp_path / "units.parquet.csv"], out=tmp_path / "units.parquet.csv", workers=1)


SPEC = """
metric = "peak"
target_deg = 1.0
[nominal]
sin_amplitude = 1.0
[tolerances]
cos_offset = { uniform = [-0.01, 0.01] }
sin_phase_deg = { normal = 0.2 }
"""


def test_cli_simulate_writes_a_seeded_lot(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    spec = _write(tmp_path / "spec.toml", SPEC)
    for name in ("a", "b"):
        code = main(["simulate", "--budget", str(spec), "--units", "4", "--out",
                     str(tmp_path / name), "--samples", "64", "--seed", "5"])
        assert code == 0, capsys.readouterr().err
    files = sorted((tmp_path / "a").glob("unit-*.csv"))
    assert [f.name for f in files] == [f"unit-0000{i}.csv" for i in range(1, 5)]
    for file in files:  # the same seed gives the same lot
        assert file.read_bytes() == (tmp_path / "b" / file.name).read_bytes()
    truth = json.loads((tmp_path / "a" / "truth.json").read_text())
    offsets = np.array(truth["offsets"]["cos_offset"])
    assert offsets.shape == (4,)
    assert np.all(np.abs(offsets) <= 0.01)
    recording = read_recording(files[2])
    assert recording.n_samples == 64
    assert recording.reference is not None
    expected = truth["units"][2]["distortion"]["cos_offset"]
    assert expected == pytest.approx(offsets[2])
    # the recorded signals are the distortion's (noise 1e-4 rms): the mean of Cos is A0
    assert np.mean(recording.cos) == pytest.approx(expected, abs=1e-4)
    # refused: an existing lot, a bad spec, a bad count
    assert main(["simulate", "--budget", str(spec), "--units", "4", "--out",
                 str(tmp_path / "a")]) == 2
    bad = _write(tmp_path / "bad.toml", SPEC.replace("cos_offset", "cos_ofset"))
    assert main(["simulate", "--budget", str(bad), "--units", "4", "--out",
                 str(tmp_path / "c")]) == 2
    assert "cos_ofset" in capsys.readouterr().err
    assert main(["simulate", "--budget", str(spec), "--units", "0", "--out",
                 str(tmp_path / "d")]) == 2


def test_a_bug_is_not_a_failed_unit(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Only bad data makes a failed row; a programming error stops the run."""
    import quaderr.fleet.unit as unit

    def broken(*args, **kwargs):  # type: ignore[no-untyped-def]
        raise TypeError("a bug")

    monkeypatch.setattr(unit, "_calibrate", broken)
    with pytest.raises(TypeError, match="a bug"):
        process_unit(str(RM44 / "xs_000u.csv"), UnitOptions(preset="rm44"))


def test_paths_are_stored_absolute_and_as_given(fleet, tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    folder, good, _ = fleet
    monkeypatch.chdir(folder.parent)
    given = f"{folder.name}/{good[0].name}"
    row = run([given], workers=1).to_pylist()[0]
    assert row["status"] == "ok"
    assert row["path"] == str(good[0].resolve())
    assert Path(row["path"]).is_absolute()
    assert row["given_path"] == given
    # resuming from another working directory still knows the unit
    out = tmp_path / "o"
    run([given], workers=1, out=out)
    monkeypatch.chdir(tmp_path)
    again = run([good[0]], workers=1, out=out, resume=True)
    assert again.num_rows == 1


def test_resume_tries_failed_units_again(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A file still being written when the run read it (cut mid-line) fails; completed, it
    is fitted on --resume, and the table holds one row for it, not two."""
    folder = tmp_path / "in"
    good, _ = make_fleet(folder, 3, seed=9, faults=False)
    text = good[-1].read_text()
    late = folder / "unit-late.csv"
    late.write_text(text[: len(text) // 2 - 3])
    partial = folder / "unit-partial.csv"  # fails again: the same row comes back
    lines = good[0].read_text().splitlines()
    partial.write_text("\n".join(lines[: len(lines) // 5]) + "\n")
    out = tmp_path / "out"
    first = {r["name"]: r for r in run([folder], out=out, workers=1).to_pylist()}
    assert first["unit-late.csv"]["status"] == "failed"
    assert first["unit-partial.csv"]["status"] == "failed"
    late.write_text(text.replace("\n", "\r\n"))  # finished (CRLF: not a copy of its source)
    table = run([folder], out=out, workers=1, resume=True)
    rows = table.to_pylist()
    assert sorted(r["name"] for r in rows) == sorted(first)  # one row per file
    by_name = {r["name"]: r for r in rows}
    assert by_name["unit-late.csv"]["status"] == "ok"
    assert by_name["unit-partial.csv"]["status"] == "failed"
    assert by_name["unit-partial.csv"]["error"] == first["unit-partial.csv"]["error"]
    for name in ("unit-00001.csv", "unit-00002.csv"):  # ok units are kept as they were
        assert by_name[name] == first[name] | {"given_path": by_name[name]["given_path"]}


def test_a_unit_fails_on_the_warning_class_not_its_wording(monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import warnings

    import quaderr.fleet.unit as unit
    from quaderr._warnings import IllConditionedWarning, PartialArcWarning, QuaderrWarning

    calibrate = unit._calibrate

    def warns(category: type[Warning]):  # type: ignore[no-untyped-def]
        def fit(*args, **kwargs):  # type: ignore[no-untyped-def]
            warnings.warn("worded some other way", category, stacklevel=2)
            return calibrate(*args, **kwargs)
        return fit

    file = str(RM44 / "xs_000u.csv")
    for category, status in ((PartialArcWarning, "failed"), (IllConditionedWarning, "failed"),
                             (QuaderrWarning, "ok")):
        monkeypatch.setattr(unit, "_calibrate", warns(category))
        row, _ = process_unit(file, UnitOptions(preset="rm44"))
        assert row["status"] == status, category
        if status == "failed":
            assert row["error"] == "worded some other way"
        else:
            assert row["warnings"] == "worded some other way"


def test_a_csv_cut_at_a_line_boundary_is_caught_only_by_an_n_samples_limit(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """A CSV recording does not declare its length, so a file cut exactly after a line break
    reads as a shorter, valid recording (a cut large enough to leave a gap in the turn fails
    as a partial arc).  Where the tester's recording length is known, an ``n_samples`` limit
    fails such units."""
    folder = tmp_path / "in"
    good, _ = make_fleet(folder, 2, seed=4, samples=400, faults=False)
    lines = good[1].read_text().splitlines(keepends=True)
    good[1].write_text("".join(lines[:396]))  # the header and 395 of 400 samples
    limits = parse_limits("[limits]\nn_samples = { min = 400 }\n")
    rows = {r["name"]: r for r in run([folder], workers=1, limits=limits).to_pylist()}
    cut = rows[good[1].name]
    assert cut["status"] == "ok"
    assert cut["n_samples"] == 395
    assert cut["verdict"] == "fail"
    assert cut["failed_limits"] == "n_samples"
    assert rows[good[0].name]["verdict"] == "pass"


def test_a_warning_of_a_cross_validation_fold_is_kept_not_raised(tmp_path) -> None:  # type: ignore[no-untyped-def]
    """390 of 400 samples of a turn: the unit's fit covers enough of it, one fold's fit (a
    fifth fewer samples) does not; its warning goes to the warnings column (it used to
    escape the unit, an error under -W error)."""
    folder = tmp_path / "in"
    good, _ = make_fleet(folder, 1, seed=4, samples=400, faults=False)
    lines = good[0].read_text().splitlines(keepends=True)
    good[0].write_text("".join(lines[:391]))
    row = run([good[0]], workers=1).to_pylist()[0]
    assert row["status"] == "ok"
    assert "cross-validation: the reference angle covers only" in row["warnings"]
