"""A curve tangent to the real axis within rounding of the origin (found by the issue-7 mutation
sweep).

``w = i(b - c)/2 u^-1 + i c + (-i(b + c)/2) u`` (``b = 1``, ``c = 0.5(1 - 1e-16)``) is
``sin theta + i c' (1 - cos theta)`` up to rounding: it touches the real axis at the origin.
Float64 finds a crossing of the negative real axis 3e-8 rad before the pass through the origin,
both of size -2 pi, and states an uncertainty of 1.7e-6 rad, but its DC was -pi/2 against +pi/2
from the mean of its own ``exact_error`` on 2^16 angles (and the oracle): a strict xfail until
tangency members were escalated.  Their jump bound now sends the member to 40 digits
(docs/theory.md 6.5, 6.9), which decides the tangency from the exact parameters: DC, harmonics
and rms come out as the 30-digit oracle's, with no warning.
"""

from __future__ import annotations

import warnings

import numpy as np

from oracle import Oracle
from quaderr import Distortion, JumpUncertaintyWarning, error_spectrum, exact_error
from quaderr.model import error_metrics

SPEC_TOL = np.radians(1e-9)


def test_dc_at_a_tangency_through_the_origin_is_exact_without_warning() -> None:
    b, c = 1.0, 0.5 * (1 - 1e-16)
    d = Distortion.from_laurent(np.array([0, 0, 0.5j * (b - 0.5), 1j * c, -0.5j * (b + 0.5)]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", JumpUncertaintyWarning)
        spec = error_spectrum(d, 4)
        rms = float(error_metrics(d).rms)
    theta = (np.arange(2**16) + 0.5) * (2 * np.pi / 2**16)
    sampled = float(np.mean(exact_error(theta, d)))
    assert abs(float(spec.dc) - sampled) <= 1e-4  # the sign of the DC (it was off by pi)
    dc, harmonics, oracle_rms = Oracle(d).spectrum(4)
    assert abs(float(spec.dc) - dc) <= SPEC_TOL
    assert np.max(np.abs(spec.harmonics - harmonics)) <= SPEC_TOL
    assert abs(rms - oracle_rms) <= SPEC_TOL
