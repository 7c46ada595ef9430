"""exact_error next to the origin: the direct Laurent form where the root form loses digits.

The root form of :func:`quaderr.model.error.exact_error` takes ``Arg`` of a product of factors
``1 - rho_j e^{-i theta}`` (numpy path) or of the two Horner sums ``A(w) B(v)`` of their
expansion (compiled path).  Its rounding is relative to the factors: next to a root on the
unit circle (the curve next to the origin) the near factor ``f`` is small and its absolute
rounding of a few ``EPS`` turns the angle by ``EPS / |f|``, while the float64 signals carry
rounding ``~ EPS sum|gamma_k|`` and turn ``atan2`` by ``EPS sum|gamma_k| / |z|``.  With large
high-order coefficients ``|z| = |C| |A| |B|`` is much larger than ``|f|`` (``|C|`` and the other
factors grow with the order), so the root form can be 10x worse than atan2 of the signals
there (issue 7; a K = 15 curve 5.5e-8 from the origin: 5.9e-6 deg against 6.1e-7 deg).

Where that can happen this module evaluates ``w = z e^{-i theta}`` directly, from the Laurent
coefficients, by two Horner sums (:func:`direct_error`), and keeps the root form elsewhere.

Bounds (``EPS = 2^-52``, ``|w| = |v| = 1``; docs/theory.md 6.10):

* direct form: Horner of degree ``d`` on the unit circle rounds by at most ``~2 d EPS sum|c|``
  and the rounding of ``cos, sin`` (``<= 1.2 EPS``) moves ``u^k`` by ``<= 1.5 |k| EPS``, so
  ``|dw| <= EPS kappa_D``, ``kappa_D = sum_k (3 |k| + 4) |gamma_k|`` (the ``4`` for the
  coefficients' own rounding and the sum), and ``|d eps| <= EPS kappa_D / |z|``: the scale
  ``S = sum|gamma_k|`` the float64 signals carry, times a factor that grows with the order as
  the signals' own does (their ``sin(k theta + phi)`` rounds ``k theta`` by ``|k theta| EPS``).
* compiled root form: the same Horner bound for ``A`` and ``B`` (coefficients expanded in
  long double in a spread order of the roots, so each is within an ulp; the expansion's
  rounding ``E_A``, ``E_B``, a first-order bound from :func:`long_expand`, is added),
  ``|dA| |B| + |dB| |A| <= EPS kappa_R + E_A sum|b| + E_B sum|a|`` with
  ``kappa_R = 4 (deg A + deg B + 1) sum|a| sum|b|`` (``|A| <= sum|a|``, ``|B| <= sum|b|``), so
  ``|d eps| <=`` that over ``|AB|``; ``|z| = |C| |AB|`` with ``|C| = |gamma_D| prod_{|r|>1} |r|``.
* numpy root form: each factor ``1 - rho e^{-i theta}`` (``|rho| <= 1``) rounds by
  ``<= 4 EPS``, so ``|d eps| <= 4 EPS sum_j 1 / |f_j|``, bounded at each sample by
  ``4 EPS (n_c / min |f_j| + far)``: the minimum over the ``n_c`` candidate roots (within
  ``8 n EPS / ROOT_FLOOR`` of the circle), ``far = sum 1 / (1 - |rho_j|)`` over the others.

A row needs the guard only if its root form can exceed :data:`ROOT_FLOOR` somewhere:
``|AB| >= prod_j (1 - |rho_j|)`` on the whole circle, so rows with
``prod_j (1 - |rho_j|) >= EPS kappa_R / ROOT_FLOOR`` (every row whose curve keeps away from the
origin, e.g. the benchmarks') are left alone, and pay nothing.  In a guarded row the direct form
replaces the root form at the samples whose root-form bound exceeds ``ROOT_FLOOR``.  The result
is within ``max(ROOT_FLOOR, EPS kappa_D / |z|)`` at every sample by these bounds: the direct
form rounds like the float64 signals do (the same coefficients, one Horner sum), so it is as
accurate as atan2 of the signals; measured on curves 1e-3 .. 1e-12 from the origin with
harmonics up to order 15, within ``2.3 EPS S / |z|`` where atan2 reaches ``5.9 EPS S / |z|``
(``S = sum|gamma_k|``; tests/test_near_origin_pointwise.py).  The promise (README) is
``max(1e-9 deg, 1e-13 deg S / |z|)``, ``1e-13 deg = 7.9 EPS``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "EPS", "ROOT_FLOOR", "Guard", "direct_error", "guard", "long_expand", "maybe_guarded",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

EPS = float(np.finfo(np.float64).eps)
#: Largest rounding bound of the root form kept without the guard: half the pointwise floor
#: of 1e-9 deg that exact_error promises (README), in radians.
ROOT_FLOOR = float(np.radians(1e-9) / 2)


@dataclass(frozen=True)
class Guard:
    """Per-row data of the near-origin guard (rows of the flattened batch x theta).

    Attributes
    ----------
    rows : int ndarray
        The guarded rows (empty: nothing to do).
    threshold : ndarray, shape ``(rows,)``
        ``EPS kappa_R / ROOT_FLOOR`` in units of ``|AB| = |z| / |C|`` (0 where unguarded): the
        compiled kernel flags the samples with ``|AB| < threshold``.
    gamma : complex ndarray, shape ``(rows, 2K + 1)``
        The Laurent coefficients per row.
    candidate : bool ndarray, shape ``(rows, slots)``
        The roots whose factor can be small enough to matter (numpy path): the others, with
        ``4 EPS / (1 - |rho_j|) <= ROOT_FLOOR / (2 n)``, enter its bound as ``far``.
    far : ndarray, shape ``(rows,)``
        ``sum_j 1 / (1 - |rho_j|)`` over the other roots (``|f_j| >= 1 - |rho_j|``).
    """

    rows: IntArray
    threshold: FloatArray
    gamma: ComplexArray
    candidate: NDArray[np.bool_]
    far: FloatArray


def long_expand(first: ComplexArray, roots: list[ComplexArray],
                degree: int) -> tuple[ComplexArray, FloatArray]:
    """``first * prod_j (1 - x_j w)`` per row, ascending (complex128), and its rounding bound.

    The float64 expansion rounds the coefficients by up to ``~n EPS |first| prod_j (1 + |x_j|)``
    in all, which for many roots near the unit circle is up to ``2^n`` times the size of the
    result's coefficients (measured: 4e-12 rad of error at |z| = 0.5 for a K = 15 curve).
    Rows where that growth exceeds twice the coefficient sum (the expansion's rounding then
    exceeds the Horner bound ``2 d EPS sum|a|`` of their evaluation) are expanded again in long
    double (64-bit mantissa on x86, float64 where the platform has none).  That leaves
    ``2^-11`` of the growth; and as the partial products' coefficients, not the final ones,
    set the rounding, the roots are multiplied in an order that keeps those small: sorted by
    angle, then taken in bit-reversed order, so each partial product has its roots spread
    round the circle (K = 48: 6e-9 absolute on a coefficient sum of 1.8 in the order given,
    5e-17 so).  Those rows carry a bound of their rounding, to first order: the multiply and
    subtract of step ``j`` round by ``4 u (||c^(j)||_1 + |x_j| ||c^(j-1)||_1)`` (unit roundoff
    ``u``; complex operations), which the remaining factors multiply by at most
    ``||prod_{i > j} (1 - x_i w)||_1`` (their expansion's coefficient sum, computed beside it),
    returned summed per row (the other rows: 0, their rounding is within the Horner bound).
    It bounds ``|dA|`` on ``|w| = 1``.
    """
    rows = first.shape[0]
    low = np.zeros((rows, degree + 1), dtype=np.complex128)
    low[:, 0] = first
    for x in roots:
        low[:, 1:] -= x[:, None] * low[:, :-1].copy()
    bound = np.zeros(rows)
    if not roots:
        return low, bound
    if rows == 1:  # one distortion: Python floats (the per-call cost of numpy ufuncs)
        growth = abs(complex(first[0]))
        for x in roots:
            growth *= 1.0 + abs(complex(x[0]))
        redo = np.flatnonzero([growth > 2.0 * float(np.abs(low).sum())])
    else:
        growth_rows = np.abs(first) * np.prod(1.0 + np.abs(np.stack(roots, axis=-1)), axis=-1)
        redo = np.flatnonzero(growth_rows > 2.0 * np.sum(np.abs(low), axis=-1))
    if redo.size:
        unit = float(np.finfo(np.longdouble).eps) / 2
        stacked = np.stack(roots, axis=-1)[redo]
        # roots by angle, taken in bit-reversed order: each partial product has its roots
        # spread round the circle, which keeps its coefficients (and their rounding) small
        by_angle = np.argsort(np.angle(stacked), axis=-1)
        factors = np.take_along_axis(stacked, by_angle[:, _spread(stacked.shape[-1])],
                                     axis=-1).astype(np.clongdouble)
        count = factors.shape[-1]
        # ||prod_{i >= j} (1 - x_i w)||_1 (coefficient sums): what a rounding at step j is
        # multiplied by on its way to the result
        tail = np.zeros((redo.size, count + 1), dtype=np.clongdouble)
        tail[:, 0] = 1.0
        after = np.ones((redo.size, count + 1))
        for j in range(count - 1, -1, -1):
            tail[:, 1:] -= factors[:, j, None] * tail[:, :-1].copy()
            after[:, j] = np.sum(np.abs(tail), axis=-1)
        wide = np.zeros((redo.size, degree + 1), dtype=np.clongdouble)
        wide[:, 0] = first[redo]
        for j in range(count):
            factor = factors[:, j]
            before = wide[:, :-1].copy()
            wide[:, 1:] -= factor[:, None] * before
            local = np.sum(np.abs(wide), axis=-1) + np.abs(factor) * np.sum(np.abs(before), -1)
            bound[redo] += 4.0 * unit * local.astype(np.float64) * after[:, j + 1]
        low[redo] = wide.astype(np.complex128)
    return low, bound


@functools.lru_cache(maxsize=64)
def _spread(n: int) -> list[int]:
    """``0 .. n-1`` in the order of their bit-reversed values (van der Corput)."""
    bits = max(n - 1, 1).bit_length()
    return sorted(range(n), key=lambda i: int(format(i, f"0{bits}b")[::-1], 2))


def guard(
    gamma: ComplexArray,
    rho_abs: FloatArray,
    sum_a: FloatArray,
    sum_b: FloatArray,
    degree: FloatArray,
    dominant: FloatArray | None = None,
    expansion: FloatArray | float = 0.0,
) -> Guard:
    """The guard of each row (see the module docstring).

    ``rho_abs`` ``(rows, slots)`` holds ``|rho_j|`` of the used roots (0 where unused),
    ``sum_a``, ``sum_b`` the
    coefficient sums of ``A`` and ``B`` and ``degree`` ``deg A + deg B`` per row.  A row is
    guarded where either root form may exceed :data:`ROOT_FLOOR` somewhere on the circle
    (compiled: ``prod (1 - |rho|) < threshold``; numpy: ``4 EPS sum_j 1 / (1 - |rho_j|) >
    ROOT_FLOOR``).  ``dominant`` (optional, per row) is a second lower bound of ``|AB|`` on
    the circle: ``max(0, 2 max_k |a_k| - sum|a|) max(0, 2 max_k |b_k| - sum|b|)`` (one
    coefficient larger than all the others together cannot be cancelled on ``|w| = 1``), far
    sharper than ``prod (1 - |rho_j|)`` for roots spread evenly round a circle.
    ``expansion`` (per row) is the rounding of the expansion of ``A`` and ``B`` beyond an ulp
    of their coefficients, ``E_A sum|b| + E_B sum|a|`` (:func:`long_expand`), added to
    ``EPS kappa_R`` (``|dA| |B| + |dB| |A|`` on the circle).
    """
    kappa_r = 4.0 * (degree + 1) * sum_a * sum_b
    threshold = (EPS * kappa_r + expansion) / ROOT_FLOOR
    gap = np.clip(1.0 - rho_abs, 0.0, None)
    lowest = np.prod(gap, axis=-1)  # |AB| >= this on the whole circle
    if dominant is not None:
        lowest = np.maximum(lowest, dominant)
    with np.errstate(divide="ignore"):
        factor_bound = 4.0 * EPS * np.sum(np.where(rho_abs > 0, 1.0 / gap, 0.0), axis=-1)
    needed = (lowest < threshold) | (factor_bound > ROOT_FLOOR)
    rows = np.flatnonzero(needed)
    slots = max(rho_abs.shape[-1], 1)
    candidate = (rho_abs > 0) & (4.0 * EPS * 2 * slots >= ROOT_FLOOR * gap)
    with np.errstate(divide="ignore"):
        far = np.sum(np.where((rho_abs > 0) & ~candidate, 1.0 / gap, 0.0), axis=-1)
    return Guard(rows=rows, threshold=np.where(needed, threshold, 0.0), gamma=gamma,
                 candidate=candidate, far=far)


def maybe_guarded(rho_abs: FloatArray, degree: FloatArray) -> NDArray[np.bool_]:
    """Rows that :func:`guard` may guard: a superset, from cheap bounds (a per-call prefilter).

    ``sum|a| sum|b| <= prod_j (1 + |rho_j|)`` and ``sum_j 1 / (1 - |rho_j|) <= n / min_j (1 -
    |rho_j|)``; unused slots (``|rho| = 0``) count 1 in both products and ``n`` is the number of
    slots.  The rows it excludes need no expansion of ``A`` and ``B`` at all.
    """
    if rho_abs.shape[0] == 1:  # one distortion: Python floats (the per-call cost of numpy ufuncs)
        sizes = rho_abs[0].tolist()
        low, grow, least = 1.0, 1.0, 1.0
        for size in sizes:
            low *= 1.0 - size
            grow *= 1.0 + size
            least = min(least, 1.0 - size)
        scale = 4.0 * EPS / ROOT_FLOOR
        return np.array([low < scale * (float(degree[0]) + 1) * grow
                         or least < scale * len(sizes)])
    gap = 1.0 - rho_abs
    lowest = gap.prod(axis=-1)
    bound = (4.0 * EPS / ROOT_FLOOR) * (degree + 1) * (1.0 + rho_abs).prod(axis=-1)
    near = gap.min(axis=-1, initial=1.0) < (4.0 * EPS / ROOT_FLOOR) * rho_abs.shape[-1]
    return np.asarray((lowest < bound) | near)


def direct_error(gamma: ComplexArray, theta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``eps = Arg w`` and ``|w|`` from the Laurent coefficients, per sample (1-D arrays).

    ``gamma`` has shape ``(n, 2K + 1)`` (one row of coefficients per sample, ``gamma[:, j]`` is
    ``gamma_{j-K}``) or ``(2K + 1,)``; ``theta`` shape ``(n,)``.

    Notes
    -----
    ``w = z e^{-i theta} = sum_{k=1}^{K} gamma_k v^{k-1} + w_- sum_{k=-K}^{0} gamma_k w_-^{-k}``
    with ``v = e^{i theta}``, ``w_- = conj(v)``: two Horner sums on the unit circle, the
    ``-pi`` of a ``-0`` imaginary part mapped to ``+pi``.  Its rounding bound is
    ``EPS kappa_D`` (module docstring).
    """
    coef = np.atleast_2d(gamma)
    order = (coef.shape[-1] - 1) // 2
    v = np.cos(theta) + 1j * np.sin(theta)
    w_minus = np.conj(v)
    top = coef[:, order + order] * np.ones_like(v)
    for k in range(order - 1, 0, -1):
        top = top * v + coef[:, order + k]
    low = coef[:, 0] * np.ones_like(v)
    for k in range(-order + 1, 1):
        low = low * w_minus + coef[:, order + k]
    value = top + low * w_minus
    angle = np.arctan2(value.imag + 0.0, value.real)
    angle[angle <= -np.pi] += 2.0 * np.pi
    return angle, np.abs(value)
