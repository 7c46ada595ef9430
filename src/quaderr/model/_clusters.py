"""Roots whose side of the unit circle matters one by one: a cusp of the curve next to the origin.

Array helpers of :mod:`quaderr.model.theory` (docs/theory.md 6.8): the bound on what the
rounding of ``Q = u^K z`` moves the spectrum through a near-double root that straddles the
circle, and the radius of each root that it rests on.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quaderr.model._trig import EPS, HORNER_FACTOR

__all__ = ["cusp_corrections", "pair_radius", "straddle_uncertainty"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

TWO_PI = 2.0 * np.pi


def straddle_uncertainty(
    coeffs: ComplexArray,
    roots: ComplexArray,
    inside: NDArray[np.bool_],
    outside: NDArray[np.bool_],
    on_circle: NDArray[np.bool_],
    lead: ComplexArray,
    zero_roots: NDArray[np.int64],
) -> FloatArray:
    """Bound on what the rounding of ``Q`` moves the spectrum through its roots, shape ``(B,)``.

    ``Q(u) = sum_j coeffs[:, j] u^j = lead u^{zero_roots} prod (u - r_j)`` (``roots`` ``(B, D)``,
    ``nan``-padded, with the masks of ``theory.Factorization``; ``lead`` its top coefficient).
    ``Q(u)`` is known to ``sigma(|u|) = HORNER_FACTOR n EPS sum_j |c_j| |u|^j`` (the bound of
    :func:`error_bound` on the circle, which covers the rounding of the coefficients from the
    parameters, a few ulps each, and the backward error of the root solver, ``4 (n + 1) EPS``
    of the same sum).  Only roots whose side of the circle is undecidable (on the circle, or
    within their own radius of it) or whose nearest neighbour lies on the other side count:
    every other group of roots enters the harmonics through power sums, which the coefficients
    fix (docs/theory.md 6.8).  Per root ``r``, with ``s`` its nearest neighbour,
    ``h = (r - s)/2`` and ``eta = sigma(|r|) / |Q(u) / ((u - r)(u - s))|`` at ``u = r`` (the
    rest of ``Q`` held fixed), the roots of ``(u - r)(u - s) + e``, ``|e| <= eta``, lie within
    ``|h| - sqrt(|h|^2 - eta)`` of ``r, s`` if ``eta <= |h|^2`` and within ``sqrt(eta)``
    otherwise, both attained (:func:`pair_radius`).
    A root inside moves ``conj(r)^n / n`` by at most its own move, one outside ``r^-n / n`` by
    at most its move over ``|r|^2``; the sum bounds the move of every ``H_n`` and of the DC (to
    first order in the rest of ``Q``).  A cusp of the curve next to the origin is such a pair: a
    near-double root ``e^{i theta_0} (1 -+ delta)`` (``delta = 2.1e-7``, radius ``4.2e-8``, for
    ``w = a + (1 + i)(1 - cos theta)`` with ``a`` three rounding bounds from the origin; its
    spectrum is then 6.5e-10 rad off, tests/test_cusp_edges.py).
    """
    n = roots.shape[-1]
    if n < 2:
        return np.zeros(roots.shape[0])
    radius, partner = pair_radius(coeffs, roots, lead, zero_roots)
    valid = np.isfinite(roots)
    modulus = np.abs(np.where(valid, roots, 0.0))
    side = np.where(on_circle, 0, np.where(inside, 1, np.where(outside, 2, -1)))
    other = np.take_along_axis(side, partner, -1)
    counted = valid & (on_circle | (np.abs(modulus - 1.0) <= radius) | (other != side))
    # A root outside moves its terms r^-n / n by |r|^-(n+1) per unit of its own move.
    moved = radius / np.maximum(1.0, modulus) ** 2
    return np.sum(np.where(counted & np.isfinite(moved), moved, 0.0), axis=-1)


def pair_radius(
    coeffs: ComplexArray, roots: ComplexArray, lead: ComplexArray, zero_roots: NDArray[np.int64]
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Per root: the radius of :func:`straddle_uncertainty` and the index of its nearest root.

    The radius is the largest move of the roots ``r, s`` of ``(u - r)(u - s) + e`` over
    ``|e| <= eta``, each matched to the nearer of ``r, s``: ``|h| - sqrt(|h|^2 - eta)`` for
    ``eta <= |h|^2`` and ``sqrt(eta)`` beyond (where ``e`` can merge the pair).  A root
    without a neighbour gets radius 0 (``eta / inf``); padding gets ``nan`` or 0.

    Notes
    -----
    With ``m = (r + s)/2``, ``w = e / h^2`` and ``S = sqrt(1 - w)`` (``Re S >= 0``) the roots are
    ``m +- h S``; the move is ``|h| min|S -+ 1| = |h| |w| / |S + 1|``.  ``Re S >= sqrt(1 - |w|)``
    gives ``|S + 1| >= 1 + sqrt(1 - |w|)``, and ``|S - 1| |S + 1| = |w|`` gives
    ``min|S -+ 1| <= sqrt(|w|)``; ``w = |w|`` attains both.
    """
    valid = np.isfinite(roots)
    n = roots.shape[-1]
    r = np.where(valid, roots, 0.0)
    diff = r[:, :, None] - r[:, None, :]
    dist = np.where(valid[:, :, None] & valid[:, None, :], np.abs(diff), np.inf)
    dist[:, np.arange(n), np.arange(n)] = np.inf
    partner = np.argmin(dist, axis=-1)
    half = np.take_along_axis(dist, partner[:, :, None], -1)[:, :, 0] / 2
    modulus = np.abs(r)
    with np.errstate(divide="ignore", invalid="ignore"):
        log_r = np.log(np.where(valid, modulus, 1.0))
        # log |Q(u) / ((u - r)(u - s))| at u = r: lead r^zero times the other root factors.
        skip = (np.arange(n)[None, None, :] == partner[:, :, None]) | ~np.isfinite(dist)
        log_rest = (
            np.log(np.abs(lead))[:, None]
            + zero_roots[:, None] * log_r
            + np.sum(np.where(skip, 0.0, np.log(np.where(skip, 1.0, dist))), axis=-1)
        )
        # log sigma(|r|), summed in logs: |r|^j overflows for a huge root.
        terms = np.log(np.abs(coeffs))[:, None, :] + np.arange(coeffs.shape[-1]) * log_r[..., None]
        top = np.max(terms, axis=-1)
        log_sigma = top + np.log(np.sum(np.exp(terms - top[..., None]), axis=-1))
        eta = HORNER_FACTOR * coeffs.shape[-1] * EPS * np.exp(log_sigma - log_rest)
        # The exact worst move (Notes): with t = eta / h^2 the roots move by at most
        # |h| - sqrt(|h|^2 - eta) = eta / (|h| (1 + sqrt(1 - t))) for t <= 1, sqrt(eta) beyond.
        ratio = eta / half**2
        radius = np.where(
            ratio <= 1.0,
            eta / (half * (1.0 + np.sqrt(np.maximum(1.0 - ratio, 0.0)))),
            np.sqrt(eta),
        )
    return np.where(valid, radius, 0.0), partner


def cusp_corrections(
    gamma: ComplexArray,
    roots: ComplexArray,
    lead: ComplexArray,
    zero_roots: NDArray[np.int64],
    on_circle: NDArray[np.bool_],
    theta0: FloatArray,
    cross_angle: FloatArray,
    cross_size: FloatArray,
    origin_size: FloatArray,
) -> None:
    """Jump corrections of a cusp within rounding of the origin, in place in ``origin_size``.

    Two roots put on the circle within each other's radius (:func:`pair_radius`) are a cusp
    of the curve at the origin: ``w'`` is rounding noise there, so the direction rule of
    :func:`quaderr.model.theory.jump_points` can give both the same correction, a +-2 pi error
    on the whole circle.
    Instead the pair's total is fixed by the error itself at the ends of a window of four radii
    on either side, where ``|w|`` is some 16 rounding bounds: the jumps inside the window (the
    lift's ``+pi`` per root, the pair's correction, the crossings kept in it) add up to the
    change of ``eps`` across it, to a multiple of ``2 pi`` (the lift's own change over the
    window is ``O(window)``).  The net jump goes to the first root of the pair (correction
    ``total - pi - kept``), none to the other (correction ``-pi``): where in the window it sits
    moves the spectrum by less than the window, which ``root_uncertainty`` covers
    (docs/theory.md 6.8).
    """
    rows = np.flatnonzero(np.sum(on_circle, axis=-1) >= 2)
    if rows.size == 0:
        return
    order = (gamma.shape[-1] - 1) // 2
    radius, partner = pair_radius(
        gamma[rows] / np.max(np.abs(gamma[rows]), axis=-1, keepdims=True),
        roots[rows], lead[rows], zero_roots[rows],
    )
    powers = np.arange(gamma.shape[-1]) - (order + 1)  # w = sum_j gamma_j u^(j - K - 1)
    for row_index, b in enumerate(rows):
        for j in np.flatnonzero(on_circle[b]):
            k = int(partner[row_index, j])
            if k <= j or not on_circle[b, k] or int(partner[row_index, k]) != j:
                continue
            reach = max(radius[row_index, j], radius[row_index, k])
            gap = float(np.angle(np.exp(1j * (theta0[b, k] - theta0[b, j]))))
            # Only a local pair: a window over 0.1 rad would take in the curve's other jumps
            # (the radius of a cusp within rounding of the origin is ~1e-7).
            # The rounding can merge the pair (a cusp) iff each root can move half the gap.
            if not abs(gap) <= 2 * reach or not 4 * reach + abs(gap) < 0.1:
                continue
            mid = theta0[b, j] + gap / 2
            half = 4 * reach + abs(gap) / 2
            ends = np.exp(1j * np.array([mid - half, mid + half]))
            w_ends = np.sum(gamma[b] * ends[:, None] ** powers, axis=-1)
            change = float(np.angle(w_ends[1]) - np.angle(w_ends[0]))
            offset = np.angle(np.exp(1j * (cross_angle[b] - mid)))
            kept = np.isfinite(cross_angle[b]) & (np.abs(offset) < half)
            total = TWO_PI * np.round(change / TWO_PI)
            # Net jumps (lift + correction): the whole change at root j, none at root k, so
            # the pair leaves no +-pi rectangle between its two angles (it cost the rms
            # pi sqrt(gap / 2 pi), 7e-5 rad for an error-free curve through the origin).
            origin_size[b, j] = total - np.pi - float(np.sum(cross_size[b][kept]))
            origin_size[b, k] = -np.pi
