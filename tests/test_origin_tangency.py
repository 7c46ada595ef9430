"""A known failure (found by the issue-7 mutation sweep, not fixed): a curve tangent to the
real axis within rounding of the origin.

``w = i(b - c)/2 u^-1 + i c + (-i(b + c)/2) u`` (``b = 1``, ``c = 0.5(1 - 1e-16)``) is
``sin theta + i c' (1 - cos theta)`` up to rounding: it touches the real axis at the origin.
``error_spectrum`` finds a crossing of the negative real axis 3e-8 rad before the pass through
the origin, both of size -2 pi, and states an uncertainty of 1.7e-6 rad, but its DC is
-pi/2 against +pi/2 from the mean of its own ``exact_error`` on 2^16 angles (and the oracle).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from quaderr import Distortion, error_spectrum, exact_error


@pytest.mark.xfail(strict=True, reason="DC off by pi at an origin tangency (issue 7, open)")
def test_dc_at_a_tangency_through_the_origin_is_within_its_stated_bound() -> None:
    b, c = 1.0, 0.5 * (1 - 1e-16)
    d = Distortion.from_laurent(np.array([0, 0, 0.5j * (b - 0.5), 1j * c, -0.5j * (b + 0.5)]))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        spec = error_spectrum(d, 4)
    theta = (np.arange(2**16) + 0.5) * (2 * np.pi / 2**16)
    sampled = float(np.mean(exact_error(theta, d)))
    assert abs(float(spec.dc) - sampled) <= 1e-4
