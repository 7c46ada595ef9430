"""Every real zero of a batch of real trigonometric polynomials, found by certified isolation.

A real trigonometric polynomial ``g(theta) = sum_{p=-P}^{P} c_p e^{i p theta}``
(``c_{-p} = conj(c_p)``) has at most ``2P`` zeros per turn.  The half-angle substitution
``theta = s + 2 atan(t)`` turns it into the real polynomial
``p(t) = (1 + t^2)^P g(theta)`` of degree ``2P`` (docs/theory.md 6.2).  Its ``2P`` complex
roots are computed as companion eigenvalues, and the Weierstrass (Braess-Hadeler) inclusion
theorem turns them into disks

    |t - t_j| <= 2P |p(t_j)| / |lead * prod_{k != j} (t_j - t_k)|

whose union contains *every* root of ``p``, a connected union of ``m`` disks holding exactly
``m`` roots.  Outside the disks that meet the real axis ``g`` has no zero, so the real zeros are
found interval by interval: one disk with a sign change is one zero (bracketed Newton); two disks
(a near-double zero, e.g. a tangency) hold two zeros or none, decided by the sign of ``g`` at its
extremum between them; three or more are sampled densely (``16 m + 1`` points, split at every
sign change of ``g'`` between two of them).  A dense group's count is kept as certain only if
its ``m`` roots are all found between points of certain sign (``|g| > sigma``), or if every
sample interval is certified zero-free or monotone by the Taylor bounds ``sum p^2 |c_p|`` and
``sum |p|^3 |c_p|``, no sample is within ``sigma`` of 0 (save a lone one on a certain slope)
and the count has the parity of ``m``; otherwise the group is reported undecided, like a pair
whose extremum is within ``sigma``.  Nothing rests on a grid being fine enough; the only
approximation is the rounding of ``g`` itself, ``sigma`` of :func:`error_bound`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr.model._inclusion import _half_angle_matrix, _half_angle_poly, _inclusion_radii
from quaderr.model._trig import EPS, TWO_PI, error_bound, ferrari_roots, horner

__all__ = ["BRACKET_ITERATIONS", "TrigZeros", "trig_zeros"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

#: Bracketed Newton iterations; each one at least halves the bracket, so 80 reach one ulp from a
#: bracket of width 2 pi (2 pi 2^-80 < 1e-23).
BRACKET_ITERATIONS = 80


def _quartic_roots(monic: FloatArray) -> ComplexArray:
    """Roots of ``x^4 + sum_k monic[:, k] x^k`` (Ferrari).

    Only approximations: :func:`_inclusion_radii` certifies them, and rows it rejects are solved
    again from the companion matrix.  They are not polished (nor required to be tight), since
    their accuracy cannot change a zero beyond its own rounding: see :func:`trig_zeros`.
    """
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return ferrari_roots(monic)


@dataclass(frozen=True)
class TrigZeros:
    """Real zeros of a batch of trigonometric polynomials.

    Attributes
    ----------
    angle : ndarray, shape ``(B, 2P)``
        Zeros in ``[0, 2 pi)``, ``nan``-padded.
    direction : ndarray, shape ``(B, 2P)``
        ``+1`` where ``g`` goes from negative to positive, ``-1`` the other way, 0 unused.
    unresolved : ndarray, shape ``(B,)``
        Width (radians) of the widest near-double zero whose existence float64 cannot decide
        (``|g| <= sigma`` at the extremum), or of the widest span of uncertain sample intervals
        of a densely sampled group whose count is not certified: 0 when every zero is certain.
    unresolved_angle : ndarray, shape ``(B,)``
        Where that near-double zero lies (``nan`` if none).
    undecided_width, undecided_angle : ndarray, shape ``(B, 2P)``
        Every such near-double zero or dense group of a row: its width and where it lies (0
        and ``nan`` padded), so that a caller can keep only those that matter to it.
    """

    angle: FloatArray
    direction: FloatArray
    unresolved: FloatArray
    unresolved_angle: FloatArray
    undecided_width: FloatArray
    undecided_angle: FloatArray


def _choose_shift(coeffs: ComplexArray) -> FloatArray:
    """Per row, a shift ``s`` with ``g(s)`` and ``g(s + pi)`` both far from zero.

    ``g`` has at most ``2P`` zeros, so among ``2P + 2`` shifts spaced ``pi / (2P + 2)`` apart
    (each testing ``s`` and ``s + pi``) at least two avoid every zero; the best one is taken.
    Then ``p(t)`` has no root at ``t = 0`` or at infinity.
    """
    half = (coeffs.shape[-1] - 1) // 2
    count = 2 * half + 2
    shifts = 0.7316 + np.pi * np.arange(count) / count
    grid = np.broadcast_to(np.concatenate([shifts, shifts + np.pi]), (coeffs.shape[0], 2 * count))
    values = np.abs(horner(coeffs, -half, np.ascontiguousarray(grid)))
    score = np.minimum(values[:, :count], values[:, count:])
    return np.asarray(shifts[np.argmax(score, axis=-1)], dtype=np.float64)


def _value_and_slope(
    coeffs: ComplexArray, lowest: int, x: FloatArray, derivative: int
) -> tuple[FloatArray, FloatArray]:
    """:func:`horner` of order ``derivative`` and ``derivative + 1`` at ``x`` ``(B,)``, one pass.

    The same operations as two :func:`horner` calls (bit-identical), sharing ``u`` and its power.
    """
    powers = np.arange(lowest, lowest + coeffs.shape[-1]).astype(np.float64)
    c0 = coeffs * (1j * powers) ** derivative if derivative else coeffs
    c1 = coeffs * (1j * powers) ** (derivative + 1)
    u = np.exp(1j * x)
    value = np.zeros(x.shape, dtype=np.complex128)
    slope = np.zeros(x.shape, dtype=np.complex128)
    for j in range(coeffs.shape[-1] - 1, -1, -1):
        value = value * u + c0[:, j]
        slope = slope * u + c1[:, j]
    shift = u**lowest
    return (value * shift).real, (slope * shift).real


def _bracket_solve(
    coeffs: ComplexArray, lowest: int, lo: FloatArray, hi: FloatArray, derivative: int = 0
) -> FloatArray:
    """Zero of ``g^(derivative)`` in ``[lo, hi]`` where it changes sign (safeguarded Newton).

    Each item stops at its own convergence: only the items still running are evaluated.
    """
    f_lo = horner(coeffs, lowest, lo[:, None], derivative)[:, 0]
    out = 0.5 * (lo + hi)
    active = np.arange(lo.size)
    x, lo, hi, c, f_lo = out.copy(), lo.copy(), hi.copy(), coeffs, f_lo
    for _ in range(BRACKET_ITERATIONS):
        fx, dfx = _value_and_slope(c, lowest, x, derivative)
        same = np.sign(fx) == np.sign(f_lo)
        lo = np.where(same, x, lo)
        hi = np.where(same, hi, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = x - fx / dfx
        inside = np.isfinite(newton) & (newton > lo) & (newton < hi)
        new_x = np.where(inside, newton, 0.5 * (lo + hi))
        # Converged: an exact zero, a Newton step of at most two ulps, or a bracket of two ulps.
        ulp2 = 2.0 * np.spacing(np.abs(x) + 1.0)
        done = (fx == 0) | (inside & (np.abs(newton - x) <= ulp2)) | (hi - lo <= ulp2)
        x = np.where(fx == 0, x, new_x)
        out[active] = x
        if np.all(done):
            break
        keep = ~done
        active, x, lo, hi, f_lo, c = (
            active[keep], x[keep], lo[keep], hi[keep], f_lo[keep], c[keep]
        )
    return np.asarray(out, dtype=np.float64)


def trig_zeros(coeffs: ComplexArray, coeff_error: FloatArray | None = None) -> TrigZeros:
    """All real zeros in one turn of ``g = sum_{p=-P}^{P} c_p e^{i p theta}`` (``(B, 2P+1)``).

    Rows that are identically zero have no zeros.  See the module docstring for the method.
    ``coeff_error`` (``(B, 2P+1)``, optional) bounds the rounding of the coefficients
    themselves, where they are computed with cancellation (``Im(conj w w')``): the zeros are
    then certified for every ``g`` within it, its sum joining ``sigma`` in every decision and
    its half-angle image joining the coefficient errors of ``p`` in the disks.

    A row whose top harmonics are exactly zero (a member of lower order in a batch, or a product
    whose top terms vanish) is solved at its own degree: the same ``g``, so the same zeros (to
    their rounding ``sigma / |g'|``); at the padded degree its half-angle polynomial has roots at
    ``t = +-i`` of the padding's multiplicity, whose inclusion disks can be wide enough to reach
    the real axis (docs/theory.md 6.2).
    """
    batch, width = coeffs.shape
    half = (width - 1) // 2
    magnitude = np.abs(coeffs) if coeff_error is None else np.abs(coeffs) + coeff_error
    pair = magnitude[:, half + 1 :] + magnitude[:, half - 1 :: -1] if half else magnitude[:, :0]
    top = np.max(np.where(pair > 0, np.arange(1, half + 1), 0), axis=-1, initial=0)
    if half == 0 or np.all(top == half):
        return _isolate(coeffs, coeff_error)
    slots = max(2 * half, 1)
    angle = np.full((batch, slots), np.nan)
    direction = np.zeros((batch, slots))
    unresolved = np.zeros(batch)
    unresolved_angle = np.full(batch, np.nan)
    undecided_width = np.zeros((batch, slots))
    undecided_angle = np.full((batch, slots), np.nan)
    for level in np.unique(top[top > 0]).tolist():
        rows = np.flatnonzero(top == level)
        keep = slice(half - level, half + level + 1)
        part = _isolate(
            coeffs[rows, keep], None if coeff_error is None else coeff_error[rows, keep], width
        )
        used = 2 * level
        angle[rows, :used] = part.angle
        direction[rows, :used] = part.direction
        unresolved[rows] = part.unresolved
        unresolved_angle[rows] = part.unresolved_angle
        undecided_width[rows, :used] = part.undecided_width
        undecided_angle[rows, :used] = part.undecided_angle
    # Rows with top == 0 are constant (or zero): no zeros.
    return TrigZeros(
        angle, direction, unresolved, unresolved_angle, undecided_width, undecided_angle
    )


def _isolate(
    coeffs: ComplexArray, coeff_error: FloatArray | None, terms: int | None = None
) -> TrigZeros:
    """:func:`trig_zeros` at the full degree of ``coeffs``.

    ``terms``: the number of coefficients the rounding bounds ``sigma`` count (default: those
    of ``coeffs``).  A row solved at a lower degree than its caller's keeps the caller's, so
    that trimming exactly zero top harmonics changes no bound, window or warning.
    """
    batch, width = coeffs.shape
    half = (width - 1) // 2
    degree = 2 * half
    angle = np.full((batch, max(degree, 1)), np.nan)
    direction = np.zeros((batch, max(degree, 1)))
    unresolved = np.zeros(batch)
    unresolved_angle = np.full(batch, np.nan)
    undecided_width = np.zeros((batch, max(degree, 1)))
    undecided_angle = np.full((batch, max(degree, 1)), np.nan)
    scale = np.max(np.abs(coeffs), axis=-1)
    rows = np.flatnonzero(scale > 0)
    if rows.size == 0 or degree == 0:
        return TrigZeros(
            angle, direction, unresolved, unresolved_angle, undecided_width, undecided_angle
        )
    sub = coeffs[rows] / scale[rows, None]
    # terms / width is exactly 1.0 unless trimmed (x * 1.0 is exact: bit-identical then).
    widen = 1.0 if terms is None else terms / width
    sigma = error_bound(sub) * widen
    sub_err = None if coeff_error is None else coeff_error[rows] / scale[rows, None]
    if sub_err is not None:
        sigma = sigma + np.sum(sub_err, axis=-1)
    shift = _choose_shift(sub)
    shifted = sub * np.exp(1j * shift[:, None] * np.arange(-half, half + 1))
    poly, size_c = _half_angle_poly(shifted)
    # Rounding of the coefficients of p (one inner product each), added to |p(t_j)| below so
    # that the disks enclose the roots of the exact p, not only of the rounded one.  The bound:
    # each entry of the matrix is i^k times an integer rounded once (relative error EPS / 2,
    # _half_angle_matrix), so a product with it costs one real rounding per part, and the sum
    # of degree + 1 of them degree more: (degree + 2) EPS / 2 |c_p| |M_pk| in all, under the
    # factor (degree + 2) EPS taken.  It holds only for an exactly rounded matrix; the float64
    # products of binomials it replaced were off by up to 16 absolute at degree 60.
    poly_err = (degree + 2) * EPS * size_c
    if sub_err is not None:
        # |e^{i s p}| = 1: the shift leaves each coefficient's error bound as it is.
        # Term by term, as the polynomial itself, so that a member's bound does not depend on
        # its batch.
        abs_half_angle = np.abs(_half_angle_matrix(half))
        for index in range(width):
            poly_err = poly_err + sub_err[:, index, None] * abs_half_angle[index]
    lead = poly[:, -1]
    monic = poly[:, :-1] / lead[:, None]
    # The inclusion below holds for any distinct approximations t_j.  Quartics (first-order
    # signals) take closed-form roots; a row whose disks are not all finite and disjoint is
    # solved again from the companion matrix, as every row of a higher degree is.  How tight the
    # disks are cannot change a zero beyond its rounding: disjoint disks hold one root each, and
    # a real one is bracketed to 2 ulp inside its interval, so only the bracket's start differs,
    # and only a zero within sigma / |g'| of another sign change (a near-tangency) can land
    # elsewhere -- inside that rounding, which the jump uncertainty states.  Measured against the
    # former rule (disks below 1e-8 (1 + |t|), Ferrari roots polished by two Newton steps) on the
    # 266 first-order rows of tests/edge_population.py (4 per point): 16 rows fewer go to the
    # companion matrix and zeros move by at most 0.24 sigma / |g'| (2.3e-10 rad next to
    # tangencies; mpmath finds neither closer); on 8116 random first-order rows by at most
    # 0.37 sigma / |g'| (3.6e-15 rad); nothing else changes, and trig_zeros takes 7-9 % less CPU.
    again = np.arange(rows.size)
    t = np.empty((rows.size, degree), dtype=np.complex128)
    radius = np.empty((rows.size, degree))
    if degree == 4:
        t = _quartic_roots(monic)
        radius = _inclusion_radii(poly, poly_err, t)
        gap = np.abs(t[:, :, None] - t[:, None, :])
        apart = gap > radius[:, :, None] + radius[:, None, :]
        apart[:, np.arange(degree), np.arange(degree)] = True
        finite = np.isfinite(radius)
        again = np.flatnonzero(~(np.all(apart, axis=(-1, -2)) & np.all(finite, axis=-1)))
    if again.size:
        companion = np.zeros((again.size, degree, degree))
        companion[:, 1:, :-1] = np.eye(degree - 1)
        companion[:, :, -1] = -monic[again]
        t[again] = np.linalg.eigvals(companion).astype(np.complex128)
        radius[again] = _inclusion_radii(poly[again], poly_err[again], t[again])
    real_touch = np.abs(t.imag) <= radius
    # Real intervals in theta (theta = s + 2 atan(t) is increasing), one per touching disk.
    t_lo = np.where(real_touch, t.real - radius, np.inf)
    t_hi = np.where(real_touch, t.real + radius, np.inf)
    a = shift[:, None] + 2.0 * np.arctan(t_lo)
    b = shift[:, None] + 2.0 * np.arctan(t_hi)
    a = np.where(real_touch, a - 8 * EPS * (1 + np.abs(a)), np.inf)
    b = np.where(real_touch, b + 8 * EPS * (1 + np.abs(b)), np.inf)
    # Merge overlapping intervals: a group starts where its start exceeds all earlier ends.
    order = np.argsort(a, axis=-1)
    a = np.take_along_axis(a, order, -1)
    b = np.take_along_axis(b, order, -1)
    b_run = np.maximum.accumulate(np.where(np.isfinite(a), b, -np.inf), axis=-1)
    starts = np.ones_like(a, dtype=bool)
    starts[:, 1:] = a[:, 1:] > b_run[:, :-1]
    starts &= np.isfinite(a)
    group = np.cumsum(starts, axis=-1) - 1
    # Per group: first start, last running end, and the number of disks.
    items_row, items_group, items_a, items_b, items_m = [], [], [], [], []
    for g in range(degree):
        member = np.isfinite(a) & (group == g)
        has = np.any(member, axis=-1)
        if not np.any(has):
            break
        first = np.argmax(member, axis=-1)
        last = degree - 1 - np.argmax(member[:, ::-1], axis=-1)
        idx = np.flatnonzero(has)
        items_row.append(idx)
        items_group.append(np.full(idx.size, g))
        items_a.append(a[idx, first[idx]])
        items_b.append(b_run[idx, last[idx]])
        items_m.append(np.sum(member[idx], axis=-1))
    if not items_row:
        return TrigZeros(
            angle, direction, unresolved, unresolved_angle, undecided_width, undecided_angle
        )
    item_row = np.concatenate(items_row)
    lo = np.concatenate(items_a)
    hi = np.concatenate(items_b)
    m = np.concatenate(items_m)
    # A disk reaching t = +-infinity spans the whole turn: fall back to dense sampling of it.
    wide = hi - lo >= TWO_PI
    hi = np.where(wide, lo + TWO_PI, hi)
    m = np.where(wide, np.maximum(m, 3), m)
    c_items = sub[item_row]
    found_row: list[IntArray] = []
    found_theta: list[FloatArray] = []
    found_dir: list[FloatArray] = []

    def add_brackets(sel: IntArray, x0: FloatArray, x1: FloatArray) -> NDArray[np.bool_]:
        """Zeros where g changes sign between x0 and x1 (items ``sel``); where it does."""
        g0 = horner(c_items[sel], -half, x0[:, None])[:, 0]
        g1 = horner(c_items[sel], -half, x1[:, None])[:, 0]
        change = np.sign(g0) * np.sign(g1) < 0
        if not np.any(change):
            return change
        s = sel[change]
        zero = _bracket_solve(c_items[s], -half, x0[change], x1[change])
        found_row.append(item_row[s])
        found_theta.append(zero)
        found_dir.append(np.sign(g1[change]))
        return change

    single = np.flatnonzero(m == 1)
    lone_unsure = np.zeros(m.shape, dtype=bool)
    if single.size:
        change = add_brackets(single, lo[single], hi[single])
        # A lone disk holds exactly one root of p (of every p within its errors), and [lo, hi]
        # meets no other disk: g has 0 or 1 zeros there.  One without a sign change at its ends
        # (a non-real root whose disk reaches the axis, or an end within rounding of 0) is not
        # dropped: it is sampled densely (m = 1), which finds its zero, certifies that there
        # is none (every sample interval zero-free or monotone) or flags it.
        lone_unsure[single] = ~change
    # Two disks hold two zeros or none, decided at the one extremum of g between them: that
    # needs g' monotone on [lo, hi], certified where |g''(mid)| > G3 (hi - lo) / 2 + sigma_2
    # (|g'''| <= G3 = sum |p|^3 |c_p|).  A pair whose interval is too wide for that (disks
    # widened by a large coefficient error) could hide two extrema: it is sampled densely.
    p_abs = np.abs(np.arange(-half, half + 1, dtype=np.float64))
    pairs = np.flatnonzero(m == 2)
    wide_pair = np.zeros(m.shape, dtype=bool)
    if pairs.size:
        c_p = c_items[pairs]
        err_p = None if sub_err is None else sub_err[item_row[pairs]]
        abs_p = np.abs(c_p) if err_p is None else np.abs(c_p) + err_p
        curv = np.abs(horner(c_p, -half, 0.5 * (lo[pairs] + hi[pairs])[:, None], 2)[:, 0])
        sig2 = error_bound(c_p, 2) * widen
        if err_p is not None:
            sig2 = sig2 + np.sum(err_p * p_abs**2, axis=-1)
        third = np.sum(abs_p * p_abs**3, axis=-1) * (1.0 + 8.0 * EPS)
        wide_pair[pairs] = ~(curv > third * (hi[pairs] - lo[pairs]) / 2 + sig2)
    double = np.flatnonzero((m == 2) & ~wide_pair)
    if double.size:
        # The extremum of g between the two zeros: a zero of g' (if g' changes sign).
        d0 = horner(c_items[double], -half, lo[double, None], 1)[:, 0]
        d1 = horner(c_items[double], -half, hi[double, None], 1)[:, 0]
        turn = np.sign(d0) * np.sign(d1) < 0
        mono = double[~turn]
        if mono.size:
            add_brackets(mono, lo[mono], hi[mono])
        tw = double[turn]
        if tw.size:
            e = _bracket_solve(c_items[tw], -half, lo[tw], hi[tw], derivative=1)
            add_brackets(tw, lo[tw], e)
            add_brackets(tw, e, hi[tw])
            ge = horner(c_items[tw], -half, e[:, None])[:, 0]
            g2 = np.abs(horner(c_items[tw], -half, e[:, None], 2)[:, 0])
            sig = sigma[item_row[tw]]
            undecided = np.abs(ge) <= sig
            if np.any(undecided):
                width_u = 2.0 * np.sqrt(2.0 * sig / np.where(g2 > 0, g2, np.inf))
                width_u = np.where(undecided, np.maximum(width_u, 0.0), 0.0)
                r_u = item_row[tw]
                better = width_u > unresolved[rows[r_u]]
                np.maximum.at(unresolved, rows[r_u], width_u)
                unresolved_angle[rows[r_u[better]]] = np.mod(e[better], TWO_PI)
                # Every undecided pair, in the order of its item (one slot per pair).
                by_row = np.argsort(r_u[undecided], kind="stable")
                u_row = rows[r_u[undecided]][by_row]
                u_slot = np.arange(u_row.size) - np.searchsorted(u_row, u_row, side="left")
                undecided_width[u_row, u_slot] = width_u[undecided][by_row]
                undecided_angle[u_row, u_slot] = np.mod(e[undecided][by_row], TWO_PI)
    dense = np.flatnonzero((m >= 3) | wide_pair | lone_unsure)
    if dense.size:
        n_s = 16 * int(np.max(m[dense])) + 1
        frac = np.linspace(0.0, 1.0, n_s)
        xs = lo[dense, None] + frac * (hi[dense] - lo[dense])[:, None]
        # The last sample is hi itself (lo + 1.0 (hi - lo) can round below it, leaving a sliver
        # of the interval unsampled).
        xs[:, -1] = hi[dense]
        c_d = c_items[dense]
        gs = horner(c_d, -half, xs)
        ds = horner(c_d, -half, xs, 1)
        sig_d = sigma[item_row[dense]]
        # Certificates per sample interval [x_k, x_k+1] of width h_k, from |g^(2)| <= G2 =
        # sum p^2 |c_p| and |g^(3)| <= G3 = sum |p|^3 |c_p| (Taylor: g is within G2 h^2 / 8 of
        # its chord): zero-free where both ends have one sign and exceed G2 h^2 / 8 + sigma;
        # monotone where g' does so with G3 and sigma_1 (then it holds at most one zero).
        # Rounding (docs/theory.md 6.2): the computed g(x_k) is within sigma of the exact g at
        # the float x_k, so the certificates speak of the float samples; h_k = x_k+1 - x_k is
        # computed exactly (Sterbenz: neighbours of one sign are within a factor 2 of each
        # other) or, across 0, to EPS/2 (+EPS in h^2); G2 and G3 are sums of 2P + 1 terms,
        # each within (2P + 3) EPS (the squares, the products, the additions), h^2 / 8 within
        # 2 EPS more: all of it inside the factor 1 + (2 n + 8) EPS (n = 2P + 1 coefficients).
        # The comparison with the rounded sum G h^2 / 8 + sigma is made against that sum times
        # 1 + 2 EPS, above the EPS / 2 of the addition and of the product.
        gap = xs[:, 1:] - xs[:, :-1]
        slack = gap * gap / 8.0 * (1.0 + (2 * width + 8) * EPS)
        abs_d = np.abs(c_d) if sub_err is None else np.abs(c_d) + sub_err[item_row[dense]]
        g2 = np.sum(abs_d * p_abs**2, axis=-1)[:, None] * slack
        g3 = np.sum(abs_d * p_abs**3, axis=-1)[:, None] * slack
        sig1 = error_bound(c_d, derivative=1) * widen
        if sub_err is not None:
            sig1 = sig1 + np.sum(sub_err[item_row[dense]] * p_abs, axis=-1)
        same = np.sign(gs[:, :-1]) == np.sign(gs[:, 1:])
        low = np.minimum(np.abs(gs[:, :-1]), np.abs(gs[:, 1:]))
        zero_free = same & (low > (g2 + sig_d[:, None]) * (1.0 + 2.0 * EPS))
        slope_same = np.sign(ds[:, :-1]) == np.sign(ds[:, 1:])
        low_d = np.minimum(np.abs(ds[:, :-1]), np.abs(ds[:, 1:]))
        monotone = slope_same & (low_d > (g3 + sig1[:, None]) * (1.0 + 2.0 * EPS))
        # A sample within rounding of 0 has no certain sign; it does no harm inside a monotone
        # stretch with certain neighbours (one simple zero, counted once whatever its sign).
        decided = np.abs(gs) > sig_d[:, None]
        absorbed = np.zeros_like(decided)
        absorbed[:, 1:-1] = (
            monotone[:, :-1] & monotone[:, 1:] & (np.sign(ds[:, :-2]) == np.sign(ds[:, 2:]))
            & decided[:, :-2] & decided[:, 2:]
        )
        sure = decided | absorbed
        certain = zero_free | (monotone & sure[:, :-1] & sure[:, 1:])
        flat_d = ~sure
        count = np.zeros(dense.size, dtype=np.int64)
        # Sample k at 2k, an extremum found in interval k at 2k + 1 (nan: none).
        points = np.full((dense.size, 2 * n_s - 1), np.nan)
        points[:, ::2] = gs
        where_d = xs[np.arange(dense.size), np.argmin(np.abs(gs), axis=-1)]
        for k in range(n_s - 1):
            x0, x1 = xs[:, k], xs[:, k + 1]
            cross = np.sign(gs[:, k]) * np.sign(gs[:, k + 1]) < 0
            # An extremum of g between two samples (g' changes sign) may hide a pair of zeros
            # (or, next to a sign change, two more): split there and decide by its sign.
            turn_d = np.sign(ds[:, k]) * np.sign(ds[:, k + 1]) < 0
            plain = np.flatnonzero(~turn_d)
            if plain.size:
                add_brackets(dense[plain], x0[plain], x1[plain])
                count[plain] += cross[plain]
            tk = np.flatnonzero(turn_d)
            if tk.size:
                e = _bracket_solve(c_d[tk], -half, x0[tk], x1[tk], derivative=1)
                ge = horner(c_d[tk], -half, e[:, None])[:, 0]
                add_brackets(dense[tk], x0[tk], e)
                add_brackets(dense[tk], e, x1[tk])
                count[tk] += (np.sign(gs[tk, k]) * np.sign(ge) < 0).astype(np.int64)
                count[tk] += (np.sign(ge) * np.sign(gs[tk, k + 1]) < 0).astype(np.int64)
                at_rounding = np.abs(ge) <= sig_d[tk]
                new_flat = at_rounding & ~np.any(flat_d[tk], axis=-1)
                where_d[tk[new_flat]] = e[new_flat]
                flat_d[tk, k] |= at_rounding
                points[tk, 2 * k + 1] = ge
        # The group holds m roots of p, its non-real ones in conjugate pairs: a real count of
        # the other parity, or above m, is certainly not all of them.
        # Found m zeros: all of the group's roots are real and accounted for.  Fewer: the rest
        # may be non-real, certain only if every sample interval is.
        # Sign changes between points of certain sign (|g| > sigma) are real zeros whatever the
        # signs in between: m of them account for every root of the group.
        lower = np.zeros(dense.size, dtype=np.int64)
        for i in range(dense.size):
            v = points[i][np.abs(points[i]) > sig_d[i]]
            lower[i] = np.count_nonzero(np.sign(v[1:]) != np.sign(v[:-1]))
        full = (lower == m[dense]) & (count == m[dense])
        # (A lone disk, m = 1, need not be conjugate-closed: its count is certain only where
        # every interval is, below.)
        odd = ((count - m[dense]) % 2 != 0) & (m[dense] >= 2)
        short = (count < m[dense]) & ~np.all(certain, axis=-1)
        bad_d = ~full & (np.any(flat_d, axis=-1) | odd | (count > m[dense]) | short)
        if np.any(bad_d):
            # A certain interval's count is exact, so a miscount lies in the span of the others
            # (the whole group, [lo, hi], if every interval is certain yet the count is not).
            unsure = ~certain
            any_unsure = np.any(unsure, axis=-1)
            first_u = np.argmax(unsure, axis=-1)
            last_u = n_s - 2 - np.argmax(unsure[:, ::-1], axis=-1)
            rng_d = np.arange(dense.size)
            span_lo = np.where(any_unsure, xs[rng_d, first_u], lo[dense])
            span_hi = np.where(any_unsure, xs[rng_d, last_u + 1], hi[dense])
            width_d = np.where(bad_d, span_hi - span_lo, 0.0)
            inside = (where_d >= span_lo) & (where_d <= span_hi)
            where_d = np.where(inside, where_d, 0.5 * (span_lo + span_hi))
            r_d = item_row[dense]
            better = width_d > unresolved[rows[r_d]]
            np.maximum.at(unresolved, rows[r_d], width_d)
            unresolved_angle[rows[r_d[better]]] = np.mod(where_d[better], TWO_PI)
            for i in np.flatnonzero(bad_d).tolist():
                row_i = rows[r_d[i]]
                slot_i = int(np.argmax(undecided_width[row_i] == 0))
                undecided_width[row_i, slot_i] = width_d[i]
                undecided_angle[row_i, slot_i] = np.mod(where_d[i], TWO_PI)
    if found_row:
        fr = rows[np.concatenate(found_row)]
        ft = np.mod(np.concatenate(found_theta), TWO_PI)
        fd = np.concatenate(found_dir)
        order_f = np.lexsort((ft, fr))
        fr, ft, fd = fr[order_f], ft[order_f], fd[order_f]
        # Slot of each zero within its row.
        first_of_row = np.searchsorted(fr, fr, side="left")
        slot = np.arange(fr.size) - first_of_row
        keep = slot < angle.shape[-1]
        angle[fr[keep], slot[keep]] = ft[keep]
        direction[fr[keep], slot[keep]] = fd[keep]
    return TrigZeros(
        angle, direction, unresolved, unresolved_angle, undecided_width, undecided_angle
    )
