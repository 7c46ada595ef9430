"""A lone inclusion disk that reaches the real axis without a sign change (issue 7, item 4).

A lone disk holds exactly one root of the half-angle polynomial ``p``, and its real interval
meets no other disk, so ``g`` has 0 or 1 zeros there.  With no sign change between ends of
certain sign (``|g| > sigma``) the count is even, hence 0: the disk holds a non-real root.
``trig_zeros`` used to drop every such disk; it now drops it only on that proof and samples it
densely (``m = 1``, found or flagged) where an end is within ``sigma`` of 0.

The inclusion theorem holds for *any* distinct approximations ``t_j`` (docs/theory.md 6.2), so
the result may not depend on them.  Here the quartic path is given approximations in which one
root of a near-double pair (``Im t = 3.2e-3``) is moved 30 % of the way to the real axis: its
disk (radius about 3.9e-3) then reaches the axis alone, its conjugate's (1e-10) does not.
"""

from __future__ import annotations

import numpy as np
import pytest

from quaderr.model import _inclusion, _isolation
from test_iso7_coeff_error import _shoulder
from test_trig_isolation import _true_zeros


@pytest.mark.parametrize("v", [1e-6, 1e-4])
def test_a_lone_disk_without_a_sign_change_changes_nothing(
    monkeypatch: pytest.MonkeyPatch, v: float
) -> None:
    c = _shoulder(v)
    assert _true_zeros(c).size == 0
    plain = _isolation.trig_zeros(c[None])
    original = _isolation._quartic_roots
    lone = []

    def skewed(monic: np.ndarray) -> np.ndarray:
        t = original(monic)
        j = int(np.argmin(np.where(t[0].imag > 0, t[0].imag, np.inf)))
        t[0, j] -= 0.3j * t[0, j].imag
        lone.append(j)
        return t

    radii = []
    real_radii = _inclusion._inclusion_radii

    def recorded(poly: np.ndarray, poly_err: np.ndarray, t: np.ndarray) -> np.ndarray:
        r = real_radii(poly, poly_err, t)
        radii.append((t.copy(), r.copy()))
        return r

    monkeypatch.setattr(_isolation, "_quartic_roots", skewed)
    monkeypatch.setattr(_isolation, "_inclusion_radii", recorded)
    skew = _isolation.trig_zeros(c[None])
    # The case is the one meant: exactly one disk meets the real axis, and it is the moved one.
    t, r = radii[0]
    touching = np.flatnonzero(np.abs(t[0].imag) <= r[0])
    assert touching.tolist() == lone
    assert np.all(np.isnan(skew.angle))
    assert skew.unresolved[0] == plain.unresolved[0] == 0.0
    assert np.array_equal(skew.undecided_width, plain.undecided_width)
