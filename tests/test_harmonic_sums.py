"""The nested solves of the harmonic fit's sums and the inverse table's forward grid."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quaderr import Distortion, angle_error, fit_harmonic
from quaderr._errors import InputError
from quaderr.sensor import inverse_build as it
from quaderr.sensor.harmonic_sums import HarmonicSums


def _sums(arc: float, order: int = 8, n: int = 3000) -> HarmonicSums:
    rng = np.random.default_rng(3)
    t = np.linspace(0.3, 0.3 + arc, n)
    s = np.sin(t) + 0.01 * np.sin(3 * t) + 1e-3 * rng.standard_normal(n)
    c = 1.02 * np.cos(t) + 0.02 + 1e-3 * rng.standard_normal(n)
    sums = HarmonicSums(order)
    sums.add(s, c, t)
    return sums


@pytest.mark.parametrize("arc", [2 * np.pi * 3, 2 * np.pi * 0.6])
def test_nested_rss_and_conditions_equal_the_per_order_solves(arc: float) -> None:
    sums = _sums(arc)
    cond, rss = sums.nested(8)
    for k in range(1, 9):
        p = 2 * k + 1
        assert cond[k - 1] == pytest.approx(np.linalg.cond(sums.gram[:p, :p]), rel=1e-6)
        if cond[k - 1] > 1e10:
            assert rss is None or np.all(np.isnan(rss[k - 1]))
            continue
        assert rss is not None
        coef, _ = sums.solve(p)
        direct = sums.channel_rss(p, coef)
        # both are Y'^T Y' minus a quadratic form; they agree to the rounding of Y'^T Y'
        np.testing.assert_allclose(rss[k - 1], direct, rtol=0, atol=1e-9 * float(sums.yy.max()))


def test_forward_grid_equals_horner_and_the_start_is_close() -> None:
    d = Distortion(cos_offset=0.02, sin_amplitude=1.05, cos_harmonics={3: (0.01, 0.4)},
                   sin_harmonics={2: (0.02, -1.0)})
    frame = it.build_frame(d, 1, 0.3, 0.0)
    frame = it.rotated_frame(frame, it.seam_error(frame))
    grid = it.forward_grid(frame, 4096)
    order = (frame.laurent.size - 1) // 2
    value, u_deriv, _ = it._laurent_horner(frame.laurent, grid.psi)
    t = grid.psi - (np.angle(value) - order * grid.psi)
    t -= 2 * np.pi * np.rint(t / (2 * np.pi))
    np.testing.assert_allclose(grid.t, t, atol=1e-13)
    np.testing.assert_allclose(grid.slope, (u_deriv / value).real - order, atol=1e-12)
    # the interpolated start is within the interpolation error of the exact inverse
    nodes = -math.pi + 2 * math.pi * np.arange(257) / 256
    exact = it._invert(nodes, frame.laurent)
    step = 2 * math.pi / 4096
    assert float(np.max(np.abs(grid.start(nodes) - exact))) < step**2 * grid.curvature()
    # the seam: the rotated frame maps phi = pi onto psi = pi
    assert abs(it.seam_error(frame)) < 1e-12


@pytest.mark.parametrize("arc", [2 * np.pi * 3, 2 * np.pi * 0.6, 2 * np.pi * 0.2])
def test_cond_bound_covers_every_order_or_is_none(arc: float) -> None:
    sums = _sums(arc)
    bound = sums.cond_bound(8)
    exact = [sums.block_cond(2 * k + 1) for k in range(1, 9)]
    np.testing.assert_allclose(exact, sums.nested(8)[0], rtol=0, atol=0)
    if max(exact) > 1e10:
        assert bound is None
    else:
        assert bound is not None
        assert max(exact) <= bound <= max(exact) * 1.01


def test_auto_fit_with_the_bound_equals_the_fit_with_exact_conditions(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    rng = np.random.default_rng(5)
    t = rng.uniform(0, 4 * np.pi, 2000)
    s = np.sin(t) + 0.01 * np.sin(3 * t + 1) + 1e-4 * rng.standard_normal(t.size)
    c = np.cos(t) + 0.004 * np.cos(2 * t) + 1e-4 * rng.standard_normal(t.size)
    bounded = fit_harmonic(s, c, t)
    monkeypatch.setattr(HarmonicSums, "cond_bound", lambda self, k_top: None)
    exact = fit_harmonic(s, c, t)
    assert bounded.harmonics == exact.harmonics >= 3
    assert bounded.bic == exact.bic
    assert bounded.stderr == exact.stderr
    # a floor above the one-pass RSS against the bound: the exact value decides
    monkeypatch.setattr(HarmonicSums, "cond_bound", lambda self, k_top: 1e10)
    assert fit_harmonic(s, c, t).bic == exact.bic


def test_inversion_check_is_the_definition_and_catches_a_faulty_evaluation(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    d = Distortion(cos_offset=0.02, sin_amplitude=1.05, cos_harmonics={3: (0.01, 0.4)},
                   sin_harmonics={2: (0.02, -1.0)})
    frame = it.build_frame(d, 1, 0.3, 0.0)
    psi = np.linspace(-3.0, 3.0, 31)
    np.testing.assert_allclose(it.phase_error(psi, frame.laurent),
                               angle_error(psi, Distortion.from_laurent(frame.laurent)),
                               rtol=0, atol=1e-14)
    original = it._arg_and_slope

    def faulty(gamma: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        arg, slope = original(gamma, points)
        return arg + 1e-9, slope

    monkeypatch.setattr(it, "_arg_and_slope", faulty)
    with pytest.raises(InputError, match="did not converge"):
        it.build_table(frame, 256)


@pytest.mark.parametrize("direction", [1, -1])
def test_frame_laurent_closed_form_equals_the_dft_of_the_mapped_signals(direction: int) -> None:
    d = Distortion(cos_offset=0.02, sin_offset=-0.01, cos_amplitude=0.97, sin_phase=0.03,
                   cos_harmonics={3: (0.01, 0.4), 5: (0.002, 1.0)},
                   sin_harmonics={2: (0.02, -1.0)})
    offset, rotation = 0.7, -0.2
    frame = it.build_frame(d, direction, offset, rotation)
    order = (frame.laurent.size - 1) // 2
    m = 4 * order + 8
    psi = 2 * np.pi * np.arange(m) / m
    sin_s, cos_s = d.signals(offset + direction * psi)
    h11, h21, h12, h22 = frame.matrix
    x, y = cos_s - frame.cos_offset, sin_s - frame.sin_offset
    mapped = (h11 * x + h12 * y) + 1j * (h21 * x + h22 * y)
    spectrum = np.fft.fft(mapped) / m
    dft = np.concatenate([spectrum[m - order:], spectrum[:order + 1]])
    np.testing.assert_allclose(frame.laurent, dft, rtol=0, atol=1e-15)
    # on the fundamental model the map gives the output angle itself: gamma_1 = 1
    assert abs(frame.laurent[order + 1] - np.exp(-1j * rotation)) < 0.05
