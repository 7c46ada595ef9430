"""`quaderr error`: tables, JSON, plot and one-line errors with exit code 2."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion, error_metrics, error_spectrum
from quaderr.cli import main


def test_default_runs_the_documented_example(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["error"]) == 0
    out = capsys.readouterr().out
    assert "Documented example" in out
    for word in ("dc", "peak", "peak-to-peak", "rms"):
        assert word in out


def test_json_matches_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    args = ["error", "--cos-offset", "0.1", "--sin-phase-deg", "2", "--sin-harmonic", "2:0.02:90",
            "--harmonics", "6", "--unit", "arcmin", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    d = Distortion(
        cos_offset=0.1, sin_phase=math.radians(2), sin_harmonics={2: (0.02, math.pi / 2)}
    )
    spectrum = error_spectrum(d, 6)
    metrics = error_metrics(d)
    to_arcmin = 60 * 180 / math.pi
    assert result["unit"] == "arcmin"
    assert result["rms"] == pytest.approx(float(metrics.rms) * to_arcmin, rel=1e-12)
    assert result["dc"] == pytest.approx(float(spectrum.dc) * to_arcmin, rel=1e-12)
    amps = [row["amplitude"] for row in result["harmonics"]]
    np.testing.assert_allclose(amps, spectrum.amplitude * to_arcmin, rtol=1e-12)
    assert len(result["harmonics"]) == 6


def test_plot_is_written(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "err.png"
    assert main(["error", "--cos-offset", "1.5", "--plot", str(target)]) == 0
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*tmp"))  # atomic write left no temporary file


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--cos-harmonic", "1:0.1:0"], "--cos-harmonic order K must be an integer >= 2"),
        (["--sin-harmonic", "2:x:0"], "K:AMP:PHASE_DEG with numbers, got '2:x:0'"),
        (["--sin-harmonic", "2:0.1"], "must be K:AMP:PHASE_DEG"),
        (["--unit", "mrad"], "--unit must be one of"),
        (["--harmonics", "-1"], "--harmonics must be >= 0, got -1"),
        (["--cos-offset", "nan"], "--cos-offset must be finite"),
        (["--cos-amplitude", "0", "--sin-amplitude", "0"], "identically zero"),
        (["--plot", "x.pdf"], "--plot must name a .png file"),
        (["--no-such-option"], "No such option"),
        (["--harmonics", "many"], "--harmonics"),
    ],
)
def test_bad_options_give_one_line_and_exit_2(
    args: list[str], fragment: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["error", *args]) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert fragment in lines[0]
    assert "Traceback" not in captured.err
