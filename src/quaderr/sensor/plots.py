"""Figures of a :class:`~quaderr.sensor.analysis.SensorAnalysis`; no computation beyond units.

Each ``plot_*(analysis, *, ax=None)`` draws on ``ax`` (a new figure when None) and returns the
Axes.  Angles are shown in degrees.
"""

from __future__ import annotations

from typing import Any

import matplotlib

matplotlib.use("Agg", force=False)
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes

from quaderr.sensor.analysis import SensorAnalysis
from quaderr.sensor.drift import WindowFits
from quaderr.sensor.periods import PeriodsAnalysis

__all__ = ["plot_attribution", "plot_error", "plot_lissajous", "plot_periods_spectrum",
           "plot_spectrum", "plot_windows"]

_DEG = 180.0 / np.pi


def _axes(ax: Axes | None, size: tuple[float, float] = (6.4, 4.0)) -> Axes:
    if ax is not None:
        return ax
    _, new = plt.subplots(figsize=size, layout="constrained")
    return new


def _radial_gain(radius: np.ndarray, mean_radius: float) -> float:
    """A round magnification (1, 2, 5 x 10^k) that makes the radial deviation ~1/4 radius."""
    spread = float(np.max(np.abs(radius - mean_radius)))
    if spread <= 0 or not np.isfinite(spread):
        return 1.0
    target = 0.25 * mean_radius / spread
    if target <= 1:
        return 1.0
    exponent = np.floor(np.log10(target))
    mantissa = target / 10**exponent
    step = 5.0 if mantissa >= 5 else 2.0 if mantissa >= 2 else 1.0
    return float(step * 10**exponent)


def plot_lissajous(analysis: SensorAnalysis, *, ax: Axes | None = None, **kw: Any) -> Axes:
    """Cos against Sin with the fitted ellipse and, with a reference, the harmonic model.

    The distortions are a fraction of a percent of the radius, invisible at true scale, so
    the distance from the fitted centre is magnified about the mean radius,
    ``r -> r_mean + g (r - r_mean)`` (the gain ``g`` is in the title); angles are kept.
    """
    ax = _axes(ax, (5.0, 5.0))
    rec = analysis.recording
    centre = (float(analysis.ellipse.distortion.cos_offset),
              float(analysis.ellipse.distortion.sin_offset))
    radius = np.hypot(rec.cos - centre[0], rec.sin - centre[1])
    mean_radius = float(np.mean(radius))
    gain = _radial_gain(radius, mean_radius)

    def magnify(cos: np.ndarray, sin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        dx, dy = cos - centre[0], sin - centre[1]
        r = np.hypot(dx, dy)
        scale = (mean_radius + gain * (r - mean_radius)) / np.where(r > 0, r, 1.0)
        return centre[0] + dx * scale, centre[1] + dy * scale

    ax.plot(*magnify(rec.cos, rec.sin), ".", ms=2, alpha=0.5, label="recorded", **kw)
    grid = np.linspace(0, 2 * np.pi, 721)
    s_e, c_e = analysis.ellipse.distortion.signals(grid)
    ax.plot(*magnify(c_e, s_e), "-", lw=1.2, label="fitted ellipse")
    if analysis.harmonic is not None:
        s_h, c_h = analysis.harmonic.distortion.signals(grid)
        ax.plot(*magnify(c_h, s_h), "--", lw=1.0,
                label=f"harmonic model (K = {analysis.harmonic.harmonics})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("Cos (recording units)")
    ax.set_ylabel("Sin (recording units)")
    title = "Lissajous figure"
    if gain > 1:
        title += f" (radial deviation x{gain:g})"
    ax.set_title(title)
    ax.legend(loc="center", fontsize=8)
    return ax


def plot_error(analysis: SensorAnalysis, *, ax: Axes | None = None) -> Axes:
    """Angle error against the true angle: measured, predicted, after correction (degrees)."""
    ax = _axes(ax, (7.5, 4.0))
    theta = np.mod(analysis.theta, 2 * np.pi) * _DEG
    order = np.argsort(theta)
    if analysis.measured_error is not None:
        ax.plot(theta[order], analysis.measured_error[order] * _DEG, ".", ms=2, alpha=0.45,
                label="measured")
    ax.plot(theta[order], analysis.predicted_error[order] * _DEG, "-", lw=1.4,
            label="predicted (exact model of the estimate)")
    if analysis.out_of_sample is not None and analysis.harmonic is not None:
        # each sample corrected by a calibration that did not see it, in the frame of theta
        held_out = analysis.harmonic.direction * analysis.out_of_sample.out_of_sample_error
        ax.plot(theta[order], held_out[order] * _DEG, ".", ms=2, alpha=0.6,
                label=f"after correction (out of sample, {analysis.out_of_sample.folds}-fold)")
    elif analysis.corrected_error is not None:
        ax.plot(theta[order], analysis.corrected_error[order] * _DEG, ".", ms=2, alpha=0.6,
                label="after correction (in sample)")
    ax.set_xlim(0, 360)
    ax.set_xticks(np.arange(0, 361, 45))
    ax.set_xlabel("true angle (deg)" if analysis.harmonic is not None
                  else "corrected angle (deg, no reference)")
    ax.set_ylabel("angle error (deg)")
    ax.set_title("Angle error")
    ax.grid(alpha=0.3)
    # a fixed place: loc="best" scans every plotted sample (seconds, and a matplotlib warning,
    # for a recording of millions)
    ax.legend(fontsize=8, loc="upper right")
    return ax


def plot_spectrum(analysis: SensorAnalysis, *, ax: Axes | None = None) -> Axes:
    """Error harmonics before and after correction, and predicted (degrees)."""
    ax = _axes(ax)
    n = np.arange(1, analysis.n_harmonics + 1)
    width = 0.28
    if analysis.measured_error is not None:
        ax.bar(n - width, analysis.spectrum_before * _DEG, width, label="measured")
    ax.bar(n, analysis.spectrum_predicted * _DEG, width, label="predicted")
    if analysis.corrected_error is not None:
        ax.bar(n + width, analysis.spectrum_after * _DEG, width,
               label="after correction (in sample)")
    ax.axhline(analysis.noise_floor * _DEG, color="0.4", lw=0.8, ls=":",
               label="angle noise rms (whole band)")
    ax.set_yscale("log")
    ax.set_xticks(n)
    ax.set_xlabel("error harmonic n")
    ax.set_ylabel("amplitude C_n (deg)")
    ax.set_title("Error spectrum")
    ax.legend(fontsize=8)
    return ax


def plot_attribution(analysis: SensorAnalysis, *, ax: Axes | None = None) -> Axes:
    """Share of the mean-square error of each cause (percent), largest first."""
    ax = _axes(ax, (6.4, 0.6 + 0.32 * len(analysis.attribution.contributions)))
    items = list(analysis.attribution.ranked())[::-1]
    shares = [c.share_percent for c in items]
    colors = ["tab:red" if s < 0 else "tab:blue" for s in shares]
    ax.barh([c.label for c in items], shares, color=colors)
    ax.axvline(0, color="0.3", lw=0.8)
    ax.set_xlabel("share of the mean-square angle error (%)")
    ax.set_title("Attribution (exact model, each cause alone)")
    ax.tick_params(axis="y", labelsize=8)
    return ax


def plot_periods_spectrum(result: PeriodsAnalysis, *, ax: Axes | None = None) -> Axes:
    """Error spectrum against the mechanical angle, the multiples of N marked (vendor tables)."""
    ax = _axes(ax, (7.2, 4.0))
    orders = result.orders
    amp = result.amplitude * _DEG
    colours = np.where(result.at_multiple, "tab:red", "tab:blue")
    ax.bar(orders, amp, color=colours, width=0.8)
    ax.errorbar(orders, amp, yerr=result.amplitude_stderr * _DEG, fmt="none", ecolor="k",
                elinewidth=0.6)
    top = float(np.max(amp)) if amp.size else 1.0
    for order, label in result.marked():
        ax.annotate(f"{order}: {label}", (order, amp[order - 1]), rotation=90, fontsize=7,
                    xytext=(0, 4), textcoords="offset points", ha="center", va="bottom")
    ax.set_ylim(0, 1.6 * top if top > 0 else 1.0)
    ax.set_xlabel(f"harmonic of the mechanical angle (N = {result.periods_per_turn}; "
                  "multiples of N in red)")
    ax.set_ylabel("amplitude (mechanical deg)")
    ax.set_title(f"eccentricity {result.eccentricity * _DEG:.4f} deg, period spread "
                 f"{result.spread_rms * _DEG:.4f} deg rms", fontsize=9)
    return ax


def plot_windows(fits: WindowFits, *, axes: Any = None) -> Any:
    """Each ellipse parameter against time with its standard error (one panel each)."""
    names = list(fits.values)
    if axes is None:
        _, axes = plt.subplots(len(names), 1, figsize=(6.4, 1.6 * len(names)), sharex=True,
                               layout="constrained")
    for ax, name in zip(np.atleast_1d(axes), names, strict=True):
        scale = _DEG if name == "phase_difference" else 1.0
        ax.errorbar(fits.time, fits.values[name] * scale, yerr=fits.stderr[name] * scale,
                    fmt="o-", ms=3, capsize=2,
                    color="tab:red" if name in fits.drifting else "tab:blue")
        unit = " (deg)" if name == "phase_difference" else ""
        ax.set_ylabel(name.replace("_", " ") + unit, fontsize=7)
    np.atleast_1d(axes)[-1].set_xlabel("time (window centre)")
    return axes
