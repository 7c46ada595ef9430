"""Roots of a batch of polynomials: companion eigenvalues, polished, with a fallback.

:func:`polynomial_roots` solves every row of a batch of polynomials (ascending coefficients) in
one vectorised call per pattern of zero end coefficients (docs/theory.md 6.3):

- coefficients below ``NEGLIGIBLE`` (``EPS/8``) of the largest are roots at 0 or at infinity
  (bound: the dropped ones move ``Arg z`` by less than ``8 EPS max|gamma| / |z|``, inside the
  pointwise accuracy promised);
- degrees 1 and 2 use closed forms, higher degrees companion-matrix eigenvalues, each given two
  Newton steps (:func:`_polish`; roots outside the unit circle as roots ``1/r`` of the reversed
  polynomial);
- roots in a cluster, another root within ``CLUSTER_FACTOR`` (1e6) rounding bounds of their
  Newton step, keep their eigenvalues (their sum and product are right to a few ulps; a polish
  would break that);
- rows in which a root still misses ``p(r) = 0`` by more than the rounding bound of its
  evaluation, ``4 (n + 1) EPS sum |c_k| |r|^k``, are solved again by Aberth's method
  (:func:`quaderr.model._trig.aberth`), and close pairs among its roots rebuilt from their
  midpoint and spread (:func:`_rebuild_pairs`).

The theory (:mod:`quaderr.model.theory`) factors ``u^K z(u)`` with it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quaderr.model._trig import EPS, _ratio_terms, aberth, backward_error, quadratic_roots

__all__ = ["CLUSTER_FACTOR", "NEGLIGIBLE", "polynomial_roots"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
BoolArray = NDArray[np.bool_]
IntArray = NDArray[np.int64]

#: Leading or trailing coefficients below this fraction of the largest are dropped (a root at
#: infinity or at 0).  Bound: the dropped coefficients, at most ``2K + 1 <= 63`` of them, each
#: below ``EPS/8 max|gamma|``, change ``z`` on the circle by less than ``8 EPS max|gamma|``, so
#: ``Arg z`` by less than ``8 EPS max|gamma| / |z|`` -- within the pointwise accuracy promised,
#: ``1e-13 deg sum|gamma| / |z| = 7.9 EPS sum|gamma| / |z|``, since a curve near the origin has
#: ``sum|gamma| >= 2 max|gamma|`` (docs/theory.md 6.3).  The spectrum moves by ``O(EPS)``.  100x
#: more (12.5 EPS) drops a harmonic that turns the error 1.5x beyond that bound next to the
#: origin (tests/test_mutation_edges.py::test_tiny_top_harmonic_next_to_the_origin).
NEGLIGIBLE = EPS / 8
#: A root is in a cluster (kept as an eigenvalue, see ``_polish_eigenvalues``) when another
#: root lies within this many rounding bounds of its Newton step, i.e. closer than about
#: ``sqrt(CLUSTER_FACTOR * 4 (n + 1) EPS sum |c_k| |r|^k / |p''/2|)``.  Measured on near-double
#: roots of ``z`` (splits 0 .. 1e-3 |r|): polished, pairs up to 1.4e4 bounds apart turned the
#: error by up to 6.6x its pointwise bound; kept below 1e6, no case exceeded 0.03x, and beyond
#: 1e6 bounds (splits over 1e-4) polishing moved it by at most 0.16x.
CLUSTER_FACTOR = 1e6


def _polish(coeffs: ComplexArray, r: ComplexArray, steps: int = 2) -> ComplexArray:
    """A few Newton steps on the polynomial (ascending ``coeffs``) at the roots ``r``.

    Roots outside the unit circle are polished as roots ``1/r`` of the reversed polynomial, so
    that Horner's scheme never forms ``r^D`` (no overflow for huge roots).
    """
    outside = np.abs(r) > 1.0
    if np.any(outside):
        inner = _polish_inner(coeffs, np.where(outside, 1.0 + 0j, r), steps)
        outer = _polish_inner(coeffs[..., ::-1], (1.0 + 0j) / np.where(outside, r, 1.0), steps)
        return np.where(outside, 1.0 / outer, inner)
    return _polish_inner(coeffs, r, steps)


def _polish_inner(coeffs: ComplexArray, r: ComplexArray, steps: int) -> ComplexArray:
    degree = coeffs.shape[-1] - 1
    for _ in range(steps):
        value = np.zeros_like(r)
        deriv = np.zeros_like(r)
        for j in range(degree, -1, -1):
            deriv = deriv * r + value
            value = value * r + coeffs[..., j, None]
        step = np.where(np.abs(deriv) > 0, value / np.where(deriv == 0, 1, deriv), 0)
        candidate = r - step
        # Keep the step only where it did not make things worse (guards multiple roots).
        new_value = np.zeros_like(r)
        for j in range(degree, -1, -1):
            new_value = new_value * candidate + coeffs[..., j, None]
        r = np.where(np.abs(new_value) <= np.abs(value), candidate, r)
    return r


def _clustered(r: ComplexArray, ratio: ComplexArray, rel: FloatArray) -> BoolArray:
    """Roots with another within ``CLUSTER_FACTOR`` rounding bounds of their Newton step.

    The bound of the step is ``4 (n + 1) EPS sum |c_k| |r|^k / |p'(r)|``; ``ratio = p / p'`` and
    ``rel = |p| / sum |c_k| |r|^k`` come from :func:`quaderr.model._trig._ratio_terms`.
    """
    n_roots = r.shape[-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        noise = 4 * (n_roots + 1) * EPS * np.abs(ratio) / rel
    noise = np.where(np.isnan(noise), 0.0, noise)  # p(r) = 0 exactly (0/0): a step of 0
    gap = np.abs(r[..., :, None] - r[..., None, :])
    gap[..., np.arange(n_roots), np.arange(n_roots)] = np.inf
    return np.asarray(np.any(gap <= CLUSTER_FACTOR * noise[..., :, None], axis=-1))


def _polish_eigenvalues(coeffs: ComplexArray, found: ComplexArray) -> ComplexArray:
    """Companion eigenvalues ``found``, polished (clusters excepted), re-solved where lost.

    Eigenvalues are accurate only relative to the largest coefficient: with a wide dynamic range
    (a tiny harmonic next to order-1 terms) the small roots can be lost.  Every root gets two
    Newton steps; rows in which a root still misses ``p(r) = 0`` by more than the rounding
    bound of its evaluation, ``4 (n + 1) EPS sum |c_k| |r|^k``, are solved again by Aberth's
    method (docs/theory.md 6.3).
    A cluster (double or near-double root) is neither polished nor re-solved: its eigenvalues,
    each off by up to ``sqrt(EPS)`` (a double root) or ``EPS / gap`` (a close pair), are the
    roots of a polynomial within a few ulps of ``p`` (backward stability), so the cluster's sum
    and product -- all that enters the error, through ``prod (1 - r_j / u)`` -- are right to a
    few ulps.  Newton or Aberth move each root by its own rounding noise and break that
    (tests/test_mutation_edges.py::test_close_roots_of_z_keep_the_error_exact).
    """
    n_roots = found.shape[-1]
    ratio, residual, _ = _ratio_terms(coeffs, found)
    cluster = _clustered(found, ratio, residual)
    rows = np.flatnonzero(np.any(~cluster, axis=-1))
    if rows.size:
        sub = coeffs[rows]
        found[rows] = np.where(cluster[rows], found[rows], _polish(sub, found[rows]))
        residual[rows] = backward_error(sub, found[rows])
    residual = np.where(cluster, 0.0, residual)
    bad = np.any(residual > 4 * (n_roots + 1) * EPS, axis=-1)
    if np.any(bad):
        found[bad] = _rebuild_pairs(coeffs[bad], aberth(coeffs[bad]))
    return found


def _rebuild_pairs(coeffs: ComplexArray, found: ComplexArray) -> ComplexArray:
    """Close pairs among Aberth's roots rebuilt from their midpoint and spread, per row.

    Aberth's method stops a double root within about ``sqrt(4 (n + 1) EPS) |r|`` of the truth
    and leaves the pair's sum and product off by about as much: a double root at 0.3i next to a
    tiny root the eigenvalues lost (the row re-solved whole) was 3.1e-10 off in its sum, the
    error 4e-10 rad (23x the pointwise bound), H_n 3.1e-10 rad
    (tests/test_mutation_edges.py::test_resolve_keeps_a_close_pair_exact).  For
    ``p = ((u - m)^2 - h^2) g``, ``p'`` has a simple zero ``m'`` (three Newton steps from the
    pair's midpoint) with ``m = m' - h^2 g'/2g + O(h^4)``, ``g'/g = p'''/3p'' + O(h^2)`` and
    ``h^2 = -2 p(m) / p''(m) + O(h^4)``; so the pair ``m +- h`` has its sum and product to the
    rounding of ``p'`` and ``p`` there, a few ulps (5e-15 there).  Only mutual nearest
    neighbours in a cluster of exactly two (:func:`_clustered`) are rebuilt, outside the circle
    as roots ``1/r`` of the reversed polynomial; a rebuilt pair that leaves its neighbourhood
    (more than twice its spread from the old midpoint) is discarded.
    """
    ratio, residual, _ = _ratio_terms(coeffs, found)
    cluster = _clustered(found, ratio, residual)
    poly = np.polynomial.polynomial
    for b in np.flatnonzero(np.sum(cluster, axis=-1) >= 2):
        r = found[b]
        gap = np.abs(r[:, None] - r[None, :])
        np.fill_diagonal(gap, np.inf)
        partner = np.argmin(gap, axis=-1)
        for j in np.flatnonzero(cluster[b]):
            k = int(partner[j])
            # the pair's own cluster: no third root closer than twice its gap
            if k <= j or int(partner[k]) != j or np.sum(gap[j] <= 2 * gap[j, k]) > 1:
                continue
            outside = abs(r[j] + r[k]) > 2.0
            c = coeffs[b, ::-1] if outside else coeffs[b]
            a, e = (1 / r[j], 1 / r[k]) if outside else (r[j], r[k])
            d1, d2 = poly.polyder(c), poly.polyder(c, 2)
            mid = (a + e) / 2
            for _ in range(3):
                mid = mid - poly.polyval(mid, d1) / poly.polyval(mid, d2)
            # p = ((u - mu)^2 - P) g: the zero m of p' lies P g'/2g = P p'''/6p'' (to O(P^2))
            # from the midpoint mu, and P = -p(mu)/g(mu) = -2 p(mu)/p''(mu) (to O(P^2)).
            square = -2 * poly.polyval(mid, c) / poly.polyval(mid, d2)
            mid = mid - square * poly.polyval(mid, poly.polyder(c, 3)) / (
                6 * poly.polyval(mid, d2))
            half = np.sqrt(-2 * poly.polyval(mid, c) / poly.polyval(mid, d2))
            if not (np.isfinite(mid) and np.isfinite(half)
                    and abs(mid - (a + e) / 2) + abs(half) <= 2 * abs(a - e)):
                continue
            new = (mid + half, mid - half)
            if abs(new[0] - a) + abs(new[1] - e) > abs(new[1] - a) + abs(new[0] - e):
                new = new[::-1]
            found[b, j], found[b, k] = (1 / new[0], 1 / new[1]) if outside else new
    return found


def polynomial_roots(
    coeffs: ComplexArray, *, polish: bool = True
) -> tuple[ComplexArray, BoolArray, IntArray]:
    """Roots of a batch of polynomials, with exact handling of roots at 0 and at infinity.

    Parameters
    ----------
    coeffs : real or complex ndarray, shape ``(B, D + 1)``
        Ascending coefficients ``c_0 .. c_D``; rows must not be all zero.

    Returns
    -------
    roots : complex ndarray, shape ``(B, D)``
        Finite nonzero roots, padded with ``nan``.
    valid : bool ndarray, shape ``(B, D)``
        Which entries of ``roots`` are roots.
    zero_roots : int ndarray, shape ``(B,)``
        Multiplicity of the root ``u = 0`` (trailing zero coefficients).
    polish : bool
        Polish companion-matrix eigenvalues (see ``_polish_eigenvalues``).

    Notes
    -----
    Only coefficients below ``NEGLIGIBLE`` (``EPS/8``) times the largest give roots at 0 or at
    infinity: a tiny but larger coefficient gives a tiny or a huge root, which enters every
    formula through ``r`` or ``1/r`` and so costs no accuracy (docs/theory.md 6.3).  Degree 1
    and 2 use closed forms; higher degrees companion-matrix eigenvalues (balanced by LAPACK),
    polished by Newton except in clusters (double or close roots).
    Rows are grouped by their pattern of zero coefficients so that each group is solved in one
    vectorised call.
    """
    batch, width = coeffs.shape
    degree = width - 1
    scale = np.max(np.abs(coeffs), axis=-1, keepdims=True)
    normalized = coeffs / scale
    nonzero = np.abs(normalized) > NEGLIGIBLE
    lowest = np.argmax(nonzero, axis=-1)  # first nonzero = multiplicity of u = 0
    highest = degree - np.argmax(nonzero[:, ::-1], axis=-1)
    roots = np.full((batch, degree), np.nan + 0j, dtype=np.complex128)
    if np.iscomplexobj(coeffs):
        normalized = normalized.astype(np.complex128)
    valid = np.zeros((batch, degree), dtype=bool)
    patterns = lowest * (degree + 1) + highest
    for pattern in np.unique(patterns):
        rows = np.flatnonzero(patterns == pattern)
        lo, hi = int(lowest[rows[0]]), int(highest[rows[0]])
        n_roots = hi - lo
        if n_roots == 0:
            continue
        trimmed = normalized[rows, lo : hi + 1]
        if n_roots == 1:
            found = (-trimmed[:, 0] / trimmed[:, 1])[:, None]
        elif n_roots == 2:
            found = quadratic_roots(*(trimmed[:, i].astype(np.complex128) for i in range(3)))
        else:
            monic = trimmed[:, :-1] / trimmed[:, -1:]
            companion = np.zeros((rows.size, n_roots, n_roots), dtype=trimmed.dtype)
            companion[:, 1:, :-1] = np.eye(n_roots - 1)
            companion[:, :, -1] = -monic
            found = np.linalg.eigvals(companion).astype(np.complex128)
            if polish:
                found = _polish_eigenvalues(trimmed, found)
        roots[rows, :n_roots] = found
        valid[rows, :n_roots] = True
    return roots, valid, lowest.astype(np.int64)
