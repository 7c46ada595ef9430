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
from quaderr.model import _isolation, _trig, error_metrics
from quaderr.model._polyroots import polynomial_roots
from quaderr.model._trig import backward_error
from quaderr.model.theory import jump_points

DEG = 180 / np.pi
EPS = float(np.finfo(np.float64).eps)
SPEC_TOL = np.radians(1e-9)
PEAK_TOL = np.radians(1e-6)


def _pointwise_tolerance(d: Distortion, theta: np.ndarray) -> np.ndarray:
    sin, cos = d.signals(theta)
    scale = np.sum(np.abs(d.laurent_coefficients()))
    return np.maximum(1e-9, 1e-13 * scale / np.hypot(sin, cos)) / DEG


def test_tiny_top_harmonic_next_to_the_origin() -> None:
    """_polyroots.NEGLIGIBLE: a top harmonic of 24 EPS (coefficients 12 EPS of the largest) is kept.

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
    assert _isolation.trig_zeros((padded - np.conj(padded[:, ::-1])) / 2j).unresolved[0] > 1e-8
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
    """_polyroots._polish: two Newton steps bring every eigenvalue to the residual bound.

    On 2000 random combined distortions no row is re-solved by Aberth's method: the fast path
    (companion eigenvalues + polish) is the one taken.  Unpolished, 4 % of the rows fail the
    residual check (the results stay right, through the fallback, at several times the cost).
    """
    from population import random_population
    from quaderr.model import _polyroots, theory

    rows: list[int] = []
    original = _polyroots.aberth

    def counting(coeffs: np.ndarray) -> np.ndarray:
        rows.append(coeffs.shape[0])
        return original(coeffs)

    monkeypatch.setattr(_polyroots, "aberth", counting)
    theory.factorize(random_population(2000, seed=8))
    assert sum(rows) == 0


@pytest.mark.parametrize("amplitude", [1.638061061012809e-15, 1.319212519623059e-13])
def test_roots_meet_their_backward_error_bound(amplitude: float) -> None:
    """_polyroots.polynomial_roots, Aberth residual trigger: every root satisfies p(r) = 0 to the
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
def test_undecidable_tangency_is_bounded_then_exact(delta: float) -> None:
    """_isolation: the disks of a near-double zero must meet the real axis (``|Im t| <=
    radius``) and an extremum within ``sigma`` of zero is undecided.

    Within 1e-15 of the tangency float64 cannot tell two crossings from none: whichever it
    returns, its bound (``JumpPoints.uncertainty``) must cover the oracle's answer, since it is
    what sends the member to the 40-digit path (docs/theory.md 6.5, 6.9); and there the member
    comes out exact, with no warning.
    """
    from quaderr.model.theory import factorize, harmonic_components

    d = _tangent(delta)
    dc, harm, _ = Oracle(d).spectrum(8)
    fac = factorize(d)
    jumps = jump_points(fac)
    comps = harmonic_components(fac, jumps)
    n = np.arange(1, 9)
    float_harm = np.sum(comps.weight[0] * comps.base[0] ** n[:, None], axis=1) / n
    bound = float(jumps.uncertainty + jumps.root_uncertainty)
    assert abs(float(comps.dc[0]) - dc) <= max(bound, 1e-15)
    assert np.max(np.abs(float_harm - harm)) <= max(bound, 1e-15)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
    assert not [w for w in caught if "uncertain by up to" in str(w.message)]
    tol = np.radians(1e-9)
    assert abs(float(spec.dc) - dc) <= tol
    assert np.max(np.abs(spec.harmonics - harm)) <= tol


# z with a double root r0 inside the circle (|r0| = 0.079, 0.071, 0.19): from_laurent of
# c (u - r0)^2 prod (u - r_k), so the float64 parameters hold a near-double root split by the
# rounding of the coefficients (companion eigenvalues 3.0e-7 .. 3.6e-7 |r0| apart, 4.7 .. 7.2
# rounding bounds of their Newton steps); then z with two roots 1.8e-5 .. 5.5e-5 |r0| apart
# (|r0| = 0.66 .. 0.78), 1.4e4 such bounds apart.
_CLUSTERS = [
    Distortion(cos_offset=-2.4069861900780958, sin_offset=-3.3771751385232487,
               cos_amplitude=0.9771481107424406, sin_amplitude=1.3628297854049292,
               cos_phase=-0.6559182977068726, sin_phase=0.4525817076093131,
               cos_harmonics={2: (0.3331935234237078, 1.6752613130671212)},
               sin_harmonics={2: (0.33082311133021136, 1.8254683288567468)}),
    Distortion(cos_offset=-0.4713838936181883, sin_offset=-0.8312428841734051,
               cos_amplitude=1.2673013516093727, sin_amplitude=1.037864798147667,
               cos_phase=-0.46591232576819314, sin_phase=0.5806282138359827,
               cos_harmonics={2: (0.34393730996739513, 1.8740302624907441),
                              3: (0.15873705113647688, -2.866987708613129)},
               sin_harmonics={2: (0.4387570772368099, 1.4440358793801273),
                              3: (0.15383955838086844, -2.833748750469518)}),
    Distortion(cos_offset=-0.28295837062045254, sin_offset=-1.4322171275204658,
               cos_amplitude=0.25501672927712143, sin_amplitude=1.7451654954314786,
               cos_phase=-0.03531415633044085, sin_phase=0.005159320941496916,
               cos_harmonics={2: (0.32554041492761127, 2.5496629369839816),
                              3: (0.10605316946160118, -2.3819334005973074),
                              4: (0.013101967934716227, -1.813659764289157)},
               sin_harmonics={2: (0.4120193850440662, 1.158494297890327),
                              3: (0.0632002713946919, 2.024599440697755),
                              4: (0.007899939568124287, 0.2670801121063633)}),
    Distortion(cos_offset=0.6455536186248736, sin_offset=-2.2664448682864067,
               cos_amplitude=2.750399541790937, sin_amplitude=3.373647324557711,
               cos_phase=1.5541433065572914, sin_phase=-0.9529827606621392,
               cos_harmonics={2: (1.7972205612608503, 2.1219451038646526),
                              3: (0.36183738174363483, 2.7708044478612783)},
               sin_harmonics={2: (1.3023454391004567, -0.4921571074263299),
                              3: (0.1990894471250166, -0.45429953349421626)}),
    Distortion(cos_offset=1.2516731013030742, sin_offset=-1.2985917210210425,
               cos_amplitude=1.9028119288401817, sin_amplitude=1.723213353478186,
               cos_phase=0.9133475551607867, sin_phase=-1.0634811464449268,
               cos_harmonics={2: (0.7831151195284077, 1.710358600620556),
                              3: (0.13198232415049443, 2.273240062049581)},
               sin_harmonics={2: (0.4765717842623638, -0.6810171642330535),
                              3: (0.05551974636145755, -0.6339427388589891)}),
    Distortion(cos_offset=2.6392145867429497, sin_offset=2.1097424247781453,
               cos_amplitude=3.860598857643462, sin_amplitude=4.942800091148904,
               cos_phase=-1.93682924731823, sin_phase=0.8173183068287041,
               cos_harmonics={2: (1.361655216294493, 2.3441837145729947)},
               sin_harmonics={2: (1.8198800212209758, -0.6244632991769984)}),
]


@pytest.mark.parametrize("d", _CLUSTERS, ids=["double-K2", "double-K3", "double-K4",
                                              "pair-K3a", "pair-K3b", "pair-K2"])
def test_close_roots_of_z_keep_the_error_exact(d: Distortion) -> None:
    """_polyroots.CLUSTER_FACTOR: close roots are kept as companion eigenvalues, not polished.

    Each root of a double root is off by about 3e-7 |r0| (that ill-conditioned), and each of a
    pair 5e-5 apart by about 1e-10, but the pair's sum and product, all that enters the error,
    are right to a few ulps.  A Newton step (or Aberth's method) moves each root by its own
    rounding noise instead, which turned the error by 3 .. 6 times the pointwise bound on the
    double roots (as the code did before clusters were detected) and by 1.6 .. 2.6 times on the
    pairs (a cluster factor 100x smaller: they are 1.4e4 rounding bounds apart).
    """
    theta = np.linspace(0.0, 2 * np.pi, 48, endpoint=False)
    oracle = Oracle(d)
    tol = _pointwise_tolerance(d, theta)
    assert np.all(np.abs(wrap(exact_error(theta, d) - oracle.error(theta))) <= tol)
    dc, harm, rms = oracle.spectrum(8)
    spec = error_spectrum(d, 8)
    assert abs(float(spec.dc) - dc) <= SPEC_TOL
    assert np.max(np.abs(spec.harmonics - harm)) <= SPEC_TOL
    assert abs(float(error_metrics(d).rms) - rms) <= SPEC_TOL


@pytest.mark.parametrize("others", [(-1.0, 2.0), (1.5, -2.0, 0.75j)])
def test_aberth_meets_its_stop_at_a_double_root(others: tuple[complex, ...]) -> None:
    """_trig.aberth stop: every root has a backward error within ``4 (n + 1) EPS``.

    At a double root ``r0`` (exact here: (u - r0)^2 prod (u - r_k) in float64) the iteration
    converges only linearly, halving the error per sweep, so where it stops is where the roots
    end: within the stop they are ``sqrt(4 (n + 1) EPS) |r0|`` from ``r0`` at most (measured
    0.46x and 0.73x that).  A stop 100x looser ends two sweeps earlier, the double root 4x
    farther and the backward error 5x and 9x over the bound.
    """
    r0 = 0.5 if len(others) == 2 else 0.25
    coeffs = np.polynomial.polynomial.polyfromroots([r0, r0, *others])[None].astype(complex)
    coeffs /= np.max(np.abs(coeffs))
    n = coeffs.shape[-1] - 1
    r = _trig.aberth(coeffs)
    assert np.max(backward_error(coeffs, r)) <= 4 * (n + 1) * EPS
    nearest = np.sort(np.abs(r[0] - r0))[:2]
    assert np.max(nearest) <= np.sqrt(4 * (n + 1) * EPS) * r0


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


@pytest.mark.parametrize(("r0", "split"), [(0.8j, 0.0), (0.8j, 1e-7), (0.3, 3e-7), (0.8j, 1e-5)])
def test_resolve_keeps_a_close_pair_exact(
    r0: complex, split: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    """_polyroots._rebuild_pairs: a row re-solved by Aberth's method keeps a close pair exact.

    ``u^2 z`` of an ideal sensor with a 2nd harmonic of 5e-16 (three tiny roots the eigenvalues
    lose, so the row fails the residual check and is re-solved whole), times a double or close
    pair ``r0 (1 -+ split)`` and two simple roots.  Aberth's method stops a double root within
    ``sqrt(EPS)`` and left the pair's sum off: on main the error was up to 5.4e-9 rad off
    pointwise and H_n 1.4e-9 (splits 0 .. 1e-5 |r|; 56 of 76 scanned rows beyond 1e-9 deg).
    Rebuilt from the pair's midpoint and spread: <= 6.2e-15 on all 76.  Against the oracle."""
    from quaderr.model import _polyroots

    calls: list[int] = []
    original = _polyroots.aberth

    def counting(coeffs: np.ndarray) -> np.ndarray:
        calls.append(coeffs.shape[0])
        return original(coeffs)

    monkeypatch.setattr(_polyroots, "aberth", counting)
    base = Distortion(sin_harmonics={2: (5e-16, 1.1)}).laurent_coefficients()
    pair = np.poly([r0 * (1 - split), r0 * (1 + split), 0.2 - 0.1j, 3.0])[::-1]
    d = Distortion.from_laurent(np.convolve(base, pair))
    theta = np.linspace(0.0, 2 * np.pi, 300, endpoint=False) + 0.0123
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        err = exact_error(theta, d)
        spec = error_spectrum(d, 8)
    assert sum(calls) >= 1  # the row did take the Aberth path
    oracle = Oracle(d)
    pointwise = float(np.max(np.abs(wrap(err - oracle.error(theta)))))
    dc0, harm0, _ = oracle.spectrum(8)
    off = max(abs(float(spec.dc) - dc0), float(np.max(np.abs(spec.harmonics - harm0))))
    assert pointwise <= np.radians(1e-9), f"pointwise {pointwise:.3g}"
    assert off <= np.radians(1e-9), f"spectrum {off:.3g}"
