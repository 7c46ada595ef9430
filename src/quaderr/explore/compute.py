"""The work the explorer does on every change: one :class:`Snapshot` of a distortion.

A snapshot holds everything the page draws: the signals and the exact error on a uniform grid
of 2048 angles, optionally the brute-force ``atan2`` error, the exact spectrum and metrics, the
winding class in words, the attribution of the error to its causes and the applicable paper
equation.  Pure computation on the package's model, paper and sensor wings; no Panel.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr.explore.attribution import fast_attribution
from quaderr.explore.paper_match import PaperMatch, match_equation
from quaderr.model import (
    Distortion,
    ErrorMetrics,
    Spectrum,
    error_metrics,
    error_spectrum,
    exact_error,
    theory,
    wrap,
)
from quaderr.sensor import Attribution

__all__ = ["N_HARMONICS", "N_POINTS", "Snapshot", "brute_force_error", "compute",
           "winding_words"]

FloatArray = NDArray[np.float64]

#: Angles of the grid on which the page draws the error (``theta_k = 2 pi k / N``).
N_POINTS = 2048
#: Harmonics of the error listed in the spectrum.
N_HARMONICS = 16


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Everything the page shows for one distortion (radians).

    Attributes
    ----------
    distortion : Distortion
    theta : ndarray, shape ``(N,)``
        ``2 pi k / N``.
    sin, cos : ndarray, shape ``(N,)``
        The signals on the grid (the Lissajous curve).
    error : ndarray, shape ``(N,)``
        The exact error (:func:`quaderr.exact_error`), wrapped to ``(-pi, pi]``.
    brute_force : ndarray or None
        ``wrap(atan2(Sin, Cos) - theta)`` computed directly from the signals, when asked for.
    spectrum : Spectrum
        The exact spectrum, ``N_HARMONICS`` harmonics.
    metrics : ErrorMetrics
        Exact peak, peak-to-peak, rms and DC.
    winding : int
        The winding class ``m``.
    winding_text : str
        The class in words.
    attribution : Attribution
        The error split among its causes on the same grid (as :func:`quaderr.attribute`,
        batched: :func:`~quaderr.explore.attribution.fast_attribution`).
    paper : PaperMatch
        The applicable paper equation, or why none applies.
    notes : tuple of str
        Numerical warnings raised on the way (QuaderrWarning messages).
    """

    distortion: Distortion
    theta: FloatArray
    sin: FloatArray
    cos: FloatArray
    error: FloatArray
    brute_force: FloatArray | None
    spectrum: Spectrum
    metrics: ErrorMetrics
    winding: int
    winding_text: str
    attribution: Attribution
    paper: PaperMatch
    notes: tuple[str, ...]

    def metric(self, name: str) -> float:
        """``peak``, ``peak_to_peak``, ``rms`` or ``dc`` as a float (radians)."""
        return float(getattr(self.metrics, name))


def brute_force_error(theta: FloatArray, d: Distortion) -> FloatArray:
    """``wrap(atan2(Sin, Cos) - theta)`` straight from the signals (the independent check)."""
    sin, cos = d.signals(theta)
    return wrap(np.arctan2(sin, cos) - theta)


def _angles(values: FloatArray) -> str:
    return ", ".join(f"{math.degrees(float(v)):.1f}" for v in np.sort(values))


def winding_words(d: Distortion) -> tuple[int, str]:
    """The winding class ``m`` of ``d`` and a sentence saying what it means for the error.

    Notes
    -----
    ``m = K + 1 - #{|r| <= 1}`` over the roots ``r`` of ``u^K z(u)`` (theory.md 3.2); the lift
    of the error falls by ``m`` turns per turn of ``theta``.  The jump points are those of
    :func:`quaderr.model.theory.jump_points`.
    """
    fac = theory.factorize(d)
    m = int(fac.winding)
    jumps = theory.jump_points(fac)
    angle = np.asarray(jumps.angle, dtype=np.float64)
    origin = np.asarray(jumps.through_origin) & np.isfinite(angle)
    crossing = np.isfinite(angle) & ~np.asarray(jumps.through_origin) & (
        np.asarray(jumps.size) != 0
    )
    n_jumps = int(np.sum(crossing))
    where = f" (at theta = {_angles(angle[crossing])} deg)" if n_jumps else ""
    if np.any(origin):
        text = (f"the curve passes through the origin at theta = {_angles(angle[origin])} deg: "
                "atan2 has no angle there and the error jumps by 180 deg")
    elif m == 0:
        text = "origin inside the curve: the error stays continuous over a turn"
        if n_jumps:
            text = (f"origin inside the curve, but the error reaches 180 deg and wraps: it "
                    f"jumps by 360 deg {n_jumps} time(s){where}")
    elif m == 1:
        text = f"origin outside the curve: the error jumps by 360 deg{where}"
    elif m == 2:
        text = ("reversed orientation: the computed angle turns backwards, the error falls by "
                f"720 deg per turn and jumps by 360 deg {n_jumps} time(s){where}")
    else:
        text = (f"the curve winds {1 - m} time(s) around the origin: the error drifts by "
                f"{-360 * m} deg per turn and jumps by 360 deg {n_jumps} time(s){where}")
    return m, f"class m = {m}: {text}"


def compute(
    d: Distortion,
    *,
    brute_force: bool = False,
    n_points: int = N_POINTS,
    n_harmonics: int = N_HARMONICS,
) -> Snapshot:
    """The snapshot of one distortion: the server's work per change.

    Parameters
    ----------
    d : Distortion
        A single distortion.
    brute_force : bool
        Also compute the brute-force atan2 error on the grid.
    n_points : int
        Grid size, at least 64.
    n_harmonics : int
        Harmonics of the spectrum, ``1 <= n_harmonics < n_points / 2``.

    Returns
    -------
    Snapshot

    Raises
    ------
    ValueError
        If the signal is identically zero (atan2 defines no angle), or for bad arguments.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    if d.batch_shape:
        raise ValueError(f"d must be a single Distortion, got batch shape {d.batch_shape}")
    theta = 2.0 * np.pi * np.arange(n_points) / n_points
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sin, cos = d.signals(theta)
        error = exact_error(theta, d)
        m, text = winding_words(d)
        spectrum = error_spectrum(d, n_harmonics)
        metrics = error_metrics(d)
        attribution = fast_attribution(d, error, n_harmonics=n_harmonics)
        paper = match_equation(d, theta, error)
        overlay = brute_force_error(theta, d) if brute_force else None
    notes = tuple(dict.fromkeys(str(item.message) for item in caught))
    return Snapshot(distortion=d, theta=theta, sin=sin, cos=cos, error=error,
                    brute_force=overlay, spectrum=spectrum, metrics=metrics, winding=m,
                    winding_text=text, attribution=attribution, paper=paper, notes=notes)
