"""Half-angle polynomials and Weierstrass inclusion radii for :mod:`quaderr.model._isolation`.

``theta = s + 2 atan t`` turns ``g = sum_{p=-P}^{P} c_p e^{i p theta}`` into the real polynomial
``p(t) = (1 + t^2)^P g`` of degree ``D = 2P`` (:func:`_half_angle_poly`, through the exactly
rounded transform matrix :func:`_half_angle_matrix`), and :func:`_inclusion_radii` gives the
disks ``|t - t_j| <= D |p(t_j)| / |lead prod_{k != j} (t_j - t_k)|`` (Braess & Hadeler 1973)
that hold every root of ``p``, with the rounding of ``p(t_j)`` and of ``p``'s coefficients
added (docs/theory.md 6.2).  From about ``D = 190`` the plain sums leave float64 (``|t_j|^D``,
``prod |t_j - t_k|``); those rows are taken again in a scaled form (:func:`_scaled_radii`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numpy.typing import NDArray

from quaderr.model._trig import EPS, HORNER_FACTOR

__all__: list[str] = []

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@functools.lru_cache(maxsize=64)
def _half_angle_matrix(half: int) -> ComplexArray:
    """``M[p, k]``: coefficient of ``t^k`` in ``(1 + i t)^{P+p} (1 - i t)^{P-p}``, p = -P..P.

    Each entry is ``i^k K_k`` with the integer ``K_k = sum_j (-1)^{k-j} C(P+p, j) C(P-p, k-j)``
    (a Krawtchouk polynomial), summed here in exact integer arithmetic and rounded to float64
    once: every entry is within half an ulp of itself, which is what the coefficient rounding
    bound ``poly_err`` of :func:`trig_zeros` assumes.  In float64 the sum is not exact beyond
    ``2P = 56``: its terms reach ``C(2P, P)`` (``1.2e17 > 2^53`` at ``2P = 60``) while ``K_k``
    cancels down to ``C(P, k/2)``, so entries came out up to 4 (``2P = 58``), 16 (``2P = 60``)
    and 372 (``2P = 64``) off in absolute terms, some that are 0 among them (exact up to
    ``2P = 56``); e.g. 16 on ``|M| = 1.6e8`` is ``1e-7`` relative, against the bound's
    ``62 EPS = 1.4e-14``.  A
    real zero of ``Im(conj w w')`` then fell outside its inclusion disk and was lost (stationary
    points of ``K >= 15`` with tiny top harmonics, peaks off by up to 4.7e-4 rad, no warning).

    Cached per degree (read-only): it is a constant (about 10 ms to build at ``P = 30``).
    """
    size = 2 * half + 1
    matrix = np.zeros((size, size), dtype=np.complex128)
    for index in range(size):
        p = index - half
        plus = np.array([math.comb(half + p, j) for j in range(half + p + 1)], dtype=object)
        minus = np.array(
            [(-1) ** j * math.comb(half - p, j) for j in range(half - p + 1)], dtype=object
        )
        krawtchouk = np.convolve(plus, minus)  # exact: Python integers
        unit = (1.0, 1j, -1.0, -1j)
        matrix[index] = [float(value) * unit[k % 4] for k, value in enumerate(krawtchouk)]
    matrix.flags.writeable = False
    return matrix


def _half_angle_poly(shifted: ComplexArray) -> tuple[FloatArray, FloatArray]:
    """``p(t) = (1 + t^2)^P g(s + 2 atan t)`` (ascending, ``(B, 2P + 1)``) and ``sum |c_p| |M_pk|``.

    ``shifted`` holds the coefficients of ``g(s + theta)``.  The products run term by term, not
    through BLAS, whose rounding depends on the batch size: a member then gets the same
    polynomial (and the same zeros, to the bit) alone or in a batch.
    """
    width = shifted.shape[-1]
    matrix = _half_angle_matrix((width - 1) // 2)
    poly_c = np.zeros((shifted.shape[0], width), dtype=np.complex128)
    size_c = np.zeros((shifted.shape[0], width))
    abs_shifted = np.abs(shifted)
    abs_matrix = np.abs(matrix)
    for index in range(width):
        poly_c += shifted[:, index, None] * matrix[index]
        size_c += abs_shifted[:, index, None] * abs_matrix[index]
    return poly_c.real, size_c


def _poly_eval(coeffs: NDArray[np.generic], x: ComplexArray) -> ComplexArray:
    value = np.zeros(x.shape, dtype=np.complex128)
    c = np.asarray(coeffs, dtype=np.complex128)
    for j in range(c.shape[-1] - 1, -1, -1):
        value = value * x + c[:, j, None]
    return value


#: Binary exponent at which the scaled evaluation of :func:`_scaled_radii` rescales its running
#: values (by ``2^-STEP``, exact): they stay below ``2^(STEP + 1) |x|``, finite for ``|x| <
#: 2^400``.  Not a tolerance: any power of two gives the same values, rounding for rounding.
_SCALE_STEP = 600


def _scaled_radii(
    poly: FloatArray, poly_err: FloatArray, t: ComplexArray, factor: float
) -> FloatArray:
    """:func:`_inclusion_radii` without overflow or underflow (high degrees, ``D >= ~190``).

    The same sums, term for term, in a scaled form: the three Horner sums share a running
    power-of-two exponent, and the product ``prod |t_j - t_k|`` is taken as mantissas in
    ``[1/2, 1)`` (``np.frexp``) and a sum of exponents.  Scaling by a power of two is exact, so
    each value carries the rounding of the plain evaluation that its bound covers; a term
    ``c_j 2^-E`` that underflows (below ``2^-1074``, against running values near 1) is lost by
    far less than that bound.
    """
    degree = t.shape[-1]
    abs_t = np.abs(t).astype(np.complex128)
    c = poly.astype(np.complex128)
    c_abs = np.abs(poly).astype(np.complex128)
    c_err = np.asarray(poly_err, dtype=np.complex128)
    v, v_abs, v_err = (np.zeros(t.shape, dtype=np.complex128) for _ in range(3))
    exponent = np.zeros(t.shape, dtype=np.int64)
    big = 2.0**_SCALE_STEP
    with np.errstate(under="ignore"):
        for j in range(degree, -1, -1):
            scale = np.ldexp(1.0, -exponent)
            v = v * t + c[:, j, None] * scale
            v_abs = v_abs * abs_t + c_abs[:, j, None] * scale
            v_err = v_err * abs_t + c_err[:, j, None] * scale
            over = np.maximum(np.abs(v_abs), np.abs(v_err)) > big
            if np.any(over):
                down = np.where(over, 2.0**-_SCALE_STEP, 1.0)
                v, v_abs, v_err = v * down, v_abs * down, v_err * down
                exponent = exponent + np.where(over, _SCALE_STEP, 0)
        value = np.abs(v) + factor * np.abs(v_abs) + np.abs(v_err)
        diff = np.abs(t[:, :, None] - t[:, None, :])
        diff[:, np.arange(degree), np.arange(degree)] = 1.0
        mantissa, power = np.frexp(diff)
        lead_m, lead_e = np.frexp(np.abs(poly[:, -1]))
        denom = lead_m[:, None] * np.prod(mantissa, axis=-1)
        shift = exponent - np.sum(power, axis=-1) - lead_e[:, None]
    with np.errstate(over="ignore", under="ignore", divide="ignore", invalid="ignore"):
        radius = np.ldexp(degree * value / denom, shift)
        return np.asarray(np.where(denom > 0, radius, np.inf), dtype=np.float64)


def _inclusion_radii(poly: FloatArray, poly_err: FloatArray, t: ComplexArray) -> FloatArray:
    """Weierstrass inclusion radii (Braess & Hadeler 1973) of the approximations ``t``.

    All roots of ``poly`` (ascending, ``(B, D + 1)``, coefficient errors ``poly_err``) lie in the
    union of the disks ``|t - t_j| <= D |W_j|``, a component of ``m`` disks holding ``m`` roots.
    Rows whose plain sums overflow or underflow (``|t|^D`` or ``prod |t_j - t_k|`` beyond
    float64, from about ``D = 190``, i.e. ``K = 48`` for the stationary points) are taken again
    in the scaled form of :func:`_scaled_radii`.
    """
    degree = t.shape[-1]
    factor = HORNER_FACTOR * (degree + 1) * EPS
    abs_t = np.abs(t).astype(np.complex128)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        value = (
            np.abs(_poly_eval(poly, t))
            + factor * np.abs(_poly_eval(np.abs(poly), abs_t))
            + np.abs(_poly_eval(poly_err, abs_t))
        )
        diff = t[:, :, None] - t[:, None, :]
        diff[:, np.arange(degree), np.arange(degree)] = 1.0
        denom = np.abs(poly[:, -1])[:, None] * np.prod(np.abs(diff), axis=-1)
    # A plain sum that left float64 is inf or nan, or a product 0 (or subnormal) by underflow.
    tiny = np.finfo(np.float64).tiny
    redo = np.flatnonzero(np.any(~np.isfinite(value) | ~np.isfinite(denom) | (denom < tiny)
                                 | (value < tiny), axis=-1))
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        radius = np.where(denom > 0, degree * value / denom, np.inf)
    if redo.size:
        radius[redo] = _scaled_radii(poly[redo], poly_err[redo], t[redo], factor)
    return np.asarray(radius, dtype=np.float64)
