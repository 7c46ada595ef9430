"""The fast paths of the exact model give what the careful paths give (issue: model speed).

Each fast path is switched off with monkeypatch and the result compared: closed-form quartic
roots against companion eigenvalues, the certified ``Re w > 0`` skip of the crossing search
against the full search, per-item stopping of bracketed Newton against the batch members alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from edge_population import population
from population import random_population
from quaderr import Distortion, error_spectrum
from quaderr.model import _isolation, _trig, error_metrics, theory


def _trig_polys(seed: int, half: int, n: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.normal(size=(n, 2 * half + 1)) + 1j * rng.normal(size=(n, 2 * half + 1))
    c = (c + np.conj(c[:, ::-1])) / 2  # Hermitian: a real trigonometric polynomial
    decay = np.exp(-np.abs(np.arange(-half, half + 1)) * rng.uniform(0, 4, (n, 1)))
    return np.asarray(c * decay)


def _near_double(n: int) -> np.ndarray:
    """``g = cos(2 theta) + a`` near ``a = 1`` (a tangency) and ``(cos theta - b)^2 - e``."""
    a = 1.0 - np.geomspace(1e-3, 1e-12, n // 2)
    g1 = np.zeros((n // 2, 5), complex)
    g1[:, 0] = g1[:, 4] = 0.5
    g1[:, 2] = a
    b, e = 0.3, np.geomspace(1e-4, 1e-14, n - n // 2)
    g2 = np.zeros((n - n // 2, 5), complex)  # cos^2 = 1/2 + cos(2 theta)/2
    g2[:, 0] = g2[:, 4] = 0.25
    g2[:, 1] = g2[:, 3] = -b
    g2[:, 2] = 0.5 + b * b - e
    return np.concatenate([g1, g2])


# Near a double zero the pair is only defined to sigma / |g'| (about 1e-15 / 1e-7 at e = 1e-14).
@pytest.mark.parametrize(("coeffs", "tol"), [(_trig_polys(3, 2, 4000), 1e-12),
                                             (_near_double(40), 1e-8)],
                         ids=["random", "near-double"])
def test_quartic_roots_find_what_the_companion_matrix_finds(
    coeffs: np.ndarray, tol: float, monkeypatch: pytest.MonkeyPatch
) -> None:
    fast = _isolation.trig_zeros(coeffs)
    # every row to the companion matrix: closed-form roots of nan have no finite disks
    monkeypatch.setattr(
        _isolation, "_quartic_roots", lambda m: np.full((m.shape[0], 4), np.nan + 0j)
    )
    slow = _isolation.trig_zeros(coeffs)
    assert np.array_equal(np.isfinite(fast.angle), np.isfinite(slow.angle))
    assert np.array_equal(fast.direction, slow.direction)
    assert np.nanmax(np.abs(fast.angle - slow.angle)) < tol
    assert np.allclose(fast.unresolved, slow.unresolved, rtol=1e-6, atol=1e-300)


def test_quartic_roots_are_roots() -> None:
    rng = np.random.default_rng(4)
    roots = rng.normal(size=(500, 4)) + 1j * rng.normal(size=(500, 4))
    roots[:, 2:] = np.conj(roots[:, :2])  # real coefficients
    poly = np.array([np.polynomial.polynomial.polyfromroots(r).real for r in roots])
    found = _isolation._quartic_roots(poly[:, :-1])
    for f, r in zip(found, roots, strict=True):
        assert np.max(np.min(np.abs(f[:, None] - r[None, :]), axis=0)) < 1e-9 * np.max(abs(r))


def test_crossing_skip_matches_the_full_search(monkeypatch: pytest.MonkeyPatch) -> None:
    members = [d for _, _, d in population(1)[::3]] + [random_population(300, seed=8)]
    batch = [theory.factorize(d) for d in members]
    searched = []

    def spy(d: np.ndarray, sigma: np.ndarray) -> np.ndarray:
        rows = _trig.may_reach_left_half_plane(d, sigma)
        searched.append(d.shape[0] - rows.size)
        return rows

    monkeypatch.setattr(theory, "may_reach_left_half_plane", spy)
    fast = [theory.crossing_points(f) for f in batch]
    assert sum(searched) > 100  # the skip is exercised
    monkeypatch.setattr(theory, "may_reach_left_half_plane",
                        lambda d, sigma: np.arange(d.shape[0]))
    slow = [theory.crossing_points(f) for f in batch]
    for a, b in zip(fast, slow, strict=True):
        assert np.array_equal(np.isnan(a[0]), np.isnan(b[0]))
        assert np.array_equal(a[1], b[1])
        assert np.allclose(a[0], b[0], rtol=0, atol=0, equal_nan=True)
        # The skipped rows may only drop an uncertainty of a tangency on the positive axis.
        assert np.all(a[3] <= b[3])


def test_right_half_plane_bound_is_a_bound() -> None:
    # Re w >= bound everywhere: the rows it clears have Re w > 0 on a fine grid.
    d = random_population(400, seed=9)
    gamma = d.laurent_coefficients().reshape(-1, d.laurent_coefficients().shape[-1])
    width = gamma.shape[-1]
    coeff = np.zeros((gamma.shape[0], width + 2), complex)
    coeff[:, :width] = gamma
    sigma = _trig.error_bound(gamma)
    cleared = np.setdiff1d(np.arange(gamma.shape[0]),
                           _trig.may_reach_left_half_plane(coeff, sigma))
    assert cleared.size > 10
    theta = np.linspace(0, 2 * np.pi, 4001)
    order = (width - 1) // 2
    w = theory._eval_laurent(gamma[cleared], -(order + 1), np.broadcast_to(theta, (cleared.size,
                                                                                   theta.size)))
    assert np.all(w.real > 0)
    # The bound is not vacuous: a curve through the left half-plane is never cleared.
    left = Distortion(cos_offset=-1.5)
    g = left.laurent_coefficients()[None, :]
    c = np.zeros((1, g.shape[-1] + 2), complex)
    c[:, : g.shape[-1]] = g
    assert _trig.may_reach_left_half_plane(c, _trig.error_bound(g)).tolist() == [0]


def test_a_member_gets_the_same_bits_alone_and_in_a_batch() -> None:
    d = random_population(40, seed=5)
    spec, metrics = error_spectrum(d, 8), error_metrics(d)
    for i in range(0, 40, 3):
        alone = error_spectrum(d[i], 8)
        assert np.array_equal(alone.amplitude, spec.amplitude[i])
        assert float(alone.dc) == spec.dc[i]
        assert float(error_metrics(d[i]).rms) == metrics.rms[i]


def test_half_angle_matrix_is_cached_and_read_only() -> None:
    first = _isolation._half_angle_matrix(3)
    assert _isolation._half_angle_matrix(3) is first
    assert not first.flags.writeable
    with pytest.raises(ValueError, match="read-only"):
        first[0, 0] = 2.0
    # (1 + i t)^{P+p} (1 - i t)^{P-p} at t = 0.5, p = -3..3
    t = 0.5
    expect = [(1 + 1j * t) ** (3 + p) * (1 - 1j * t) ** (3 - p) for p in range(-3, 4)]
    assert np.allclose(first @ t ** np.arange(7), expect, rtol=1e-14)
