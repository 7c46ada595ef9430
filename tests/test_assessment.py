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
