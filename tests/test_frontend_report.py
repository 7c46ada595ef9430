"""The front-end facts of `quaderr analyze` reach report.html and report.md, computed.

Each option's section must appear with the number the run computed (read back from
frontend.json and results.json), and not appear when its option is not used.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr.cli import main

DEG = 180.0 / math.pi


def _write(path: Path, header: str, columns: list[np.ndarray]) -> Path:
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=header, comments="",
               fmt="%.17g")
    return path


def _deg(value: float, digits: int = 4) -> str:
    return f"{value * DEG:.{digits}f} deg"


def _reports(out: Path) -> tuple[str, str, dict, dict]:
    return ((out / "report.md").read_text(), html.unescape((out / "report.html").read_text()),
            json.loads((out / "frontend.json").read_text()),
            json.loads((out / "results.json").read_text()))


@pytest.fixture(autouse=True)
def _wide_console(monkeypatch):
    monkeypatch.setenv("COLUMNS", "400")


@pytest.fixture(scope="module")
def ring(tmp_path_factory):
    """A rail-referenced 8-bit ring of 8 periods per turn with a time column, analysed with
    --periods-per-turn, --window and --wavelength."""
    folder = tmp_path_factory.mktemp("ring")
    rng = np.random.default_rng(4)
    n, periods = 6000, 8
    m = np.sort(rng.uniform(0, 2 * np.pi, n))
    s, c = Distortion(cos_offset=0.02, sin_phase=0.03).signals(periods * (m + 1e-3 * np.sin(m)))
    step = 5.0 / 256

    def adc(x: np.ndarray) -> np.ndarray:
        return np.round((2.5 + x + 0.2 * step * rng.standard_normal(n)) / step) * step

    path = _write(folder / "ring.csv", "sin,cos,reference,time",
                  [adc(s), adc(c), m / (2 * np.pi), m])
    out = folder / "out"
    code = main(["analyze", str(path), "--periods-per-turn", "8", "--window", "2",
                 "--wavelength", "633", "--columns", "sin=sin,cos=cos,reference=reference,"
                 "time=time", "-o", str(out)])
    assert code == 0
    return out


@pytest.fixture(scope="module")
def spin(tmp_path_factory):
    """Differential pairs of a motor spinning three turns with speed ripple, time as the
    reference (the recorded reference only checks the result)."""
    folder = tmp_path_factory.mktemp("spin")
    rng = np.random.default_rng(5)
    n = 6000
    t = np.linspace(0.0, 3.0, n)
    theta = 2 * np.pi * t + 0.01 * np.sin(2 * np.pi * 0.4 * t)
    s, c = Distortion(sin_amplitude=0.98, sin_phase=0.02).signals(theta)
    cm = 1.65 + 0.004 * np.cos(2 * theta)
    noise = 2e-4
    columns = [cm + s / 2 + noise * rng.standard_normal(n), cm - s / 2,
               1.65 + c / 2 + noise * rng.standard_normal(n), 1.65 - c / 2,
               np.mod(theta, 2 * np.pi) / (2 * np.pi), t]
    path = _write(folder / "spin.csv", "a,b,c,d,ref,t", columns)
    out = folder / "out"
    code = main(["analyze", str(path), "--columns",
                 "sin_p=a,sin_n=b,cos_p=c,cos_n=d,reference=ref,time=t",
                 "--time-reference", "3", "-o", str(out)])
    assert code == 0
    return out


def test_bias_section_with_the_centre_and_why(ring):
    md, page, facts, _ = _reports(ring)
    bias = facts["bias"]
    assert bias["is_bias"]
    assert bias["removed"]
    for text in (md, page):
        assert "Front end: Front-end bias" in text
        assert bias["reason"] in text
        assert f"{bias['cos_centre']:.4g} +- {bias['cos_centre_stderr']:.2g}" in text
        assert f"{bias['offset_ratio']:.3f}" in text
        assert "every figure above is that of the centred signals" in text


def test_periods_section_with_eccentricity_spread_and_the_spectrum_figure(ring):
    md, page, facts, _ = _reports(ring)
    p = facts["periods"]
    assert p["eccentricity"] == pytest.approx(1e-3, rel=0.1)
    for text in (md, page):
        assert "Front end: Many periods per turn" in text
        assert f"{_deg(p['eccentricity'])} +- {p['eccentricity_stderr'] * DEG:.2g} deg" in text
        assert f"{_deg(p['spread_rms'])} rms" in text
        assert f"{_deg(p['after_turn'])} rms" in text
        assert "order 16 (gain mismatch / quadrature)" in text
    assert "![Error spectrum against the mechanical angle" in md
    assert "(periods.png)" in md
    assert page.count("data:image/png;base64,") == 6  # 4 analysis figures, periods, drift


def test_quantisation_section_with_levels_and_the_floor(ring):
    md, page, facts, results = _reports(ring)
    q = facts["quantisation"]
    floor = results["noise_floor"]
    assert floor["quantisation_rms_rad"] == pytest.approx(q["rounding_rms"], rel=1e-12)
    assert floor["angle_rms_rad"] == pytest.approx(q["floor_rms"], rel=1e-12)
    assert q["sin"]["coarse"]
    assert q["sin"]["levels_spanned"] > 50
    for text in (md, page):
        assert "Front end: Coarse ADC" in text
        assert f"{q['sin']['levels_spanned']} levels spanned" in text
        assert f"{_deg(q['rounding_rms'])} rms (Delta^2/12 per channel)" in text
        assert f"noise floor | {_deg(q['floor_rms'])} rms" in text.replace(
            "</td><td>", " | ")
        assert "not added again" in text


def test_windows_and_displacement_sections(ring):
    md, page, facts, _ = _reports(ring)
    w = facts["windows"]
    assert w["n_windows"] == 4
    d = facts["displacement"]
    for text in (md, page):
        assert "Front end: Drifting parameters" in text
        assert w["sentence"] in text
        item = w["parameters"]["sin_amplitude"]
        assert f"{item['min']:.5g} .. {item['max']:.5g}" in text
        assert f"p = {item['p_value']:.2g}" in text
        phase = w["parameters"]["phase_difference"]
        assert f"{phase['min'] * DEG:.5g} .. {phase['max'] * DEG:.5g} deg" in text
        assert "Front end: Displacement" in text
        assert f"{d['total']:.6g} (unit of the wavelength)" in text
    assert "(drift.png)" in md


def test_common_mode_and_time_reference_sections(spin):
    md, page, facts, _ = _reports(spin)
    pairs = facts["common_mode"]["pairs"]
    assert pairs["sin"]["ripple"][1] == pytest.approx(0.004, rel=0.05)
    t = facts["time_reference"]
    for text in (md, page):
        assert "Front end: Differential pairs: the common mode" in text
        assert facts["common_mode"]["diagnosis"] in text
        assert f"{pairs['sin']['mean']:.6g} +- {pairs['sin']['mean_stderr']:.2g}" in text
        assert f"k=2: {pairs['sin']['ripple'][1]:.3g} +- " in text
        assert "Front end: Time as the reference" in text
        assert ", ".join(f"{v:.3f}" for v in t["separation"]) in text
        assert t["sentence"] in text
        assert f"time-based {_deg(t['rms_time_based'])} rms" in text
        # no bias here (a differential pair cancels the common mode), no periods, no windows
        assert "Front end: Front-end bias" not in text
        assert "Many periods per turn" not in text
        assert "Drifting parameters" not in text


def test_no_centre_says_the_bias_was_kept(tmp_path):
    rng = np.random.default_rng(6)
    theta = np.sort(rng.uniform(0, 2 * np.pi, 1500))
    s, c = Distortion(sin_phase=0.05).signals(theta)
    path = _write(tmp_path / "rail.csv", "sin,cos,reference",
                  [2.5 + s + 1e-3 * rng.standard_normal(theta.size), 2.5 + c,
                   theta / (2 * np.pi)])
    assert main(["analyze", str(path), "--no-centre", "-o", str(tmp_path / "o")]) == 0
    md, page, facts, _ = _reports(tmp_path / "o")
    assert facts["bias"]["is_bias"]
    assert not facts["bias"]["removed"]
    for text in (md, page):
        assert "kept in the figures (--no-centre)" in text
        assert "Coarse ADC" not in text  # float samples: no ADC grid
