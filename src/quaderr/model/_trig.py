"""Trigonometric and algebraic polynomials of the exact model: evaluation with rounding bounds.

:func:`horner` evaluates ``g(theta) = sum_p c_p e^{i p theta}`` (and its derivatives) for a batch,
:func:`error_bound` bounds the rounding of that evaluation (``sigma``, the only approximation
the certified zero isolation of :mod:`quaderr.model._isolation` rests on),
:func:`may_reach_left_half_plane` skips the crossing search where ``Re w`` is certainly positive,
and the polynomial helpers (:func:`quadratic_roots`, :func:`ferrari_roots`, :func:`backward_error`,
:func:`aberth`) serve the root solvers of :mod:`quaderr.model.theory` and ``_isolation``.
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

EPS = float(np.finfo(np.float64).eps)
TWO_PI = 2.0 * np.pi

#: Rounding bound factor of complex Horner evaluation: ``|fl(g) - g| <= HORNER_FACTOR * n * EPS
#: * sum |c_p|`` for ``n`` coefficients on ``|u| = 1``.  One complex multiply-add costs at most
#: ``2 sqrt(2) + 1 < 4`` roundings (Higham, ASNA 2nd ed., 3.6) and ``u = e^{i theta}`` itself is
#: off by ``EPS`` per power, both absorbed by the factor 4 (tested against mpmath).
HORNER_FACTOR = 4.0


def horner(coeffs: ComplexArray, lowest: int, theta: FloatArray, derivative: int = 0) -> FloatArray:
    """Real part of ``d^k/dtheta^k sum_j coeffs[:, j] e^{i (j + lowest) theta}`` at ``theta``.

    ``coeffs`` has shape ``(B, n)`` and ``theta`` shape ``(B, M)``.
    """
    powers = np.arange(lowest, lowest + coeffs.shape[-1]).astype(np.float64)
    c = coeffs * (1j * powers) ** derivative if derivative else coeffs
    u = np.exp(1j * theta)
    value = np.zeros(theta.shape, dtype=np.complex128)
    for j in range(c.shape[-1] - 1, -1, -1):
        value = value * u + c[:, j, None]
    return (value * u**lowest).real


def error_bound(coeffs: ComplexArray, derivative: int = 0) -> FloatArray:
    """``sigma``: bound on the rounding error of :func:`horner`, shape ``(B,)``."""
    n = coeffs.shape[-1]
    half = (n - 1) // 2
    weight = np.abs(np.arange(-half, n - half, dtype=np.float64)) ** derivative
    return HORNER_FACTOR * n * EPS * np.sum(np.abs(coeffs) * weight, axis=-1)


def may_reach_left_half_plane(d: ComplexArray, sigma: FloatArray) -> IntArray:
    """Rows of ``w = sum_{p=-P}^{P} d_p e^{i p theta}`` that may have ``Re w <= 0`` somewhere.

    Every row except those with ``Re d_0 - sum_{p>0} |d_p + conj d_{-p}| > 4 sigma``, a lower
    bound of ``Re w`` on the whole circle; ``sigma`` is the rounding bound of the evaluation of
    ``w``.  The margin: the caller counts a zero of ``Im w`` where the evaluated ``Re w <= 2
    sigma`` (``theory.ORIGIN_FACTOR``), which is possible only where the exact ``Re w <= 3
    sigma``; the bound's own rounding (a few ``EPS sum |d_p|``, below ``sigma``) takes the rest.
    A cusp of the curve within rounding of the origin needs it (tests/test_mutation_edges.py::
    test_cusp_within_rounding_of_the_origin_is_searched).
    """
    centre = (d.shape[-1] - 1) // 2
    pairs = d[:, centre + 1 :] + np.conj(d[:, centre - 1 :: -1])
    low = d[:, centre].real - np.sum(np.abs(pairs), axis=-1)
    return np.flatnonzero(~(low > 4.0 * sigma))


# ----------------------------------------------------------------------------- polynomials
def quadratic_roots(c0: ComplexArray, c1: ComplexArray, c2: ComplexArray) -> ComplexArray:
    """Both roots of ``c0 + c1 u + c2 u^2`` (``c2 != 0``, ``c0 != 0``), cancellation-free."""
    disc = np.sqrt(c1 * c1 - 4.0 * c2 * c0)
    # Pick the sign that adds |c1| and |disc| constructively.
    sign = np.where((np.conj(c1) * disc).real >= 0.0, 1.0, -1.0)
    q = -0.5 * (c1 + sign * disc)
    out = np.empty((*c0.shape, 2), dtype=np.complex128)
    out[..., 0] = q / c2
    out[..., 1] = c0 / q
    return out


def ferrari_roots(monic: FloatArray) -> ComplexArray:
    """Roots of ``x^4 + sum_k monic[:, k] x^k`` by Ferrari's method (approximations only)."""
    c0, c1, c2, c3 = (monic[:, k].astype(np.complex128) for k in range(4))
    shift = c3 / 4.0
    p = c2 - 6.0 * shift**2
    q = c1 - 2.0 * c2 * shift + 8.0 * shift**3
    r = c0 - c1 * shift + c2 * shift**2 - 3.0 * shift**4
    # Resolvent cubic m^3 - (p/2) m^2 - r m + (p r / 2 - q^2 / 8) = 0 (Cardano); of its three
    # roots the one with the largest |2m - p| splits the depressed quartic best.
    a2, a1, a0 = -p / 2.0, -r, p * r / 2.0 - q * q / 8.0
    big_p = a1 - a2 * a2 / 3.0
    big_q = 2.0 * a2**3 / 27.0 - a2 * a1 / 3.0 + a0
    root = np.sqrt(big_q * big_q / 4.0 + big_p**3 / 27.0)
    cube = np.where(np.abs(-big_q / 2 + root) >= np.abs(-big_q / 2 - root), -big_q / 2 + root,
                    -big_q / 2 - root)
    u = cube ** (1.0 / 3.0)
    best = np.zeros_like(u)
    score = np.full(u.shape, -1.0)
    for k in range(3):
        uk = u * np.exp(2j * np.pi * k / 3.0)
        m = np.where(uk != 0, uk - big_p / (3.0 * uk), 0.0) - a2 / 3.0
        s = np.abs(2.0 * m - p)
        better = s > score
        best = np.where(better, m, best)
        score = np.where(better, s, score)
    s = np.sqrt(2.0 * best - p)
    half = np.where(s != 0, q / (2.0 * s), 0.0).astype(np.complex128)
    one = np.ones_like(s)
    y = np.concatenate(
        [quadratic_roots(best + half, -s, one), quadratic_roots(best - half, s, one)], axis=-1
    )
    return np.asarray(y - shift[:, None], dtype=np.complex128)


def _ratio_terms(
    coeffs: ComplexArray, r: ComplexArray
) -> tuple[ComplexArray, FloatArray, ComplexArray]:
    """``p(r)``-scaled pieces without overflow: ``(p/p', |p| / sum|c||r|^k, ...)`` per root.

    For ``|r| > 1`` the reversed polynomial ``q(x) = x^D p(1/x)`` is evaluated at ``x = 1/r``:
    ``p/p' = r q / (D q - x q')`` and the relative residual is the same for ``p`` and ``q``.
    """
    degree = coeffs.shape[-1] - 1
    outside = np.abs(r) > 1.0
    x = np.where(outside, 1.0 / np.where(outside, r, 1.0), r)
    value = np.zeros_like(r)
    deriv = np.zeros_like(r)
    size = np.zeros(r.shape)
    value_q = np.zeros_like(r)
    deriv_q = np.zeros_like(r)
    size_q = np.zeros(r.shape)
    ax = np.abs(x)
    for j in range(degree, -1, -1):
        deriv = deriv * x + value
        value = value * x + coeffs[..., j, None]
        size = size * ax + np.abs(coeffs[..., j, None])
        deriv_q = deriv_q * x + value_q
        value_q = value_q * x + coeffs[..., degree - j, None]
        size_q = size_q * ax + np.abs(coeffs[..., degree - j, None])
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_in = value / deriv
        ratio_out = r * value_q / (degree * value_q - x * deriv_q)
        rel = np.where(outside, np.abs(value_q) / size_q, np.abs(value) / size)
    return np.where(outside, ratio_out, ratio_in), rel, x


def backward_error(coeffs: ComplexArray, r: ComplexArray) -> FloatArray:
    """``|p(r)| / sum_k |c_k| |r|^k`` (about ``D EPS`` for an accurately computed root)."""
    return _ratio_terms(coeffs, r)[1]


def _newton_polygon_guess(coeffs: ComplexArray) -> ComplexArray:
    """Starting points from the Newton polygon (Bini 1996).

    Per edge ``i -> j`` of the upper convex hull of ``(k, log|c_k|)``: ``m = j - i`` points on
    the circle of radius ``(|c_i| / |c_j|)^(1/m)``.
    """
    batch, width = coeffs.shape
    degree = width - 1
    out = np.empty((batch, degree), dtype=np.complex128)
    with np.errstate(divide="ignore"):
        logs = np.log(np.abs(coeffs))
    for b in range(batch):
        hull: list[int] = []
        for k in range(width):
            if not np.isfinite(logs[b, k]):
                continue
            while len(hull) >= 2:
                i, j = hull[-2], hull[-1]
                # drop j if it lies below the segment i -> k
                if (logs[b, j] - logs[b, i]) * (k - i) <= (logs[b, k] - logs[b, i]) * (j - i):
                    hull.pop()
                else:
                    break
            hull.append(k)
        slot = 0
        for e, (i, j) in enumerate(itertools.pairwise(hull)):
            m = j - i
            radius = np.exp((logs[b, i] - logs[b, j]) / m)
            angles = TWO_PI * (np.arange(m) + 0.25) / m + 0.7 * e + 0.4
            out[b, slot : slot + m] = radius * np.exp(1j * angles)
            slot += m
    return out


def aberth(coeffs: ComplexArray, iterations: int = 200) -> ComplexArray:
    """All roots by Aberth-Ehrlich iteration from Newton-polygon starting points.

    Stops when every root has a step below ``4 EPS |r|`` or a backward error
    (:func:`backward_error`) within ``4 (n + 1) EPS``, the rounding bound of its evaluation, and
    is then one sweep past it.  A simple root converges quadratically and ends at a few ulps; a
    double root only linearly, and ends within about ``sqrt(4 (n + 1) EPS) |r|`` of the truth
    (tests/test_mutation_edges.py::test_aberth_meets_its_stop_at_a_double_root).
    """
    r = _newton_polygon_guess(coeffs)
    degree = r.shape[-1]
    eye = np.eye(degree, dtype=bool)
    for _ in range(iterations):
        ratio, rel, _ = _ratio_terms(coeffs, r)
        diff = r[:, :, None] - r[:, None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(eye, 0.0, 1.0 / np.where(eye, 1.0, diff))
            step = ratio / (1.0 - ratio * np.sum(inv, axis=-1))
        step = np.where(np.isfinite(step), step, 0.0)
        r = r - step
        if np.all((np.abs(step) <= 4 * EPS * np.abs(r)) | (rel <= 4 * (degree + 1) * EPS)):
            break
    return r
