"""Exact summary figures of the wrapped angle error: peak, peak-to-peak, rms and DC."""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.special import spence

from quaderr._warnings import QuaderrWarning
from quaderr.model._trig import EPS
from quaderr.model.distortion import Distortion
from quaderr.model.theory import (
    Factorization,
    JumpPoints,
    _eval_laurent,
    factorize,
    harmonic_components,
    jump_points,
    unit_circle_roots,
    warn_uncertain,
)

__all__ = ["ErrorExtrema", "ErrorMetrics", "error_extrema", "error_metrics", "stationary_points"]

FloatArray = NDArray[np.float64]
TWO_PI_F = 2.0 * np.pi

#: Accuracy promised for peak and peak-to-peak (1e-6 deg, in radians).  Where the one-sided limit
#: +-pi at a crossing is approached within this only in a window narrower than the float64 spacing
#: of theta there, ``error_metrics`` warns with that window's width (docs/theory.md 6.6).
PEAK_TOL = np.radians(1e-6)
#: Rounding bound of the Parseval double sum, in units of ``EPS * sum |c_a c_b Li2|`` (one
#: rounding per product and per addition of ``N^2`` terms, pairwise summation: ``4 log2(N^2) + 8``
#: is below 64 for N < 2^7 components).  A computed power below ``-bound`` cannot be rounding: it
#: raises instead of being clamped to zero (docs/theory.md 6.7).
PARSEVAL_FACTOR = 64.0


#: Harmonics summed directly before the closed-form remainder; for ``|x| <= DILOG_PAIR`` the
#: remainder ``sum_{n>60} x^n / n^2 < 2^-60 / 3600`` is below ``EPS^2``.
DILOG_TERMS = 60
#: Pairs ``x_ab = base_a conj(base_b)`` with ``|x_ab|`` above this get the closed-form tail
#: ``Li2(x) - sum_{n<=60} x^n / n^2``; for the others the tail is below ``EPS^2`` (above).
DILOG_PAIR = 0.5


def _parseval_power(
    weight: NDArray[np.complex128], base: NDArray[np.complex128]
) -> tuple[FloatArray, FloatArray]:
    """``sum_n |H_n|^2`` with ``n H_n = sum_a weight_a base_a^n``, and its rounding bound.

    The first ``DILOG_TERMS`` harmonics are summed directly (squares after the cancellation
    inside each ``H_n``, so clustered roots cost nothing); the rest in closed form,
    ``sum_{a,b} c_a conj(c_b) [Li2(x_ab) - sum_{n<=N} x_ab^n / n^2]``, which only pairs with
    ``|x_ab| > 1/2`` feed (for the others the remainder is below ``EPS^2``).
    """
    # Components of zero weight add exact zeros: move the used ones of each row to the front
    # (stable) and drop the columns no row uses.  The sum over components runs column by column
    # so that a row's result does not depend on how many columns its batch keeps.
    used = weight != 0
    if not np.all(used):
        order_idx = np.argsort(~used, axis=-1, kind="stable")
        count = int(np.max(np.sum(used, axis=-1), initial=0))
        weight = np.take_along_axis(weight, order_idx, -1)[:, :count]
        base = np.take_along_axis(base, order_idx, -1)[:, :count]
    head = np.zeros(weight.shape[0])
    power_n = np.ones_like(base)
    for n in range(1, DILOG_TERMS + 1):
        power_n = power_n * base
        term = weight * power_n
        total = term[:, 0].copy() if term.shape[-1] else np.zeros(term.shape[0], complex)
        for j in range(1, term.shape[-1]):
            total += term[:, j]
        head += np.abs(total) ** 2 / (n * n)
    # The pair (b, a) is the conjugate of (a, b) (Li2(conj x) = conj Li2(x)): only a <= b is
    # evaluated, the real part of an off-diagonal pair counted twice.
    pair = base[:, :, None] * np.conj(base[:, None, :])
    coupling = weight[:, :, None] * np.conj(weight[:, None, :])
    width = base.shape[-1]
    upper = np.triu(np.ones((width, width), dtype=bool))
    big = (np.abs(pair) > DILOG_PAIR) & (coupling != 0) & upper
    tail = np.zeros(weight.shape[0])
    bound = PARSEVAL_FACTOR * EPS * head
    if np.any(big):
        x = pair[big]
        rows, first, second = np.nonzero(big)
        twice = np.where(first < second, 2.0, 1.0)
        partial = np.zeros_like(x)
        size = np.zeros(x.shape)
        px = np.ones_like(x)
        abs_x = np.abs(x)
        pa = np.ones(x.shape)
        for n in range(1, DILOG_TERMS + 1):
            px = px * x
            partial += px * (1.0 / (n * n))
            pa = pa * abs_x
            size += pa * (1.0 / (n * n))
        li2 = spence(1.0 - x)
        rest = coupling[big] * (li2 - partial)
        np.add.at(tail, rows, twice * rest.real)
        scale = np.abs(coupling[big]) * (np.abs(li2) + size)
        np.add.at(bound, rows, PARSEVAL_FACTOR * EPS * twice * scale)
    return head + tail, bound


def _nonnegative_power(power: FloatArray, bound: FloatArray) -> FloatArray:
    """``sum_n |n H_n|^2 / n^2`` is a sum of squares: clamp rounding noise within ``bound``."""
    if np.any(power < -bound):
        worst = float(np.min(power + bound))
        raise ArithmeticError(
            f"Parseval sum is negative beyond its rounding bound (by {-worst:.3g}): the jump "
            "points or roots are inconsistent; please report this distortion"
        )
    return np.maximum(power, 0.0)


@dataclass(frozen=True)
class ErrorExtrema:
    """The extremes of the wrapped error ``eps`` over one turn (radians), each of shape ``batch``.

    Attributes
    ----------
    peak : ndarray
        ``max |eps|`` (a supremum: ``pi`` when the error jumps across ``+-pi``).
    peak_to_peak : ndarray
        ``max eps - min eps``.
    maximum, minimum : ndarray
        ``sup eps`` and ``inf eps``.
    """

    peak: FloatArray
    peak_to_peak: FloatArray
    maximum: FloatArray
    minimum: FloatArray


@dataclass(frozen=True)
class ErrorMetrics:
    """Summary of the wrapped error ``eps`` over one turn (radians), each of shape ``batch``.

    Attributes
    ----------
    peak : ndarray
        ``max |eps|`` (a supremum: ``pi`` when the error jumps across ``+-pi``).
    peak_to_peak : ndarray
        ``max eps - min eps`` (suprema, as for ``peak``).
    rms : ndarray
        ``sqrt(mean eps^2)``.
    dc : ndarray
        ``mean eps``.
    maximum, minimum : ndarray
        ``sup eps`` and ``inf eps``.
    """

    peak: FloatArray
    peak_to_peak: FloatArray
    rms: FloatArray
    dc: FloatArray
    maximum: FloatArray
    minimum: FloatArray


def stationary_points(d: Distortion) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Angles where ``d eps / d theta = 0``, shape ``(*batch, 4K)``, ``nan``-padded, and a mask.

    Notes
    -----
    ``d eps/d theta = Im(conj(w) w') / |w|^2`` with ``w = z e^{-i theta}``, so the stationary
    points are the real zeros of the trigonometric polynomial ``Im(conj(w) w')`` of degree
    ``2K``.  All of them are found by certified isolation of the ``4K`` roots of its half-angle
    polynomial (docs/theory.md 6.2): no grid, no acceptance threshold.
    """
    gamma = d.laurent_coefficients()
    shape = gamma.shape[:-1]
    flat = gamma.reshape(-1, gamma.shape[-1])
    width = flat.shape[-1]
    order = (width - 1) // 2
    powers = np.arange(-(order + 1), order).astype(np.float64)
    dw = 1j * powers * flat
    prod = np.zeros((flat.shape[0], 2 * width - 1), dtype=np.complex128)
    for i in range(width):
        # conj(d_p) u^{-p} times sum_q (i q d_q) u^q -> power q - p
        start = width - 1 - i
        prod[:, start : start + width] += np.conj(flat[:, i, None]) * dw
    f = (prod - np.conj(prod[:, ::-1])) / 2j  # powers -2K .. 2K
    theta, ok = unit_circle_roots(f, -2 * order)
    return theta.reshape(*shape, -1), ok.reshape(*shape, -1)


def error_metrics(d: Distortion) -> ErrorMetrics:
    """Exact peak, peak-to-peak, rms and DC of the wrapped error of ``d``.

    Returns
    -------
    ErrorMetrics
        Arrays of the batch shape, radians.

    Notes
    -----
    * Extrema: ``eps`` at every stationary point (:func:`stationary_points`), plus the one-sided
      limits at each jump: ``+-pi`` at a crossing of the negative real axis, ``Arg(+-w')`` where
      the curve passes through the origin.
    * rms: Parseval with the exact harmonics ``H_n = (1/n) sum_a c_a z_a^n``:
      ``mean eps^2 = C0^2 + (1/2) sum_n |H_n|^2``, the first 60 terms summed directly and the
      rest in closed form with the dilogarithm ``Li2(x) = spence(1 - x)`` -- no truncation.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    fac = factorize(d)
    jumps = jump_points(fac)
    warn_uncertain(jumps, "error_metrics")
    comps = harmonic_components(fac, jumps)
    shape = fac.batch_shape

    # rms via Parseval + dilogarithm
    weight, base = comps.weight, comps.base
    power, bound = _parseval_power(weight, base)
    mean_square = comps.dc**2 + 0.5 * _nonnegative_power(power, bound)
    rms = np.sqrt(mean_square)

    extrema = _extrema(d, fac, jumps, "error_metrics")
    return ErrorMetrics(
        peak=extrema.peak,
        peak_to_peak=extrema.peak_to_peak,
        rms=rms.reshape(shape),
        dc=comps.dc.reshape(shape),
        maximum=extrema.maximum,
        minimum=extrema.minimum,
    )


def error_extrema(d: Distortion) -> ErrorExtrema:
    """Exact peak, peak-to-peak, maximum and minimum of the wrapped error of ``d``, alone.

    The same values as :func:`error_metrics` (the same code computes them), without the DC and
    the rms: where only the extremes are wanted (a tolerance budget on the peak) this skips the
    harmonic components and the Parseval sum.  Jump positions enter only as the one-sided
    limits ``+-pi``, so their uncertainty near a tangency (which :func:`error_metrics` warns
    about for the DC and rms) does not concern these figures.

    Returns
    -------
    ErrorExtrema
        Arrays of the batch shape, radians.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    fac = factorize(d)
    return _extrema(d, fac, jump_points(fac), "error_extrema")


def _extrema(
    d: Distortion, fac: Factorization, jumps: JumpPoints, caller: str
) -> ErrorExtrema:
    """Extremes from the stationary points and the one-sided limits at the jumps."""
    shape = fac.batch_shape
    batch = int(np.prod(shape, dtype=np.int64))
    gamma = fac.gamma.reshape(batch, -1)
    order = fac.order
    theta, ok = stationary_points(d)
    theta = theta.reshape(batch, -1)
    ok = ok.reshape(batch, -1)
    candidates = np.concatenate([np.where(ok, theta, 0.0), np.zeros((batch, 1))], axis=-1)
    values = np.angle(_eval_laurent(gamma, -(order + 1), candidates))
    values = np.where(values <= -np.pi, np.pi, values)
    valid = np.concatenate([ok, np.ones((batch, 1), dtype=bool)], axis=-1)
    maximum = np.max(np.where(valid, values, -np.inf), axis=-1)
    minimum = np.min(np.where(valid, values, np.inf), axis=-1)
    angle = jumps.angle.reshape(batch, -1)
    size = jumps.size.reshape(batch, -1)
    origin = jumps.through_origin.reshape(batch, -1)
    crossing = np.isfinite(angle) & ~origin & (size != 0)
    has_crossing = np.any(crossing, axis=-1)
    maximum = np.where(has_crossing, np.pi, maximum)
    minimum = np.where(has_crossing, -np.pi, minimum)
    # Width of the window in which a crossing's limit +-pi is approached within PEAK_TOL.
    slope = np.abs(jumps.slope.reshape(batch, -1))
    with np.errstate(divide="ignore", invalid="ignore"):
        window = np.where(crossing, PEAK_TOL / slope, 0.0)
    widest = np.max(window, axis=-1, initial=0.0)
    spacing = np.spacing(TWO_PI_F)
    narrow = has_crossing & (widest < spacing)
    if np.any(narrow):
        index = int(np.flatnonzero(narrow)[0])
        member = tuple(int(i) for i in np.unravel_index(index, shape))
        where = f" (batch member {member})" if shape else ""
        warnings.warn(
            f"{caller}{where}: the error reaches +-180 deg only inside a window "
            f"{widest[index]:.3g} rad wide, below the float64 resolution of theta "
            f"({spacing:.3g} rad); peak and peak-to-peak are suprema no sample can show",
            QuaderrWarning,
            stacklevel=3,
        )
    if np.any(origin):
        theta0 = np.where(origin, angle, 0.0)
        powers = np.arange(-(order + 1), order).astype(np.float64)
        dw = _eval_laurent(1j * powers * gamma, -(order + 1), theta0)
        for limit in (np.angle(dw), np.angle(-dw)):
            maximum = np.maximum(maximum, np.max(np.where(origin, limit, -np.inf), axis=-1))
            minimum = np.minimum(minimum, np.min(np.where(origin, limit, np.inf), axis=-1))
    peak = np.maximum(np.abs(maximum), np.abs(minimum))
    return ErrorExtrema(
        peak=peak.reshape(shape),
        peak_to_peak=(maximum - minimum).reshape(shape),
        maximum=maximum.reshape(shape),
        minimum=minimum.reshape(shape),
    )
