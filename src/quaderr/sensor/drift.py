"""Drifting parameters of long recordings (interferometers, temperature runs).

:func:`fit_windows` fits the distortion in windows of ``W`` signal periods and returns each
parameter against time with its standard error, and a chi-square test of whether it drifts
more than its standard errors allow.  :class:`DriftCalibration` corrects with parameters
interpolated between the windows.  :func:`displacement` turns the unwrapped phase into a
displacement for an interferometer (single or double pass).  Pure computation.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from quaderr._errors import InputError
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.ellipse import fit_ellipse

__all__ = ["DriftCalibration", "WindowFits", "displacement", "fit_windows"]

FloatArray = NDArray[np.float64]

#: Parameters followed over the windows (those of the ellipse model).
PARAMETERS: tuple[str, ...] = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                               "amplitude_ratio", "phase_difference")

#: A parameter drifts when its chi-square about the weighted mean has a p-value below this.
DRIFT_P_VALUE = 1e-3


def _ellipse_angle(sin: FloatArray, cos: FloatArray, a0: FloatArray, b0: FloatArray,
                   a1: FloatArray, b1: FloatArray, pc: FloatArray, ps: FloatArray) -> FloatArray:
    """Exact inverse of the fundamental ellipse, sample by sample (parameters per sample)."""
    x = (cos - a0) / a1  # = cos t cos pc - sin t sin pc
    y = (sin - b0) / b1  # = sin t cos ps + cos t sin ps
    det = np.cos(pc) * np.cos(ps) + np.sin(pc) * np.sin(ps)  # cos(pc - ps)
    cos_t = (np.cos(ps) * x + np.sin(pc) * y) / det
    sin_t = (np.cos(pc) * y - np.sin(ps) * x) / det
    return np.asarray(np.arctan2(sin_t, cos_t))


@dataclass(frozen=True, eq=False)
class DriftCalibration:
    """An ellipse correction with parameters interpolated linearly between window centres.

    Attributes
    ----------
    time : ndarray, shape ``(w,)``
        Window centres (s, or sample index without a time column).
    parameters : dict
        ``{name: ndarray (w,)}`` for ``cos_offset, sin_offset, cos_amplitude, sin_amplitude,
        cos_phase, sin_phase``; held constant beyond the first and last centre.
    """

    time: FloatArray
    parameters: dict[str, FloatArray]

    def correct(self, sin: ArrayLike, cos: ArrayLike, time: ArrayLike) -> FloatArray:
        """Corrected angle (rad, wrapped) of samples taken at ``time``."""
        s = np.asarray(sin, dtype=np.float64)
        c = np.asarray(cos, dtype=np.float64)
        t = np.asarray(time, dtype=np.float64)
        if not (s.shape == c.shape == t.shape):
            raise InputError(f"sin, cos and time must have equal shapes, got {s.shape}, "
                             f"{c.shape}, {t.shape}")
        p = {name: np.interp(t, self.time, v) for name, v in self.parameters.items()}
        return _ellipse_angle(s, c, p["cos_offset"], p["sin_offset"], p["cos_amplitude"],
                              p["sin_amplitude"], p["cos_phase"], p["sin_phase"])


@dataclass(frozen=True, eq=False)
class WindowFits:
    """Result of :func:`fit_windows`.

    Attributes
    ----------
    time : ndarray, shape ``(w,)``
        Centre of each window (s, or sample index without ``time``).
    bounds : ndarray of int, shape ``(w, 2)``
        First and one-past-last sample of each window.
    values, stderr : dict
        ``{parameter: ndarray (w,)}``: the fitted value and its standard error per window.
    chi2, p_value : dict
        ``{parameter: float}``: ``sum ((v - v_bar) / se)^2`` about the inverse-variance
        weighted mean and its p-value with ``w - 1`` degrees of freedom.
    drifting : tuple of str
        Parameters with ``p_value < 1e-3``: they drift more than their standard errors allow.
    periods_per_window : int
    calibration : DriftCalibration
        The time-varying correction (offered when ``drifting`` is not empty).
    static : Calibration
        The single calibration of the whole recording, for comparison.
    """

    time: FloatArray
    bounds: NDArray[np.int64]
    values: dict[str, FloatArray]
    stderr: dict[str, FloatArray]
    chi2: dict[str, float]
    p_value: dict[str, float]
    drifting: tuple[str, ...]
    periods_per_window: int
    calibration: DriftCalibration
    static: Calibration

    def sentence(self) -> str:
        """One line: which parameters drift beyond their standard errors."""
        w = self.time.size
        if not self.drifting:
            return (f"no parameter drifts beyond its standard errors over {w} windows of "
                    f"{self.periods_per_window} periods; one calibration serves")
        return (f"{', '.join(self.drifting)} drift beyond their standard errors over {w} "
                f"windows of {self.periods_per_window} periods (chi-square p < "
                f"{DRIFT_P_VALUE:g}); a time-varying calibration is offered")


def fit_windows(
    sin: ArrayLike,
    cos: ArrayLike,
    *,
    periods_per_window: int,
    time: ArrayLike | None = None,
) -> WindowFits:
    """Fit the ellipse model in windows of ``W`` signal periods.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
    periods_per_window : int
        ``W``; a window holds ``W`` turns of the unwrapped signal angle.
    time : array_like, optional
        Sample times (s); default the sample index.

    Notes
    -----
    The windows are cut where the unwrapped angle of the whole recording's ellipse-corrected
    signals crosses multiples of ``2 pi W``; a last partial window with fewer than ``W / 2``
    periods joins the one before.  Each window is fitted by
    :func:`quaderr.sensor.ellipse.fit_ellipse` (values and standard errors).  The drift test
    per parameter is ``chi2 = sum_i ((v_i - v_bar) / se_i)^2`` with
    ``v_bar = sum(v_i / se_i^2) / sum(1 / se_i^2)``, compared with chi-square on ``w - 1``
    degrees of freedom.
    """
    w = periods_per_window
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise InputError(f"periods_per_window must be an integer >= 1, got {w!r}")
    s = np.asarray(sin, dtype=np.float64)
    c = np.asarray(cos, dtype=np.float64)
    if s.ndim != 1 or s.shape != c.shape:
        raise InputError(f"sin and cos must be 1-D of equal length, got {s.shape}, {c.shape}")
    t = np.arange(s.size, dtype=np.float64) if time is None else np.asarray(time, np.float64)
    if t.shape != s.shape:
        raise InputError(f"time must have the length of sin, got {t.shape}")
    static = Calibration.from_fit(fit_ellipse(s, c), n_samples=s.size)
    phase = np.unwrap(static.correct(s, c))
    periods = np.abs(phase - phase[0]) / (2 * math.pi)
    n_windows = int(periods[-1] // w)
    if periods[-1] - n_windows * w >= w / 2:
        n_windows += 1
    if n_windows < 2:
        raise InputError(f"the recording holds {periods[-1]:.1f} periods: fewer than two "
                         f"windows of {w} periods")
    cuts = np.searchsorted(periods, w * np.arange(1, n_windows), side="left")
    edges = np.concatenate([[0], cuts, [s.size]]).astype(np.int64)
    values: dict[str, list[float]] = {name: [] for name in (*PARAMETERS, "cos_phase",
                                                             "sin_phase")}
    errors: dict[str, list[float]] = {name: [] for name in PARAMETERS}
    centres = []
    for lo, hi in itertools.pairwise(edges):
        fit = fit_ellipse(s[lo:hi], c[lo:hi])
        got = fit.values()
        for name in values:
            values[name].append(got[name])
        for name in PARAMETERS:
            errors[name].append(float(fit.stderr[name]))
        centres.append(0.5 * (t[lo] + t[hi - 1]))
    v = {name: np.asarray(x) for name, x in values.items()}
    se = {name: np.asarray(x) for name, x in errors.items()}
    chi2: dict[str, float] = {}
    p_value: dict[str, float] = {}
    for name in PARAMETERS:
        weight = 1.0 / se[name] ** 2
        mean = float(np.sum(weight * v[name]) / np.sum(weight))
        chi2[name] = float(np.sum(((v[name] - mean) / se[name]) ** 2))
        p_value[name] = float(stats.chi2.sf(chi2[name], v[name].size - 1))
    drifting = tuple(name for name in PARAMETERS if p_value[name] < DRIFT_P_VALUE)
    centre_time = np.asarray(centres)
    kept = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
            "sin_phase")
    return WindowFits(
        time=centre_time, bounds=np.stack([edges[:-1], edges[1:]], axis=1),
        values={name: v[name] for name in PARAMETERS}, stderr=se, chi2=chi2, p_value=p_value,
        drifting=drifting, periods_per_window=w,
        calibration=DriftCalibration(time=centre_time, parameters={k: v[k] for k in kept}),
        static=static,
    )


def displacement(
    angle: ArrayLike,
    *,
    wavelength: float,
    passes: Literal[1, 2] = 2,
) -> FloatArray:
    """Displacement of an interferometer from its (corrected) phase.

    Parameters
    ----------
    angle : array_like, shape ``(n,)``
        Phase per sample (rad, wrapped or not); unwrapped here, zero at the first sample.
    wavelength : float
        The light's wavelength (any length unit; the result has the same unit).
    passes : {1, 2}
        2 for a double-pass (Michelson-type) interferometer, ``lambda / (4 pi)`` per radian;
        1 for a single pass, ``lambda / (2 pi)``.
    """
    if not (isinstance(wavelength, int | float) and math.isfinite(wavelength) and wavelength > 0):
        raise InputError(f"wavelength must be a positive finite number, got {wavelength!r}")
    if passes not in (1, 2):
        raise InputError(f"passes must be 1 or 2, got {passes!r}")
    phase = np.unwrap(np.asarray(angle, dtype=np.float64))
    return np.asarray((phase - phase[0]) * wavelength / (2 * math.pi * passes))
