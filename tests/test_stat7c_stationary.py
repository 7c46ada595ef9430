"""The two bounds of model/_stationary.py checked against exact arithmetic (issue 7).

* :func:`_stationary_rounding` states how far the float64 coefficients of ``f = Im(conj(w) w')``
  (:func:`_stationary_polynomial`) may be from the same coefficients computed exactly from the
  same float64 Laurent coefficients; the certified isolation of the stationary points
  (``_isolation.trig_zeros``) is only as good as that claim.  Here the rounding that actually
  occurs is measured with :class:`fractions.Fraction` (exact) on an adversarial population:
  harmonic orders 1..15 with amplitudes 1e-15..1e-1 beside ones of order 1, and curves almost
  on a ray from the origin (``Im(conj w w')`` far below ``|w| |w'|``, where the rounding is
  most of ``f``).
* :func:`_undecided_stationary` states that on each step ``[x_i, x_{i+1}]`` across an
  undecided window of stationary points ``eps`` stays within ``reach_i`` of ``eps(x_i)``: the
  peak warning's bound is built from it.  Here the move is measured with mpmath (40 digits,
  ``w`` from the same float64 coefficients) at points inside the steps, on near-cusp curves
  whose stationary points float64 cannot decide (tests/test_stationary_edges.py::_ray).
"""

from __future__ import annotations

from fractions import Fraction

import mpmath as mp
import numpy as np
import pytest

from quaderr import Distortion
from quaderr.model._isolation import trig_zeros
from quaderr.model._stationary import (
    _stationary_polynomial,
    _stationary_rounding,
    _undecided_stationary,
)
from quaderr.model.metrics import PEAK_TOL
from test_stationary_edges import _ray

ExactComplex = tuple[Fraction, Fraction]


def _exact_stationary(gamma: np.ndarray) -> list[ExactComplex]:
    """The coefficients of ``Im(conj(w) w')`` (powers ``-2K .. 2K``) in exact rationals.

    ``gamma`` holds the float64 Laurent coefficients of ``w`` (powers ``-(K+1) .. K-1``), taken
    exactly: ``P = sum_i conj(gamma_i) (i p_j gamma_j)`` slotted by ``p_j - p_i``, then
    ``f_q = (P_q - conj P_{-q}) / 2i``.
    """
    width = gamma.size
    order = (width - 1) // 2
    g = [(Fraction(float(c.real)), Fraction(float(c.imag))) for c in gamma]
    powers = range(-(order + 1), order)
    dw = [(-p * gi, p * gr) for p, (gr, gi) in zip(powers, g, strict=True)]  # i p gamma
    prod = [(Fraction(0), Fraction(0)) for _ in range(2 * width - 1)]
    for i, (ar, ai) in enumerate(g):
        ai = -ai  # conj(gamma_i)
        for j, (br, bi) in enumerate(dw):
            pr, pi = prod[width - 1 - i + j]
            prod[width - 1 - i + j] = (pr + ar * br - ai * bi, pi + ar * bi + ai * br)
    n = len(prod)
    out = []
    for q in range(n):
        (ar, ai), (br, bi) = prod[q], prod[n - 1 - q]
        out.append(((ai + bi) / 2, -(ar - br) / 2))  # (P_q - conj P_-q) / 2i
    return out


def _population() -> list[Distortion]:
    rng = np.random.default_rng(20261215)
    cases = []
    for order in (1, 2, 3, 5, 8, 15):
        for _ in range(3):
            harmonics = [
                {k: (10 ** rng.uniform(-15, -1), rng.uniform(-np.pi, np.pi))
                 for k in range(2, order + 1)} for _ in range(2)]
            cases.append(Distortion(
                cos_offset=0.1 * rng.normal(), sin_offset=0.1 * rng.normal(),
                cos_amplitude=1 + 0.1 * rng.normal(), sin_amplitude=1 + 0.1 * rng.normal(),
                cos_phase=0.1 * rng.normal(), sin_phase=0.1 * rng.normal(),
                cos_harmonics=harmonics[0], sin_harmonics=harmonics[1]))
    cases += [_ray(1.5e-6, 1e-11), _ray(1e-6, 3e-11, True), _ray(1e-9, 1e-12),
              _ray(1e-3, 1e-14, True)]
    return cases


def test_stationary_rounding_covers_the_rounding_that_occurs() -> None:
    """``|f_float64 - f_exact| <= _stationary_rounding`` for every coefficient.

    The bound is a worst case (``(n + 8) EPS`` of the summed sizes); the rounding measured here
    reaches 2 % .. 5 % of it on every member, so a bound 100x smaller is exceeded on each.
    """
    worst = 0.0
    for d in _population():
        gamma = d.laurent_coefficients().reshape(-1)
        f = _stationary_polynomial(d)[0]
        bound = _stationary_rounding(d)[0]
        for value, (er, ei), b in zip(f, _exact_stationary(gamma), bound, strict=True):
            dr, di = Fraction(float(value.real)) - er, Fraction(float(value.imag)) - ei
            err = float(dr * dr + di * di) ** 0.5
            assert err <= b, (d, err, b)
            if b > 0:
                worst = max(worst, err / b)
    assert worst > 0  # the check measured real rounding, not only exact zeros


def _eps_mp(gamma: np.ndarray, theta: mp.mpf) -> mp.mpf:
    """``Arg w(theta)`` from the float64 Laurent coefficients, in mpmath."""
    order = (gamma.size - 1) // 2
    u = mp.expj(theta)
    value = mp.mpc(0)
    for c in gamma[::-1]:
        value = value * u + mp.mpc(complex(c))
    return mp.arg(value * mp.expj(-(order + 1) * theta))


@pytest.mark.parametrize(("r", "delta", "asymmetric"), [
    (1.5e-6, 1e-11, False), (1e-6, 3e-11, True), (1e-5, 1e-10, False), (1e-9, 1e-12, False),
])
def test_window_reach_covers_the_move_of_eps(r: float, delta: float, asymmetric: bool) -> None:
    """On each step across the undecided window, ``|eps(t) - eps(x_i)| <= reach_i``.

    Measured at 8 points inside each of 64 steps spread over the window (a lower bound of the
    move).  Where ``|f|`` at the step's start is above its rounding the reach is
    ``h |f| / |w|^2`` to first order, nearly the move itself (up to 0.66 of it here): cut
    100x, it is exceeded by about 60x, and the peak warning would understate what the samples
    can miss.
    """
    d = _ray(r, delta, asymmetric)
    gamma = d.laurent_coefficients().reshape(1, -1)
    f, f_error = _stationary_polynomial(d), _stationary_rounding(d)
    zeros = trig_zeros(f, f_error)
    windows = np.flatnonzero(np.isfinite(zeros.undecided_angle[0]))
    assert windows.size == 1  # the steps below are those of one window
    x, reach = _undecided_stationary(gamma, f, zeros, f_error, tol=PEAK_TOL)
    keep = np.isfinite(x[0])
    x, reach = x[0][keep], reach[0][keep]
    slot = windows[0]
    right = float(zeros.undecided_angle[0, slot] + zeros.undecided_width[0, slot])
    assert np.all(np.diff(x) > 0)
    assert x[-1] < right
    ends = np.append(x[1:], right)
    picks = np.unique(np.linspace(0, x.size - 1, 64).astype(int))
    worst = 0.0
    with mp.workdps(40):
        g = gamma[0]
        for i in picks:
            a, b = mp.mpf(float(x[i])), mp.mpf(float(ends[i]))
            start = _eps_mp(g, a)
            moved = max(abs(_eps_mp(g, a + (b - a) * j / 8) - start) for j in range(1, 9))
            assert float(moved) <= reach[i], (i, float(moved), reach[i])
            worst = max(worst, float(moved) / reach[i])
    assert worst > 0
