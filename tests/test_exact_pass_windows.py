"""A symmetric curve exactly through the origin: a triple root at theta = pi with no finite radius.

Found by the stat7c helper: ``_clusters._cluster_windows`` took an infinite root radius as the
reach of the cluster window, so its lower end was -inf and numpy raised "invalid value
encountered in remainder" (an error under pytest, a stray RuntimeWarning for a user). A radius
without a finite bound places the root anywhere on the circle, so the window is the whole circle
and the member is warned as undecidable, with its spectrum still the mean of its own error.
"""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, JumpUncertaintyWarning, error_spectrum, exact_error


def test_exact_pass_with_unbounded_root_radius_warns_instead_of_nan() -> None:
    d = Distortion(cos_offset=0.625, cos_harmonics={2: (0.375, 0.0)},
                   sin_harmonics={2: (0.246, 0.0), 3: (0.009, 0.0)})
    with pytest.warns(JumpUncertaintyWarning, match="closer than even extended precision"):
        spec = error_spectrum(d, 4)  # a RuntimeWarning here is an error (filterwarnings)
    theta = (np.arange(2**16) + 0.5) * (2 * np.pi / 2**16)
    error = exact_error(theta, d)
    assert np.isfinite(spec.dc)
    assert abs(float(spec.dc) - float(np.mean(error))) <= 1e-9
    sampled = np.abs(2 * np.mean(error * np.exp(-1j * np.outer(spec.orders, theta)), axis=-1))
    assert np.isfinite(spec.harmonics).all()
    assert np.max(np.abs(spec.amplitude - sampled)) <= 1e-6  # amplitudes |H_n| on 2^16 angles
