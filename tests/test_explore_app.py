"""The Panel page object without a browser: controls -> state -> views, refusals, throttle."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np
import pytest

from quaderr import Distortion, error_metrics, exact_error
from quaderr.explore.state import UNITS, ExplorerState, parse_query

if os.environ.get("CI") == "true":
    import panel  # noqa: F401  (in CI the explore extra must be installed)
else:
    pytest.importorskip("panel", reason="the explore extra (Panel) is not installed")

from quaderr.explore.app import ExplorerConfig, ExplorerPage

THETA = 2 * np.pi * np.arange(2048) / 2048


class FakeDoc:
    """Collects timeout callbacks instead of running them later."""

    def __init__(self) -> None:
        self.callbacks: list[tuple[Any, int]] = []

    def add_timeout_callback(self, callback: Any, ms: int) -> None:
        self.callbacks.append((callback, ms))

    def run(self) -> None:
        callbacks, self.callbacks = self.callbacks, []
        for callback, _ in callbacks:
            callback()


def _peak(page: ExplorerPage) -> str:
    text = page.metrics.object
    start = text.index("data-testid='metric-peak'>") + len("data-testid='metric-peak'>")
    return text[start:text.index("<", start)]


def _expected_peak(d: Distortion) -> str:
    return f"{math.degrees(float(error_metrics(d).peak)):.9g}"


@pytest.fixture
def page() -> ExplorerPage:
    return ExplorerPage(ExplorerConfig(), {"cos_offset": [b"0.1"], "unit": [b"arcmin"]})


def test_the_query_sets_the_controls_and_the_views(page: ExplorerPage) -> None:
    assert page.sliders["cos_offset"].value == 0.1
    assert page.unit.value == "arcmin"
    assert _peak(page) == _expected_peak(Distortion(cos_offset=0.1))
    np.testing.assert_array_equal(page.figures.src_error.data["exact"],
                                  exact_error(THETA, Distortion(cos_offset=0.1))
                                  * UNITS["arcmin"])
    assert page.command.value == parse_query("?cos_offset=0.1&unit=arcmin").command_line()
    assert not page.message.visible


def test_a_control_change_updates_every_view(page: ExplorerPage) -> None:
    page.sliders["sin_amplitude"].value = 1.2
    d = Distortion(cos_offset=0.1, sin_amplitude=1.2)
    assert page.state.distortion() == d
    assert _peak(page) == _expected_peak(d)
    assert page._url.value == "?cos_offset=0.1&sin_amplitude=1.2&unit=arcmin"
    assert "sin-amplitude=1.2" in page.command.value


def test_non_finite_values_are_refused_and_the_views_kept(page: ExplorerPage) -> None:
    before = _peak(page)
    page.sliders["sin_offset"].value = math.inf
    assert page.message.visible
    assert "sin_offset must be finite" in page.message.object
    assert _peak(page) == before
    assert page.state.values["sin_offset"] == 0.0
    page.sliders["sin_offset"].value = 0.2
    assert not page.message.visible
    assert page.state.values["sin_offset"] == 0.2


def test_harmonics_add_refuse_and_remove(page: ExplorerPage) -> None:
    page._on_add()
    page._on_add()
    assert [h.order for h in page.state.harmonics] == [2, 3]
    first, second = page._rows
    first.order.value = 1
    assert "order must be an integer &gt;= 2, got 1" in page.message.object
    assert [h.order for h in page.state.harmonics] == [2, 3]
    first.order.value = 3
    assert "cos harmonic order 3 is given twice" in page.message.object
    second.channel.value = "sin"  # the same order in the other channel is fine
    assert not page.message.visible
    assert [(h.channel, h.order) for h in page.state.harmonics] == [("cos", 3), ("sin", 3)]
    page._on_remove(first)
    assert [(h.channel, h.order) for h in page.state.harmonics] == [("sin", 3)]
    assert _peak(page) == _expected_peak(page.state.distortion())


def test_a_zero_signal_is_refused_with_the_model_message(page: ExplorerPage) -> None:
    page.sliders["cos_offset"].value = 0.0
    page.sliders["cos_amplitude"].value = 0.0
    page.sliders["sin_amplitude"].value = 0.0
    assert "identically zero" in page.message.object


def test_presets_apply_and_can_be_chosen_again(page: ExplorerPage) -> None:
    page.preset.value = "eq-26"
    assert page.state.distortion() == Distortion(common_cos=0.3)
    assert page.preset.value == ""
    assert "eq-26" not in page._preset_note.object
    assert "(26)" in page._preset_note.object
    page.sliders["common_cos"].value = 0.1
    page.preset.value = "eq-26"
    assert page.state.values["common_cos"] == 0.3
    assert page.state.unit == "arcmin"  # a preset keeps the display options
    assert "data-eq='26'" in page.paper.object


def test_changes_are_coalesced_into_one_recomputation() -> None:
    page = ExplorerPage(ExplorerConfig())
    doc = FakeDoc()
    page._doc = doc
    for step in range(1, 6):
        page.sliders["cos_offset"].value = 0.01 * step
        page.sliders["sin_phase_deg"].value = float(step)
    assert len(doc.callbacks) == 1
    assert doc.callbacks[0][1] == 40
    assert page.state == ExplorerState()  # nothing recomputed yet
    doc.run()
    assert page.state.values["cos_offset"] == 0.05
    assert page.state.values["sin_phase_deg"] == 5.0
    page.sliders["cos_offset"].value = 0.2
    assert len(doc.callbacks) == 1  # the next change schedules anew


def test_a_recording_draws_measured_fitted_and_corrected_errors() -> None:
    from pathlib import Path

    from quaderr.explore.sources import paper_presets, recording_preset

    preset, overlay = recording_preset(Path(__file__).parent / "data" / "rm44" / "xs_250u.csv",
                                       key="recording-1", preset="rm44")
    assert overlay is not None
    config = ExplorerConfig(presets=(*paper_presets(), preset),
                            overlays={preset.key: overlay}, initial=preset.key)
    page = ExplorerPage(config)
    assert page.state == preset.state
    order = np.argsort(overlay.theta)
    np.testing.assert_array_equal(page.figures.src_rec.data["measured"],
                                  overlay.measured[order] * UNITS["deg"])
    np.testing.assert_array_equal(page.figures.src_rec.data["after"],
                                  overlay.corrected[order] * UNITS["deg"])
    assert page.figures.r_fitted.visible
    assert "xs_250u.csv: 1000 samples" in page.recording_note.object
    page.show_recording.value = False
    assert not page.figures.r_measured.visible
    assert len(page.figures.src_rec.data["x"]) == 0


def test_a_port_in_use_is_one_line_and_exit_code_2(capsys: pytest.CaptureFixture[str]) -> None:
    import socket

    from quaderr.cli import main

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        assert main(["explore", "--port", str(port), "--no-browser"]) == 2
    err = capsys.readouterr().err
    assert f"--port {port} is already in use" in err
    assert err.count("\n") == 1
