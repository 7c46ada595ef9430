"""Curves tangent to the real axis at (within rounding of) the origin, against the mpmath oracle.

``w = sin theta + i (c - cos(theta) / 2)`` with ``c`` within a few ulp of ``1/2`` touches the
real axis at the origin (``w = theta + i theta^2 / 4 + ...``): for ``c`` just below ``1/2`` the
exact curve passes ``1/2 - c`` below the origin and crosses the negative real axis some
``sqrt(4 (1/2 - c))`` rad before it (a jump of ``-2 pi``), for ``c`` just above it passes above
with no crossing.  The root of ``u^K z`` is within rounding of the unit circle and is put on it.
``error_spectrum`` used to count the crossing and the passage's own ``-pi`` both, a DC off by
``pi`` (and every harmonic by 2) under a stated 1.7e-6 rad; ``theory._settle_passages`` now takes
the passage's correction from the error beside it (docs/theory.md 6.4).  Measured against the
oracle (tests/oracle.py, 30 digits) on the 25 cases below: off by at most 2.3e-8 rad, where a
warning states 6.8e-8 .. 2.4e-6 rad, and by at most 1.1e-14 rad where none is given; main was
off by pi (2 pi, 3 pi at harmonic 2, 3) in 18 of them, from 1 to 300 ulp below, each under a
stated 1.2e-7 .. 2.4e-6 rad.
"""

from __future__ import annotations

import os
import re
import warnings

import numpy as np
import pytest

from oracle import Oracle
from quaderr import Distortion, JumpUncertaintyWarning, error_spectrum, exact_error
from quaderr.model import error_metrics
from quaderr.model.theory import SPECTRUM_TOL

# Each case costs about 1 s of oracle quadrature: a representative third by default, all of them
# with CI=true (or QUADERR_FULL_EDGES=1), as in tests/test_cusp_edges.py.
_FULL = os.environ.get("CI") == "true" or os.environ.get("QUADERR_FULL_EDGES") == "1"
_OFFSETS = [-1, -2, -3, -10, -30, -100, -300, -1000, 1, 3, 30, 100, 1000]
_SHAPES: list[tuple[int, dict[str, float]]] = [
    (-1, {"reverse": True}), (-30, {"reverse": True}), (3, {"reverse": True}),
    (-1, {"turn": 1.0}), (-100, {"turn": 2.5}), (10, {"turn": -2.0}),
    (-3, {"n": 2}), (-30, {"n": 3}), (30, {"n": 2}),
    (-1, {"flat": 0.3}), (-100, {"flat": -0.2, "turn": 0.7}), (3, {"flat": 0.3}),
]
if not _FULL:
    _OFFSETS = [-1, -100, -300, 3]
    _SHAPES = [_SHAPES[i] for i in (0, 4, 7, 9)]


def _tangent(c: float, *, turn: float = 0.0, n: int = 1, reverse: bool = False,
             flat: float = 0.0) -> Distortion:
    """``w = s sin(n t) + i (c - cos(n t) / 2) + flat (1 - cos t)^2`` with ``t = theta - turn``.

    ``c - 1/2`` is how far above the origin the curve passes at ``t = 0`` (where it is tangent
    to the real axis); ``s = -1`` if ``reverse`` (the curve runs the other way through it).
    """
    s = -1.0 if reverse else 1.0
    d: dict[int, complex] = {0: 1j * c, n: -0.5j * s - 0.25j, -n: 0.5j * s - 0.25j}
    for p, v in {0: 1.5 * flat, 1: -flat, -1: -flat, 2: 0.25 * flat, -2: 0.25 * flat}.items():
        d[p] = d.get(p, 0.0) + v
    d = {p: v * np.exp(-1j * p * turn) for p, v in d.items()}
    order = max(abs(p + 1) for p in d)
    gamma = np.zeros(2 * order + 1, complex)
    for p, v in d.items():
        gamma[p + 1 + order] += v  # z = w u: gamma_k = d_{k-1}
    return Distortion.from_laurent(gamma)


def _ulps(x: float, k: int) -> float:
    for _ in range(abs(k)):
        x = float(np.nextafter(x, np.sign(k) * np.inf))
    return x


def _stated(caught: list[warnings.WarningMessage]) -> float:
    found = [float(m.group(1)) for w in caught
             if (m := re.search(r"up to ([0-9.e+-]+) rad", str(w.message)))]
    return max(found, default=0.0)


def _off(d: Distortion, n: int = 6) -> tuple[float, float]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        spec = error_spectrum(d, n)
    dc0, harm0, _ = Oracle(d).spectrum(n)
    off = max(abs(float(spec.dc) - dc0), float(np.max(np.abs(spec.harmonics - harm0))))
    return off, _stated(caught)


@pytest.mark.parametrize("k", _OFFSETS)
def test_tangency_at_the_origin_matches_the_oracle(k: int) -> None:
    """``c = 1/2`` moved by ``k`` ulp (below: a crossing 1e-8 .. 5e-7 rad before the origin;
    above: none): DC and H_1..H_6 within ``max(SPECTRUM_TOL, stated)`` of the oracle.  Main:
    off by pi (H_n by 2) for k = -1 .. -300 under a stated 1.2e-7 .. 2.2e-6 rad."""
    off, stated = _off(_tangent(_ulps(0.5, k)))
    assert off <= max(SPECTRUM_TOL, stated), f"off by {off:.3g}, stated {stated:.3g}"


@pytest.mark.parametrize(("k", "shape"), _SHAPES)
def test_other_tangencies_at_the_origin_match_the_oracle(k: int, shape: dict[str, float]) -> None:
    """The same tangency run backwards, turned to another angle, at harmonic 2 or 3 (two or
    three passages, each with its own crossing) and flattened by a real ``(1 - cos)^2`` term
    (order 3): within ``max(SPECTRUM_TOL, stated)`` of the oracle."""
    off, stated = _off(_tangent(_ulps(0.5, k), **shape))
    assert off <= max(SPECTRUM_TOL, stated), f"off by {off:.3g}, stated {stated:.3g}"


def test_dc_at_a_tangency_agrees_with_the_mean_of_exact_error() -> None:
    """The first case found (``c = 0.5 (1 - 1e-16)``): the DC against the mean of the package's
    own ``exact_error`` on 2^16 angles (pointwise exact; the window of the crossing is 3e-8
    rad, so the mean is within 1e-6 of the DC).  Main: -pi/2 against +pi/2."""
    d = _tangent(0.5 * (1 - 1e-16))
    with warnings.catch_warnings(record=True):
        warnings.simplefilter("always")
        spec = error_spectrum(d, 4)
    theta = (np.arange(2**16) + 0.5) * (2 * np.pi / 2**16)
    sampled = float(np.mean(exact_error(theta, d)))
    assert abs(float(spec.dc) - sampled) <= 1e-4


def test_dc_at_a_tangency_through_the_origin_is_exact_without_warning() -> None:
    """The case that was a strict xfail (DC off by pi under a stated 1.7e-6 rad): its jump bound
    now sends it to 40 digits (docs/theory.md 6.9), exact and with no warning."""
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
    assert abs(float(spec.dc) - dc) <= SPECTRUM_TOL
    assert np.max(np.abs(spec.harmonics - harmonics)) <= SPECTRUM_TOL
    assert abs(rms - oracle_rms) <= SPECTRUM_TOL
