"""Shared machinery of the estimators: checked signals, coverage of a turn, least squares.

Used by :mod:`~quaderr.sensor.ellipse`, :mod:`~quaderr.sensor.harmonic` and
:mod:`~quaderr.sensor.error_fit` (and the analysis pipeline): input checks, the histogram of
angles behind the partial-arc warning, the delta method for standard errors, the named
parameter vector of a Distortion, the common base of the fit results, and the normal equations
of a Fourier design accumulated block by block (sufficient statistics that add up over
chunks).  Imports only numpy and scipy (and the package's own model).

Conventions of every estimator
------------------------------
Angles are radians.  The estimated Distortion has ``common_cos = common_sin = 0``: the common
signals of eqs. (3)-(4) add to the fundamentals exactly like amplitude and phase changes, so no
recording can tell them apart from those.  The common phase (the zero of the angle) is fixed by
the *zero-mean normalisation* ``arg gamma_1 = 0`` (``gamma_1`` the coefficient of
``e^{i theta}`` in ``Cos + i Sin``, see :meth:`quaderr.Distortion.laurent_coefficients`); for
a sensor whose origin lies inside its Lissajous figure this makes the DC of the angle error
``arg gamma_1 = 0`` exactly without input harmonics (theory.md 3.4), and close to zero with
them.  Covariance matrices are over ``parameter_names`` and are singular by one rank where the
normalisation ties two phases together; that is intended.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr._warnings import IllConditionedWarning, PartialArcWarning, QuaderrWarning
from quaderr.model.distortion import Distortion
from quaderr.model.error import wrap

__all__ = [
    "ARC_BINS",
    "CHUNK",
    "EPS",
    "FitResult",
    "add_block",
    "angle_histogram",
    "arc_coverage",
    "as_signal",
    "check_lengths",
    "distortion_from_laurent",
    "distortion_vector",
    "emit_warnings",
    "fourier_design",
    "fourier_fit",
    "ill_conditioned",
    "normal_equations",
    "parameter_names_for",
    "parameter_vector",
    "partial_arc_warning",
    "propagate",
    "propagate_batch",
    "ratio_and_difference_from",
    "ratio_and_difference_stderr",
    "residual_sums",
    "rss_resolution",
    "solve_gram",
    "stderr_of",
    "warning_text",
]

FloatArray = NDArray[np.float64]

#: Samples per block of the blocked sums (2^16).
CHUNK = 1 << 16
#: A largest gap in angle coverage above this (and above 3 sample spacings) warns "partial arc".
_PARTIAL_GAP = math.radians(10.0)


# =========================================================================== shared helpers
def as_signal(name: str, value: ArrayLike) -> FloatArray:
    """A checked 1-D float64 signal; the errors name ``name`` (TypeError, ValueError)."""
    array = np.asarray(value)
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real numbers, got dtype {array.dtype}")
    if array.ndim != 1:
        raise InputError(f"{name} must be one-dimensional (n_samples,), got shape {array.shape}")
    array = array.astype(np.float64, copy=False)
    # a finite sum proves every value finite; only otherwise look elementwise
    if not math.isfinite(float(np.add.reduce(array, axis=None))) and not np.all(
        np.isfinite(array)
    ):
        index = int(np.flatnonzero(~np.isfinite(array))[0])
        raise InputError(f"{name} must be finite, got {array[index]!r} at sample {index}")
    return array


def check_lengths(**arrays: FloatArray) -> int:
    """The common length of ``arrays`` (at least 16 samples), or ValueError naming them."""
    sizes = {name: a.size for name, a in arrays.items()}
    if len(set(sizes.values())) != 1:
        raise InputError(f"the signals must have equal lengths, got {sizes}")
    n = next(iter(sizes.values()))
    if n < 16:
        raise InputError(f"at least 16 samples are needed, got {n}")
    return n


ARC_BINS = 3600  # 0.1 deg bins for the coverage of a turn


def angle_histogram(angles: FloatArray) -> NDArray[np.int64]:
    """Counts of ``angles`` (radians, any range) in the 3600 bins of 0.1 deg of a turn."""
    counts = np.zeros(ARC_BINS, dtype=np.int64)
    block = min(angles.size, 8192)
    scaled = np.empty(block)
    index = np.empty(block, dtype=np.intp)
    for start in range(0, angles.size, 8192):  # buffers reused block by block
        part = angles[start:start + 8192]
        u, i = scaled[: part.size], index[: part.size]
        # bin floor(a / (0.1 deg)) mod 3600: one float product, then integers
        np.multiply(part, ARC_BINS / (2 * np.pi), out=u)
        np.floor(u, out=u)
        np.copyto(i, u, casting="unsafe")
        np.remainder(i, ARC_BINS, out=i)
        counts += np.bincount(i, minlength=ARC_BINS)
    return counts


def _coverage(histogram: NDArray[np.int64]) -> tuple[float, float]:
    """``(covered, gap)`` of a histogram of :func:`angle_histogram` (see arc_coverage)."""
    filled = histogram > 0
    if filled.all():
        return 2 * np.pi, 0.0
    # longest circular run of empty bins
    doubled = np.concatenate([filled, filled])
    positions = np.flatnonzero(doubled)
    runs = np.diff(positions) - 1
    gap_bins = int(runs.max()) if runs.size else ARC_BINS
    gap_bins = min(gap_bins, ARC_BINS)
    gap = gap_bins * 2 * np.pi / ARC_BINS
    return 2 * np.pi - gap, gap


def arc_coverage(angles: ArrayLike) -> tuple[float, float]:
    """Covered arc and largest uncovered gap of a set of angles (radians), from 0.1 deg bins.

    Returns
    -------
    covered, gap : float
        ``covered = 2 pi - gap``; ``gap`` is the longest circular run of empty bins.
    """
    return _coverage(angle_histogram(np.asarray(angles, dtype=np.float64)))


def partial_arc_warning(
    histogram: NDArray[np.int64], n: int, what: str
) -> tuple[float, str | None]:
    """Covered arc of ``histogram`` and a warning text when its largest gap is too wide."""
    covered, gap = _coverage(histogram)
    threshold = max(_PARTIAL_GAP, 3 * 2 * np.pi / n)
    if gap > threshold:
        return covered, warning_text(
            f"{what} covers only {math.degrees(covered):.1f} deg of a turn (largest gap "
            f"{math.degrees(gap):.1f} deg); parameters that need the missing arc are poorly "
            "determined", PartialArcWarning)
    return covered, None


class _WarningText(str):
    """A warning's text that remembers its class; a plain ``str`` everywhere else."""

    category: type[QuaderrWarning] = QuaderrWarning


def warning_text(text: str, category: type[QuaderrWarning]) -> str:
    """``text`` to be emitted by :func:`emit_warnings` as a ``category`` warning.

    Fits keep their warnings as text (``FitResult.warnings``) and emit them later, at the
    public entry point; the class travels with the text, so that callers can filter by class
    (e.g. :class:`~quaderr._warnings.IllConditionedWarning`) rather than by wording.
    """
    item = _WarningText(text)
    item.category = category
    return item


def ill_conditioned(text: str) -> str:
    """``text`` as an :class:`~quaderr._warnings.IllConditionedWarning` (:func:`warning_text`)."""
    return warning_text(text, IllConditionedWarning)


def emit_warnings(messages: list[str]) -> tuple[str, ...]:
    """Emit each message at the estimator's caller, as its class; return them.

    The class is the one :func:`warning_text` gave the text; QuaderrWarning for plain text.
    """
    for message in messages:
        warnings.warn(message, getattr(message, "category", QuaderrWarning), stacklevel=3)
    return tuple(messages)


def _phase_diff(a: FloatArray, b: FloatArray, is_phase: NDArray[np.bool_]) -> FloatArray:
    diff = a - b
    diff[is_phase] = wrap(diff[is_phase])
    return diff


def propagate(
    func: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    cov: FloatArray,
    is_phase: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray]:
    """Value and covariance of ``func(x)`` by the delta method (central differences).

    ``is_phase`` marks outputs that are angles (differences are wrapped).
    """
    y0 = func(x)
    jac = np.empty((y0.size, x.size))
    scale = float(np.max(np.abs(x)))
    if not scale > 0.0:  # pragma: no cover - every caller has refused a zero fundamental
        raise InputError("the fitted coefficients are all zero: the model has no scale")
    for j in range(x.size):
        h = 1e-7 * max(scale, abs(float(x[j])))
        xp = x.copy()
        xm = x.copy()
        xp[j] += h
        xm[j] -= h
        jac[:, j] = _phase_diff(func(xp), func(xm), is_phase) / (2 * h)
    return y0, jac @ cov @ jac.T


def propagate_batch(
    func: Callable[[FloatArray], FloatArray],
    x: FloatArray,
    cov: FloatArray,
    is_phase: NDArray[np.bool_],
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`propagate` for a ``func`` that maps rows ``(m, q) -> (m, r)``: one call.

    Returns the value, its covariance and the Jacobian; the steps are those of
    :func:`propagate`, so the results agree with it to rounding.
    """
    q = x.size
    scale = max(float(np.max(np.abs(x))), 1e-300)
    steps = 1e-7 * np.maximum(scale, np.abs(x))
    points = np.repeat(x[None, :], 2 * q + 1, axis=0)
    index = np.arange(q)
    points[1 + index, index] += steps
    points[1 + q + index, index] -= steps
    values = func(points)
    diff = values[1 : q + 1] - values[q + 1 :]
    diff[:, is_phase] = wrap(diff[:, is_phase])
    jac = (diff / (2 * steps[:, None])).T
    return values[0], jac @ cov @ jac.T, jac


def ratio_and_difference_from(values: FloatArray, cov: FloatArray) -> dict[str, float]:
    """Standard errors of ``B1/A1`` and ``wrap(phi_s - phi_c)`` from propagated parameters.

    ``values`` and ``cov`` begin with ``(A0, B0, A1, B1, phi_c, phi_s)``; the delta method
    composed with the exact derivatives ``d(B1/A1) = (-B1/A1^2, 1/A1)`` and ``(-1, 1)``.
    """
    a1, b1 = float(values[2]), float(values[3])
    grad_ratio = np.zeros(values.size)
    grad_ratio[2], grad_ratio[3] = -b1 / a1**2, 1.0 / a1
    grad_diff = np.zeros(values.size)
    grad_diff[4], grad_diff[5] = -1.0, 1.0
    return {
        "amplitude_ratio": math.sqrt(max(float(grad_ratio @ cov @ grad_ratio), 0.0)),
        "phase_difference": math.sqrt(max(float(grad_diff @ cov @ grad_diff), 0.0)),
    }


def stderr_of(names: tuple[str, ...], cov: FloatArray) -> dict[str, float]:
    """``{name: sqrt(cov[i, i])}`` (negative rounding clipped to 0)."""
    var = np.clip(np.diag(cov), 0.0, None)
    return {name: float(math.sqrt(v)) for name, v in zip(names, var, strict=True)}


def ratio_and_difference_stderr(
    to_values: Callable[[FloatArray], FloatArray], x0: FloatArray, cov: FloatArray
) -> dict[str, float]:
    """Standard errors of ``B1/A1`` and ``wrap(phi_s - phi_c)`` (delta method).

    ``to_values`` maps the fitted parameters to Distortion values that begin with
    ``(A0, B0, A1, B1, phi_c, phi_s)``.
    """

    def derived(x: FloatArray) -> FloatArray:
        v = to_values(x)
        return np.array([v[3] / v[2], wrap(v[5] - v[4])])

    _, cov_d = propagate(derived, x0, cov, np.array([False, True]))
    return {
        "amplitude_ratio": float(math.sqrt(max(cov_d[0, 0], 0.0))),
        "phase_difference": float(math.sqrt(max(cov_d[1, 1], 0.0))),
    }


def distortion_from_laurent(gamma: Mapping[int, complex]) -> Distortion:
    """The Distortion with Laurent coefficients ``{k: gamma_k}``; see Distortion.from_laurent."""
    return Distortion.from_laurent(gamma)


def parameter_names_for(orders: list[int]) -> tuple[list[str], list[bool]]:
    """Names of :func:`parameter_vector` for input harmonics ``orders``; which are phases."""
    names = ["cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
             "sin_phase"]
    phase = [False, False, False, False, True, True]
    for k in orders:
        for channel in ("cos", "sin"):
            names += [f"{channel}_harmonic_{k}_amplitude", f"{channel}_harmonic_{k}_phase"]
            phase += [False, True]
    return names, phase


def parameter_vector(d: Distortion) -> tuple[tuple[str, ...], FloatArray]:
    """Named scalar parameters of a single Distortion, in the estimators' order.

    The order is ``cos_offset, sin_offset, cos_amplitude, sin_amplitude, cos_phase,
    sin_phase``, then for each input-harmonic order ``k`` present in either channel
    ``cos_harmonic_k_amplitude, cos_harmonic_k_phase, sin_harmonic_k_amplitude,
    sin_harmonic_k_phase``.  The common signals are not included.
    """
    if d.batch_shape:
        raise InputError(f"d must be a single Distortion, got batch shape {d.batch_shape}")
    orders = sorted(set(d.cos_harmonics) | set(d.sin_harmonics))
    names, _ = parameter_names_for(orders)
    values = [d.cos_offset, d.sin_offset, d.cos_amplitude, d.sin_amplitude, d.cos_phase,
              d.sin_phase]
    for k in orders:
        values += [*d.cos_harmonics.get(k, (0.0, 0.0)), *d.sin_harmonics.get(k, (0.0, 0.0))]
    return tuple(names), np.array([float(v) for v in values])


def distortion_vector(d: Distortion, orders: list[int]) -> FloatArray:
    """Values of ``d`` in the order of :func:`parameter_names_for` ``(orders)``."""
    values = [d.cos_offset, d.sin_offset, d.cos_amplitude, d.sin_amplitude, d.cos_phase,
              d.sin_phase]
    for k in orders:
        values += [*d.cos_harmonics.get(k, (0.0, 0.0)), *d.sin_harmonics.get(k, (0.0, 0.0))]
    return np.array([float(v) for v in values])


# =========================================================================== results
@dataclass(frozen=True, eq=False)
class FitResult:
    """Fields and named values common to the three estimators' results."""

    distortion: Distortion
    stderr: Mapping[str, float]
    covariance: FloatArray
    parameter_names: tuple[str, ...]
    noise_rms: float
    residuals: FloatArray
    warnings: tuple[str, ...]
    undetermined: tuple[str, ...]

    def parameter(self, name: str) -> float:
        """Value of a named parameter (a Distortion field or a derived quantity)."""
        values = self.values()
        if name not in values:
            raise KeyError(f"unknown parameter {name!r}; known: {sorted(values)}")
        return values[name]

    def values(self) -> dict[str, float]:
        """All named parameter values (those with a standard error)."""
        names, vector = parameter_vector(self.distortion)
        out = dict(zip(names, (float(v) for v in vector), strict=True))
        d = self.distortion
        out["amplitude_ratio"] = float(d.sin_amplitude) / float(d.cos_amplitude)
        out["phase_difference"] = float(wrap(float(d.sin_phase) - float(d.cos_phase)))
        out.update(self._extra_values())
        return out

    def _extra_values(self) -> dict[str, float]:
        return {}


# =========================================================================== normal equations
def normal_equations(
    theta: FloatArray, channels: tuple[FloatArray, ...], order: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """``G = X^T X``, ``b = X^T Y``, ``Y^T Y`` for the Fourier design of ``order``, chunked.

    Columns of ``X``: ``1, cos t, sin t, cos 2t, sin 2t, ..., cos Kt, sin Kt``.
    """
    p = 2 * order + 1
    gram = np.zeros((p, p))
    rhs = np.zeros((p, len(channels)))
    yy = np.zeros(len(channels))
    for start in range(0, theta.size, CHUNK):
        t = theta[start:start + CHUNK]
        design = fourier_design(t, order)
        ys = np.stack([c[start:start + CHUNK] for c in channels], axis=1)
        add_block(design, ys, gram, rhs, yy)
    return gram, rhs, yy


def add_block(
    design: FloatArray, ys: FloatArray, gram: FloatArray, rhs: FloatArray, yy: FloatArray
) -> None:
    """Add one block's ``X^T X``, ``X^T Y`` and ``Y^T Y`` to the running sums (in place)."""
    gram += np.einsum("ij,ik->jk", design, design)  # no threaded BLAS on small blocks
    rhs += np.einsum("ij,ik->jk", design, ys)
    yy += np.einsum("ij,ij->j", ys, ys)


def fourier_design(t: FloatArray, order: int) -> FloatArray:
    """Design matrix ``(n, 2K + 1)``: columns ``1, cos t, sin t, ..., cos Kt, sin Kt``."""
    design = np.empty((t.size, 2 * order + 1))
    design[:, 0] = 1.0
    c1, s1 = np.cos(t), np.sin(t)
    ck, sk = c1.copy(), s1.copy()
    for k in range(1, order + 1):
        design[:, 2 * k - 1] = ck
        design[:, 2 * k] = sk
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1  # angle addition, exact to rounding
    return design


def solve_gram(gram: FloatArray, rhs: FloatArray) -> FloatArray:
    """Solve the normal equations ``G c = b`` (``G`` symmetric positive definite)."""
    return np.asarray(scipy.linalg.solve(gram, rhs, assume_a="pos", check_finite=False),
                      dtype=np.float64)


def fourier_fit(t: FloatArray, y: FloatArray, order: int) -> tuple[FloatArray, float]:
    """Least-squares Fourier coefficients of ``y`` against ``t`` (``order`` harmonics) and the RSS.

    Raises ValueError when the design is singular (``t`` covers too little of a turn).
    """
    gram, rhs, _ = normal_equations(t, (y,), order)
    cond = float(np.linalg.cond(gram))
    if not cond < 1e10:
        raise InputError(
            f"a Fourier fit of {order} harmonic(s) is singular for these angles (condition "
            f"number {cond:.2g}): they cover too little of a turn"
        )
    coef = solve_gram(gram, rhs)
    rss = float(residual_sums(t, (y,), order, coef)[0])
    return coef[:, 0], max(rss, rss_resolution(y.size, float(np.max(np.abs(y)))))


#: Unit roundoff of float64.
EPS = float(np.finfo(np.float64).eps)


def rss_resolution(n: int, scale: float) -> float:
    """The smallest residual sum of squares float64 residuals resolve: ``n (eps scale / 2)^2``.

    A residual ``y - model`` of samples of size ``scale`` is exact only to half an ulp of
    ``scale``; an RSS below ``n`` such half-ulps squared is rounding, not noise.  Used as the
    floor of an RSS that enters a logarithm (BIC): a fit that is exact to rounding scores as
    rounding, never as ``log 0``.
    """
    return max(n, 1) * (0.5 * EPS * max(scale, np.finfo(np.float64).tiny)) ** 2


def residual_sums(
    theta: FloatArray, channels: tuple[FloatArray, ...], order: int, coef: FloatArray
) -> FloatArray:
    """Per-channel ``sum (y - X c)^2`` computed from the residuals themselves, chunked.

    Unlike ``Y^T Y - b^T G^{-1} b`` from the normal equations, which cancels to a relative
    error of about ``eps |Y|^2 / RSS`` (all digits lost once the noise is ~1e-8 of the
    signal), the residuals are exact to rounding of the samples.
    """
    out = np.zeros(len(channels))
    for start in range(0, theta.size, CHUNK):
        design = fourier_design(theta[start:start + CHUNK], order)
        for j, channel in enumerate(channels):
            r = channel[start:start + CHUNK] - design @ coef[:, j]
            out[j] += float(r @ r)
    return out

