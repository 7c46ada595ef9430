"""Installation tolerance from the RM44 displacement sweep (tests/data/rm44/xs_*.csv)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest

from quaderr import _errors
from quaderr.budget import Tolerance, load_spec, worst_case
from quaderr.budget.courses import CourseMap
from quaderr.budget.sweep import SweepBudget, sweep_budget
from quaderr.cli import main
from quaderr.sensor import read_recording

DATA = Path(__file__).parent / "data" / "rm44"
FILES = sorted(DATA.glob("xs_*.csv"))


@pytest.fixture(scope="module")
def sweep() -> SweepBudget:
    recordings = [read_recording(f, preset="rm44") for f in FILES]
    values = [float(re.search(r"xs_(\d+)u", f.name).group(1)) for f in FILES]  # type: ignore[union-attr]
    # K = 3 keeps the test fast; the report in the README uses the auto choice (K = 6)
    return sweep_budget(recordings, values, quantity="displacement_um", harmonics=3,
                        targets_deg=(0.5, 1.0))


def test_points_and_courses(sweep: SweepBudget) -> None:
    assert len(FILES) == 19
    assert [p.value for p in sweep.points] == [25.0 * i for i in range(19)]
    assert all(p.harmonics == 3 for p in sweep.points)
    # the uncalibrated peak grows with the displacement from ~0.5 deg to ~3.2 deg
    peaks = np.degrees([p.metric for p in sweep.points])
    assert 0.4 < peaks.min() < 0.6
    assert 3.0 < peaks[-1] < 3.3
    # the recorded error samples carry noise and unmodelled harmonics on top of the fit
    recorded = np.degrees([p.measured for p in sweep.points])
    assert np.all(np.abs(recorded - peaks) < 0.25)
    names = {c.component for c in sweep.choices}
    assert {"cos_offset", "sin_amplitude", "cos_harmonic_3_inphase"} <= names
    for c in sweep.choices:
        bics = {f: b for f, _s, b in c.ranking}
        assert c.family in bics
        # polynomials have no poles, so they are always eligible: BIC picks no worse one
        polynomials = [b for f, b in bics.items() if f.startswith(("linear", "polynomial"))]
        assert bics[c.family] <= min(polynomials) + 1e-9
    # the amplitude ratio is the best-determined course: its chosen family explains it
    ratio = next(c for c in sweep.choices if c.component == "sin_amplitude")
    assert ratio.chi2_dof < 10


def test_leave_one_out(sweep: SweepBudget) -> None:
    loo = sweep.loo
    assert loo.values.size == 19
    # every recording predicted from the 18 others to a few hundredths of a degree
    assert math.degrees(loo.rms_error) < 0.05
    assert math.degrees(loo.max_error) < 0.1
    # and not trivially: the prediction is not the fitted value itself
    assert math.degrees(loo.rms_error) > 1e-4


def test_tolerances_tight(sweep: SweepBudget) -> None:
    for tol in sweep.tolerances:
        assert 0 < tol.best_value < 100  # the magnet's best position lies near 40 um
        t = tol.half_width
        assert t is not None
        assert t > 0
        spec = sweep.spec(tol.target_deg, tol.best_value, 1.0)
        boxes = [spec.with_tolerances({"displacement_um": Tolerance.symmetric(h)})
                 for h in (t, 1.01 * t)]
        assert worst_case(boxes[0]).value <= math.radians(tol.target_deg)
        assert worst_case(boxes[1]).value > math.radians(tol.target_deg)
    one = sweep.tolerances[1]
    assert one.extrapolated  # best - t < 0 um: below the measured range
    assert one.within_sweep is not None
    upper = one.within_sweep[1]
    assert 150 < upper < 200
    assert math.degrees(float(sweep.predict(upper))) == pytest.approx(1.0, abs=0.01)


def test_courses_round_trip_and_spec(sweep: SweepBudget, tmp_path: Path) -> None:
    data = json.loads(json.dumps(sweep.courses.to_json()))
    again = CourseMap.from_json(data)
    x = np.array([0.0, 123.0, 450.0])
    for key, value in sweep.courses.evaluate(x).items():
        assert np.allclose(again.evaluate(x)[key], value, rtol=1e-12, atol=1e-15)
    (tmp_path / "courses.json").write_text(json.dumps(data))
    (tmp_path / "spec.toml").write_text(
        'metric = "peak"\ntarget_deg = 1.0\ncourses = "courses.json"\n'
        "[nominal]\ndisplacement_um = 40\n"
        "[tolerances]\ndisplacement_um = { uniform = [-100, 100] }\n"
    )
    spec = load_spec(tmp_path / "spec.toml")
    assert spec.keys == ("displacement_um",)
    # the fields the courses set default to their course at the nominal displacement
    d = spec.distortion({"displacement_um": 60.0})
    assert math.isclose(float(d.sin_amplitude),
                        float(sweep.courses.evaluate(np.array(100.0))["sin_amplitude"]))
    peak = worst_case(spec).value
    assert peak == pytest.approx(float(np.max(sweep.predict(np.linspace(-60, 140, 2001)))),
                                 abs=1e-9)
    # a field the courses set may carry a tolerance of its own: offsets from its course
    (tmp_path / "both.toml").write_text(
        'target_deg = 1.0\ncourses = "courses.json"\n[nominal]\ndisplacement_um = 40\n'
        "[tolerances]\ndisplacement_um = { uniform = [-10, 10] }\n"
        "cos_offset = { uniform = [-0.001, 0.001] }\n")
    both = load_spec(tmp_path / "both.toml")
    course_offset = float(sweep.courses.evaluate(np.array(40.0))["cos_offset"])
    assert both.nominal["cos_offset"] == pytest.approx(course_offset, rel=1e-12)
    assert course_offset != 0.0
    moved = both.distortion({"displacement_um": 5.0, "cos_offset": 0.001})
    expected = float(sweep.courses.evaluate(np.array(45.0))["cos_offset"]) + 0.001
    assert float(moved.cos_offset) == pytest.approx(expected, rel=1e-12)
    (tmp_path / "bad.toml").write_text(
        'target_deg = 1.0\ncourses = "missing.json"\n[tolerances]\n'
        "displacement_um = { uniform = [-1, 1] }\n")
    with pytest.raises(_errors.InputError, match="courses"):
        load_spec(tmp_path / "bad.toml")


def test_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    files = [str(f) for f in FILES[::3]]  # 7 recordings keep it quick
    code = main(["budget-sweep", *files, "--value-from-name", r"xs_(\d+)u",
                 "--quantity", "displacement_um", "--preset", "rm44", "--harmonics", "2",
                 "--target-deg", "1", "--json", "--out", str(tmp_path / "out"),
                 "--no-progress"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    data = json.loads(captured.out)
    assert data["quantity"] == "displacement_um"
    assert len(data["points"]) == 7
    assert "keep displacement_um within +-" in data["tolerances"][0]["answer"]
    for name in ("courses.json", "sweep_report.md", "sweep_report.html", "sweep.png"):
        assert (tmp_path / "out" / name).stat().st_size > 0
    assert "Leave-one-out" in (tmp_path / "out" / "sweep_report.md").read_text()
    code = main(["budget-sweep", *files, "--value-from-name", r"zz_(\d+)",
                 "--quantity", "displacement_um", "--preset", "rm44"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1
    assert "value-from-name" in err[0]
