"""error_metrics against independent numerical methods."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from population import random_population
from quaderr import Distortion, angle_error, error_metrics, theory

DEG = 180 / np.pi


def _refined_extremum(d: Distortion, sign: float) -> float:
    """Dense grid, then bounded Brent refinement around the best grid point (independent)."""
    n = 2**14
    theta = 2 * np.pi * np.arange(n) / n
    eps = sign * angle_error(theta, d)
    i = int(np.argmax(eps))
    h = 2 * np.pi / n
    res = minimize_scalar(
        lambda t: -sign * float(angle_error(t, d)),
        bounds=(theta[i] - h, theta[i] + h),
        method="bounded",
        options={"xatol": 1e-13},
    )
    return sign * max(float(eps[i]), -float(res.fun))


def _piecewise_mean_square(d: Distortion) -> tuple[float, float]:
    """Mean and mean square by Gauss-Legendre between the jumps, found by bisection on atan2."""
    n = 2**14
    theta = 2 * np.pi * (np.arange(n) + 0.37) / n
    eps = angle_error(theta, d)
    diff = np.diff(np.concatenate([eps, eps[:1]]))
    edges = []
    for i in np.flatnonzero(np.abs(diff) > 0.75 * np.pi):
        lo, hi = theta[i], theta[i] + 2 * np.pi / n
        left, right = eps[i], eps[(i + 1) % n]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            v = float(angle_error(mid, d))
            lo, hi = (mid, hi) if abs(v - left) < abs(v - right) else (lo, mid)
        edges.append(0.5 * (lo + hi))
    start = theta[0]
    points = sorted([start, start + 2 * np.pi, *[e if e > start else e + 2 * np.pi for e in edges]])
    x, w = np.polynomial.legendre.leggauss(200)
    total = total_sq = 0.0
    for a, b in itertools.pairwise(points):
        sub = np.linspace(a, b, 65)
        for c0, c1 in itertools.pairwise(sub):
            t = 0.5 * (c1 - c0) * x + 0.5 * (c1 + c0)
            e = angle_error(t, d)
            total += 0.5 * (c1 - c0) * np.sum(w * e)
            total_sq += 0.5 * (c1 - c0) * np.sum(w * e**2)
    return total / (2 * np.pi), total_sq / (2 * np.pi)


def test_metrics_of_ideal_and_constant_error() -> None:
    m = error_metrics(Distortion())
    assert float(m.peak) == 0.0
    assert float(m.rms) == 0.0
    m = error_metrics(Distortion(sin_phase=0.2, cos_phase=0.2))
    assert float(m.peak) == pytest.approx(0.2)
    assert float(m.peak_to_peak) == pytest.approx(0.0, abs=1e-15)
    assert float(m.rms) == pytest.approx(0.2)


def test_amplitude_mismatch_closed_form() -> None:
    # eps = atan2(q sin 2t, 1 - q cos 2t): peak asin(q), rms^2 = Li2(q^2)/2
    k = 1.4
    q = (k - 1) / (k + 1)
    m = error_metrics(Distortion(sin_amplitude=k))
    assert float(m.peak) == pytest.approx(np.arcsin(q), abs=1e-15)
    n = np.arange(1, 400)
    assert float(m.rms) == pytest.approx(np.sqrt(0.5 * np.sum(q ** (2 * n) / n**2)), abs=1e-15)


@pytest.mark.parametrize("index", range(12))
def test_metrics_against_refined_grid_and_quadrature(index: int) -> None:
    d = random_population(12, seed=99)[index]
    m = error_metrics(d)
    mean, mean_sq = _piecewise_mean_square(d)
    assert float(m.dc) == pytest.approx(mean, abs=1e-11 / DEG)
    assert float(m.rms) == pytest.approx(np.sqrt(mean_sq), abs=1e-11 / DEG)
    jumps = theory.jump_points(d)
    if np.any(np.isfinite(jumps.angle)):
        assert float(m.peak) == np.pi
        assert float(m.peak_to_peak) == pytest.approx(2 * np.pi)
    else:
        assert float(m.maximum) == pytest.approx(_refined_extremum(d, 1.0), abs=1e-9 / DEG)
        assert float(m.minimum) == pytest.approx(_refined_extremum(d, -1.0), abs=1e-9 / DEG)
        # the exact extremum is never below what any sample shows
        grid = angle_error(np.linspace(0, 2 * np.pi, 10001), d)
        assert float(m.maximum) >= grid.max() - 1e-15
        assert float(m.minimum) <= grid.min() + 1e-15


def test_metrics_batch_matches_members() -> None:
    d = random_population(20, seed=5)
    m = error_metrics(d)
    for i in (0, 7, 19):
        mi = error_metrics(d[i])
        assert float(mi.rms) == pytest.approx(m.rms[i], abs=1e-15)
        assert float(mi.peak) == pytest.approx(m.peak[i], abs=1e-15)


def test_error_extrema_equals_the_extremes_of_error_metrics() -> None:
    # error_extrema is error_metrics without the DC and rms: the same numbers, bit for bit, on
    # every winding class (crossings, reversed orientation), and it is checked against the
    # refined independent extremum above through error_metrics.
    from quaderr.model.metrics import error_extrema

    d = random_population(500, seed=7)
    full = error_metrics(d)
    ext = error_extrema(d)
    for name in ("peak", "peak_to_peak", "maximum", "minimum"):
        np.testing.assert_array_equal(getattr(ext, name), getattr(full, name), err_msg=name)
    one = error_extrema(Distortion(cos_offset=0.3, sin_amplitude=1.2))
    assert one.peak.shape == ()
    assert one.peak == pytest.approx(float(error_metrics(Distortion(cos_offset=0.3,
                                                                    sin_amplitude=1.2)).peak))
