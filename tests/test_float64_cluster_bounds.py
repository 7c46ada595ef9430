"""The float64 bound of cusp and cluster members covers the float64 error (before escalation).

Since tangency members are escalated as well as cusps (model/_escalate_spectrum.py), the
members of tests/test_cusp_edges.py come out exact whatever the float64 path says, so their
float64 cluster windows (``_clusters.WINDOW_RADII`` radii each side of a cluster) are no longer
checked by the public results. They still decide what is escalated: a member whose float64
bound is below a quarter of the promise is trusted as it is. So the float64 DC and harmonics
must lie within that bound (``uncertainty + root_uncertainty``) of the 30-digit oracle, on the
same members. A window too narrow leaves jumps outside it uncounted, and the float64 result
moves beyond its bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from oracle import Oracle
from test_cusp_edges import CASES
from test_tang7_tangency import N_HARM, _float64_spectrum


@pytest.mark.parametrize("name", [n for n in CASES if "pair" in n or "fold" in n])
def test_float64_cluster_bound_covers_the_float64_error(name: str) -> None:
    d = CASES[name]
    dc, harmonics, bound = _float64_spectrum(d)
    o_dc, o_harm, _ = Oracle(d).spectrum(N_HARM)
    off = max(abs(dc - o_dc), float(np.max(np.abs(harmonics - o_harm))))
    assert off <= max(bound, 4 * np.finfo(float).eps), (off, bound)
