"""The compiled exact_error kernels with the near-origin guard (one kernel per degree pair).

* The guard flags and never changes a value: in a guarded call, the unguarded rows and the
  unflagged samples of the guarded rows are bit for bit those of the plain call, and the
  flagged samples are exactly those with ``|A|^2 |B|^2 < limit2[r]`` (up to the rounding of
  that product), their flat indices returned in order.
* exact_error on batches that mix guarded rows (curves 1e-4 .. 1e-11 from the origin) with
  ordinary ones, in one compiled pass, against the 30-digit oracle within the promise
  ``max(1e-9 deg, 1e-13 deg S / |z|)`` (README, docs/theory.md 6.10); orders 3 (an unrolled
  kernel) and 12 (the blocked one).
* High orders, K = 48 and 64 (96 and 128 roots), pointwise against the oracle: the long-double
  expansion of the compiled root form rounded there far beyond an ulp of its coefficients
  (K = 48: 6e-9 on a coefficient sum of 1.8; the result was 100x the promise on an ordinary
  curve, 2e5x at 1e-10 from the origin).  :func:`quaderr.model._direct.long_expand` now
  multiplies the roots in a spread order (5e-17 there) and returns a bound of its rounding,
  checked here against 60-digit arithmetic, which the guard adds.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from quaderr import Distortion, exact_error, wrap
from quaderr.model._kernels import available, use_kernels
from test_near_origin_pointwise import FLOOR, PROMISE, _truth

pytestmark = pytest.mark.skipif(not available(), reason="numba is not installed")


def _parts(low: np.ndarray) -> np.ndarray:
    """(rows, degree + 1, 2) real and imaginary parts, highest degree first."""
    high = low[:, ::-1]
    return np.ascontiguousarray(np.stack([high.real, high.imag], axis=-1))


def _poly(rng: np.random.Generator, rows: int, degree: int, first: np.ndarray) -> np.ndarray:
    """``first prod (1 - x_j w)``, lowest degree first; one root 1e-6 inside the unit circle."""
    coef = np.zeros((rows, degree + 1), dtype=complex)
    coef[:, 0] = first
    for j in range(degree):
        size = 1 - 1e-6 if j == 0 else 0.9 * rng.uniform(0, 1, rows)
        root = size * np.exp(2j * np.pi * rng.uniform(0, 1, rows))
        coef[:, 1:] -= root[:, None] * coef[:, :-1].copy()
    return coef


@pytest.mark.parametrize("pair", [(2, 0), (4, 2), (8, 8), (3, 0), (10, 8), (16, 14)])
def test_guard_flags_without_changing_a_value(pair: tuple[int, int]) -> None:
    from quaderr.model import _numba_kernels as nk

    rng = np.random.default_rng(sum(pair))
    deg_a, deg_b = pair
    rows, n = 4, 1300  # more than two blocks of 512, and a remainder
    theta = rng.uniform(-4, 4, (rows, n))
    a_low = _poly(rng, rows, deg_a, np.exp(1j * rng.uniform(-3, 3, rows)))
    b_low = _poly(rng, rows, deg_b, np.ones(rows)) if deg_b else np.ones((rows, 1), complex)
    a, b = _parts(a_low), _parts(b_low)
    w = np.exp(-1j * theta)
    polyval = np.polynomial.polynomial.polyval
    size2 = np.array([np.abs(polyval(w[r], a_low[r]) * polyval(np.conj(w[r]), b_low[r])) ** 2
                      for r in range(rows)])
    limit2 = np.array([0.0, np.quantile(size2[1], 0.03), 0.0, np.quantile(size2[3], 0.2)])
    plain = np.empty((rows, n))
    assert nk.exact_error_rows(theta, a, b, plain) == 0
    guarded = np.empty((rows, n))
    bad, index = nk.exact_guarded_rows(theta, a, b, limit2, guarded)
    assert bad == 0
    flagged = np.zeros(rows * n, dtype=bool)
    flagged[index] = True
    flagged = flagged.reshape(rows, n)
    assert np.all(np.diff(index) > 0)
    assert np.array_equal(np.isnan(guarded), flagged)
    assert np.array_equal(guarded[~flagged].view(np.int64), plain[~flagged].view(np.int64))
    assert not flagged[[0, 2]].any()
    clear = np.abs(size2 / np.where(limit2 > 0, limit2, 1.0)[:, None] - 1) > 1e-9
    assert np.array_equal(flagged[clear], (size2 < limit2[:, None])[clear])
    assert 0.01 < flagged[1].mean() < 0.05
    assert 0.15 < flagged[3].mean() < 0.25


def _curve(rng: np.random.Generator, order: int, dist: float) -> tuple[Distortion, float]:
    """A distortion of the given order whose curve passes ``dist`` from the origin (or, for
    ``dist = 0``, an ordinary one: offsets 1e-2), and the angle where it does."""
    harmonics = {k: (float(10 ** rng.uniform(-3, -0.5)), float(rng.uniform(-np.pi, np.pi)))
                 for k in range(2, order + 1) if k == order or rng.random() < 0.5}
    shape = {"cos_amplitude": float(rng.uniform(0.8, 1.2)),
             "sin_amplitude": float(rng.uniform(0.8, 1.2)),
             "sin_phase": float(rng.normal(0, 0.1)), "sin_harmonics": harmonics,
             "cos_harmonics": {order: (float(rng.uniform(0.3, 1.0)), 0.4)}}
    t0 = float(rng.uniform(-np.pi, np.pi))
    if dist == 0.0:
        return Distortion(cos_offset=0.01, sin_offset=-0.01, **shape), t0  # type: ignore[arg-type]
    s0, c0 = Distortion(**shape).signals(np.array([t0]))  # type: ignore[arg-type]
    phi = rng.uniform(-np.pi, np.pi)
    return Distortion(cos_offset=float(dist * np.cos(phi) - c0[0]),  # type: ignore[arg-type]
                      sin_offset=float(dist * np.sin(phi) - s0[0]), **shape), t0


def _stack(members: list[Distortion]) -> Distortion:
    """One batch of the members (harmonics absent from a member get amplitude 0)."""
    fields = {k: np.array([getattr(m, k) for m in members])
              for k in ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                        "sin_phase")}
    sides = {}
    for side in ("sin_harmonics", "cos_harmonics"):
        orders = sorted({k for m in members for k in getattr(m, side)})
        sides[side] = {k: tuple(np.array([getattr(m, side).get(k, (0.0, 0.0))[i]
                                          for m in members]) for i in (0, 1))
                       for k in orders}
    return Distortion(**fields, **sides)  # type: ignore[arg-type]


@pytest.mark.parametrize("order", [3, 12])
def test_mixed_batch_is_within_the_promise(order: int) -> None:
    rng = np.random.default_rng(order)
    dists = [1e-4, 0.0, 1e-7, 1e-11, 0.0, 1e-9]
    pairs = [_curve(rng, order, dist) for dist in dists]
    batch = _stack([m for m, _ in pairs])
    steps = np.array([-3, -1, -0.1, 0, 0.1, 1, 3])
    theta = np.stack([np.concatenate([t0 + steps * max(dist, 1e-12), rng.uniform(-4, 4, 9)])
                      for (_, t0), dist in zip(pairs, dists, strict=True)])
    with use_kernels("numba"):
        got = exact_error(theta, batch)
    for r, (member, _) in enumerate(pairs):
        truth = _truth(member, theta[r])
        sin, cos = member.signals(theta[r])
        scale = float(np.sum(np.abs(member.laurent_coefficients())))
        bound = np.maximum(FLOOR, PROMISE * scale / np.hypot(sin, cos))
        assert np.all(np.abs(wrap(got[r] - truth)) <= bound), (order, dists[r])


@pytest.mark.parametrize(("order", "dist"), [(48, 0.0), (48, 1e-10), (64, 0.0), (64, 1e-10)])
def test_high_orders_are_within_the_promise(order: int, dist: float) -> None:
    rng = np.random.default_rng(order + (0 if dist == 0 else 10))
    member, t0 = _curve(rng, order, dist)
    steps = np.array([-3, -1, -0.1, 0, 0.1, 1, 3])
    theta = np.concatenate([t0 + steps * max(dist, 1e-12), rng.uniform(-4, 4, 20)])
    truth = _truth(member, theta)
    sin, cos = member.signals(theta)
    scale = float(np.sum(np.abs(member.laurent_coefficients())))
    bound = np.maximum(FLOOR, PROMISE * scale / np.hypot(sin, cos))
    for mode in ("numba", "numpy"):
        with use_kernels(mode):  # type: ignore[arg-type]
            got = exact_error(theta, member)
        assert np.all(np.abs(wrap(got - truth)) <= bound), mode


@pytest.mark.parametrize("count", [30, 96, 128])
def test_long_expand_bound_covers_its_rounding(count: int) -> None:
    """Roots 0.9 .. 1 in modulus spread round the circle (the growth ``prod (1 + |x|)`` is
    ``~2^n``, the product's coefficients of order 1): the returned bound is at least the
    rounding of each row, measured against the expansion in 60-digit arithmetic."""
    from quaderr.model._direct import long_expand

    rng = np.random.default_rng(count)
    rows = 3
    roots = [rng.uniform(0.9, 1.0, rows) * np.exp(2j * np.pi * rng.uniform(0, 1, rows))
             for _ in range(count)]
    first = np.exp(1j * rng.uniform(-3, 3, rows))
    low, bound = long_expand(first, roots, count)
    with mp.workdps(60):
        for r in range(rows):
            coef = [mp.mpc(complex(first[r]))] + [mp.mpc(0)] * count
            for x in roots:
                value = mp.mpc(complex(x[r]))
                for k in range(count, 0, -1):
                    coef[k] -= value * coef[k - 1]
            error = float(mp.fsum(abs(complex(low[r, k]) - coef[k]) for k in range(count + 1)))
            ulp = float(np.finfo(np.float64).eps) * float(np.abs(low[r]).sum())
            assert error <= bound[r] + ulp, (r, error, bound[r])
