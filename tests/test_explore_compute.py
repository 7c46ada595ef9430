"""The explorer's work per change, its paper-equation match, presets and HTML (no browser)."""

from __future__ import annotations

import html
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quaderr import Calibration, Distortion, error_metrics, error_spectrum, exact_error
from quaderr._errors import InputError
from quaderr.cli import main
from quaderr.explore import compute, match_equation
from quaderr.explore.compute import brute_force_error, winding_words
from quaderr.explore.html import error_html, metrics_html, paper_html
from quaderr.explore.paper_match import active_kinds
from quaderr.explore.sources import (
    PAPER_CASES,
    calibration_preset,
    normalized,
    paper_presets,
    recording_preset,
)
from quaderr.paper import EQUATIONS

DATA = Path(__file__).parent / "data" / "rm44"
THETA = 2 * np.pi * np.arange(2048) / 2048
COMBINED = Distortion(cos_offset=0.05, sin_amplitude=1.1, sin_phase=0.05, common_cos=0.02,
                      cos_harmonics={3: (0.01, 0.3)}, sin_harmonics={2: (0.02, -1.0)})


@pytest.mark.parametrize("d", [Distortion(), COMBINED, Distortion(cos_offset=1.4),
                               Distortion(sin_phase=math.radians(120))])
def test_snapshot_agrees_with_the_model_and_brute_force(d: Distortion) -> None:
    snap = compute(d, brute_force=True)
    assert snap.theta.shape == (2048,)
    np.testing.assert_array_equal(snap.error, exact_error(THETA, d))
    # exact error vs atan2 of the signals: equal to rounding, except +-pi at a wrap point
    assert snap.brute_force is not None
    gap = np.abs(np.angle(np.exp(1j * (snap.error - snap.brute_force))))
    assert gap.max() < 1e-12
    m = error_metrics(d)
    for name in ("peak", "peak_to_peak", "rms", "dc"):
        assert snap.metric(name) == float(getattr(m, name))
    np.testing.assert_array_equal(snap.spectrum.amplitude, error_spectrum(d, 16).amplitude)
    from quaderr import attribute

    ref = attribute(d, n_samples=2048, n_harmonics=16)
    shares = [c.share for c in snap.attribution.contributions]
    np.testing.assert_allclose(shares, [c.share for c in ref.contributions], rtol=0, atol=1e-12)
    sin, cos = d.signals(THETA)
    np.testing.assert_array_equal(snap.sin, sin)
    np.testing.assert_array_equal(snap.cos, cos)


def test_no_brute_force_unless_asked() -> None:
    assert compute(COMBINED).brute_force is None
    np.testing.assert_allclose(brute_force_error(THETA, COMBINED), exact_error(THETA, COMBINED),
                               rtol=0, atol=1e-12)


def test_a_signal_that_is_zero_everywhere_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="identically zero"):
        compute(Distortion(cos_amplitude=0.0, sin_amplitude=0.0))


@pytest.mark.parametrize(
    ("d", "m", "words"),
    [
        (Distortion(cos_offset=0.3), 0, "origin inside the curve: the error stays continuous"),
        (Distortion(cos_offset=1.5), 1, "origin outside the curve: the error jumps by 360 deg "
                                        "(at theta = 180.0 deg)"),
        (Distortion(sin_phase=math.radians(120)), 2, "reversed orientation"),
        (Distortion(cos_offset=1.0), 0, "passes through the origin at theta = 180.0 deg"),
        (Distortion(cos_amplitude=-1.0, sin_amplitude=-1.0, cos_offset=0.2), 0,
         "reaches 180 deg and wraps"),
    ],
)
def test_winding_class_in_words(d: Distortion, m: int, words: str) -> None:
    got_m, text = winding_words(d)
    assert got_m == m
    assert text.startswith(f"class m = {m}: ")
    assert words in text


@pytest.mark.parametrize(("eq_id", "params"), PAPER_CASES)
def test_each_paper_case_finds_its_own_equation(eq_id: str, params: dict[str, float]) -> None:
    entry = EQUATIONS[eq_id]
    d = entry.distortion(params)
    exact = exact_error(THETA, d)
    match = match_equation(d, THETA, exact)
    assert match.eq_id == eq_id
    assert match.printed is not None
    assert match.corrected is not None
    if entry.convergence == "geometric":
        # a corrected geometric series summed to ratio^n < 1e-13 matches the exact error
        assert match.corrected_deviation < 1e-10
    else:
        # conditionally convergent: the maximum sits at the jump, the rms is what converges
        assert match.corrected_rms < math.radians(1)
    assert html.escape(entry.number) in paper_html(compute(d))


@pytest.mark.parametrize("eq_id", ["23b", "27"])
def test_errata_show_as_a_deviation_of_the_printed_form(eq_id: str) -> None:
    params = dict(PAPER_CASES)[eq_id]
    d = EQUATIONS[eq_id].distortion(params)
    match = match_equation(d, THETA, exact_error(THETA, d))
    assert match.has_correction
    assert match.printed_deviation > math.radians(1)
    assert match.corrected_deviation < 1e-10


@pytest.mark.parametrize(
    ("d", "why"),
    [
        (Distortion(), "no distortion is active"),
        (COMBINED, "more than one kind of distortion is active"),
        (Distortion(cos_harmonics={3: (0.01, 0.0)}), "no series for input harmonics"),
        (Distortion(cos_offset=0.1, sin_offset=0.2), "not for A0 = 0.1 and B0 = 0.2"),
        (Distortion(cos_offset=0.2, cos_amplitude=-1, sin_amplitude=-1),
         "eq. (21) does not apply: it is stated only for"),
        (Distortion(sin_phase=math.radians(120)), "eq. (19) does not apply"),
        (Distortion(common_cos=-1.5), "eq. (26) does not apply"),
    ],
)
def test_why_no_paper_equation_applies(d: Distortion, why: str) -> None:
    match = match_equation(d, THETA, exact_error(THETA, d))
    assert match.eq_id is None
    assert match.printed is None
    assert why in match.reason


def test_active_kinds_ignore_zero_harmonics() -> None:
    assert active_kinds(Distortion(cos_harmonics={3: (0.0, 1.0)})) == ()
    assert active_kinds(COMBINED) == ("offset", "amplitude", "phase", "common_cos", "harmonics")


def test_paper_presets_come_from_the_registry() -> None:
    presets = paper_presets()
    assert presets[0].key == "ideal"
    for preset, (eq_id, params) in zip(presets[1:], PAPER_CASES, strict=True):
        assert preset.key == f"eq-{eq_id}"
        assert preset.state.distortion() == EQUATIONS[eq_id].distortion(params) or np.allclose(
            exact_error(THETA, preset.state.distortion()),
            exact_error(THETA, EQUATIONS[eq_id].distortion(params)), rtol=0, atol=1e-15)


def test_normalizing_keeps_the_error() -> None:
    d = Distortion(cos_offset=0.01, cos_amplitude=0.4, sin_amplitude=0.42, common_sin=0.003,
                   sin_harmonics={3: (0.002, 0.5)})
    scaled, scale = normalized(d)
    assert scale == pytest.approx(0.41, rel=1e-15)
    assert 0.5 * (scaled.cos_amplitude + scaled.sin_amplitude) == pytest.approx(1.0, rel=1e-15)
    np.testing.assert_allclose(exact_error(THETA, scaled), exact_error(THETA, d), rtol=0,
                               atol=1e-14)
    with pytest.raises(InputError, match="no fundamental amplitude"):
        normalized(Distortion(cos_amplitude=0.0, sin_amplitude=0.0, cos_offset=1.0))


def test_calibration_preset(tmp_path: Path) -> None:
    d = Distortion(cos_offset=0.01, cos_amplitude=0.5, sin_amplitude=0.52)
    path = tmp_path / "cal.json"
    path.write_text(Calibration.from_distortion(d).to_json(), encoding="utf-8")
    preset = calibration_preset(path)
    assert "cal.json" in preset.label
    assert "divided by 0.51" in preset.note
    np.testing.assert_allclose(exact_error(THETA, preset.state.distortion()),
                               exact_error(THETA, d), rtol=0, atol=1e-14)
    (tmp_path / "bad.json").write_text("{}", encoding="utf-8")
    with pytest.raises(InputError, match=r"bad.json.*not a quaderr calibration"):
        calibration_preset(tmp_path / "bad.json")
    with pytest.raises(InputError, match="cannot be read"):
        calibration_preset(tmp_path / "missing.json")


def test_recording_preset_and_overlay() -> None:
    preset, overlay = recording_preset(DATA / "xs_250u.csv", preset="rm44")
    assert overlay is not None
    assert overlay.theta.shape == overlay.measured.shape == overlay.corrected.shape
    rms = lambda e: float(np.sqrt(np.mean((e - e.mean()) ** 2)))  # noqa: E731
    # the fitted model explains the measured error; the correction removes most of it
    assert rms(overlay.measured - overlay.fitted) < 0.2 * rms(overlay.measured)
    assert rms(overlay.corrected) < 0.2 * rms(overlay.measured)
    assert "harmonic fit" in preset.label
    np.testing.assert_allclose(exact_error(THETA, preset.state.distortion()),
                               exact_error(THETA, overlay.distortion), rtol=0, atol=1e-13)


def test_metrics_html_carries_plain_degrees_in_any_unit() -> None:
    snap = compute(Distortion(cos_offset=0.1))
    text = metrics_html(snap, "arcsec")
    m = error_metrics(Distortion(cos_offset=0.1))
    for attr, testid in (("peak", "metric-peak"), ("peak_to_peak", "metric-peak-to-peak"),
                         ("rms", "metric-rms"), ("dc", "metric-dc")):
        found = re.search(f"data-testid='{testid}'>([^<]*)<", text)
        assert found is not None
        assert found.group(1) == f"{math.degrees(float(getattr(m, attr))):.9g}"
    assert "data-testid='winding-class'" in text
    assert error_html([]) == ""
    assert "&lt;b&gt;" in error_html(["<b>"])  # messages are escaped


def test_explore_cli_refuses_bad_options(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    cal = tmp_path / "cal.json"
    cal.write_text(Calibration.from_distortion(Distortion()).to_json(), encoding="utf-8")
    cases = [
        (["explore", "--calibration", str(cal), "--recording", str(cal)], "not both"),
        (["explore", "--port", "70000"], "--port must be in [0, 65535]"),
        (["explore", "--calibration", str(tmp_path / "none.json")], "cannot be read"),
        (["explore", "--preset", "rm44"], "apply to --recording only"),
        (["explore", "--recording", str(tmp_path / "none.csv")], "does not exist"),
    ]
    for argv, message in cases:
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err
        assert err.count("\n") == 1
        assert "Traceback" not in err


def test_the_cli_does_not_import_panel() -> None:
    code = ("import sys, quaderr.cli; "
            "print(any(m.split('.')[0] in ('panel', 'bokeh') for m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "False"


@pytest.mark.parametrize("d", [COMBINED, Distortion(), Distortion(cos_offset=0.2),
                               Distortion(cos_offset=1.4, sin_phase=0.3),
                               Distortion(sin_amplitude=1.3, cos_harmonics={2: (0.0, 1.0)},
                                          sin_harmonics={4: (0.02, 0.3), 2: (0.01, -2.0)})])
def test_the_batched_attribution_equals_quaderr_attribute(d: Distortion) -> None:
    from quaderr import attribute
    from quaderr.explore.attribution import fast_attribution

    mine = fast_attribution(d, exact_error(THETA, d), n_harmonics=16)
    ref = attribute(d, n_samples=2048, n_harmonics=16)
    assert [c.name for c in mine.contributions] == [c.name for c in ref.contributions]
    assert [c.label for c in mine.contributions] == [c.label for c in ref.contributions]
    for a, b in zip(mine.contributions, ref.contributions, strict=True):
        # angle_error vs exact_error and FFT vs exact spectrum: equal to rounding
        assert a.share == pytest.approx(b.share, abs=1e-12)
        assert a.rms == pytest.approx(b.rms, abs=1e-13)
        assert a.peak_to_peak == pytest.approx(b.peak_to_peak, abs=1e-13)
        assert [n for n, _ in a.dominant] == [n for n, _ in b.dominant]
    assert mine.total_rms == pytest.approx(ref.total_rms, abs=1e-14)
    if ref.total_rms > 0 and abs(d.cos_offset) < 1:  # no wrap in the interaction
        assert sum(c.share for c in mine.contributions) == pytest.approx(1.0, abs=1e-12)
