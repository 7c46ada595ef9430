"""Stationary points of high orders (K >= 15) with tiny top harmonics (issue 7, review).

The stationary points are the real zeros of ``Im(conj w w')``, a trigonometric polynomial of
degree ``2K``; ``trig_zeros`` isolates the ``4K`` roots of its half-angle polynomial
``p(t) = (1 + t^2)^{2K} g``.  Its transform matrix holds the integers
``K_k = sum_j (-1)^{k-j} C(P+p, j) C(P-p, k-j)``, whose terms reach ``C(4K, 2K)``: beyond
``4K = 56`` they pass ``2^53``, and summed in float64 the entries came out up to 16 (``4K =
60``) .. 372 (``4K = 64``) off, far past the coefficient rounding bound of the inclusion disks.
A real zero then fell outside its disk: one of the two stationary points of a first-order
distortion with a harmonic of order 15 and amplitude 1e-12 was lost and the minimum came out
4.5e-5 rad high, with no warning.  The tests below check the matrix against exact integers,
the zeros of that polynomial against mpmath, the extrema of a seeded scan over orders
2 .. 31 and amplitudes 1e-15 .. 1e-4 against the oracle (tests/oracle.py) to 1e-6 deg, and
the crossings (zeros of ``Im w``, degree ``K + 1``: inexact from ``K = 28``) through the DC
and harmonics.  By
default a subset of the scan runs; with CI=true (or QUADERR_FULL_EDGES=1) all of it does.
"""

from __future__ import annotations

import os
import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import Oracle, mp_polyroots
from quaderr import Distortion, error_spectrum
from quaderr._warnings import QuaderrWarning
from quaderr.model import _isolation, error_metrics
from quaderr.model.metrics import _stationary_polynomial, error_extrema, stationary_points

PEAK_TOL = np.radians(1e-6)
SPEC_TOL = np.radians(1e-9)
FULL = os.environ.get("CI") == "true" or os.environ.get("QUADERR_FULL_EDGES") == "1"

#: The reviewer's base (two stationary points) and the harmonics that lost one of them.
BASE = {"cos_offset": 0.04, "sin_offset": -0.07, "sin_amplitude": 1.01, "cos_phase": 0.04}
REPRODUCERS = [{15: (1e-12, 0.7)}, {16: (1e-9, 0.7)}, {15: (1e-6, 0.7)}]


def _exact_row(half: int, p: int) -> list[complex]:
    """Coefficients of ``(1 + i t)^{P+p} (1 - i t)^{P-p}``, by repeated exact multiplication.

    Gaussian integers as pairs of Python ints (independent of the Krawtchouk sum in _isolation),
    rounded to float64 once at the end.
    """
    re, im = [1], [0]
    for sign in [1] * (half + p) + [-1] * (half - p):
        # (re + i im)(t) * (1 + sign i t)
        new_re = [*re, 0]
        new_im = [*im, 0]
        for k in range(len(re)):
            new_re[k + 1] -= sign * im[k]
            new_im[k + 1] += sign * re[k]
        re, im = new_re, new_im
    return [complex(float(a), float(b)) for a, b in zip(re, im, strict=True)]


@pytest.mark.parametrize("half", [2, 28, 29, 30, 32, 62])
def test_half_angle_matrix_is_exactly_rounded(half: int) -> None:
    matrix = _isolation._half_angle_matrix(half)
    for index in range(2 * half + 1):
        row = _exact_row(half, index - half)
        assert matrix[index].tolist() == row, (half, index - half)


def _zeros_mpmath(c: np.ndarray) -> np.ndarray:
    """Real zeros in ``[0, 2 pi)`` of ``g = sum_p c[p + P] e^{ip theta}`` (mpmath, 50 digits)."""
    with mp.workdps(50):
        coeffs = [mp.mpc(complex(x)) for x in c]
        while coeffs and coeffs[-1] == 0:  # exactly zero top and bottom powers
            coeffs = coeffs[:-1]
        while coeffs and coeffs[0] == 0:
            coeffs = coeffs[1:]
        roots = mp_polyroots(coeffs, maxsteps=600, extraprec=400)
        on = [r for r in roots if abs(abs(r) - 1) < mp.mpf(10) ** -20]
        return np.sort([float(mp.arg(r) % (2 * mp.pi)) for r in on])


def test_stationary_points_of_a_tiny_top_harmonic_are_all_found() -> None:
    # The zeros of the degree-60 polynomial itself (mpmath's roots of u^30 g: about 2 s).
    d = Distortion(**BASE, cos_harmonics=REPRODUCERS[0])
    f = _stationary_polynomial(d)
    truth = _zeros_mpmath(f[0])
    theta, ok = stationary_points(d)
    found = np.sort(theta[ok])
    assert truth.size == 2
    assert found.size == truth.size, (found, truth)
    assert np.max(np.abs(found - truth)) < 1e-9


def _check_extrema(d: Distortion) -> None:
    sup, inf = Oracle(d).extrema()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("error")
        warnings.simplefilter("always", QuaderrWarning)
        metrics = error_metrics(d)
        extrema = error_extrema(d)
    # Far from every boundary: exact, and no warning may stand in for exactness.
    assert not caught, [str(w.message) for w in caught]
    for got in (metrics, extrema):
        assert abs(float(got.maximum) - sup) <= PEAK_TOL, (float(got.maximum), sup)
        assert abs(float(got.minimum) - inf) <= PEAK_TOL, (float(got.minimum), inf)
        assert abs(float(got.peak) - max(sup, -inf)) <= PEAK_TOL
        assert abs(float(got.peak_to_peak) - (sup - inf)) <= PEAK_TOL


@pytest.mark.parametrize("harmonic", REPRODUCERS, ids=str)
def test_reproducers_match_the_oracle(harmonic: dict[int, tuple[float, float]]) -> None:
    _check_extrema(Distortion(**BASE, cos_harmonics=harmonic))


def _scan() -> list[tuple[str, Distortion]]:
    """Orders 2 .. 31, each with a tiny harmonic (1e-15 .. 1e-4) on a random first-order base."""
    rng = np.random.default_rng(20261215)
    out = []
    for k in range(2, 32):
        base = Distortion(
            cos_offset=rng.normal(0, 0.05), sin_offset=rng.normal(0, 0.05),
            cos_amplitude=rng.uniform(0.9, 1.1), sin_amplitude=rng.uniform(0.9, 1.1),
            cos_phase=rng.normal(0, 0.05), sin_phase=rng.normal(0, 0.05),
        )
        amp = 10.0 ** rng.uniform(-15, -4)
        channel = str(rng.choice(["cos", "sin"]))
        d = base.replace(**{f"{channel}_harmonics": {k: (amp, rng.uniform(-np.pi, np.pi))}})
        out.append((f"k{k}-{channel}-{amp:.0e}", d))
    return out


SCAN = _scan()
#: By default orders 5, 15 and 20 (the half-angle transform is beyond 2^53 from 15 on; 31 is
#: in the count test below); all 30 with CI=true.
SCAN_SELECTED = range(len(SCAN)) if FULL else [3, 13, 18]


@pytest.mark.parametrize("i", SCAN_SELECTED, ids=lambda i: SCAN[i][0])
def test_tiny_harmonic_scan_matches_the_oracle(i: int) -> None:
    _check_extrema(SCAN[i][1])


def test_stationary_count_of_tiny_harmonics_is_the_base_count() -> None:
    # A harmonic of 1e-13 moves each stationary point by about 1e-13 and creates none
    # (eps' of the base is O(1) away from its two zeros): the count of every order must be that
    # of the base.  One batch per order, so this runs in about a second.
    rng = np.random.default_rng(7)
    n = 6
    base = {
        "cos_offset": rng.normal(0, 0.05, n), "sin_offset": rng.normal(0, 0.05, n),
        "cos_amplitude": rng.uniform(0.9, 1.1, n), "sin_amplitude": rng.uniform(0.9, 1.1, n),
        "cos_phase": rng.normal(0, 0.05, n), "sin_phase": rng.normal(0, 0.05, n),
    }
    plain = stationary_points(Distortion(**base))[1].sum(axis=-1)
    for k in (14, 15, 16, 23, 31):
        d = Distortion(**base, cos_harmonics={k: (np.full(n, 1e-13), rng.uniform(-3, 3, n))})
        count = stationary_points(d)[1].sum(axis=-1)
        assert np.array_equal(count, plain), (k, count, plain)


@pytest.mark.parametrize("order", [28, 31] if FULL else [28])
def test_crossings_of_high_orders_match_the_oracle(order: int) -> None:
    # Im w has degree K + 1, so its half-angle polynomial passes 2^53 from K = 28 (2P = 58)
    # on: with the inexact matrix a crossing was lost and the DC came out about 2 pi off.
    d = Distortion(
        cos_offset=0.2, sin_offset=-0.1, sin_amplitude=-0.7, cos_phase=0.05,
        cos_harmonics={order: (1e-12, 0.4)},
    )
    oracle = Oracle(d)
    dc, harmonics, _ = oracle.spectrum(4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        spectrum = error_spectrum(d, 4)
    assert len(oracle.crossings) == 2
    assert abs(float(spectrum.dc) - dc) <= SPEC_TOL
    assert np.max(np.abs(spectrum.harmonics - harmonics)) <= SPEC_TOL
