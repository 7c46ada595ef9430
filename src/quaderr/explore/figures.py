"""The explorer's Bokeh figures: the Lissajous curve, the error against the angle, the spectrum.

:class:`Figures` builds them once per session and :meth:`Figures.draw` refills their data
sources from a :class:`~quaderr.explore.compute.Snapshot` on every accepted change.  The data
sources carry names (``qx-curve``, ``qx-error``, ``qx-brute``, ``qx-recording``,
``qx-spectrum``) so that the browser tests can read what is drawn.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import panel as pn
from bokeh.models import ColumnDataSource, Range1d
from bokeh.models.annotations import Legend, LegendItem, Title
from bokeh.plotting import figure

from quaderr.explore.compute import Snapshot
from quaderr.explore.sources import RecordingOverlay
from quaderr.explore.state import UNITS

__all__ = ["Figures"]


def _title(fig: Any) -> Title:
    """The title annotation of a Bokeh figure (always a Title when set through ``title=``)."""
    title = fig.title
    assert isinstance(title, Title)
    return title


class Figures:
    """The three figures of a page and their data sources."""

    def __init__(self) -> None:
        tools = "pan,wheel_zoom,box_zoom,reset,save"
        self.src_curve = ColumnDataSource({"x": [], "y": []}, name="qx-curve")
        self.src_circle = ColumnDataSource({"x": [], "y": []})
        fig = figure(title="Lissajous (dashed: ideal circle, +: origin)", width=320,
                     height=320, match_aspect=True, tools=tools, x_axis_label="Cos",
                     y_axis_label="Sin", css_classes=["qx-lissajous"])
        _title(fig).text_font_size = "9pt"
        fig.line("x", "y", source=self.src_circle, color="#999", line_dash="dashed")
        fig.line("x", "y", source=self.src_curve, color="#1f77b4", line_width=2)
        fig.scatter([0.0], [0.0], marker="cross", size=14, color="black", line_width=2)
        self.lissajous = fig
        self.lissajous_pane = pn.pane.Bokeh(fig)

        self.src_error = ColumnDataSource({"x": [], "exact": [], "printed": [], "corrected": []},
                                          name="qx-error")
        self.src_rec = ColumnDataSource({"x": [], "measured": [], "fitted": [], "after": []},
                                        name="qx-recording")
        err = figure(title="Angle error", height=300, min_width=380, tools=tools,
                     sizing_mode="stretch_width", x_axis_label="theta (deg)",
                     y_axis_label="error (deg)", x_range=Range1d(start=0, end=360),
                     css_classes=["qx-error-plot"], styles={"flex": "1 1 380px"})
        err.xaxis.ticker = [0, 45, 90, 135, 180, 225, 270, 315, 360]
        self.r_measured = err.scatter("x", "measured", source=self.src_rec, size=3,
                                      color="#bbbbbb")
        self.r_fitted = err.line("x", "fitted", source=self.src_rec, color="#ff7f0e",
                                 line_width=6, alpha=0.7)  # under the exact line, wider
        self.r_after = err.scatter("x", "after", source=self.src_rec, size=3, color="#2ca02c")
        self.r_exact = err.line("x", "exact", source=self.src_error, color="#1f77b4",
                                line_width=2)
        self.src_brute = ColumnDataSource({"x": [], "brute": []}, name="qx-brute")
        self.r_brute = err.scatter("x", "brute", source=self.src_brute, size=4,
                                   color="#d62728", marker="circle")
        self.r_printed = err.line("x", "printed", source=self.src_error, color="#9467bd",
                                  line_dash="dashed", line_width=2)
        self.r_corrected = err.line("x", "corrected", source=self.src_error, color="#8c564b",
                                    line_dash="dotted", line_width=3)
        self._legend_items: tuple[tuple[str, Any], ...] = (
            ("exact", self.r_exact), ("brute-force atan2", self.r_brute),
            ("paper, printed", self.r_printed), ("paper, corrected", self.r_corrected),
            ("recording: measured", self.r_measured), ("fitted model", self.r_fitted),
            ("after correction", self.r_after),
        )
        self.legend = Legend(items=[], orientation="horizontal", label_text_font_size="8pt",
                             click_policy="mute", spacing=4)
        self.legend.margin = 2
        err.add_layout(self.legend, "below")
        self.error_fig = err
        self.error_pane = pn.pane.Bokeh(err)

        self.src_spec = ColumnDataSource({"n": [], "c": []}, name="qx-spectrum")
        spec = figure(title="Spectrum C_n", height=220, min_width=300, tools=tools,
                      sizing_mode="stretch_width", x_axis_label="harmonic n",
                      y_axis_label="C_n (deg)", css_classes=["qx-spectrum-plot"],
                      styles={"flex": "1 1 100%"})
        spec.vbar(x="n", top="c", width=0.7, source=self.src_spec, color="#1f77b4")
        self.spectrum_fig = spec
        self.spectrum_pane = pn.pane.Bokeh(spec)

    def draw(self, snap: Snapshot, unit: str, overlay: RecordingOverlay | None) -> None:
        """Redraw every figure for ``snap`` in ``unit`` (with the recording's errors, if any)."""
        factor = UNITS[unit]
        d = snap.distortion
        radius = 0.5 * (abs(float(d.cos_amplitude)) + abs(float(d.sin_amplitude)))
        circle = np.linspace(0.0, 2 * np.pi, 361)
        self.src_circle.data = {"x": radius * np.cos(circle), "y": radius * np.sin(circle)}
        self.src_curve.data = {"x": np.append(snap.cos, snap.cos[:1]),
                               "y": np.append(snap.sin, snap.sin[:1])}
        x = np.degrees(snap.theta)
        empty = np.full_like(x, np.nan)
        paper = snap.paper
        if snap.brute_force is not None:  # every 16th point, so that the exact line shows
            self.src_brute.data = {"x": x[::16], "brute": snap.brute_force[::16] * factor}
        else:
            self.src_brute.data = {"x": [], "brute": []}
        self.src_error.data = {
            "x": x,
            "exact": snap.error * factor,
            "printed": paper.printed * factor if paper.printed is not None else empty,
            "corrected": paper.corrected * factor if paper.corrected is not None else empty,
        }
        self.r_brute.visible = snap.brute_force is not None
        self.r_printed.visible = paper.printed is not None
        self.r_corrected.visible = paper.corrected is not None and paper.has_correction
        if overlay is not None:
            order = np.argsort(overlay.theta)
            self.src_rec.data = {"x": np.degrees(overlay.theta[order]),
                                 "measured": overlay.measured[order] * factor,
                                 "fitted": overlay.fitted[order] * factor,
                                 "after": overlay.corrected[order] * factor}
        else:
            self.src_rec.data = {"x": [], "measured": [], "fitted": [], "after": []}
        for renderer in (self.r_measured, self.r_fitted, self.r_after):
            renderer.visible = overlay is not None
        self.legend.items = [LegendItem(label=label, renderers=[renderer])
                             for label, renderer in self._legend_items if renderer.visible]
        self.error_fig.yaxis.axis_label = f"error ({unit})"
        _title(self.error_fig).text = f"Angle error ({unit})"
        self.spectrum_fig.yaxis.axis_label = f"C_n ({unit})"
        self.src_spec.data = {"n": snap.spectrum.orders.astype(float),
                              "c": snap.spectrum.amplitude * factor}
