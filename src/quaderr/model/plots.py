"""Matplotlib figures of the exact error model; they take computed results and only draw.

matplotlib is imported lazily (inside the functions) so that importing quaderr stays light.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from quaderr.model.spectrum import Spectrum

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["plot_error_overview", "plot_error_waveform", "plot_spectrum_bars"]


def plot_error_waveform(
    theta: NDArray[np.float64],
    error: NDArray[np.float64],
    *,
    unit_factor: float = 180 / np.pi,
    unit_label: str = "deg",
    ax: Axes | None = None,
    **style: Any,
) -> Axes:
    """Draw the error against the true angle (``theta`` in rad, shown in degrees)."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    # Break the line where the wrapped error jumps across +-180 deg instead of drawing a wall.
    shown = np.array(error, dtype=np.float64) * unit_factor
    breaks = np.flatnonzero(np.abs(np.diff(error)) > np.pi / 2) + 1
    x = np.insert(np.degrees(theta), breaks, np.nan)
    y = np.insert(shown, breaks, np.nan)
    ax.plot(x, y, **({"lw": 1.2} | style))
    ax.set_xlabel("true angle θ [deg]")
    ax.set_ylabel(f"error ε [{unit_label}]")
    ax.set_xlim(float(np.degrees(theta[0])), float(np.degrees(theta[-1])))
    ax.grid(True, alpha=0.3)
    return ax


def plot_spectrum_bars(
    spectrum: Spectrum,
    *,
    unit_factor: float = 180 / np.pi,
    unit_label: str = "deg",
    ax: Axes | None = None,
    **style: Any,
) -> Axes:
    """Draw the harmonic amplitudes ``C_n`` (and the DC as bar 0) of one spectrum."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    orders = np.arange(0, spectrum.n_harmonics + 1)
    values = np.concatenate([[abs(float(spectrum.dc))], spectrum.amplitude]) * unit_factor
    bars = ax.bar(orders, values, **({"color": "tab:blue"} | style))
    bars[0].set_color("tab:gray")
    ax.set_xlabel("harmonic n (0 = |DC|)")
    ax.set_ylabel(f"amplitude C_n [{unit_label}]")
    ax.set_xticks(orders)
    ax.grid(True, axis="y", alpha=0.3)
    return ax


def plot_error_overview(
    theta: NDArray[np.float64],
    error: NDArray[np.float64],
    spectrum: Spectrum,
    *,
    unit_factor: float = 180 / np.pi,
    unit_label: str = "deg",
    title: str | None = None,
) -> Figure:
    """Waveform (top) and spectrum bars (bottom) in one figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.5), constrained_layout=True)
    plot_error_waveform(theta, error, unit_factor=unit_factor, unit_label=unit_label, ax=top)
    plot_spectrum_bars(spectrum, unit_factor=unit_factor, unit_label=unit_label, ax=bottom)
    if title:
        fig.suptitle(title)
    return fig
