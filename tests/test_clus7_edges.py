"""Edges of ``model/_clusters.py`` that make its bounds bind (issue 7, tests/mutation_check.py).

Each case is checked against the mpmath oracle (tests/oracle.py, 30 digits): DC, H_1..H_8 and
the rms exact to ``SPECTRUM_TOL`` (1e-9 deg), or a package warning whose stated bound covers the
error.
"""

from __future__ import annotations

import inspect
import itertools
import re
import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import Oracle
from quaderr import Distortion, error_spectrum
from quaderr.model import error_metrics, theory
from quaderr.model._clusters import pair_radius
from quaderr.model._polyroots import _rebuild_pairs
from quaderr.model._trig import aberth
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
# counted by straddle_uncertainty move the spectrum by < 1e-14.  float64 alone is 1.3e-9 and
# 9.8e-10 rad off here (DC, H_n; checked with the escalation switched off), beyond the promise.
RADIAL = [(1.1e-7, 0.9e-7, 2.7, -1), (1.1e-7, 1.0e-7, 2.8, 1)]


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
    messages = [str(w.message) for w in caught]
    assert off <= SPECTRUM_TOL, f"off by {off:.3g} rad; warnings: {messages}"
    assert not caught, messages


def _exact_roots(coeffs: np.ndarray) -> np.ndarray:
    """Roots of the float64 polynomial (ascending ``coeffs``, taken exactly) at 60 digits."""
    ascending = "asc" in inspect.signature(mp.polyroots).parameters
    values = [mp.mpc(complex(x)) for x in (coeffs if ascending else coeffs[::-1])]
    options = {"asc": True} if ascending else {}
    with mp.workdps(60):
        found = mp.polyroots(values, maxsteps=2000, extraprec=2000, **options)
    return np.array([complex(x) for x in found])


def _pair_and_group(half: float, distance: float, mult: int) -> np.ndarray:
    """Ascending coefficients (max 1) of a pair ``1 +- half`` and a ``mult``-fold root
    ``distance`` half-gaps beyond ``1 - half``, with two simple roots."""
    roots = [1 + half, 1 - half] + [1 - half - distance * half] * mult + [0.3 + 0.2j, -2.0]
    c = np.poly(roots)[::-1].astype(complex)
    return np.asarray(c / np.max(np.abs(c)))


# (half, distance, mult): a close pair (a cluster of _clustered) with a six-fold root 2.3 .. 2.6
# half-gaps beyond it, which turns the Newton step on p' from the pair's midpoint away: the
# rebuilt pair lands beyond twice the pair's gap (with the guard at 200x: 0.13 and 0.21 from the
# truth, against Aberth's 3.7e-8 and 6.6e-9), and only the locality guard (2x the gap) discards
# it.
RUNAWAY = [(0.03, 2.6, 6), (0.05, 2.3, 6)]
# Known defect (left open): with a six- or eight-fold root 2.6 .. 6 half-gaps beyond the pair
# the expansion of _rebuild_pairs (h^2 g'/2g to O(h^4)) is not accurate and the rebuilt pair
# stays inside the guard yet lands 0.066 and 0.18 from the truth (Aberth: 4.7e-8, 2e-7).  Not
# reached through polynomial_roots in the configurations tried (no row re-solved).
WRONG_INSIDE = [(0.03, 3.0, 6), (0.05, 2.6, 8)]


# Known defects are non-strict xfails: a mutation elsewhere that happens to change them (e.g.
# linking more roots, which states a larger bound) must not count as a test that bites.
_KNOWN = pytest.mark.xfail(strict=False, reason="rebuild inaccurate next to a multiple root")


@pytest.mark.parametrize(("half", "distance", "mult"),
                         [*RUNAWAY, *(pytest.param(*c, marks=_KNOWN) for c in WRONG_INSIDE)])
def test_rebuilt_pair_is_never_worse_than_aberths(half: float, distance: float, mult: int) -> None:
    """_polyroots._rebuild_pairs on Aberth's roots (its input in polynomial_roots): the pair it
    returns is no farther from the exact roots (mpmath, 60 digits) than Aberth's, i.e. a rebuilt
    pair that ran away from its neighbourhood is discarded (the locality guard, 2x the gap)."""
    coeffs = _pair_and_group(half, distance, mult)
    found = aberth(coeffs[None].copy())
    rebuilt = _rebuild_pairs(coeffs[None], found.copy())[0]
    truth = _exact_roots(coeffs)
    pair = [t for t in truth if min(abs(t - 1 - half), abs(t - 1 + half)) < half / 2]
    assert len(pair) == 2

    def worst(roots: np.ndarray) -> float:
        return max(float(np.min(np.abs(roots - t))) for t in pair)

    assert worst(rebuilt) <= worst(found[0]) * (1 + 1e-9) + 1e-15, (
        f"rebuilt pair {worst(rebuilt):.3g} from the truth, Aberth's {worst(found[0]):.3g}")


def _line_through_origin(k: int) -> Distortion:
    """``z = (1 + i)(cos theta - c)``, ``c = 1 - 2^-k``: a curve through the origin exactly twice,
    at ``theta = +-alpha`` (``alpha = acos c ~ 2^((1 - k)/2)``), with exactly binary parameters."""
    c = 1 - 2.0**-k
    return Distortion(cos_offset=-c, sin_offset=-c, cos_amplitude=0.0, sin_amplitude=0.0,
                      common_cos=1.0)


def _line_truth(k: int, n_harmonics: int) -> tuple[float, np.ndarray, float]:
    """DC, H_n (``H_n = C_n e^{i phi_n} = 2i X_n``) and rms of :func:`_line_through_origin`.

    ``eps = Arg(z e^{-i theta})`` is ``pi/4 - theta`` for ``|theta| < alpha`` and ``-3 pi/4 -
    theta`` outside, each wrapped to ``(-pi, pi]``: integrated piece by piece at 40 digits
    (the oracle of tests/oracle.py refuses curves exactly through the origin)."""
    with mp.workdps(40):
        alpha = mp.acos(1 - mp.mpf(2) ** -k)
        starts = (mp.pi / 4, -3 * mp.pi / 4)
        cuts = {-mp.pi, mp.pi, -alpha, alpha}
        for s in starts:  # where s - theta = pi (mod 2 pi): the wrap
            cuts |= {t for j in range(-2, 3) if -mp.pi < (t := s - mp.pi + 2 * mp.pi * j) < mp.pi}
        points = sorted(cuts)
        dc, square = mp.mpf(0), mp.mpf(0)
        harm = [mp.mpc(0)] * n_harmonics
        for a, b in itertools.pairwise(points):
            mid = (a + b) / 2
            s = starts[0] if abs(mid) < alpha else starts[1]
            shift = -2 * mp.pi * mp.floor((s - mid + mp.pi) / (2 * mp.pi))

            def eps(t: mp.mpf, s: mp.mpf = s, shift: mp.mpf = shift) -> mp.mpf:
                return s - t + shift

            dc += mp.quad(eps, [a, b])
            square += mp.quad(lambda t: eps(t) ** 2, [a, b])
            for n in range(1, n_harmonics + 1):
                harm[n - 1] += mp.quad(lambda t, n=n: eps(t) * mp.expj(-n * t), [a, b])
        return (float(dc / (2 * mp.pi)), np.array([complex(1j * h / mp.pi) for h in harm]),
                float(mp.sqrt(square / (2 * mp.pi))))


def _line_case(k: int) -> tuple[float, float]:
    """Worst error of DC, H_1..H_8 and the rms of the line case, and the largest bound stated."""
    d = _line_through_origin(k)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, 8)
        rms = float(error_metrics(d).rms)
    dc0, harm0, rms0 = _line_truth(k, 8)
    off = max(abs(float(spec.dc) - dc0), float(np.max(np.abs(spec.harmonics - harm0))),
              abs(rms - rms0))
    stated = [float(m.group(1)) for w in caught
              if (m := re.search(r"uncertain by up to ([0-9.e+-]+) rad", str(w.message)))]
    return off, max(stated, default=0.0)


@pytest.mark.parametrize("k", [48, 51])
def test_two_exact_passes_in_one_cluster_window_are_covered(k: int) -> None:
    """Two passes through the origin 1.7e-7 and 6e-8 apart, within each other's reach: one
    cluster window (_clusters.cusp_corrections), which 40 digits cannot settle (the curve is
    exactly through the origin).  The float64 values are off by 3.4e-7 and 1.2e-7 rad (H_n; the
    net jump put on one member), and the warning's bound (4.8e-6, 4.4e-6 rad, nearly all of it
    the window's W S / pi) covers that."""
    off, stated = _line_case(k)
    assert stated > 0.0
    assert off <= stated, f"off by {off:.3g} rad, stated {stated:.3g}"


@pytest.mark.xfail(strict=False, reason="undecided passages off the real axis are not linked")
def test_two_exact_passes_apart_are_covered() -> None:
    """Known wrong value at an exact boundary (left open): the passes 4.8e-7 apart (``k = 45``)
    are too far apart to link by their radii (2.3e-8), and both directions count as undecided
    (``|Im w'| = 2.4e-7`` is within theory.jump_points' drift bound, 3.7e-7), so the rule for a
    curve along the real axis (``+pi`` for ``w' < 0``) corrects them, which is wrong for this
    curve at 45 deg; _clusters links undecided neighbours only where the curve between them
    lies on the negative real axis.  The DC comes out 4.8e-7 rad off (2 alpha: a 2 pi jump
    between the passes) and H_n 9.5e-7, while the warning states 4.7e-8.  (The cusp pair test
    at 200 radii links them: still 9.5e-7 off, but then 9.2e-6 stated.)"""
    off, stated = _line_case(45)
    assert off <= stated, f"off by {off:.3g} rad, stated {stated:.3g}"
