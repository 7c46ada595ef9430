"""The stationary points of the error: the zeros of ``Im(conj(w) w')`` and what float64 leaves open.

``d eps / d theta = Im(conj(w) w') / |w|^2``: the extremes of the error are taken at the real
zeros of ``f = Im(conj(w) w')`` (certified isolation, :mod:`quaderr.model._isolation`), whose
coefficients carry the rounding of their own computation (:func:`_stationary_rounding`), and,
where float64 cannot decide them, at samples across the undecided windows
(:func:`_undecided_stationary`; docs/theory.md 6.2, 6.6b).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from quaderr.model._isolation import TrigZeros, trig_zeros
from quaderr.model._trig import EPS, error_bound, horner
from quaderr.model.distortion import Distortion
from quaderr.model.theory import _eval_laurent

__all__ = ["WINDOW_MAX", "WINDOW_SAMPLES", "stationary_points"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Steps across each undecided window of stationary points (:func:`_undecided_stationary`) at
#: the start, and at most after halving: ``eps`` at their left ends become peak candidates and
#: bound it on each step.  The cap keeps a window next to the origin (where ``|w|`` is within a
#: few rounding bounds, so no step is fine enough) to a few ms; the warning then states the
#: bound that is left.
WINDOW_SAMPLES = 32
WINDOW_MAX = 4096


def stationary_points(d: Distortion) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Angles where ``d eps / d theta = 0``, shape ``(*batch, 4K)``, ``nan``-padded, and a mask.

    Notes
    -----
    ``d eps/d theta = Im(conj(w) w') / |w|^2`` with ``w = z e^{-i theta}``, so the stationary
    points are the real zeros of the trigonometric polynomial ``Im(conj(w) w')`` of degree
    ``2K``.  All of them are found by certified isolation of the ``4K`` roots of its half-angle
    polynomial (docs/theory.md 6.2), certified for every ``f`` within the rounding of its
    coefficients (:func:`_stationary_rounding`): no grid, no acceptance threshold.
    """
    shape = d.batch_shape
    f = _stationary_polynomial(d)
    zeros = trig_zeros(f, _stationary_rounding(d))
    theta = zeros.angle
    return theta.reshape(*shape, -1), np.isfinite(theta).reshape(*shape, -1)


def _stationary_polynomial(d: Distortion) -> ComplexArray:
    """Laurent coefficients (powers ``-2K .. 2K``, flat batch) of ``Im(conj(w) w')``."""
    flat = d.laurent_coefficients().reshape(-1, 2 * d.max_order + 1)
    width = flat.shape[-1]
    order = (width - 1) // 2
    powers = np.arange(-(order + 1), order).astype(np.float64)
    dw = 1j * powers * flat
    prod = np.zeros((flat.shape[0], 2 * width - 1), dtype=np.complex128)
    for i in range(width):
        start = width - 1 - i
        prod[:, start : start + width] += np.conj(flat[:, i, None]) * dw
    return np.asarray((prod - np.conj(prod[:, ::-1])) / 2j, dtype=np.complex128)


def _stationary_rounding(d: Distortion) -> FloatArray:
    """Bound on the rounding of :func:`_stationary_polynomial`'s coefficients, same shape.

    ``f_q = (P_q - conj P_{-q}) / 2i`` with ``P_q = sum conj(gamma_i) (i k_j gamma_j)`` over the
    pairs of powers with ``k_j - k_i = q``: ``i k_j gamma_j`` is off by ``EPS |k_j gamma_j|``,
    each complex product by ``sqrt(5) EPS`` of its size (Brent, Percival & Zimmermann 2007),
    the ``n`` additions of a slot (``n = 2K + 1``) by ``n EPS`` of the sum of the sizes, the
    difference and the division by ``2i`` by ``4 EPS``: ``(n + 8) EPS (S_q + S_{-q}) / 2`` with
    ``S_q = sum |gamma_i| |k_j gamma_j|`` (the sizes' own rounding is of second order).  Where
    the curve's error is nearly constant (``Im(conj w w')`` far below ``|w| |w'|``, a curve
    almost on a ray from the origin) this is most of ``f`` and the stationary points rest on it.
    The rounding measured in exact arithmetic is 2 % .. 5 % of this bound (orders 1 .. 15,
    near-ray curves; tests/test_stat7c_stationary.py).
    """
    flat = d.laurent_coefficients().reshape(-1, 2 * d.max_order + 1)
    width = flat.shape[-1]
    order = (width - 1) // 2
    size = np.abs(flat)
    slope = np.abs(np.arange(-(order + 1), order, dtype=np.float64)) * size
    total = np.zeros((flat.shape[0], 2 * width - 1))
    for i in range(width):
        start = width - 1 - i
        total[:, start : start + width] += size[:, i, None] * slope
    return np.asarray((width + 8) * EPS * (total + total[:, ::-1]) / 2, dtype=np.float64)


def _undecided_stationary(
    gamma: ComplexArray, f: ComplexArray, zeros: TrigZeros, f_error: FloatArray, *, tol: float
) -> tuple[FloatArray, FloatArray]:
    """Sample angles across every undecided window of stationary points, and their reach.

    Returns ``theta`` and ``reach``, shape ``(B, S)`` (``nan`` and 0 where unused): ``eps`` at
    the samples are real values of the error (peak candidates), and on ``[x_i, x_{i+1}]`` it
    stays within ``reach_i`` of ``eps(x_i)``.  A window of width ``W`` about its recorded angle
    ``a`` is covered from ``a - W`` to ``a + W`` by ``WINDOW_SAMPLES`` steps, each halved while
    its reach exceeds ``tol / 4`` (``tol`` is ``metrics.PEAK_TOL``; at most ``WINDOW_MAX``
    steps per window): next to the origin, where ``|w|`` is small, the steps grow fine.

    On a step of width ``h``, ``|eps'| = |f| / |w|^2`` with ``|f| <= |f(x_i)| + sigma +
    (|f'(x_i)| + sigma_1) h + F2 h^2 / 2`` (``F2 = sum p^2 (|f_p| + e_p)``; ``sigma``, ``sigma_1``
    the rounding of ``f`` and ``f'``, of the evaluation and of the coefficients ``e_p =
    f_error``) and ``|w| >= |w(x_i)| - sigma_w - (|w'(x_i)| + sigma_w') h - W2 h^2 / 2`` (``W2 =
    sum k^2 |gamma_k|``, ``sigma_w' = 4 n EPS sum |k| |gamma_k|``): the reach is ``h`` times
    their ratio.  The rounding ``2 sigma_w / |w(x_i)|`` of ``eps(x_i)`` itself is not in it:
    the samples are candidates like the others, and ``warn_near_origin`` states that
    (docs/theory.md 6.6a).  Where ``|f(x_i)|`` dominates, the reach is nearly the move itself
    (up to 0.66 of it measured at 40 digits on near-cusp windows; tests/test_stat7c_stationary.py).
    """
    at = zeros.undecided_angle
    has = np.isfinite(at)
    batch = f.shape[0]
    if not np.any(has):
        return np.full((batch, 0), np.nan), np.zeros((batch, 0))
    half = (f.shape[-1] - 1) // 2
    order = (gamma.shape[-1] - 1) // 2
    p1 = np.abs(np.arange(-half, half + 1, dtype=np.float64))
    k1 = np.abs(np.arange(-(order + 1), order, dtype=np.float64))
    pieces: list[list[tuple[FloatArray, FloatArray]]] = [[] for _ in range(batch)]
    for row, slot in zip(*np.nonzero(has), strict=True):
        fr, gr, er = f[row : row + 1], gamma[row : row + 1], f_error[row : row + 1]
        sig = float(error_bound(fr)[0] + np.sum(er))
        sig1 = float(error_bound(fr, 1)[0] + np.sum(er * p1))
        f2 = float(np.sum((np.abs(fr) + er) * p1**2))
        w2 = float(np.sum(np.abs(gr) * k1**2))
        sigma_w = float(error_bound(gr)[0])
        sigma_w1 = float(4.0 * gr.shape[-1] * EPS * np.sum(np.abs(gr) * k1))
        dgr = 1j * np.arange(-(order + 1), order) * gr
        width = float(zeros.undecided_width[row, slot])
        edges = float(at[row, slot]) + width * np.linspace(-1.0, 1.0, WINDOW_SAMPLES + 1)
        while True:
            x, h = edges[:-1], np.diff(edges)
            f_at = np.abs(horner(fr, -half, x[None]))[0] + sig
            f1_at = np.abs(horner(fr, -half, x[None], 1))[0] + sig1
            w_at = np.abs(_eval_laurent(gr, -(order + 1), x[None]))[0]
            w1_at = np.abs(_eval_laurent(dgr, -(order + 1), x[None]))[0] + sigma_w1
            w_low = w_at - sigma_w - h * w1_at - h * h * w2 / 2
            with np.errstate(divide="ignore", invalid="ignore"):
                reach = np.where(
                    w_low > 0, h * (f_at + f1_at * h + f2 * h * h / 2) / w_low**2, np.inf
                )
            split = reach > tol / 4
            if not np.any(split) or x.size + np.count_nonzero(split) > WINDOW_MAX:
                break
            edges = np.sort(np.concatenate([edges, x[split] + h[split] / 2]))
        pieces[row].append((x, reach))
    size = max(sum(p[0].size for p in rows) for rows in pieces)
    theta = np.full((batch, size), np.nan)
    out = np.zeros((batch, size))
    for row, rows in enumerate(pieces):
        if rows:
            xs = np.concatenate([p[0] for p in rows])
            theta[row, : xs.size] = xs
            out[row, : xs.size] = np.concatenate([p[1] for p in rows])
    return theta, out
