"""The explorer page: Panel widgets and Bokeh figures on top of the pure state and computation.

One :class:`ExplorerPage` per browser session.  Every control edits an
:class:`~quaderr.explore.state.ExplorerState`; a refused value (not finite, harmonic order
below 2 or repeated) shows a message and leaves the views at the last accepted state.  Accepted
changes are coalesced (at most one recomputation per :data:`THROTTLE_MS` while a slider is
dragged, the last value always applied) and all views are redrawn from one
:class:`~quaderr.explore.compute.Snapshot`.  The state is written to the URL query on every
accepted change.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import panel as pn

from quaderr._errors import InputError
from quaderr.explore import html as views
from quaderr.explore.compute import Snapshot, compute
from quaderr.explore.figures import Figures
from quaderr.explore.sources import Preset, RecordingOverlay, paper_presets
from quaderr.explore.state import UNITS, ExplorerState, Harmonic, restore_query

__all__ = ["THROTTLE_MS", "ExplorerConfig", "ExplorerPage", "create_page"]

log = logging.getLogger(__name__)

#: Minimum time between two recomputations while a control changes (milliseconds).
THROTTLE_MS = 40

#: (query key, label, slider start, end, step) of every scalar field.
CONTROLS: tuple[tuple[str, str, float, float, float], ...] = (
    ("cos_offset", "cos_offset A0", -1.5, 1.5, 0.001),
    ("sin_offset", "sin_offset B0", -1.5, 1.5, 0.001),
    ("cos_amplitude", "cos_amplitude A1", 0.0, 2.0, 0.001),
    ("sin_amplitude", "sin_amplitude B1", 0.0, 2.0, 0.001),
    ("cos_phase_deg", "cos_phase phi_c (deg)", -180.0, 180.0, 0.1),
    ("sin_phase_deg", "sin_phase phi_s (deg)", -180.0, 180.0, 0.1),
    ("common_cos", "common_cos Delta_c", -1.0, 1.0, 0.001),
    ("common_sin", "common_sin Delta_s", -1.0, 1.0, 0.001),
)
_CHOOSE = "choose a preset ..."
_GROUPS = (("Offsets", 0, 2), ("Amplitudes", 2, 4), ("Phases", 4, 6), ("Common signals", 6, 8))

_CSS = """
.qx-table { border-collapse: collapse; font-size: 12px; }
.qx-table td, .qx-table th { padding: 1px 8px; border-bottom: 1px solid #ddd; text-align: left; }
.qx-table td.num { text-align: right; font-family: monospace; }
.qx-small { font-size: 11px; color: #555; margin: 2px 0; }
.qx-winding { font-weight: bold; margin: 6px 0; }
.qx-error { background: #fde2e1; border: 1px solid #d9534f; color: #8a1f1b; padding: 4px 8px;
            border-radius: 4px; font-size: 13px; }
.qx-error ul { margin: 2px 0 2px 16px; padding: 0; }
code { font-size: 11px; white-space: normal; }
"""


@dataclass(frozen=True)
class ExplorerConfig:
    """What the server offers every session: the presets and the recordings' overlays."""

    presets: tuple[Preset, ...] = field(default_factory=paper_presets)
    overlays: dict[str, RecordingOverlay] = field(default_factory=dict)
    initial: str | None = None

    def preset(self, key: str) -> Preset:
        """The preset called ``key``."""
        for item in self.presets:
            if item.key == key:
                return item
        raise KeyError(key)


def _number(key: str, label: str, start: float, end: float, step: float,
            value: float) -> pn.widgets.EditableFloatSlider:
    return pn.widgets.EditableFloatSlider(
        label=label, start=start, end=end, step=step, value=value, format="0[.]000000",
        sizing_mode="stretch_width", css_classes=["qx-control", f"qx-{key}"], margin=(2, 6),
    )


class HarmonicRow:
    """The widgets of one input harmonic: channel, order, amplitude, phase, remove."""

    def __init__(self, item: Harmonic, index: int, on_change: Callable[..., None],
                 on_remove: Callable[[HarmonicRow], None]) -> None:
        tag = f"qx-harmonic-{index}"
        self.channel = pn.widgets.Select(options=["cos", "sin"], value=item.channel, width=64,
                                         css_classes=["qx-channel"], margin=(2, 4))
        self.order = pn.widgets.IntInput(value=item.order, width=64, css_classes=["qx-order"],
                                         margin=(2, 4))
        self.amplitude = _number("amplitude", "amplitude", 0.0, 0.3, 0.0005, item.amplitude)
        self.phase = _number("phase_deg", "phase (deg)", -180.0, 180.0, 0.5, item.phase_deg)
        self.remove = pn.widgets.Button(label="remove", width=70, color="light",
                                        css_classes=["qx-remove"], margin=(2, 4))
        for widget in (self.channel, self.order, self.amplitude, self.phase):
            widget.param.watch(on_change, "value")
        self.remove.on_click(lambda _event: on_remove(self))
        self.view = pn.Column(
            pn.Row(pn.pane.HTML("<b>k</b>", margin=(8, 2)), self.order, self.channel,
                   self.remove),
            self.amplitude, self.phase,
            css_classes=["qx-harmonic", tag], styles={"border-top": "1px solid #ccc"},
            sizing_mode="stretch_width", margin=(4, 0),
        )

    def raw(self) -> tuple[Any, Any, Any, Any]:
        """The values as the widgets hold them (not validated)."""
        return self.channel.value, self.order.value, self.amplitude.value, self.phase.value


class ExplorerPage:
    """The page of one session."""

    def __init__(self, config: ExplorerConfig, query: dict[str, list[bytes]] | None = None):
        self.config = config
        self._doc: Any = pn.state.curdoc
        self._scheduled = False
        self._quiet = False
        self._rows: list[HarmonicRow] = []
        self._row_index = 0
        self._problems: list[str] = []
        problems: tuple[str, ...] = ()
        if query:
            state, problems = restore_query({k: v for k, v in query.items()})
            note = ""
        else:
            key = config.initial or config.presets[0].key
            preset = config.preset(key)
            state, note = preset.state, preset.note
        self.state = state
        self.overlay: RecordingOverlay | None = next(iter(config.overlays.values()), None)
        self._build()
        self._set_widgets(state)
        self._preset_note.object = f"<p class='qx-small'>{views._e(note)}</p>" if note else ""
        self._problems = list(problems)
        self._apply(push_url=False)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        cfg = self.config
        self.preset = pn.widgets.Select(
            label="Preset", options={_CHOOSE: "", **{p.label: p.key for p in cfg.presets}},
            value="",
            sizing_mode="stretch_width", css_classes=["qx-preset"],
        )
        self.preset.param.watch(self._on_preset, "value")
        self._preset_note = pn.pane.HTML("", sizing_mode="stretch_width", margin=(0, 6))
        self.unit = pn.widgets.RadioButtonGroup(options=list(UNITS), value="deg",
                                                css_classes=["qx-unit"], color="light")
        self.unit.param.watch(self._on_display, "value")
        self.brute = pn.widgets.Checkbox(label="overlay brute-force atan2", value=False,
                                         css_classes=["qx-brute"])
        self.brute.param.watch(self._on_change, "value")
        self.show_recording = pn.widgets.Checkbox(label="show the recording", value=True,
                                                  visible=bool(cfg.overlays))
        self.show_recording.param.watch(self._on_display, "value")
        self.message = pn.pane.HTML("", sizing_mode="stretch_width", visible=False,
                                    css_classes=["qx-message"])
        # The URL query follows the state (history.replaceState: no entry per slider step).
        self._url = pn.widgets.TextInput(value="", visible=False)
        self._url.jscallback(value="window.history.replaceState(null, '', "
                                   "window.location.pathname + (cb_obj.value === '?' ? '' : "
                                   "cb_obj.value))")
        self.sliders = {key: _number(key, label, start, end, step, 0.0)
                        for key, label, start, end, step in CONTROLS}
        for widget in self.sliders.values():
            widget.param.watch(self._on_change, "value")
        groups: list[Any] = []
        for title, first, last in _GROUPS:
            items = [self.sliders[key] for key, *_ in CONTROLS[first:last]]
            groups.append(pn.pane.HTML(f"<b>{title}</b>", margin=(6, 6, 0, 6)))
            groups.extend(items)
        self.harmonics = pn.Column(sizing_mode="stretch_width", css_classes=["qx-harmonics"])
        self.add_harmonic = pn.widgets.Button(label="+ add harmonic", color="primary",
                                              css_classes=["qx-add-harmonic"], width=130)
        self.add_harmonic.on_click(self._on_add)
        self.command = pn.widgets.TextAreaInput(label="Equivalent command", height=70,
                                                sizing_mode="stretch_width",
                                                css_classes=["qx-command"])
        self.json = pn.widgets.TextAreaInput(label="Distortion (JSON, radians)", height=120,
                                             sizing_mode="stretch_width",
                                             css_classes=["qx-json"])
        copy_cmd = pn.widgets.Button(label="copy command", css_classes=["qx-copy-command"],
                                     width=110, margin=(2, 3))
        copy_cmd.js_on_click(args={"src": self.command},
                             code="navigator.clipboard.writeText(src.value)")
        copy_json = pn.widgets.Button(label="copy JSON", css_classes=["qx-copy-json"], width=90,
                                      margin=(2, 3))
        copy_json.js_on_click(args={"src": self.json},
                              code="navigator.clipboard.writeText(src.value)")
        copy_link = pn.widgets.Button(label="copy link", css_classes=["qx-copy-link"], width=80,
                                      margin=(2, 3))
        copy_link.js_on_click(code="navigator.clipboard.writeText(window.location.href)")
        controls = pn.Column(
            self.preset, self._preset_note,
            pn.Row(pn.pane.HTML("error unit", margin=(8, 6)), self.unit),
            self.brute, self.show_recording, self.message, self._url, *groups,
            pn.pane.HTML("<b>Input harmonics</b> (order k &ge; 2, once per channel)",
                         margin=(8, 6, 0, 6)),
            self.harmonics, self.add_harmonic,
            pn.pane.HTML("<b>Share</b>: the URL holds the state", margin=(8, 6, 0, 6)),
            pn.Row(copy_link, copy_cmd, copy_json), self.command, self.json,
            width=330, css_classes=["qx-controls"], styles={"background": "#f7f7f7"},
        )
        self.figures = Figures()
        self.metrics = pn.pane.HTML("", css_classes=["qx-metrics"], margin=(0, 10))
        self.spectrum_table = pn.pane.HTML("", css_classes=["qx-spectrum"], margin=(0, 10))
        self.paper = pn.pane.HTML("", sizing_mode="stretch_width", css_classes=["qx-paper"])
        self.attribution = pn.pane.HTML("", sizing_mode="stretch_width",
                                        css_classes=["qx-attribution"])
        self.recording_note = pn.pane.HTML("", sizing_mode="stretch_width",
                                           visible=bool(cfg.overlays))
        self.notes = pn.pane.HTML("", sizing_mode="stretch_width", visible=False)
        fig = self.figures
        plots = pn.FlexBox(fig.lissajous_pane, fig.error_pane, fig.spectrum_pane,
                           flex_wrap="wrap", sizing_mode="stretch_width")
        tables = pn.FlexBox(pn.Column(pn.pane.HTML("<b>Metrics</b>"), self.metrics),
                            pn.Column(pn.pane.HTML("<b>Spectrum</b>"), self.spectrum_table),
                            flex_wrap="wrap", sizing_mode="stretch_width")
        main = pn.Column(
            plots, tables,
            pn.pane.HTML("<b>Paper equation</b>", margin=(4, 10, 0, 10)), self.paper,
            self.recording_note,
            pn.pane.HTML("<b>Attribution</b>", margin=(4, 10, 0, 10)), self.attribution,
            self.notes, sizing_mode="stretch_width", styles={"min-width": "420px"},
        )
        header = pn.pane.HTML(
            "<h2 style='margin:4px 0'>quaderr explorer</h2><p class='qx-small'>The exact angle "
            "error of atan2(Sin, Cos) for a distorted quadrature pair.</p>",
            sizing_mode="stretch_width")
        body = pn.Row(controls, main, sizing_mode="stretch_width")
        self.view = pn.Column(header, body, sizing_mode="stretch_width",
                              stylesheets=[_CSS])

    # ------------------------------------------------------------------ state <-> widgets
    def _set_widgets(self, state: ExplorerState) -> None:
        self._quiet = True
        try:
            for key, widget in self.sliders.items():
                widget.value = state.values[key]
            self.unit.value = state.unit
            self.brute.value = state.brute_force
            self._rows = []
            for item in state.harmonics:
                self._rows.append(self._new_row(item))
            self.harmonics.objects = [row.view for row in self._rows]
        finally:
            self._quiet = False

    def _new_row(self, item: Harmonic) -> HarmonicRow:
        self._row_index += 1
        return HarmonicRow(item, self._row_index, self._on_change, self._on_remove)

    def _read(self) -> ExplorerState:
        """The state the widgets describe; InputError for a refused value."""
        state = ExplorerState(unit=self.unit.value, brute_force=bool(self.brute.value))
        for key, widget in self.sliders.items():
            state = state.with_value(key, widget.value)
        harmonics = []
        for channel, order, amplitude, phase in (row.raw() for row in self._rows):
            harmonics.append(Harmonic(channel, order, amplitude, phase))
        return state.with_harmonics(harmonics)

    # ------------------------------------------------------------------ events
    def _on_change(self, _event: object = None) -> None:
        if self._quiet:
            return
        self._schedule()

    def _on_display(self, _event: object = None) -> None:
        if not self._quiet:
            self._schedule()

    def _on_preset(self, event: Any) -> None:
        if not event.new:
            return
        preset = self.config.preset(event.new)
        if event.new in self.config.overlays:
            self.overlay = self.config.overlays[event.new]
        state = ExplorerState(values=preset.state.values, harmonics=preset.state.harmonics,
                              unit=self.unit.value, brute_force=bool(self.brute.value))
        self._set_widgets(state)
        self._preset_note.object = (f"<p class='qx-small'>{views._e(preset.label)}: "
                                    f"{views._e(preset.note)}</p>")
        self._quiet = True
        try:
            self.preset.value = ""  # the same preset can be chosen again
        finally:
            self._quiet = False
        self._schedule()

    def _on_add(self, _event: object = None) -> None:
        used = {row.order.value for row in self._rows if row.channel.value == "cos"}
        order = next(k for k in range(2, 10_000) if k not in used)
        self._rows.append(self._new_row(Harmonic("cos", order, 0.01, 0.0)))
        self.harmonics.objects = [row.view for row in self._rows]
        self._schedule()

    def _on_remove(self, row: HarmonicRow) -> None:
        self._rows = [r for r in self._rows if r is not row]
        self.harmonics.objects = [r.view for r in self._rows]
        self._schedule()

    def _schedule(self) -> None:
        """Recompute once after THROTTLE_MS, however many changes arrive meanwhile."""
        if self._scheduled:
            return
        self._scheduled = True
        if self._doc is None:  # outside a server (tests of the page object)
            self._flush()
            return
        self._doc.add_timeout_callback(self._flush, THROTTLE_MS)

    def _flush(self) -> None:
        self._scheduled = False
        try:
            state = self._read()
        except InputError as exc:
            self._show_problems([str(exc)])
            return
        self.state = state
        self._problems = []
        self._apply(push_url=True)

    # ------------------------------------------------------------------ drawing
    def _show_problems(self, problems: Sequence[str]) -> None:
        self.message.object = views.error_html(list(problems))
        self.message.visible = bool(problems)

    def _apply(self, *, push_url: bool) -> None:
        state = self.state
        try:
            snap = compute(state.distortion(), brute_force=state.brute_force)
        except ValueError as exc:  # e.g. both amplitudes zero: no angle at all
            log.info("refused state %s: %s", state.query_string(), exc)
            self._show_problems([*self._problems, f"this distortion cannot be evaluated: {exc}"])
            return
        self._show_problems(self._problems)
        self._draw(snap, state.unit)
        self.command.value = state.command_line()
        self.json.value = state.distortion_json()
        if push_url:
            self._url.value = state.query_string() or "?"

    def _draw(self, snap: Snapshot, unit: str) -> None:
        overlay = self.overlay if self.show_recording.value else None
        self.figures.draw(snap, unit, overlay)
        if overlay is not None:
            self.recording_note.object = f"<p class='qx-small'>{views._e(overlay.summary)}</p>"
        self.metrics.object = views.metrics_html(snap, unit)
        self.spectrum_table.object = views.spectrum_html(snap, unit)
        self.paper.object = views.paper_html(snap)
        self.attribution.object = views.attribution_html(snap, unit)
        self.notes.object = "".join(f"<p class='qx-small'>note: {views._e(n)}</p>"
                                    for n in snap.notes)
        self.notes.visible = bool(snap.notes)


def create_page(config: ExplorerConfig) -> pn.viewable.Viewable:
    """The page of a new session, restored from the request's query when it has one."""
    args = dict(pn.state.session_args or {}) if pn.state.curdoc is not None else {}
    page = ExplorerPage(config, args or None)
    if pn.state.curdoc is not None:
        pn.state.curdoc.title = "quaderr explorer"
    return page.view
