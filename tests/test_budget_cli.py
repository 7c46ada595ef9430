"""`quaderr budget`: the JSON contract, the reports, and one clear line for a bad spec."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import pytest

from quaderr.budget import load_spec
from quaderr.cli import main
from quaderr.model import error_metrics

SPEC = """
metric = "peak"
target_deg = 0.5
[nominal]
sin_amplitude = 1.0
[tolerances]
cos_offset = { uniform = [-0.004, 0.006] }
sin_amplitude = { normal = 0.003 }
sin_phase_deg = { truncnormal = [0.1, 0.2] }
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object], str]:
    folder = tmp_path_factory.mktemp("budget")
    spec = folder / "spec.toml"
    spec.write_text(SPEC)
    out = folder / "report"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        # progress bars on (the default): they go to stderr, stdout keeps only the JSON
        code = main(["budget", str(spec), "--json", "--samples", "800", "--seed", "5",
                     "--out", str(out)])
    assert code == 0, stderr.getvalue()
    return folder, json.loads(stdout.getvalue()), stdout.getvalue()


def test_stdout_is_exactly_one_json_object(run: tuple[Path, dict[str, object], str]) -> None:
    _, _, text = run
    decoder = json.JSONDecoder()
    obj, end = decoder.raw_decode(text.strip())
    assert end == len(text.strip())  # nothing but the object
    assert set(obj) == {"metric", "target_deg", "worst_case", "first_order", "monte_carlo",
                        "sensitivity", "allowed"}


def test_json_fields(run: tuple[Path, dict[str, object], str]) -> None:
    folder, data, _ = run
    spec = load_spec(folder / "spec.toml")
    keys = set(spec.keys)
    assert data["metric"] == "peak"
    assert data["target_deg"] == 0.5
    wc = data["worst_case"]
    assert isinstance(wc, dict)
    assert set(wc["at"]) == keys
    assert {"value_deg", "at", "method"} <= set(wc)
    # the metric recomputed at `at` is the reported value
    again = math.degrees(float(error_metrics(spec.distortion(wc["at"])).peak))
    assert again == pytest.approx(wc["value_deg"], abs=1e-12)
    fo = data["first_order"]
    assert isinstance(fo, dict)
    assert {"worst_case_deg", "rss_deg"} <= set(fo)
    mc = data["monte_carlo"]
    assert isinstance(mc, dict)
    assert mc["samples"] == 800
    assert mc["seed"] == 5
    assert set(mc["quantiles_deg"]) == {"0.5", "0.9", "0.99", "0.999"}
    assert set(mc["quantiles_ci95_deg"]) == {"0.5", "0.9", "0.99", "0.999"}
    assert 0.0 <= mc["yield"] <= 1.0
    lo, hi = mc["yield_ci95"]
    assert lo <= mc["yield"] <= hi
    sens = data["sensitivity"]
    assert isinstance(sens, list)
    assert {s["parameter"] for s in sens} == keys
    shares = [s["variance_share"] for s in sens]
    assert shares == sorted(shares, reverse=True)
    allowed = data["allowed"]
    assert isinstance(allowed, dict)
    assert set(allowed) == keys | {"scale_all"}
    for key in keys:
        assert set(allowed[key]) == {"alone"}
    # the 3-sigma box of the normal amplitude is +-0.009, the worst case over the box is above
    # the target only if scale_all < 1
    assert (allowed["scale_all"] < 1) == (wc["value_deg"] > 0.5)


def test_reports_written(run: tuple[Path, dict[str, object], str]) -> None:
    folder, data, _ = run
    out = folder / "report"
    for name in ("report.html", "report.md", "histogram.png", "tornado.png",
                 "worst_case_error.png"):
        assert (out / name).stat().st_size > 0, name
    md = (out / "report.md").read_text()
    assert f"{data['worst_case']['value_deg']:.6g}" in md  # type: ignore[index]
    assert "3 sigma" in md
    assert "untruncated" in md
    assert (out / "histogram.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_rich_table_mode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('metric = "rms"\ntarget_deg = 0.2\n[tolerances]\n'
                    'cos_offset = { uniform = [-0.002, 0.002] }\n')
    assert main(["budget", str(spec), "--samples", "200", "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "exact worst case" in out
    assert "cos_offset" in out


@pytest.mark.parametrize(
    ("body", "named"),
    [
        ('target_deg = 0.5\n[tolerances]\ncos_ofset = { uniform = [-1, 1] }\n', "cos_ofset"),
        ('target_deg = 0.5\n[tolerances]\nsin_amplitude = { normal = -0.1 }\n', "sin_amplitude"),
        ('target_deg = 0.5\n[tolerances]\ncos_offset = { uniform = [0.1, -0.1] }\n', "lo > hi"),
        ('target_deg = 0\n[tolerances]\ncos_offset = { uniform = [-0.1, 0.1] }\n', "target_deg"),
        ('target_deg = -2\n[tolerances]\ncos_offset = { uniform = [-0.1, 0.1] }\n', "target_deg"),
        ('target_deg = 1\nmystery = 3\n[tolerances]\ncos_offset = { normal = 0.1 }\n', "mystery"),
    ],
)
def test_bad_spec_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], body: str, named: str
) -> None:
    spec = tmp_path / "bad.toml"
    spec.write_text(body)
    assert main(["budget", str(spec), "--json", "--no-progress"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1
    assert named in lines[0]
    assert "Traceback" not in captured.err


def test_out_may_not_overwrite_the_spec(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "report.md"
    spec.write_text(SPEC)
    assert main(["budget", str(spec), "--out", str(tmp_path), "--no-progress"]) == 2
    assert "overwrite" in capsys.readouterr().err
