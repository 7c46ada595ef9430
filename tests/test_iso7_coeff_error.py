"""``trig_zeros`` with a coefficient error: every zero of every ``g`` within it, found or flagged.

``trig_zeros(c, coeff_error)`` promises its zeros for *every* trigonometric polynomial whose
coefficients lie within ``coeff_error`` of ``c`` (the stationary polynomial ``Im(conj w w')``
is known only to its rounding, docs/theory.md 6.2): each real zero of each such ``g`` is
either reported (to its rounding) or inside a window flagged undecided (``undecided_angle``
+- ``undecided_width``, which ``metrics._undecided_stationary`` then samples).  The proof step
has two parts, and each case below needs its own:

* the disks must hold the roots of every ``g`` in the ball (the error's half-angle image in
  the radii), else a zero that only a neighbour of ``c`` has lies outside every disk and no
  decision is ever made about it;
* the sign decisions must hold for every ``g`` in the ball (``sum e_p`` in ``sigma``), else a
  pair whose extremum is within the error is decided from ``c`` alone;
* a densely sampled group (3+ merged disks) must certify a sample interval zero-free or
  monotone only with the full Taylor remainder ``G2 h^2 / 8`` (``G3 h^2 / 8``), else a whole
  near-triple cluster inside one interval is taken for one simple zero.

Every zero is from mpmath at 50 digits (the float coefficients of each ``g`` taken exactly).
"""

from __future__ import annotations

import numpy as np
import pytest

from quaderr.model import _isolation
from test_trig_isolation import _hermitian, _near_triple_at, _true_zeros


def _shoulder(v: float, x0: float = 1.3) -> np.ndarray:
    """``g = (1 - cos(x - x0)) (1 + 0.5 cos(x + 1)) + v``: no zero, a minimum ``v`` at ``x0``."""
    bump = np.array([-np.exp(1j * x0) / 2, 1.0, -np.exp(-1j * x0) / 2])
    tilt = np.array([0.25 * np.exp(-1j), 1.0, 0.25 * np.exp(1j)])
    c = _hermitian(np.convolve(bump, tilt))
    c[c.size // 2] += v
    return c


def _uncovered(c: np.ndarray, err: np.ndarray, truth: np.ndarray) -> list[float]:
    """The zeros in ``truth`` that ``trig_zeros(c, err)`` neither reports nor flags."""
    z = _isolation.trig_zeros(c[None], err[None])
    found = z.angle[0][np.isfinite(z.angle[0])]
    flagged = z.undecided_width[0] > 0
    where, width = z.undecided_angle[0][flagged], z.undecided_width[0][flagged]
    out = []
    for x in truth:
        near = np.any(np.abs(found - x) <= 1e-9)
        gap = np.abs(np.mod(where - x + np.pi, 2 * np.pi) - np.pi)
        if not near and not np.any(gap <= width):
            out.append(float(x))
    return out


@pytest.mark.parametrize("v", [1e-12, 1e-10])
def test_a_pair_only_a_neighbour_has_is_flagged(v: float) -> None:
    """_isolation coefficient error in the disks and in sigma (each needed alone).

    ``c`` has no real zero, but ``c - 3v`` (its constant coefficient moved by the error
    ``e_0 = 3v``) has two, ``sqrt(4 v / 1.5)`` from ``x0``.  With the error's image cut 100x in
    the disks, ``c``'s disks stay off the real axis and nothing is decided there; with it cut
    100x in ``sigma``, the pair's extremum ``v`` counts as a certain "no zero".
    """
    c = _shoulder(v)
    err = np.zeros(c.size)
    err[c.size // 2] = 3 * v
    neighbour = c.copy()
    neighbour[c.size // 2] -= 3 * v
    truth = _true_zeros(neighbour)
    assert truth.size == 2
    assert _true_zeros(c).size == 0
    assert not _uncovered(c, err, truth)
    # The error is what makes the window: without it the same c is decided (no zero), which is
    # right for c itself.
    assert not np.any(_isolation.trig_zeros(c[None]).undecided_width > 0)


@pytest.mark.parametrize("shift", [0.0, -1.0, 1.0])
def test_a_cluster_inside_one_sample_interval_is_flagged(shift: float) -> None:
    """_isolation dense-sampling Taylor slack h^2 / 8 (zero-free, monotone).

    Two near-triple zeros (``sin x (sin^2 x - 1e-8)``: three zeros 1e-4 apart each) with an
    error of 1e-10 on the constant coefficient: the widened disks merge into groups so wide
    that a whole cluster falls inside one of the ``16 m + 1`` sample intervals, where ``g'``
    keeps its sign at both ends.  Only the Taylor remainder shows that such an interval may
    hold more than one zero; cut 100x, it is certified monotone, one zero is counted for three
    and two of them (of ``c`` itself, and of its neighbours ``c +- e_0``) are lost unflagged.
    """
    c = _near_triple_at(1e-8, 1.1)
    err = np.zeros(c.size)
    err[c.size // 2] = 1e-10
    member = c.copy()
    member[c.size // 2] += shift * 1e-10
    truth = _true_zeros(member)
    assert truth.size >= 2
    assert not _uncovered(c, err, truth)
