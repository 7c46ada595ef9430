"""Drifting parameters of long recordings (interferometers, temperature runs).

:func:`fit_windows` fits the distortion in windows of ``W`` signal periods (the ellipse model,
or the harmonic model against a reference) and returns each parameter against time with its
standard error, and a chi-square test of whether it drifts more than its standard errors
allow.  Its :attr:`WindowFits.calibration` is the time-varying correction,
:class:`~quaderr.sensor.calibration_windowed.WindowedCalibration` (the signal model
interpolated linearly between window centres, storable in the calibration file).
:func:`displacement` turns the unwrapped phase into a displacement for an interferometer
(single or double pass).  Pure computation.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import stats

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.calibration_windowed import WindowedCalibration
from quaderr.sensor.drift_fit import fit_piecewise_linear
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic

__all__ = ["WindowFits", "displacement", "fit_windows"]

FloatArray = NDArray[np.float64]

#: Parameters followed over the windows and tested for drift (those of the fundamental).
PARAMETERS: tuple[str, ...] = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                               "amplitude_ratio", "phase_difference")

#: A parameter drifts when its chi-square about the weighted mean has a p-value below this.
DRIFT_P_VALUE = 1e-3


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
    calibration : WindowedCalibration
        The time-varying correction (offered when ``drifting`` is not empty).
    static : Calibration
        The single calibration of the whole recording, for comparison.
    model : {"ellipse", "harmonic"}
    harmonics : int
        ``K`` of every window (1 for the ellipse model).
    """

    time: FloatArray
    bounds: NDArray[np.int64]
    values: dict[str, FloatArray]
    stderr: dict[str, FloatArray]
    chi2: dict[str, float]
    p_value: dict[str, float]
    drifting: tuple[str, ...]
    periods_per_window: int
    calibration: WindowedCalibration
    static: Calibration
    model: str = "ellipse"
    harmonics: int = 1

    @property
    def offered(self) -> bool:
        """Whether the time-varying calibration is offered: some parameter drifts."""
        return bool(self.drifting)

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
    reference: ArrayLike | None = None,
    model: Literal["auto", "ellipse", "harmonic"] = "auto",
    harmonics: int | Literal["auto"] = "auto",
) -> WindowFits:
    """Fit the distortion in windows of ``W`` signal periods.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
    periods_per_window : int
        ``W``; a window holds ``W`` turns of the unwrapped signal angle.
    time : array_like, optional
        Sample times (s); default the sample index.  The window centres are on this axis.
    reference : array_like, optional
        Reference angle (rad); needed by the harmonic model.
    model : {"ellipse", "harmonic", "auto"}
        The model of every window; ``"auto"`` is the harmonic model when there is a
        reference, else the ellipse model.
    harmonics : int or "auto"
        ``K`` of the harmonic model: ``"auto"`` chooses it once, by
        :func:`~quaderr.fit_harmonic` on the whole recording, and every window uses it.

    Notes
    -----
    The windows are cut where the unwrapped angle of the whole recording's corrected signals
    crosses multiples of ``2 pi W``; a last partial window with fewer than ``W / 2`` periods
    joins the one before.  Each window is fitted by :func:`quaderr.sensor.ellipse.fit_ellipse`
    or :func:`quaderr.sensor.harmonic.fit_harmonic` (values and standard errors).  The drift
    test per parameter is ``chi2 = sum_i ((v_i - v_bar) / se_i)^2`` with
    ``v_bar = sum(v_i / se_i^2) / sum(1 / se_i^2)``, compared with chi-square on ``w - 1``
    degrees of freedom.

    The time-varying calibration is not made of those window fits (a drift inside a window
    biases them): :func:`quaderr.sensor.drift_fit.fit_piecewise_linear` fits the Fourier
    coefficients at the window centres, interpolated linearly between them, to all samples at
    once, against the reference times its direction (harmonic model, or ellipse model with a
    reference), or without a reference against the angle of the window fits and then three
    times against its own corrected angle.
    """
    w = periods_per_window
    if isinstance(w, bool) or not isinstance(w, int) or w < 1:
        raise InputError(f"periods_per_window must be an integer >= 1, got {w!r}")
    if model not in ("auto", "ellipse", "harmonic"):
        raise InputError(f"model must be 'auto', 'ellipse' or 'harmonic', got {model!r}")
    s = np.asarray(sin, dtype=np.float64)
    c = np.asarray(cos, dtype=np.float64)
    if s.ndim != 1 or s.shape != c.shape:
        raise InputError(f"sin and cos must be 1-D of equal length, got {s.shape}, {c.shape}")
    t = np.arange(s.size, dtype=np.float64) if time is None else np.asarray(time, np.float64)
    if t.shape != s.shape:
        raise InputError(f"time must have the length of sin, got {t.shape}")
    ref = None if reference is None else np.asarray(reference, dtype=np.float64)
    if ref is not None and ref.shape != s.shape:
        raise InputError(f"reference must have the length of sin, got {ref.shape}")
    chosen = ("harmonic" if ref is not None else "ellipse") if model == "auto" else model
    if chosen == "harmonic" and ref is None:
        raise InputError("model 'harmonic' needs a reference angle (reference=...)")
    whole: HarmonicFit | EllipseFit = (
        fit_harmonic(s, c, ref, harmonics=harmonics) if chosen == "harmonic" and ref is not None
        else fit_ellipse(s, c))
    order = int(whole.harmonics) if isinstance(whole, HarmonicFit) else 1
    static = Calibration.from_fit(whole, n_samples=s.size)
    phase = np.unwrap(static.correct(s, c))
    periods = np.abs(phase - phase[0]) / (2 * math.pi)
    if w > periods[-1]:
        raise InputError(f"a window of {w} periods is larger than the recording, which holds "
                         f"{periods[-1]:.1f} periods")
    n_windows = int(periods[-1] // w)
    if periods[-1] - n_windows * w >= w / 2:
        n_windows += 1
    if n_windows < 2:
        raise InputError(f"too few windows: the recording holds {periods[-1]:.1f} periods, "
                         f"fewer than two windows of {w} periods")
    cuts = np.searchsorted(periods, w * np.arange(1, n_windows), side="left")
    edges = np.concatenate([[0], cuts, [s.size]]).astype(np.int64)
    values: dict[str, list[float]] = {name: [] for name in PARAMETERS}
    errors: dict[str, list[float]] = {name: [] for name in PARAMETERS}
    centres, distortions, directions = [], [], set()
    for lo, hi in itertools.pairwise(edges):
        fit: HarmonicFit | EllipseFit
        if ref is not None and chosen == "harmonic":
            fit = fit_harmonic(s[lo:hi], c[lo:hi], ref[lo:hi], harmonics=order)
            directions.add(int(fit.direction))
        else:
            fit = fit_ellipse(s[lo:hi], c[lo:hi])
        got = fit.values()
        for name in PARAMETERS:
            values[name].append(got[name])
            errors[name].append(float(fit.stderr[name]))
        distortions.append(fit.distortion)
        centres.append(0.5 * (t[lo] + t[hi - 1]))
    if len(directions) > 1:
        raise InputError("the windows disagree on the counting direction of the reference")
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
    axis = "sample" if time is None else "time"
    info = {"model": chosen, "harmonics": order, "n_samples": int(s.size),
            "drifting": list(drifting), "p_value": p_value, "chi2": chi2,
            "window_bounds": [[int(a), int(b)] for a, b in itertools.pairwise(edges)]}
    if ref is not None:
        direction = directions.pop() if directions else _direction(phase, ref)
        calibration = _joint(s, c, direction * ref, t, centre_time, chosen, order, axis,
                             direction, w, info)
    else:
        # no reference: start from the windows fitted one by one (each in its own frame),
        # then refit jointly against the angle they give, three times
        calibration = WindowedCalibration(
            model=chosen, axis=axis, centres=centre_time,  # type: ignore[arg-type]
            distortions=tuple(distortions), direction=1,
            reference_offsets=np.zeros(centre_time.size), periods_per_window=w, info=info)
        for _ in range(3):
            angle = calibration.correct(s, c, t)
            calibration = _joint(s, c, angle, t, centre_time, chosen, order, axis, 1, w, info)
    return WindowFits(
        time=centre_time, bounds=np.stack([edges[:-1], edges[1:]], axis=1),
        values=v, stderr=se, chi2=chi2, p_value=p_value,
        drifting=drifting, periods_per_window=w, calibration=calibration, static=static,
        model=chosen, harmonics=order,
    )


def _direction(phase: FloatArray, reference: FloatArray) -> int:
    """Sign ``d`` that maximises ``|mean exp(i (phase - d reference))|``."""
    same = abs(np.mean(np.exp(1j * (phase - reference))))
    flipped = abs(np.mean(np.exp(1j * (phase + reference))))
    return 1 if same >= flipped else -1


def _joint(s: FloatArray, c: FloatArray, angle: FloatArray, t: FloatArray, centres: FloatArray,
           model: str, order: int, axis: str, direction: int, w: int,
           info: Mapping[str, object]) -> WindowedCalibration:
    """The windowed calibration of the joint piecewise-linear fit against ``angle``."""
    fit = fit_piecewise_linear(s, c, angle, t, centres, harmonics=order)
    return WindowedCalibration(
        model=model, axis=axis, centres=centres,  # type: ignore[arg-type]
        distortions=tuple(Distortion.from_laurent(g) for g in fit.laurent),
        direction=direction, reference_offsets=np.zeros(centres.size), periods_per_window=w,
        info={**info, "fit": "joint least squares of the parameters, linear between the "
              "centres (quaderr.sensor.drift_fit)", "noise_rms": list(fit.noise_rms)},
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
