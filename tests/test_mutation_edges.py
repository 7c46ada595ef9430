"""Constructed edge cases that make each tolerance of the exact model able to fail (issue 7).

Each test here is the case that turns one loosened constant of ``quaderr.model`` red (see
tests/mutation_check.py and docs/mutation_table.md); the constant it guards is named in the
docstring.  Targets are the issue's: pointwise ``max(1e-9 deg, 1e-13 sum|gamma| / |z| deg)``,
spectrum, rms and DC 1e-9 deg, peaks 1e-6 deg, against the mpmath oracle (tests/oracle.py).
"""

from __future__ import annotations

import re
import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import Oracle
from quaderr import Distortion, angle_error, error_spectrum, exact_error, wrap
from quaderr.model import _trig, error_metrics
from quaderr.model._trig import backward_error
from quaderr.model.theory import jump_points, polynomial_roots

DEG = 180 / np.pi
EPS = float(np.finfo(np.float64).eps)
SPEC_TOL = np.radians(1e-9)
PEAK_TOL = np.radians(1e-6)


def _pointwise_tolerance(d: Distortion, theta: np.ndarray) -> np.ndarray:
    sin, cos = d.signals(theta)
    scale = np.sum(np.abs(d.laurent_coefficients()))
    return np.maximum(1e-9, 1e-13 * scale / np.hypot(sin, cos)) / DEG


def test_tiny_top_harmonic_next_to_the_origin() -> None:
    """theory.NEGLIGIBLE: a top harmonic of 24 EPS (coefficients 12 EPS of the largest) is kept.

    The curve passes 1e-7 from the origin at theta = pi, where the harmonic adds 24 EPS to Sin:
    it turns the error by 5.3e-8 rad, 1.5x the pointwise bound there.  Dropping it (as a
    cutoff of 12.5 EPS would) returns the error of the distortion without it.
    """
    gap = 1e-7
    d = Distortion(cos_offset=1 - gap, sin_harmonics={2: (24 * EPS, np.pi / 2)})
    theta = np.pi + gap * np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    truth = Oracle(d).error(theta)
    tol = _pointwise_tolerance(d, theta)
    for fn in (exact_error, angle_error):
        assert np.all(np.abs(wrap(fn(theta, d) - truth)) <= tol), fn.__name__
    # The case is sharp: without the harmonic the error is off by more than the bound.
    without = exact_error(theta, Distortion(cos_offset=1 - gap))
    assert np.max(np.abs(wrap(without - truth)) / tol) > 1.4


def _rotated_to_touch_zero(base: Distortion, theta0: float) -> Distortion:
    """``base`` rotated so that its error has a local extremum of exactly 0 near ``theta0``."""
    o = Oracle(base)
    with mp.workdps(40):
        t = mp.findroot(lambda x: mp.diff(o.eps, x), mp.mpf(theta0))
        value = float(o.eps(t))
    return Distortion.from_laurent(base.laurent_coefficients() * np.exp(-1j * value))


def test_tangency_on_the_positive_axis_is_no_uncertainty() -> None:
    """crossing_points: an undecidable tangency of Im w where Re w > 0 makes no jump.

    The error touches 0 at a local extremum (w touches the positive real axis), in a row whose
    crossing search cannot be skipped.  Float64 cannot decide that tangency, but either way
    no jump appears: no uncertainty, no warning (before: 2e-7 rad stated), spectrum exact.
    """
    d = _rotated_to_touch_zero(Distortion(sin_amplitude=0.5, cos_harmonics={3: (0.7, 0.3)}), 0.41)
    gamma = d.laurent_coefficients()[None]
    padded = np.zeros((1, gamma.shape[1] + 2), complex)
    padded[:, : gamma.shape[1]] = gamma
    assert _trig.may_reach_left_half_plane(padded, _trig.error_bound(gamma)).size == 1
    assert _trig.trig_zeros((padded - np.conj(padded[:, ::-1])) / 2j).unresolved[0] > 1e-8
    assert float(jump_points(d).uncertainty) == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spec = error_spectrum(d, 16)
        metrics = error_metrics(d)
    dc, harm, rms = Oracle(d).spectrum(16)
    assert abs(float(spec.dc) - dc) <= SPEC_TOL
    assert np.max(np.abs(spec.harmonics - harm)) <= SPEC_TOL
    assert abs(float(metrics.rms) - rms) <= SPEC_TOL


def test_polished_eigenvalues_need_no_fallback_on_benign_signals(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """theory._polish: two Newton steps bring every eigenvalue to the residual bound.

    On 2000 random combined distortions no row is re-solved by Aberth's method: the fast path
    (companion eigenvalues + polish) is the one taken.  Unpolished, 4 % of the rows fail the
    residual check (the results stay right, through the fallback, at several times the cost).
    """
    from population import random_population
    from quaderr.model import theory

    rows: list[int] = []
    original = theory.aberth

    def counting(coeffs: np.ndarray) -> np.ndarray:
        rows.append(coeffs.shape[0])
        return original(coeffs)

    monkeypatch.setattr(theory, "aberth", counting)
    theory.factorize(random_population(2000, seed=8))
    assert sum(rows) == 0


@pytest.mark.parametrize("amplitude", [1.638061061012809e-15, 1.319212519623059e-13])
def test_roots_meet_their_backward_error_bound(amplitude: float) -> None:
    """theory.polynomial_roots, Aberth residual trigger: every root satisfies p(r) = 0 to the
    rounding bound of its own evaluation, ``4 (n + 1) EPS sum |c_k| |r|^k``.

    ``u^2 z`` of an ideal sensor with a tiny 2nd harmonic, ``a + u^3 + b u^4``, has three roots
    of modulus ``a^(1/3)`` that companion eigenvalues plus two Newton steps leave at 31 and 9.7
    times ``(n + 1) EPS`` (a trigger 100x looser keeps them); Aberth's method meets the bound.
    The angle error cannot show this (those roots enter only through their power sums, fixed
    by the coefficients), so the contract of the root finder is what is checked.
    """
    coeffs = Distortion(sin_harmonics={2: (amplitude, 0.3)}).laurent_coefficients()[None]
    r, valid, _ = polynomial_roots(coeffs)
    n = int(np.sum(valid))
    assert n == 4
    scaled = coeffs / np.max(np.abs(coeffs))
    assert np.max(backward_error(scaled, r[valid][None])) <= 4 * (n + 1) * EPS


def _tangent(delta: float) -> Distortion:
    """test_edges' tangency: the error's maximum rotated to 180 deg, plus ``delta``."""
    base = Distortion(sin_amplitude=1.2, sin_phase=0.2, cos_harmonics={2: (0.25, 0.4)})
    top = 0.32651890127625427
    return Distortion.from_laurent(base.laurent_coefficients() * np.exp(1j * (np.pi - top + delta)))


@pytest.mark.parametrize("delta", [-1e-15, 0.0, 1e-15])
def test_undecidable_tangency_warns_on_both_sides(delta: float) -> None:
    """_trig: the disks of a near-double zero must meet the real axis (``|Im t| <= radius``) and
    an extremum within ``sigma`` of zero is undecided.

    Within 1e-15 of the tangency float64 cannot tell two crossings from none: whichever it
    returns, the warning must state a bound that covers the oracle's answer.  With the disks
    shrunk 100x where they meet the axis (the complex pair is then ignored), or the undecided
    band shrunk 100x, the warning is lost on the side without crossings.
    """
    d = _tangent(delta)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
    stated = [float(m.group(1)) for w in caught
              if (m := re.search(r"uncertain by up to ([0-9.e+-]+) rad", str(w.message)))]
    assert stated, "no uncertainty warning"
    dc, harm, _ = Oracle(d).spectrum(8)
    assert abs(float(spec.dc) - dc) <= max(stated)
    assert np.max(np.abs(spec.harmonics - harm)) <= max(stated)


@pytest.mark.parametrize("rounding_bounds", [0.5, 1.5])
def test_cusp_within_rounding_of_the_origin_is_searched(rounding_bounds: float) -> None:
    """_trig.may_reach_left_half_plane, margin ``4 sigma``: a row is skipped only if ``Re w`` is
    certified beyond ``ORIGIN_FACTOR sigma`` (where crossing_points counts a tangency) on the
    whole circle.

    ``w = a + (1 + i)(1 - cos theta)``: a cusp (``w' = 0``) at ``theta = 0``, ``a`` = 0.5 or 1.5
    rounding bounds ``sigma_w`` from the origin, with ``Re w >= a`` (the lower bound is sharp)
    and a double zero of ``Im w`` there.  The near-double root of ``z`` is put on the circle
    (docs/theory.md 6.4), so float64 cannot tell a passage through the origin from a miss, and
    the spectrum is off by about 1e-9 rad: the undecidable tangency must be counted and the
    warning must cover the oracle's answer.  With the margin cut to ``0.04 sigma`` the row is
    skipped, and the spectrum is silently 6e-10 .. 1.1e-9 rad off.
    """
    side = -(1 + 1j) / 2
    gamma = np.array([0, 0, side, 1 + 1j, side])
    sigma = float(_trig.error_bound(Distortion.from_laurent(gamma).laurent_coefficients()[None])[0])
    gamma[3] += rounding_bounds * sigma
    d = Distortion.from_laurent(gamma)
    d_w = np.zeros((1, 7), complex)
    d_w[:, :5] = d.laurent_coefficients()
    assert _trig.may_reach_left_half_plane(d_w, _trig.error_bound(d_w[:, :5])).size == 1
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
    stated = [float(m.group(1)) for w in caught
              if (m := re.search(r"uncertain by up to ([0-9.e+-]+) rad", str(w.message)))]
    dc, harm, _ = Oracle(d).spectrum(8)
    off = max(abs(float(spec.dc) - dc), float(np.max(np.abs(spec.harmonics - harm))))
    assert off <= max([SPEC_TOL, *stated]), f"off by {off:.3g} rad, stated {stated}"


def test_cancelling_root_pair_at_the_pair_threshold() -> None:
    """metrics.DILOG_PAIR: the Parseval pairs left without a remainder (``|x_ab| <=`` it) cost
    at most ``sqrt(R(DILOG_PAIR) / 2)`` in the rms, which must stay inside 1e-9 deg.

    The worst case: a root pair ``r_1``, ``r_2 ~ 1/conj r_1`` whose two components nearly cancel
    (the error is ~1e-12 rad, its power ~1e-24), with bases of modulus ``sqrt(tau)(1 - 3 delta)``
    and ``sqrt(tau)(1 + delta)`` around the threshold ``tau`` (read from the code), so that the
    pairs (1, 1) and (1, 2) are left out and (2, 2) is not: the power is then off by ``R(tau)``.
    At ``tau = 0.5`` that moves the rms by 8.2e-12 rad (inside 1.7e-11); at 0.539 by 1.1e-10.
    """
    from quaderr.model import metrics
    from quaderr.model.theory import factorize, harmonic_components

    tau, delta, phase = metrics.DILOG_PAIR, 1e-12, np.exp(0.4j)
    r1 = np.sqrt(tau) * (1 - 3 * delta) * phase
    r2 = phase / (np.sqrt(tau) * (1 + delta))
    lead = -np.conj(r1)  # w = lead (u - r1)(u - r2) / u ~ |u - r1|^2 > 0
    d = Distortion.from_laurent(np.array([0, 0, lead * r1 * r2, -lead * (r1 + r2), lead]))
    fac = factorize(d)
    comps = harmonic_components(fac, jump_points(fac))
    base = comps.base[0][comps.weight[0] != 0]
    x = np.abs(base[:, None] * np.conj(base[None, :]))
    assert np.sort(x.ravel()).tolist() == pytest.approx([tau] * 4, rel=1e-10)
    assert np.sum(x <= tau) == 3  # (1, 1), (1, 2), (2, 1) left out
    _, _, rms = Oracle(d).spectrum(1)
    assert rms < 1e-11
    assert abs(float(error_metrics(d).rms) - rms) <= SPEC_TOL
