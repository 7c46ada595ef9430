"""Inclusion radii and stationary points of orders K >= 48 (issue 7, open item 4).

The stationary points are the real zeros of ``f = Im(conj w w')`` (degree ``2K``), isolated
through the roots of its half-angle polynomial of degree ``D = 4K``.  The Weierstrass radii
``D |p(t_j)| / |lead prod_{k != j} (t_j - t_k)|`` were summed plainly: from ``D ~ 190`` the sums
``|t_j|^D`` overflow (RuntimeWarning) and the products ``prod |t_j - t_k|`` underflow to 0.  An
infinite radius is a disk over the whole turn, sampled densely, and at ``K = 100`` it came out
as a false "undecidable" window of 6.28 rad.  ``model._inclusion`` now takes such rows again in
a scaled form (exact power-of-two scaling).  Checked here against mpmath:

* the radii themselves, at degree 256, against the same formula summed at 40 digits;
* the stationary points and the extremes of distortions with a harmonic of order 48, 64 (and
  100: with QUADERR_FULL_EDGES=1 only, about a minute) against a refined mpmath supremum:
  no RuntimeWarning, no QuaderrWarning, peaks to PEAK_TOL.
"""

from __future__ import annotations

import os
import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import _gammas
from quaderr.model import Distortion, _isolation, error_metrics
from quaderr.model._inclusion import _inclusion_radii
from quaderr.model._stationary import _stationary_polynomial, _stationary_rounding
from quaderr.model._trig import EPS, HORNER_FACTOR
from quaderr.model.metrics import PEAK_TOL
from reference import _eps

FULL = os.environ.get("CI") == "true" or os.environ.get("QUADERR_FULL_EDGES") == "1"
HUNDRED = os.environ.get("QUADERR_FULL_EDGES") == "1"
BASE = {"cos_offset": 0.04, "sin_offset": -0.07, "sin_amplitude": 1.01, "cos_phase": 0.04}


def _mp_radii(
    poly: np.ndarray, poly_err: np.ndarray, t: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The radius formula of ``_inclusion_radii``, every sum and product in mpmath.

    First the radius that the inclusion needs, ``D (|p(t_j)| + err(|t_j|)) / |lead prod|``
    (``p`` the float coefficients taken exactly), then the formula with its rounding term.
    """
    degree = t.size
    factor = mp.mpf(HORNER_FACTOR * (degree + 1) * EPS)
    with mp.workdps(40):
        c = [mp.mpf(float(x)) for x in poly]
        e = [mp.mpf(float(x)) for x in poly_err]
        tt = [mp.mpc(complex(x)) for x in t]

        def horner(coeffs: list[mp.mpf], x: mp.mpc) -> mp.mpc:
            value = mp.mpc(0)
            for ck in reversed(coeffs):
                value = value * x + ck
            return value

        need, formula = [], []
        for j, tj in enumerate(tt):
            a = abs(tj)
            value = abs(horner(c, tj)) + abs(horner(e, a))
            rounding = factor * abs(horner([abs(x) for x in c], a))
            denom = abs(c[-1]) * mp.fprod(abs(tj - tk) for k, tk in enumerate(tt) if k != j)
            need.append(float(degree * value / denom))
            formula.append(float(degree * (value + rounding) / denom))
    return np.array(need), np.array(formula)


def test_radii_of_degree_256_are_the_formula_without_overflow() -> None:
    # Roots crowded about +-i (as the half-angle polynomials of tiny top harmonics have them)
    # and a few real ones far out (|t| up to 300: |t|^256 ~ 1e634), the approximations off by
    # a relative 1e-13, so that every radius is finite and about 1e-13 |t_j| D.
    rng = np.random.default_rng(48)
    sides = np.sign(rng.uniform(-1, 1, 240))
    crowd = 1j * sides * (1 + 0.05 * np.exp(2j * np.pi * rng.random(240)))
    far = np.array([20.0, -35.0, 60.0, -90.0, 150.0, 300.0, -0.4, 0.7])
    roots = np.concatenate([crowd[:124], np.conj(crowd[:124]), far])
    poly = np.real(np.poly(roots))[::-1].copy()  # ascending, real (conjugate pairs)
    poly_err = 8 * EPS * np.abs(poly)
    t = (roots * (1 + 1e-13 * rng.standard_normal(roots.size)))[None]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = _inclusion_radii(poly[None], poly_err[None], t)[0]
    need, want = _mp_radii(poly, poly_err, t[0])
    assert np.all(np.isfinite(want))
    assert np.all(need > 0)
    assert np.all(np.isfinite(got))
    # The float64 |p(t_j)| is mostly rounding, which its bound (the second term) covers: so the
    # radius is at least the one the inclusion needs (the disks enclose the roots; scaling by
    # powers of two adds no rounding, and the products' own is a few 1e-14), and at most about
    # twice the formula's (the rounding can at most double the value).
    assert np.all(got >= need * (1 - 1e-12)), np.min(got / need)
    assert np.all(got <= 2.0 * want), np.max(got / want)


def _mp_extremes(d: Distortion) -> tuple[float, float]:
    """(sup, inf) of the wrapped error: a float grid's best local extremes refined in mpmath.

    ``eps = Arg w``, ``w = sum gamma_k u^(k - 1)`` at 30 digits; each of the grid's three
    largest local maxima (smallest minima) is refined by a bracketed root of
    ``Im(conj w w')`` between its grid neighbours (it changes sign there for a simple extremum).
    """
    theta = np.linspace(0.0, 2 * np.pi, 8192, endpoint=False)
    eps = _eps(d, theta)
    with mp.workdps(30):
        g = _gammas(d)

        def w(x: mp.mpf, derivative: int = 0) -> mp.mpc:
            u = mp.expj(x)
            return mp.fsum(c * (1j * (k - 1)) ** derivative * u ** (k - 1) for k, c in g.items())

        def f(x: mp.mpf) -> mp.mpf:
            return mp.im(mp.conj(w(x)) * w(x, 1))

        out = []
        for sign in (1, -1):
            local = np.flatnonzero((sign * eps >= sign * np.roll(eps, 1))
                                   & (sign * eps >= sign * np.roll(eps, -1)))
            best = local[np.argsort(-sign * eps[local])[:3]]
            values = []
            for i in best:
                lo, hi = mp.mpf(theta[i] - 2 * np.pi / 8192), mp.mpf(theta[i] + 2 * np.pi / 8192)
                x = mp.findroot(f, (lo, hi), solver="anderson")
                values.append(mp.arg(w(x)))
            out.append(float(sign * max(sign * v for v in values)))
    return out[0], out[1]


ORDERS = [48] + ([64] if FULL else []) + ([100] if HUNDRED else [])


@pytest.mark.parametrize("order", ORDERS)
def test_peaks_of_high_orders_match_mpmath(order: int) -> None:
    d = Distortion(**BASE, cos_harmonics={order: (2e-5, 0.7)})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # neither a RuntimeWarning nor a QuaderrWarning
        zeros = _isolation.trig_zeros(_stationary_polynomial(d), _stationary_rounding(d))
        m = error_metrics(d)
    assert float(zeros.unresolved[0]) == 0.0
    sup, inf = _mp_extremes(d)
    assert abs(float(m.maximum) - sup) <= PEAK_TOL
    assert abs(float(m.minimum) - inf) <= PEAK_TOL
    assert abs(float(m.peak_to_peak) - (sup - inf)) <= PEAK_TOL
