"""Edges of ``model/_clusters.py`` that make its bounds bind (issue 7, tests/mutation_check.py).

Each case is checked against the mpmath oracle (tests/oracle.py, 30 digits): DC, H_1..H_8 and
the rms exact to ``SPECTRUM_TOL`` (1e-9 deg), or a package warning whose stated bound covers the
error.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from oracle import Oracle
from quaderr import Distortion, error_spectrum
from quaderr.model import error_metrics, theory
from quaderr.model._clusters import pair_radius
from quaderr.model.theory import SPECTRUM_TOL

_FAR = (0.3 + 0.1j, 2.5 * np.exp(1j))


def _radial_pair(near: float, half: float, theta0: float, side: int) -> Distortion:
    """``z`` with a radial pair ``e^{i theta0} (1 - side (near + half) (1 -+ half))`` and
    ``_FAR``: both roots on one side (``side`` 1 inside, -1 outside), the nearer one about
    ``near`` from the circle, the pair split by ``2 half``."""
    r0 = np.exp(1j * theta0) * (1 - side * (near + half))
    q = np.poly([r0 * (1 - half), r0 * (1 + half), *_FAR])[::-1] * 0.8 * np.exp(0.3j)
    return Distortion.from_laurent(q)


def _within_radius_same_side(d: Distortion) -> np.ndarray:
    """Roots off the circle but within their own radius of it whose partner is on their side."""
    fac = theory.factorize(d)
    gamma = fac.gamma.reshape(1, -1)
    lead, zero = theory._leading(fac)
    roots = fac.roots.reshape(1, -1)
    radius, partner = pair_radius(gamma / np.max(np.abs(gamma)), roots, lead, zero)
    on = fac.on_circle.reshape(1, -1)
    side = np.where(on, 0, np.where(fac.inside.reshape(1, -1), 1, 2))
    same = np.take_along_axis(side, partner, -1) == side
    near = np.isfinite(roots) & (np.abs(np.abs(roots) - 1) <= radius)
    return np.asarray((near & ~on & same)[0])


# (near, half, theta0, side): a radial near-double root ~1e-7 from the circle, both roots on one
# side, the nearer within its pair radius (1.5e-7) of the circle but not on it; the other roots
# counted by straddle_uncertainty move the spectrum by < 1e-14.  float64 alone is 1.2e-9 ..
# 1.3e-9 rad off here (DC, H_n; checked with the escalation switched off), beyond the promise.
RADIAL = [
    (1.1e-7, 0.9e-7, 2.7, -1),
    (1.0e-7, 1.0e-7, 2.7, -1),
    (0.8e-7, 0.9e-7, 3.2, 1),
    (1.1e-7, 1.0e-7, 2.8, 1),
]


@pytest.mark.parametrize(("near", "half", "theta0", "side"), RADIAL)
def test_root_within_its_radius_of_the_circle_is_counted(
    near: float, half: float, theta0: float, side: int
) -> None:
    """_clusters.straddle_uncertainty counts a root within its radius of the circle even when
    its partner is on its side: the rounding can carry it across.  Counted, the member is
    recomputed at 40 digits and comes out exact; left out (as with the radius cut 100x), its
    float64 spectrum is returned, up to 1.3e-9 rad off (beyond the promise; warned only through
    a crossing's bound, 1.1e-7 rad, where there is one)."""
    d = _radial_pair(near, half, theta0, side)
    assert np.any(_within_radius_same_side(d)), "the case lost its root within its radius"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
        rms = float(error_metrics(d).rms)
    dc0, harm0, rms0 = Oracle(d).spectrum(8)
    off = max(abs(float(spec.dc) - dc0), float(np.max(np.abs(spec.harmonics - harm0))),
              abs(rms - rms0))
    assert off <= SPECTRUM_TOL, f"off by {off:.3g} rad; warnings: {[str(w.message) for w in caught]}"
    assert not caught, [str(w.message) for w in caught]
