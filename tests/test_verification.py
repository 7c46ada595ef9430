"""verify-paper's computation: references, verdicts and diagnoses that follow the deviation."""

import dataclasses
import math

import numpy as np
import pytest

from quaderr import Distortion, error_spectrum, paper
from quaderr.paper.claims import fig7_claim, truncation_studies
from quaderr.paper.formula import Formula
from quaderr.paper.reference import brute_force_coefficients
from quaderr.paper.verification import verify_equation, verify_paper


@pytest.mark.parametrize(
    "d",
    [Distortion(cos_offset=2.0), Distortion(sin_phase=math.pi / 2),
     Distortion(cos_offset=0.3, sin_offset=-0.8, sin_amplitude=0.7)],
)
def test_jump_aware_fft_matches_exact_spectrum(d):
    dc, h = brute_force_coefficients(d, 32)
    exact = error_spectrum(d, 32)
    # jump located by bisection to ~1e-16 rad; smooth rest has geometric FFT convergence
    assert abs(dc - exact.dc) < 1e-12
    np.testing.assert_allclose(h, exact.harmonics, atol=1e-12)


@pytest.mark.parametrize(
    ("eq_id", "printed_passes", "fragment"),
    [
        ("13", True, ""),
        ("21c", True, ""),
        ("18", False, "sign of the series flipped and phase off by +180 deg * n"),
        ("20", False, "phase off by -90 deg * n"),
        ("23b", False, "phase off by +135 deg * n"),
        ("26", False, "holds only for A1 = 1"),
        ("27", False, "phase mirrored"),
        ("25", False, "constant +45 deg"),
    ],
)
def test_verdicts_and_diagnoses(eq_id, printed_passes, fragment):
    check = verify_equation(eq_id)
    assert check.printed.passed is printed_passes
    assert fragment in check.printed.diagnosis
    if check.corrected is not None:
        assert check.corrected.passed, check.corrected.diagnosis
        assert check.corrected.max_deg < 1e-10


def test_verdict_flips_when_formulas_are_swapped(monkeypatch):
    right = paper.EQUATIONS["13"]
    series = right.printed_formula.series
    assert series is not None

    def flipped(values, count):
        c = series(values, count)
        return dataclasses.replace(c, terms=-c.terms)

    monkeypatch.setitem(paper.EQUATIONS, "13", dataclasses.replace(
        right, printed_formula=Formula("wrong sign", series=flipped)))
    (check,) = verify_paper(ids=["13"])
    assert check.verdict == "FAIL"
    assert check.printed.diagnosis == "sign of the series flipped"

    wrong = paper.EQUATIONS["20"]
    assert wrong.corrected_formula is not None
    monkeypatch.setitem(paper.EQUATIONS, "20", dataclasses.replace(
        wrong, printed_formula=wrong.corrected_formula))
    (check,) = verify_paper(ids=["20"])
    assert check.verdict == "PASS"
    assert check.printed.diagnosis == ""


def test_truncation_is_diagnosed_as_such():
    check = verify_equation("13", n_terms=15)
    assert check.verdict == "FAIL"
    assert check.printed.diagnosis.startswith("truncation only: 15 terms")


def test_fifteen_terms_claims():
    (study,) = truncation_studies(ids=["13"])
    low, high = study.limits
    assert low < 1.0 < high
    # the tail of (13) beyond 15 terms is about q^16/16 / (1 - |q|): check the crossing
    q = (high - 1) / (high + 1)
    tail = q**16 / 16 / (1 - q) * 180 / math.pi
    assert 0.3e-3 < tail < 3e-3
    err, amp = fig7_claim()
    assert err < 1e-12
    assert amp < 1e-12


def test_bad_n_terms():
    with pytest.raises(ValueError, match=r"n_terms.*0"):
        verify_equation("13", n_terms=0)


def test_phase_grid_reaches_into_the_band_next_to_the_domain_edge():
    # the pointwise test must cover 60° < |phi_s - phi_c| < 90°, not only the edge itself
    from quaderr.paper.verification import _grid

    grid = _grid(paper.EQUATIONS["19"])
    gap = np.degrees(np.abs(grid["phi_s"] - grid["phi_c"]))
    assert np.any((gap > 70) & (gap < 90))
