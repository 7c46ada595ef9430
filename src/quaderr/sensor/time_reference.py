"""Time as the reference: calibrate without a reference encoder.

A recording of several turns at roughly constant speed carries its own reference: the true
angle is a smooth function of time (:func:`fit_time_reference` fits it as a low-order
polynomial or a cubic spline) while the sensor's error is periodic in the angle.  Both are
fitted together to the unwrapped angle of the signals; over several turns the two separate,
and :attr:`TimeReferenceFit.separation` says how well.  The fitted angle then serves as the
reference of the ordinary harmonic fit (:meth:`TimeReferenceFit.calibration`).  Firmware such as
moteus' "inertial" compensation works this way.

Pure computation (numpy, scipy and the wing's estimators).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import BSpline

from quaderr._errors import InputError
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.ellipse import fit_ellipse
from quaderr.sensor.harmonic import fit_harmonic

__all__ = ["TimeReferenceFit", "fit_time_reference"]

FloatArray = NDArray[np.float64]
Basis = Literal["polynomial", "spline"]

_ITERATIONS = 8


@dataclass(frozen=True, eq=False)
class TimeReferenceFit:
    """Result of :func:`fit_time_reference` (radians, seconds).

    Attributes
    ----------
    time : ndarray, shape ``(n,)``
    theta : ndarray, shape ``(n,)``
        The fitted true angle ``theta(t)``, unwrapped, increasing with the signals' angle.
    measured : ndarray, shape ``(n,)``
        The unwrapped angle of the signals the fit explains.
    error_cos, error_sin : ndarray, shape ``(n_harmonics,)``
        ``e(theta) = sum_n error_cos[n-1] cos n theta + error_sin[n-1] sin n theta``: the
        angle-periodic sensor error.
    error_amplitude, error_amplitude_stderr : ndarray, shape ``(n_harmonics,)``
        ``C_n = hypot(error_cos, error_sin)`` and its standard error.
    separation : ndarray, shape ``(n_harmonics,)``
        Per harmonic ``n``, ``1 - R^2`` of its two columns regressed on the time basis: 1 when
        the periodic error and the speed model are orthogonal, 0 when they are confounded.
        Its inverse is the variance inflation the time basis causes.
    residual_rms : float
        rms of ``measured - theta - e(theta)`` (the noise and what neither model holds).
    noise_floor : float
        Angle noise (rad rms) from the second differences of the unwrapped angle,
        ``sqrt(mean((phi[i+1] - 2 phi[i] + phi[i-1])^2) / 6)`` (white noise; the smooth part
        cancels when a turn has many samples); ``residual_rms`` well above it means the time
        model is too simple.
    turns : float
        Turns covered.
    basis : str
        ``"polynomial"`` or ``"spline"``.
    order : int
        Polynomial degree of ``theta(t)``, or number of spline pieces.
    iterations : int
        Fixed-point iterations used (the harmonic columns depend on ``theta``).
    """

    time: FloatArray
    theta: FloatArray
    measured: FloatArray
    error_cos: FloatArray
    error_sin: FloatArray
    error_amplitude: FloatArray
    error_amplitude_stderr: FloatArray
    separation: FloatArray
    residual_rms: float
    noise_floor: float
    turns: float
    basis: str
    order: int
    iterations: int

    @property
    def speed(self) -> FloatArray:
        """Angular speed ``d theta / d t`` per sample (rad/s), by central differences."""
        return np.asarray(np.gradient(self.theta, self.time))

    @property
    def min_separation(self) -> float:
        """The worst harmonic's separation."""
        return float(np.min(self.separation))

    def sentence(self) -> str:
        """One line on how well speed and sensor error separated."""
        worst = int(np.argmin(self.separation)) + 1
        inflation = 1.0 / max(self.min_separation, 1e-300)
        quality = ("well" if self.min_separation > 0.9 else
                   "partly" if self.min_separation > 0.5 else "poorly")
        fit = self.residual_rms / self.noise_floor if self.noise_floor > 0 else math.inf
        return (f"speed and sensor error separated {quality} over {self.turns:.2f} turns: "
                f"worst at harmonic {worst} ({self.min_separation:.3f}, the speed model "
                f"inflates its variance {inflation:.2f}-fold); residual {fit:.2f} x the noise "
                "floor" + (" (the speed model is too simple)" if fit > 2.0 else ""))

    def calibration(self, sin: ArrayLike, cos: ArrayLike, *,
                    harmonics: Literal["auto"] | int = "auto") -> Calibration:
        """A harmonic calibration with the fitted ``theta(t)`` as the reference angle."""
        fit = fit_harmonic(sin, cos, self.theta, harmonics=harmonics)
        return Calibration.from_fit(
            fit, n_samples=self.theta.size,
            reason=f"harmonic model against time as the reference ({self.basis}, "
                   f"order {self.order}, {self.turns:.2f} turns)",
        )


def _time_basis(t: FloatArray, basis: Basis, order: int) -> FloatArray:
    u = (t - t[0]) / (t[-1] - t[0]) * 2.0 - 1.0  # [-1, 1]
    if basis == "polynomial":
        return np.polynomial.legendre.legvander(u, order)
    k = 3
    inner = np.linspace(-1.0, 1.0, order + 1)
    knots = np.concatenate([[-1.0] * k, inner, [1.0] * k])
    design = BSpline.design_matrix(np.clip(u, -1.0, 1.0), knots, k).toarray()
    return np.asarray(design, dtype=np.float64)


def _harmonic_columns(theta: FloatArray, n_harmonics: int) -> FloatArray:
    k = np.arange(1, n_harmonics + 1)
    arg = theta[:, None] * k[None, :]
    out = np.empty((theta.size, 2 * n_harmonics))
    out[:, 0::2] = np.cos(arg)
    out[:, 1::2] = np.sin(arg)
    return out


def _separation(time_cols: FloatArray, harm: FloatArray, n_harmonics: int) -> FloatArray:
    q, _ = np.linalg.qr(time_cols)
    out = np.empty(n_harmonics)
    for n in range(n_harmonics):
        pair = harm[:, 2 * n:2 * n + 2]
        pair = pair - pair.mean(axis=0)  # the constant is in every time basis
        inside = q @ (q.T @ pair)
        out[n] = 1.0 - float(np.sum(inside * pair)) / float(np.sum(pair * pair))
    return np.clip(out, 0.0, 1.0)


def fit_time_reference(
    sin: ArrayLike,
    cos: ArrayLike,
    time: ArrayLike,
    *,
    basis: Basis = "polynomial",
    order: int = 3,
    n_harmonics: int = 6,
    ellipse_first: bool = True,
) -> TimeReferenceFit:
    """Fit the true angle as a smooth function of time jointly with the periodic sensor error.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
        The channels (centred or not: the ellipse fit removes the centre first).
    time : array_like, shape ``(n,)``
        Sample times (s), increasing.
    basis : {"polynomial", "spline"}
        ``theta(t)`` as a Legendre polynomial of degree ``order`` (speed of degree
        ``order - 1``), or as a cubic spline with ``order`` equal pieces.
    order : int
        See ``basis``; ``polynomial`` needs ``order >= 1``, ``spline`` ``order >= 1``.
    n_harmonics : int
        Harmonics ``N`` of the angle-periodic error.
    ellipse_first : bool
        Take the angle of the ellipse-corrected signals (the fundamental distortion removed),
        not the raw ``atan2``; the periodic error left is then smaller and the fixed point
        converges in fewer steps.

    Returns
    -------
    TimeReferenceFit

    Notes
    -----
    With ``phi(t)`` the unwrapped angle of the signals, the model is::

        phi(t) = theta(t) + sum_{n=1..N} (a_n cos n theta(t) + b_n sin n theta(t)) + noise
        theta(t) = sum_j c_j B_j(t)

    (``B_j`` the time basis).  It is linear in ``(c, a, b)`` for given ``theta`` in the
    harmonic columns, so it is solved by the fixed point ``theta_0`` = linear fit of ``phi``,
    ``theta_{k+1}`` = the time part of the least-squares solution with the columns at
    ``theta_k``, until the change is below 1e-12 rad.  Standard errors are those of the last
    linear solve, ``s^2 (X^T X)^{-1}`` with ``s^2 = RSS / (n - p)``.  The error is periodic
    in ``theta`` and the speed variation is not, so over several turns the two separate; the
    separation of harmonic ``n`` is ``1 - R^2`` of its (mean-removed) columns on the time
    basis.  Over a single turn a polynomial of degree ``>= 2`` is nearly a low harmonic and
    the separation of ``n = 1, 2`` is poor.
    """
    s = np.asarray(sin, dtype=np.float64)
    c = np.asarray(cos, dtype=np.float64)
    t = np.asarray(time, dtype=np.float64)
    if s.ndim != 1 or s.shape != c.shape or s.shape != t.shape:
        raise InputError(f"sin, cos and time must be 1-D of equal length, got {s.shape}, "
                         f"{c.shape}, {t.shape}")
    if basis not in ("polynomial", "spline"):
        raise InputError(f"basis must be 'polynomial' or 'spline', got {basis!r}")
    if isinstance(order, bool) or not isinstance(order, int) or order < 1:
        raise InputError(f"order must be an integer >= 1, got {order!r}")
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int) or n_harmonics < 1:
        raise InputError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
    if not np.all(np.isfinite(t)) or not np.all(np.diff(t) > 0):
        raise InputError("time must be finite and strictly increasing")
    phi = np.unwrap(np.arctan2(s, c))
    turns = abs(float(phi[-1] - phi[0])) / (2 * math.pi)
    if turns < 0.9:
        raise InputError(f"the signals turn {turns:.2f} times; time as the reference needs at "
                         "least about one turn (several for a good separation)")
    if ellipse_first:
        phi = np.unwrap(Calibration.from_fit(fit_ellipse(s, c), n_samples=s.size).correct(s, c))
    if phi[-1] < phi[0]:  # turning backwards: fit the mirror image, theta increasing
        phi = -phi
    time_cols = _time_basis(t, basis, order)
    p = time_cols.shape[1] + 2 * n_harmonics
    if s.size < 2 * p + 16:
        raise InputError(f"{s.size} samples are too few for {p} parameters")
    theta: FloatArray = np.asarray(np.polyval(np.polyfit(t, phi, 1), t), dtype=np.float64)
    coef = np.zeros(p)
    design = np.empty((s.size, p))
    iterations = 0
    for iterations in range(1, _ITERATIONS * 4 + 1):  # noqa: B007 - kept for the result
        design = np.hstack([time_cols, _harmonic_columns(theta, n_harmonics)])
        coef, *_ = np.linalg.lstsq(design, phi, rcond=None)
        new = time_cols @ coef[:time_cols.shape[1]]
        change = float(np.max(np.abs(new - theta)))
        theta = np.asarray(new, dtype=np.float64)
        if change < 1e-12:
            break
    design = np.hstack([time_cols, _harmonic_columns(theta, n_harmonics)])
    coef, *_ = np.linalg.lstsq(design, phi, rcond=None)
    resid = phi - design @ coef
    s2 = float(resid @ resid) / (s.size - p)
    cov = s2 * np.linalg.pinv(design.T @ design)
    m = time_cols.shape[1]
    a, b = coef[m::2], coef[m + 1::2]
    va, vb = np.diag(cov)[m::2], np.diag(cov)[m + 1::2]
    cab = np.array([cov[m + 2 * i, m + 2 * i + 1] for i in range(n_harmonics)])
    amp = np.hypot(a, b)
    safe = np.where(amp > 0, amp, 1.0)
    var = np.where(amp > 0, (a * a * va + b * b * vb + 2 * a * b * cab) / safe**2,
                   0.5 * (va + vb))
    return TimeReferenceFit(
        time=t, theta=time_cols @ coef[:m], measured=phi, error_cos=a, error_sin=b,
        error_amplitude=amp, error_amplitude_stderr=np.sqrt(var),
        separation=_separation(time_cols, design[:, m:], n_harmonics),
        residual_rms=float(math.sqrt(np.mean(resid * resid))),
        noise_floor=float(math.sqrt(np.mean(np.diff(phi, 2) ** 2) / 6.0)), turns=turns,
        basis=basis, order=order, iterations=iterations,
    )
