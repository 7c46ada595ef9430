"""Roots whose side of the unit circle matters one by one: a cusp of the curve next to the origin.

Array helpers of :mod:`quaderr.model.theory` (docs/theory.md 6.8): the bound on what the
rounding of ``Q = u^K z`` moves the spectrum through a near-double root that straddles the
circle, and the radius of each root that it rests on.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from quaderr.model._trig import EPS, HORNER_FACTOR

__all__ = ["cusp_corrections", "pair_radius", "straddle_uncertainty"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

TWO_PI = 2.0 * np.pi
#: A cluster's window reaches this many of its largest radii (:func:`pair_radius`) beyond its
#: outer roots: there ``|w|`` is some ``4^2 = 16`` rounding bounds (``w ~ c t^2`` next to a
#: cusp), so ``eps`` at the ends is known to ``asin(1/16)`` and the window sum ``D(b) - D(a)``
#: rounds to the right multiple of ``2 pi``.  100x less puts the ends inside the rounding
#: (tests/test_cusp_edges.py: a pair within rounding of the origin gets a 2 pi error).
WINDOW_RADII = 4.0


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
    inside: NDArray[np.bool_],
    outside: NDArray[np.bool_],
    winding: NDArray[np.int64],
    theta0: FloatArray,
    undecided: NDArray[np.bool_],
    band: FloatArray,
    cross_angle: FloatArray,
    cross_size: FloatArray,
    origin_size: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Jump corrections of a cusp within rounding of the origin, in place in ``origin_size``.

    Roots put on the circle within each other's reach (:func:`pair_radius`) are a cusp of the
    curve at the origin, or a flatter contact (a root of multiplicity 3+ spread by the
    rounding): ``w'`` is rounding noise there, so the direction rule of
    :func:`quaderr.model.theory.jump_points` can give them wrong corrections, a +-2 pi error on
    the whole circle.  Instead each cluster (:func:`_cluster_windows`) gets its total fixed by
    the error itself at the ends ``a < b`` of its window, four radii beyond its outer roots,
    where ``|w|`` is some 16 rounding bounds: ``D = eps - L`` (``L`` the continuous lift of
    docs/theory.md 3.3, with its ``+pi`` at each root on the circle) is a step function whose
    steps are the jump corrections and the crossings, so their sum over the window is
    ``D(b) - D(a)``, a multiple of ``2 pi`` (both ``eps`` and ``L`` evaluated, not assumed
    small: the window may be of any width up to the whole circle, and every root on the circle
    inside it is a member).  The net jump goes to the member nearest the window's middle, none
    to the others (correction ``-pi``): where in the window it sits, and what the curve does
    inside it, moves the spectrum by at most ``W S / pi`` (``S`` of :func:`_window_bound`),
    returned per row (shape ``(B,)``, 0 where no cluster) and added to ``root_uncertainty``; the
    second array bounds the move of the mean square, ``sum W S^2 / 2 pi`` (``|eps^2 - eps'^2| <=
    |eps - eps'| |eps + eps'| <= S^2``), for the rms (docs/theory.md 6.8).  ``undecided`` marks
    the passages whose direction ``Arg w'`` is within rounding of the real axis (a curve running
    along it, e.g. ``Im w = 0``): two such neighbours form a cluster whatever their gap where the
    curve half-way lies on the negative real axis within ``band`` (``ORIGIN_FACTOR sigma_w``).
    """
    bound = np.zeros(gamma.shape[0])
    square = np.zeros(gamma.shape[0])
    rows = np.flatnonzero(np.sum(on_circle, axis=-1) >= 2)
    if rows.size == 0:
        return bound, square
    order = (gamma.shape[-1] - 1) // 2
    radius, _ = pair_radius(
        gamma[rows] / np.max(np.abs(gamma[rows]), axis=-1, keepdims=True),
        roots[rows], lead[rows], zero_roots[rows],
    )
    powers = np.arange(gamma.shape[-1]) - (order + 1)  # w = sum_j gamma_j u^(j - K - 1)
    for row_index, b in enumerate(rows):
        members_all = np.flatnonzero(on_circle[b])
        def negative(a: float, c: float, row: int = int(b)) -> bool:
            # On the negative real axis within rounding (band: the through-origin band of |w|)
            middle = np.sum(gamma[row] * np.exp(0.5j * (a + c)) ** powers)
            return bool(middle.real < 0 and abs(middle.imag) <= band[row])

        for members, low, high in _cluster_windows(theta0[b, members_all],
                                                   radius[row_index, members_all],
                                                   undecided[b, members_all], negative):
            idx = members_all[members]
            ends = np.array([low, high])
            w_ends = np.sum(gamma[b] * np.exp(1j * ends)[:, None] ** powers, axis=-1)
            lift = _lift(roots[b], inside[b], outside[b], float(winding[b]), ends)
            steps = float(np.angle(w_ends[1]) - np.angle(w_ends[0]) - (lift[1] - lift[0]))
            offset = np.mod(cross_angle[b] - low, TWO_PI)
            kept = np.isfinite(cross_angle[b]) & (offset < high - low)
            kept_sum = float(np.sum(cross_size[b][kept]))
            mid = (low + high) / 2
            angles = low + np.mod(theta0[b, idx] - low, TWO_PI)
            centre = idx[int(np.argmin(np.abs(angles - mid)))]
            total = TWO_PI * np.round(steps / TWO_PI)
            # Passages along the real axis keep the corrections of their direction rule (exact
            # for a real curve) where those sum to D(b) - D(a); the bound below covers a curve
            # just off the axis.
            keep = bool(np.all(undecided[b, idx])) and abs(
                float(np.sum(origin_size[b, idx])) - (total - kept_sum)) < np.pi
            if not keep:
                # Corrections: -pi at every member but the centre (net jump 0: no +-pi
                # rectangle between two angles, which cost an error-free curve through the
                # origin 7e-5 rad of rms), and at the centre whatever makes the steps in the
                # window sum to D(b) - D(a).
                origin_size[b, idx] = -np.pi
                origin_size[b, centre] = total - kept_sum + (idx.size - 1) * np.pi
            width = high - low
            spread = _window_bound(
                width, float(np.sum(np.abs(origin_size[b, idx] + np.pi)))
                + float(np.sum(np.abs(cross_size[b][kept]))),
                roots[b], inside[b], outside[b], on_circle[b], float(winding[b]))
            bound[b] += width * spread / np.pi
            square[b] += width * spread**2 / TWO_PI
    return bound, square


def _cluster_windows(
    angle: FloatArray,
    radius: FloatArray,
    undecided: NDArray[np.bool_],
    negative: Callable[[float, float], bool],
) -> list[tuple[NDArray[np.int64], float, float]]:
    """Clusters of roots on the circle and their windows ``[low, high]`` (``high - low <= 2 pi``).

    Two neighbours in angle are linked when the rounding can merge them (their gap at most twice
    the larger radius: each can move half of it) or when the directions of both are undecidable
    (``undecided``) and the curve runs along the negative real axis between them
    (``negative(a, b)``: ``Re w < 0`` half-way), where the sign of ``eps = +-pi`` rests on
    rounding.  A run of linked gaps is a cluster; its window reaches four of its largest radii
    beyond its outer members.  Every root on the circle inside a window joins its cluster and
    overlapping windows merge (repeated until stable), so that no jump inside a window is left
    out of its sum.  Returns the members (indices into ``angle``) of clusters of two or more
    roots.
    """
    n = angle.size
    if n < 2:
        return []
    order = np.argsort(np.mod(angle, TWO_PI))
    t = np.mod(angle, TWO_PI)[order]
    # A radius of 2 pi or more (infinite where a multiple root's radius has no finite bound)
    # places the root anywhere on the circle: its window is the whole circle.  Clipping keeps
    # the window arithmetic finite (an infinite reach made ``low`` infinite and its offsets NaN).
    r = np.minimum(radius[order], TWO_PI)
    flat = undecided[order]
    following = np.roll(np.arange(n), -1)
    gap = np.diff(np.append(t, t[0] + TWO_PI))  # gap i -> i + 1; the last one wraps
    link = gap <= 2 * np.maximum(r, r[following])
    for i in range(n):
        k = int(following[i])
        if not link[i] and flat[i] and flat[k]:
            link[i] = negative(float(t[i]), float(t[i] + gap[i]))
    # Arcs: [start, start + length] with their members; runs of linked gaps first.
    arcs: list[tuple[float, float, set[int]]] = []
    if np.all(link):
        arcs.append((float(t[0]), TWO_PI, set(range(n))))
    else:
        first = int(np.flatnonzero(~link)[0]) + 1  # a run never starts inside a linked gap
        i = 0
        while i < n:
            a = (first + i) % n
            members, length = {a}, 0.0
            while link[(first + i) % n] and i < n - 1:
                length += float(gap[(first + i) % n])
                i += 1
                members.add((first + i) % n)
            i += 1
            arcs.append((float(t[a]), length, members))
    changed = True
    while changed:
        changed = False
        grown: list[tuple[float, float, set[int]]] = []
        for start, length, members in arcs:
            reach = WINDOW_RADII * float(np.max(r[list(members)]))
            low, width = start - reach, min(length + 2 * reach, TWO_PI)
            for k in range(n):  # roots inside the window join
                offset = float(np.mod(t[k] - low, TWO_PI))
                if k not in members and offset < width and len(members) > 1:
                    members = members | {k}
                    start, length = _arc_union(start, length, float(t[k]), 0.0)
                    changed = True
            merged = False
            for index, (other_start, other_length, other_members) in enumerate(grown):
                if len(members) > 1 and len(other_members) > 1 and _windows_meet(
                        start, length, reach, other_start, other_length,
                        WINDOW_RADII * float(np.max(r[list(other_members)]))):
                    grown[index] = (*_arc_union(other_start, other_length, start, length),
                                    other_members | members)
                    merged = changed = True
                    break
            if not merged:
                grown.append((start, length, members))
        arcs = grown
    out = []
    for start, length, members in arcs:
        if len(members) < 2:
            continue
        reach = WINDOW_RADII * float(np.max(r[list(members)]))
        low = start - reach
        picked = np.array(sorted(members), dtype=np.int64)
        out.append((order[picked].astype(np.int64), low, low + min(length + 2 * reach, TWO_PI)))
    return out


def _arc_union(start: float, length: float, other: float, other_length: float
               ) -> tuple[float, float]:
    """The shorter covering arc of two arcs, as ``(start, length)``.

    Of the arcs that cover ``[start, start + length]`` and ``[other, other + other_length]`` and
    begin at one of the two starts, the shorter (length at most ``2 pi``).
    """
    from_first = max(length, float(np.mod(other - start, TWO_PI)) + other_length)
    from_other = max(other_length, float(np.mod(start - other, TWO_PI)) + length)
    if from_first <= from_other:
        return start, min(from_first, TWO_PI)
    return other, min(from_other, TWO_PI)


def _windows_meet(start: float, length: float, reach: float, other: float, other_length: float,
                  other_reach: float) -> bool:
    """Whether the windows of two arcs (each widened by its reach on both sides) overlap."""
    low, width = start - reach, length + 2 * reach
    other_low, other_width = other - other_reach, other_length + 2 * other_reach
    return bool(np.mod(other_low - low, TWO_PI) < width
                or np.mod(low - other_low, TWO_PI) < other_width)


def _lift(
    roots: ComplexArray, inside: NDArray[np.bool_], outside: NDArray[np.bool_], winding: float,
    theta: FloatArray,
) -> FloatArray:
    """The lift ``-m theta + g(theta)`` of docs/theory.md 3.3 (without ``K_c``) at ``theta``."""
    rho = np.where(inside, roots, np.where(outside, np.conj(1.0 / np.where(outside, roots, 1.0)),
                                           0.0))
    sign = np.where(inside, 1.0, np.where(outside, -1.0, 0.0))
    factor = 1.0 - rho[None, :] * np.exp(-1j * theta)[:, None]
    return np.asarray(-winding * theta + np.sum(sign * np.angle(factor), axis=-1))


def _window_bound(
    width: float, jumps: float, roots: ComplexArray, inside: NDArray[np.bool_],
    outside: NDArray[np.bool_], on_circle: NDArray[np.bool_], winding: float,
) -> float:
    """``S``: bound on the error of the model inside a cluster's window of width ``W``.

    Inside a window of width ``W`` the corrected model ``L + D`` and the true error differ by
    at most ``S = pi + pi + dev``: ``|eps| <= pi``, the model equals ``eps`` at the window's
    start (``|.| <= pi``), and it departs from that value by at most ``dev = jumps`` (the net
    jumps inside: the centre's and the kept crossings') plus the lift's continuous change,
    ``|m| W`` from ``-m theta``, ``W / 2`` per root on the circle (``arg(1 - e^{-ix}) = (pi -
    x)/2``) and ``min(pi, W |rho| / (1 - |rho|))`` per other root (``|d arg(1 - rho e^{-i theta})
    / d theta| <= |rho| / (1 - |rho|)``, and the term stays within an interval of length pi).
    So ``|Delta DC| <= W S / 2 pi``, ``|Delta H_n| = |(1/pi) int Delta e^{-in theta}| <=
    W S / pi`` and the mean square moves by at most ``W S^2 / 2 pi`` (docs/theory.md 6.8).
    """
    valid = inside | outside
    rho = np.abs(np.where(inside, roots, np.where(outside, 1.0 / np.where(outside, roots, 1.0),
                                                  0.0)))
    off = valid & ~on_circle
    with np.errstate(divide="ignore"):
        slope = np.where(off, rho / np.maximum(1.0 - rho, 0.0), 0.0)
    terms = np.where(off, np.minimum(np.pi, width * slope), 0.0)
    dev = jumps + abs(winding) * width + np.sum(on_circle) * width / 2 + float(np.sum(terms))
    return float(TWO_PI + dev)
