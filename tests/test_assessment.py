"""The one-pass circular statistics of the assessment against their direct definitions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quaderr.sensor.assessment import _Spread


def _direct(error: np.ndarray) -> tuple[float, float, float]:
    mean = float(np.angle(np.mean(np.exp(1j * error))))
    centred = (error - mean + math.pi) % (2 * math.pi) - math.pi
    return mean, float(np.sqrt(np.mean(centred**2))), float(np.ptp(centred))


@pytest.mark.parametrize("spread", [1e-4, 0.3, 2.5])
@pytest.mark.parametrize("centre", [0.0, 3.1, -math.pi, 40.0])
def test_spread_equals_the_direct_statistics(spread: float, centre: float) -> None:
    rng = np.random.default_rng(7)
    error = centre + spread * rng.standard_normal(30_001)
    error[:4] = [centre + math.pi, centre - math.pi, centre, centre + 2 * math.pi]
    stats = _Spread()
    for part in np.array_split(error, 7):
        stats.add(part)
    result = stats.result()
    if result is None:  # too wide for one pass: the second pass about the mean is exact
        again = _Spread(stats.mean())
        for part in np.array_split(error, 7):
            again.add(part)
        result = again.result()
    assert result is not None
    mean, rms, p2p = _direct(error)
    assert abs(math.remainder(result[0] - mean, 2 * math.pi)) < 1e-12
    assert result[1] == pytest.approx(rms, rel=1e-9, abs=1e-15)
    assert result[2] == pytest.approx(p2p, rel=1e-12, abs=1e-12)


# ------------------------------------------------------------- compiled path against numpy
def _assessments(calibration, chunks, before=None):  # type: ignore[no-untyped-def]
    from quaderr.model._kernels import set_kernels
    from quaderr.sensor.assessment import assess_chunks

    results = []
    previous = set_kernels("numpy")
    try:
        for mode in ("numpy", "numba"):
            set_kernels(mode)
            results.append(assess_chunks(
                calibration.correct, calibration.direction, calibration.reference_offset,
                lambda: chunks, before=before))
    finally:
        set_kernels(previous)
    return results


def _assert_same_assessment(a, b) -> None:  # type: ignore[no-untyped-def]
    # stated tolerance: 1e-12 relative on rms and peak-to-peak, means within 1e-12 of the rms
    assert a.n_samples == b.n_samples
    for name in ("rms_before", "rms_after", "peak_to_peak_before", "peak_to_peak_after",
                 "improvement"):
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=1e-12), name
    assert abs(b.mean_before - a.mean_before) <= 1e-12 * a.rms_before
    assert abs(b.mean_after - a.mean_after) <= 1e-12 * a.rms_after


@pytest.mark.parametrize(("direction", "offset"), [(1, 0.7), (-1, -2.9)])
def test_compiled_statistics_equal_the_numpy_ones(direction: int, offset: float) -> None:
    from quaderr import Distortion
    from quaderr.sensor import Calibration

    truth = Distortion(cos_offset=0.02, sin_amplitude=1.05, cos_harmonics={3: (0.01, 0.4)})
    rng = np.random.default_rng(3)
    theta = rng.uniform(-math.pi, math.pi, 20_000)
    s, c = truth.signals(theta)
    s, c = s + 1e-3 * rng.standard_normal(theta.size), c + 1e-3 * rng.standard_normal(theta.size)
    reference = direction * theta + offset  # beyond (-pi, pi]: the errors wrap
    calibration = Calibration.fit(s, c, reference=reference, model="harmonic")
    chunks = [(s[lo:hi], c[lo:hi], reference[lo:hi])
              for lo, hi in [(0, 5), (5, 9000), (9000, 9001), (9001, 20_000)]]
    numpy_result, compiled = _assessments(calibration, chunks)
    _assert_same_assessment(numpy_result, compiled)
    assert compiled.rms_after < 0.1 * compiled.rms_before  # the figures mean something
    # a raw angle from a callable (the periodic kind) takes the compiled path too
    raw = _assessments(calibration, chunks, before=lambda si, co: np.arctan2(si, co) * 1.0)
    _assert_same_assessment(*raw)


def test_compiled_statistics_take_the_second_pass_like_numpy() -> None:
    from quaderr.sensor import Calibration

    # errors spread over the whole circle: the one-pass figures cannot be exact
    rng = np.random.default_rng(5)
    theta = rng.uniform(-math.pi, math.pi, 40_000)
    s, c = np.sin(theta), np.cos(theta)
    reference = theta + rng.uniform(-3.0, 3.0, theta.size)
    calibration = Calibration.fit(s, c, reference=theta, model="harmonic", harmonics=1)
    chunks = [(s[:20_000], c[:20_000], reference[:20_000]),
              (s[20_000:], c[20_000:], reference[20_000:])]
    _assert_same_assessment(*_assessments(calibration, chunks))


def test_wrapped_spread_kernel_wraps_into_minus_pi_pi_and_counts_non_finite() -> None:
    from quaderr.model import _numba_kernels as kernels

    def sums() -> np.ndarray:
        return np.array([0.0, 0.0, 0.0, 0.0, math.inf, -math.inf])

    e = np.array([math.pi, -math.pi, 3 * math.pi, 0.25, -7.0, 2 * math.pi - 1e-9, 1e5])
    got = sums()
    assert kernels.wrapped_spread(e, np.empty(0), np.zeros(e.size), 0.0, 1.0, 0.0, got) == 0
    c = e - 2 * math.pi * np.floor(e / (2 * math.pi) + 0.5)
    assert np.all((c >= -math.pi) & (c < math.pi))
    # 2 pi k near 1e5 carries ~1e-11 of rounding, whichever way it is computed
    np.testing.assert_allclose(got[:4], [np.cos(c).sum(), np.sin(c).sum(), c.sum(),
                                         (c * c).sum()], rtol=1e-13, atol=1e-10)
    assert got[4] == pytest.approx(c.min(), abs=1e-11)
    assert got[5] == pytest.approx(c.max(), abs=1e-11)
    assert got[4] == -math.pi  # +pi and -pi both land on -pi
    # the raw angle: atan2 of (sin, cos), shifted, signed, minus the reference
    s, co = np.array([0.3, -1.0]), np.array([0.8, -0.2])
    got = sums()
    kernels.wrapped_spread(s, co, np.array([0.1, 0.2]), 0.05, -1.0, 0.0, got)
    e = -(np.arctan2(s, co) - 0.05) - [0.1, 0.2]
    c = e - 2 * math.pi * np.floor(e / (2 * math.pi) + 0.5)
    assert got[2] == pytest.approx(c.sum(), abs=1e-14)
    assert kernels.wrapped_spread(np.array([1.0, np.nan, np.inf]), np.empty(0), np.zeros(3),
                                  0.0, 1.0, 0.0, sums()) == 2
