"""`quaderr analyze`: the packaged default, outputs, overwrite protection, one-line errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from quaderr.cli import main

DATA = Path(__file__).parent / "data" / "rm44"
OUTPUTS = {"report.html", "report.md", "results.json", "lissajous.png", "error.png",
           "spectrum.png", "attribution.png"}


def test_analyze_without_file_uses_the_packaged_recording(tmp_path, capsys):
    out = tmp_path / "report"
    assert main(["analyze", "--out", str(out)]) == 0
    assert {p.name for p in out.iterdir()} == OUTPUTS
    printed = capsys.readouterr().out
    assert "xs_250u.csv" in printed
    assert "mean-square error comes from" in printed
    for words in ("out of sample", "interleaved", "in sample", "projected onto", "deg peak"):
        assert words in printed
    results = json.loads((out / "results.json").read_text())
    assert results["n_samples"] == 1000
    assert results["harmonic_fit"]["direction"] == -1
    assert results["improvement"] > 2.5
    assert results["prediction_over_noise"] < 1.2
    shares = [c["share"] for c in results["attribution"]["contributions"]]
    assert sum(shares) == pytest.approx(1.0, abs=1e-9)
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") == 4  # self-contained
    assert "src='http" not in html
    assert "![" in (out / "report.md").read_text()
    for png in ("lissajous.png", "error.png", "spectrum.png", "attribution.png"):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_existing_output_needs_force(tmp_path, capsys):
    out = tmp_path / "r"
    out.mkdir()
    (out / "report.md").write_text("keep me")
    assert main(["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "exists; pass --force" in err
    assert (out / "report.md").read_text() == "keep me"
    assert main(["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44", "--out", str(out),
                 "--force"]) == 0
    assert (out / "report.md").read_text() != "keep me"


def test_columns_option_and_no_reference(tmp_path, capsys):
    rec = np.genfromtxt(DATA / "xd_250u.csv", delimiter=",", skip_header=1)
    path = tmp_path / "signals.csv"
    lines = [f"{float(s)!r},{float(c)!r}" for s, c in rec[:, [7, 9]]]
    path.write_text("a,b\n" + "\n".join(lines) + "\n")
    out = tmp_path / "o"
    assert main(["analyze", str(path), "--columns", "sin=a,cos=b", "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["has_reference"] is False
    assert results["harmonic_fit"] is None
    assert results["calibration"]["model"] == "ellipse"
    assert results["error_after_out_of_sample_rad"] is None
    predicted = results["error_predicted_exact_rad"]
    assert predicted["peak"] > predicted["rms"] > 0
    printed = capsys.readouterr().out
    assert "ellipse" in printed
    assert "predicted error" in printed
    assert "deg peak" in printed


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["analyze", "missing.csv"], "does not exist"),
        (["analyze", str(DATA / "xs_000u.csv"), "--preset", "nope"], "--preset must be one of"),
        (["analyze", str(DATA / "xs_000u.csv"), "--columns", "sin"], "--columns expects"),
        (["analyze", str(DATA / "xs_000u.csv"), "--columns", "sin=zz,cos=y0004"],
         "missing column 'zz'"),
        (["analyze", "--harmonics", "0"], "--harmonics must be"),
    ],
)
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, args, message):
    assert main([*args, "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_a_recording_covering_30_degrees_is_analysed_with_warnings(tmp_path, capsys):
    lines = (DATA / "xs_250u.csv").read_text().splitlines()
    part = tmp_path / "arc.csv"
    part.write_text("\n".join(lines[:84]) + "\n")  # 83 samples, about 30 deg of a turn
    out = tmp_path / "o"
    assert main(["analyze", str(part), "--preset", "rm44", "--out", str(out)]) == 0
    results = json.loads((out / "results.json").read_text())
    assert any("covers only" in w for w in results["warnings"])
    assert any("no error spectrum" in w for w in results["warnings"])
    assert results["spectrum_rad"]["measured"][0] is None  # not a made-up zero
    assert "Traceback" not in capsys.readouterr().err


def test_summary_says_how_k_was_chosen(tmp_path, capsys):
    args = ["analyze", str(DATA / "xs_000u.csv"), "--preset", "rm44"]
    assert main([*args, "--out", str(tmp_path / "a")]) == 0
    assert "(by BIC)" in capsys.readouterr().out
    assert main([*args, "--harmonics", "3", "--out", str(tmp_path / "b")]) == 0
    printed = capsys.readouterr().out
    assert "K = 3 (given)" in printed
    assert "BIC" not in printed


def test_summary_states_the_quadrature_error_of_a_rail_capture(tmp_path, capsys):
    # the interferometer: both channels around 2.4 V, 1.1 V amplitude, 9 deg quadrature
    # error, no reference: the console states the 9 deg with its standard error
    import re

    rng = np.random.default_rng(3)
    theta = np.linspace(0, 40 * 2 * np.pi, 20_000, endpoint=False)
    s = 2.4 + 1.1 * np.sin(theta + np.radians(9)) + 0.002 * rng.standard_normal(theta.size)
    c = 2.45 + 1.07 * np.cos(theta) + 0.002 * rng.standard_normal(theta.size)
    path = tmp_path / "scope.csv"
    np.savetxt(path, np.column_stack([s, c]), delimiter=",", header="ch1,ch2", comments="",
               fmt="%.17g")
    assert main(["analyze", str(path), "--columns", "sin=ch1,cos=ch2",
                 "--out", str(tmp_path / "o")]) == 0
    printed = " ".join(capsys.readouterr().out.replace("│", " ").split())
    found = re.search(r"quadrature error \(phase difference\) (\S+) \+- (\S+) deg, amplitude "
                      r"ratio Sin/Cos (\S+) \+- (\S+)", printed)
    assert found, printed
    phase, phase_se, ratio, ratio_se = (float(x) for x in found.groups())
    assert 0 < phase_se < 0.05
    assert abs(phase - 9.0) < 4 * phase_se
    assert abs(ratio - 1.1 / 1.07) < 4 * ratio_se
