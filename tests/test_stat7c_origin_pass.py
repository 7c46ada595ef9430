"""Peaks of curves exactly through the origin whose extremes are stationary points (issue 7).

``Cos = c0 + cos t + a2 cos 2t + a3 cos 3t + s sin t`` and ``Sin = sin t + b2 sin 2t + b3 sin 3t +
s sin t`` with ``c0 = 1 - a2 + a3`` vanish exactly at ``t = pi`` from their float64 parameters,
so the 40-digit peak path (model/_escalate_peaks.py) takes a pass through the origin at
``MAX_DPS``.  Its stationary polynomial ``Im(conj(w) w')`` has a double root there, which that
path now divides out before the root solve (it made the iteration converge linearly: 6 .. 13 s
per member at order 3 before, 0.2 s after, the same values bit for bit).  The extremes of these
members lie at stationary points away from the pass, beyond its one-sided limits ``Arg(+-w')``,
so the roots left after the division decide them.  The reference is independent of the model:
``eps`` from the parameters at 50 digits (tests/oracle.py's Laurent coefficients), dense samples
refined by ``findroot`` on ``eps'``, and the limits at the pass.
"""

from __future__ import annotations

import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import _gammas
from quaderr import Distortion, PeakUncertaintyWarning
from quaderr.model import error_metrics
from quaderr.model._escalate_peaks import MAX_DPS, escalated_extremes
from quaderr.model.metrics import PEAK_TOL

CASES = [  # (a2, a3, s, b2, b3)
    (0.125, 0.5, 0.229, -0.499, -0.534),
    (-0.5, 0.0, 0.183, -0.173, -0.375),
    (-0.25, 0.5, 0.349, 0.231, -0.112),
    (-0.5, 0.5, 0.266, -0.148, -0.365),
]


def _through_origin(a2: float, a3: float, s: float, b2: float, b3: float) -> Distortion:
    return Distortion(cos_offset=1.0 - a2 + a3, cos_harmonics={2: (a2, 0.0), 3: (a3, 0.0)},
                      common_sin=s, sin_harmonics={2: (b2, 0.0), 3: (b3, 0.0)})


def _reference(d: Distortion, samples: int = 500) -> tuple[float, float]:
    """``(sup eps, inf eps)`` at 50 digits: samples off the pass, refined, and its limits."""
    with mp.workdps(50):
        g = _gammas(d)

        def w(t: mp.mpf) -> mp.mpc:
            return sum((c * mp.expj((k - 1) * t) for k, c in g.items()), mp.mpc(0))

        def eps(t: mp.mpf) -> mp.mpf:
            return mp.arg(w(t))

        w1 = sum((c * mp.mpc(0, k - 1) * mp.expj((k - 1) * mp.pi) for k, c in g.items()),
                 mp.mpc(0))
        assert abs(w(mp.pi)) < mp.mpf(10) ** -45  # exactly through the origin
        nodes = [-mp.pi + 2 * mp.pi * (j + mp.mpf(1) / 3) / samples for j in range(samples)]
        values = [eps(t) for t in nodes]
        out = []
        for sign in (1, -1):
            best = [sign * v for v in (mp.arg(w1), mp.arg(-w1))] + [sign * v for v in values]
            for j in sorted(range(samples), key=lambda i: -sign * values[i])[:4]:
                t = mp.findroot(lambda x: mp.diff(eps, x), nodes[j])
                best.append(sign * eps(t))
            out.append(sign * max(best))
        return float(out[0]), float(out[1])


@pytest.mark.parametrize("case", CASES)
def test_pass_through_the_origin_with_stationary_extremes(case: tuple[float, ...]) -> None:
    d = _through_origin(*case)
    found = escalated_extremes(d, np.array([]), tol=PEAK_TOL)
    assert found.resolved
    assert found.dps == MAX_DPS  # taken as a pass only at full precision
    assert not found.jumps
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = error_metrics(d)
    assert not [w for w in caught if issubclass(w.category, PeakUncertaintyWarning)]
    high, low = _reference(d)
    # the extremes are not the pass's limits, which differ by pi
    assert high - low > 3.15
    assert abs(float(m.maximum) - high) <= PEAK_TOL
    assert abs(float(m.minimum) - low) <= PEAK_TOL
    assert abs(float(m.peak_to_peak) - (high - low)) <= PEAK_TOL
