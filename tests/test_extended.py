"""The extended-precision path (model/_extended.py) against the independent tests/oracle.py."""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from oracle import Oracle, _gammas
from quaderr import Distortion, InputError
from quaderr.model._extended import (
    error_mp,
    laurent_coefficients_mp,
    polynomial_roots_mp,
    w_mp,
)

EPS = np.finfo(np.float64).eps

CASES = [
    Distortion(
        cos_offset=0.1, sin_phase=0.3, common_cos=0.02, common_sin=-0.013,
        cos_amplitude=1.02, sin_amplitude=0.97, cos_phase=-0.011,
        cos_harmonics={3: (0.01, 0.4)}, sin_harmonics={5: (1e-7, 2.0), 3: (0.004, -1.1)},
    ),
    # a cusp 1e-14 from the origin: w ~ a + (1 + i)(1 - cos theta) (docs/theory.md 6.8)
    Distortion.from_laurent({-1: -0.5 - 0.5j, 0: 1 + 1j, 1: 1e-14 - 0.5 - 0.5j}),
]


@pytest.mark.parametrize("d", CASES)
def test_coefficients_match_the_float_ones_and_the_independent_builder(d: Distortion) -> None:
    gamma = laurent_coefficients_mp(d)
    gamma_float = d.laurent_coefficients()
    scale = float(np.sum(np.abs(gamma_float)))
    # float64 rounds each coefficient by a few ulps of the terms it sums
    assert max(abs(complex(a) - b) for a, b in zip(gamma, gamma_float, strict=True)) <= (
        4 * EPS * scale
    )
    with mp.workdps(40):
        reference = _gammas(d)
        order = d.max_order
        gap = max(abs(gamma[k + order] - reference.get(k, 0)) for k in range(-order, order + 1))
    assert gap <= mp.mpf(10) ** -38 * scale


@pytest.mark.parametrize("d", CASES)
def test_error_matches_the_oracle_to_thirty_digits(d: Distortion) -> None:
    oracle = Oracle(d)
    gamma = laurent_coefficients_mp(d)
    with mp.workdps(30):
        # includes theta = 0, where the cusp case passes 1e-14 from the origin (float64 gives
        # Arg w there only to ~EPS sum|gamma| / 1e-14 ~ 0.1 rad)
        for theta in [*np.linspace(-3.1, 3.1, 12), 0.0, 1e-9]:
            t = mp.mpf(float(theta))
            w = oracle.w(t)
            # both sides at >= 30 digits: Arg w to 1e-29 sum|gamma| / |w|
            allowed = mp.mpf(10) ** -28 / abs(w)
            assert abs(error_mp(gamma, float(theta)) - oracle.eps(t)) <= allowed
            assert abs(w_mp(gamma, float(theta)) - w) <= mp.mpf(10) ** -28


def test_roots_reach_forty_digits_and_split_a_double_root() -> None:
    d = CASES[0]
    gamma = laurent_coefficients_mp(d)
    roots = polynomial_roots_mp(gamma, init=list(np.roots(d.laurent_coefficients()[::-1])))
    assert len(roots) == 2 * d.max_order
    with mp.workdps(40):
        for r in roots:
            size = sum(abs(c) * abs(r) ** k for k, c in enumerate(gamma))
            assert abs(sum(c * r**k for k, c in enumerate(gamma))) <= mp.mpf(10) ** -39 * size
    # (u - 1/2)^2 exactly: the pair comes out to ~1e-20 relative or better, float64 to ~1e-8
    double = polynomial_roots_mp([mp.mpf(0.25), mp.mpf(-1), mp.mpf(1)])
    with mp.workdps(40):
        assert max(abs(r - mp.mpf(0.5)) for r in double) <= mp.mpf(10) ** -19


def test_bad_input_is_named() -> None:
    batch = Distortion(cos_offset=np.array([0.1, 0.2]))
    with pytest.raises(InputError, match=r"batch shape \(2,\)"):
        laurent_coefficients_mp(batch)
    with pytest.raises(InputError, match="degree >= 1, got 0"):
        polynomial_roots_mp([mp.mpc(1), mp.mpc(0)])
