"""The peak next to a cusp whose float64 rounding is near its worst case (issue 7).

``_near_origin.near_origin_hidden`` sends a member to the extended-precision path where ``eps`` at
a candidate, known only to ``2 sigma_w / |w|``, may move the maximum or the minimum by more than
``PEAK_TOL``.  ``sigma_w`` is a worst-case bound on the rounding of ``w``; in most curves the
rounding that occurs is some 1e-3 of it, but on a curve with few terms, evaluated away from
``theta = 0`` (where ``u = 1`` is exact), it reaches 1/40 of it.  The case below is the worst of
3000 seeded candidates (a segment cusp ``w = g (1 - cos(theta - t_1)) + delta``, ``|delta| =
0.0215 sigma_w / PEAK_TOL``, turned to a random ``t_1``): float64 alone gets its minimum, the
dip, 1.14 ``PEAK_TOL`` off (the rounding is 0.0245 ``sigma_w`` there), so a bound 100x smaller
than ``2 sigma_w / |w|`` (0.93 ``PEAK_TOL`` there) would keep it out of the extended path and
return it silently wrong.
"""

from __future__ import annotations

import warnings

import numpy as np

from oracle import Oracle
from quaderr import Distortion, error_metrics
from quaderr.model._trig import error_bound
from quaderr.model.metrics import PEAK_TOL
from quaderr.model.theory import factorize

_GAMMA = [("0x0.0p+0", "0x0.0p+0"), ("0x0.0p+0", "0x0.0p+0"),
          ("0x1.f25a0eca6416cp-2", "0x1.29ad03901c256p-1"),
          ("-0x1.70abde862787fp+0", "0x1.e64ecc29e725cp-2"),
          ("0x1.7393243094f04p-5", "-0x1.83814e2ebc2a0p-1")]


def test_cusp_with_near_worst_rounding_has_exact_extremes() -> None:
    """Against the mpmath oracle: maximum and minimum within ``PEAK_TOL``, no warning needed.
    Checked: with ``2.0 * sigma / size`` cut to ``0.02`` the minimum is 1.14 ``PEAK_TOL`` off."""
    d = Distortion.from_laurent(
        np.array([complex(float.fromhex(a), float.fromhex(b)) for a, b in _GAMMA]))
    fac = factorize(d)
    sigma = float(error_bound(fac.gamma.reshape(1, -1))[0])
    high, low = Oracle(d).extrema()
    # The case as built: the dip is the minimum (eps = Arg delta there).
    assert 1.3 < low < 1.4
    assert high > 2.8
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        m = error_metrics(d)
    assert abs(float(m.maximum) - high) <= PEAK_TOL
    assert abs(float(m.minimum) - low) <= PEAK_TOL, (
        f"minimum off by {abs(float(m.minimum) - low) / PEAK_TOL:.3g} PEAK_TOL "
        f"(sigma_w {sigma:.3g})")
