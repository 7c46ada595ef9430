"""Matplotlib figures of the paper reproduction: presentation only, from computed data.

Each function takes a result object of :mod:`~quaderr.paper.claims` or
:mod:`~quaderr.paper.figure_data` and returns a
:class:`matplotlib.figure.Figure` (no pyplot state, so it works in any backend and in threads).
Curves are styled by their role, so that a reader sees at once where the paper is right:
brute-force atan2 is a wide grey band, the exact result a thin black line, the FFT a dotted
blue line, the printed formula dashed red and the corrected formula dash-dotted green.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from quaderr.paper.claims import CourseCheck, TruncationStudy
from quaderr.paper.equations import EQUATIONS
from quaderr.paper.figure_data import FigureData

__all__ = ["plot_course", "plot_paper_figure", "plot_truncation"]

_STYLE: dict[str, dict[str, Any]] = {
    "brute": {"color": "0.7", "linewidth": 4.0, "zorder": 1},
    "exact": {"color": "black", "linewidth": 1.2, "zorder": 3},
    "fft": {"color": "tab:blue", "linewidth": 1.6, "linestyle": ":", "zorder": 4},
    "printed": {"color": "tab:red", "linewidth": 1.4, "linestyle": "--", "zorder": 5},
    "corrected": {"color": "tab:green", "linewidth": 1.4, "linestyle": "-.", "zorder": 6},
}

_SECONDARY = {"printed": "tab:orange", "exact": "0.35", "fft": "tab:cyan"}


def plot_paper_figure(data: FigureData, *, width: float = 7.5) -> Figure:
    """Draw one paper figure (all its panels, stacked) from :class:`FigureData`."""
    count = len(data.panels)
    fig = Figure(figsize=(width, 2.6 + 2.3 * count), layout="constrained")
    axes = fig.subplots(count, 1, squeeze=False)[:, 0]
    for ax, panel in zip(axes, data.panels, strict=True):
        seen: dict[str, int] = {}
        for curve in panel.curves:
            style = dict(_STYLE[curve.role])
            index = seen.get(curve.role, 0)
            seen[curve.role] = index + 1
            if index and curve.role in _SECONDARY:
                style["color"] = _SECONDARY[curve.role]
            y = np.asarray(curve.y, dtype=float)
            ax.plot(curve.x, y, label=curve.label, **style)
        ax.set_ylabel(panel.ylabel)
        if panel.xlabel:
            ax.set_xlabel(panel.xlabel)
        ax.set_xscale(panel.xscale)
        ax.set_yscale(panel.yscale)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(data.title, fontsize=10)
    return fig


def plot_truncation(studies: Sequence[TruncationStudy], *, width: float = 7.5) -> Figure:
    """Error of the truncated series against the distortion: one panel per equation."""
    count = max(len(studies), 1)
    rows = (count + 1) // 2
    fig = Figure(figsize=(width, 1.2 + 2.0 * rows), layout="constrained")
    axes = fig.subplots(rows, 2, squeeze=False).ravel()
    for ax, study in zip(axes, studies, strict=False):
        angle = study.parameter in ("phi_s", "phi_c")
        x = np.degrees(study.values) if angle else np.asarray(study.values)
        ax.semilogy(x, np.maximum(study.error_deg, 1e-17), color="black", linewidth=1.2)
        ax.axhline(study.tolerance_deg, color="tab:red", linestyle="--", linewidth=1)
        for limit in study.limits:
            ax.axvline(np.degrees(limit) if angle else limit, color="tab:red", linewidth=0.8,
                       alpha=0.6)
        if study.parameter == "k":
            ax.set_xscale("log")
        ax.set_xlabel(study.parameter + (" (deg)" if angle else ""), fontsize=8)
        ax.set_title(f"({study.eq_id})", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in axes[len(studies):]:
        ax.set_visible(False)
    n_terms = studies[0].n_terms if studies else 15
    tol = studies[0].tolerance_deg if studies else 1e-3
    fig.suptitle(f"Max error of the {n_terms}-term series (deg); red: {tol:g} deg and where it "
                 "is crossed", fontsize=9)
    return fig


def plot_course(course: CourseCheck, *, width: float = 6.0) -> Figure:
    """One course (exact, FFT, formula) with the best fitted family."""
    fig = Figure(figsize=(width, 3.4), layout="constrained")
    ax = fig.subplots()
    ax.plot(course.x, course.y_exact_deg, **_STYLE["exact"], label="exact spectrum")
    ax.plot(course.x, course.y_fft_deg, **_STYLE["fft"], label="FFT of atan2")
    entry = EQUATIONS[course.eq_id]
    ax.plot(course.x, course.y_formula_deg, **_STYLE["corrected" if entry.has_correction
                                                  else "printed"],
            label=f"eq. ({course.eq_id})" + (" corrected" if entry.has_correction else ""))
    best = course.fit_fft.best
    ax.plot(course.x, best.predict(course.x), color="tab:purple", linestyle="--",
            label=f"best fit: {best.family} (SSE {best.sse:.2g} deg²)")
    ax.set_xlabel(f"{course.parameter}" + (f" ({course.x_unit})" if course.x_unit else ""))
    ax.set_ylabel("deg")
    ax.set_title(course.label, fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return fig
