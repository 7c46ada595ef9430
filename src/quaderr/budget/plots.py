"""Figures of a budget: Monte Carlo histogram, tornado chart, worst-case error curve.

They only draw computed results; matplotlib is imported lazily inside the functions.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from quaderr.budget.analysis import Budget, error_curve
from quaderr.budget.sweep import SweepBudget

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["plot_histogram", "plot_sweep", "plot_tornado", "plot_worst_curve"]

_LABELS = {"peak": "peak |error|", "peak_to_peak": "peak-to-peak error", "rms": "rms error"}


def _axes(ax: Axes | None) -> Axes:
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, new = plt.subplots(figsize=(6.4, 4.0))
    return new


def plot_histogram(budget: Budget, *, ax: Axes | None = None, **style: Any) -> Axes:
    """Histogram of the Monte Carlo metric with the target and the exact worst case marked."""
    ax = _axes(ax)
    values = np.degrees(budget.mc.values)
    ax.hist(values, bins=80, **({"color": "0.55"} | style))
    ax.axvline(budget.spec.target_deg, color="tab:green", lw=1.5,
               label=f"target {budget.spec.target_deg:g} deg")
    ax.axvline(budget.worst.value_deg, color="tab:red", lw=1.5, ls="--",
               label=f"exact worst case {budget.worst.value_deg:.4g} deg")
    ax.set_xlabel(f"{_LABELS[budget.spec.metric]} [deg]")
    ax.set_ylabel("units")
    share = 100 * budget.mc.yield_fraction
    ax.set_title(f"Monte Carlo, {budget.mc.samples} units, yield {share:.2f} %")
    ax.legend(fontsize=8)
    return ax


def plot_tornado(budget: Budget, *, ax: Axes | None = None) -> Axes:
    """Tornado chart: each tolerance's variance share and its worst case alone."""
    ax = _axes(ax)
    rows = list(budget.sensitivity)[::-1]
    y = np.arange(len(rows))
    shares = [100 * s.variance_share for s in rows]
    ax.barh(y, shares, color="tab:blue", alpha=0.8, label="variance share [%]")
    ax.set_yticks(y, [s.parameter for s in rows])
    ax.set_xlabel("first-order variance share [%]")
    twin = ax.twiny()
    twin.plot([s.worst_case_alone_deg for s in rows], y, "o", color="tab:red",
              label="worst case alone [deg]")
    twin.set_xlabel("worst case with only this tolerance [deg]", color="tab:red")
    ax.set_title("Sensitivities (tighten the top one first)", fontsize=10, pad=34)
    return ax


def plot_worst_curve(budget: Budget, *, ax: Axes | None = None) -> Axes:
    """The exact error curve of the worst-case distortion over one turn."""
    ax = _axes(ax)
    theta, eps = error_curve(budget.spec, budget.worst.at)
    shown = np.degrees(eps)
    breaks = np.flatnonzero(np.abs(np.diff(eps)) > math.pi / 2) + 1
    ax.plot(np.insert(np.degrees(theta), breaks, np.nan), np.insert(shown, breaks, np.nan),
            lw=1.2, color="tab:red")
    if budget.spec.metric == "peak":
        for sign in (1, -1):
            ax.axhline(sign * budget.spec.target_deg, color="tab:green", lw=1, ls=":")
    ax.set_xlabel("true angle θ [deg]")
    ax.set_ylabel("error ε [deg]")
    ax.set_xlim(0, 360)
    ax.grid(True, alpha=0.3)
    ax.set_title(f"error at the worst case ({budget.worst.value_deg:.4g} deg {budget.spec.metric})",
                 fontsize=10)
    return ax


def plot_sweep(sb: SweepBudget, *, ax: Axes | None = None) -> Axes:
    """The metric against the quantity: recordings, courses' prediction, leave-one-out."""
    ax = _axes(ax)
    lo, hi = sb.courses.x_range
    margin = 0.25 * (hi - lo)
    x = np.linspace(lo - margin, hi + margin, 301)
    inside = (x >= lo) & (x <= hi)
    curve = np.degrees(sb.predict(x))
    ax.plot(x[inside], curve[inside], color="tab:blue", lw=1.5, label="courses (exact metric)")
    ax.plot(x[x < lo], curve[x < lo], color="tab:blue", lw=1, ls="--", label="extrapolated")
    ax.plot(x[x > hi], curve[x > hi], color="tab:blue", lw=1, ls="--")
    values = [p.value for p in sb.points]
    ax.plot(values, [np.degrees(p.metric) for p in sb.points], "o", color="k", ms=4,
            label="fitted distortion of each recording")
    ax.plot(values, [np.degrees(p.measured) for p in sb.points], "x", color="0.5", ms=4,
            label="recorded error samples")
    ax.plot(sb.loo.values, np.degrees(sb.loo.predicted), "s", mfc="none", color="tab:orange",
            ms=6, label="leave-one-out prediction")
    for tol in sb.tolerances:
        ax.axhline(tol.target_deg, color="tab:green", lw=0.8, ls=":")
        if tol.half_width:
            ax.axvspan(tol.best_value - tol.half_width, tol.best_value + tol.half_width,
                       color="tab:green", alpha=0.07)
    ax.set_xlabel(sb.quantity)
    ax.set_ylabel(f"uncalibrated {_LABELS[sb.metric]} [deg]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return ax
