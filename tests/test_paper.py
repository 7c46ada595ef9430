"""The paper's equations as data: registry, domains, shapes, and independent spot checks.

Reference values are plain-numpy atan2 (no quaderr kernels), so these tests do not lean on the
model they audit.  Tolerance 1e-12 rad: closed forms and converged series agree to rounding.
"""

import math

import numpy as np
import pytest

from quaderr import Distortion, paper

EXPECTED_IDS = ["8", "12", "13", "14", "18", "19", "20", "21a", "21b", "21c", "22a", "22b",
                "22c", "23a", "23b", "23c", "24", "25", "26", "27"]
THETA = 2 * np.pi * (np.arange(256) + 0.5) / 256


def atan2_error(d: Distortion, theta: np.ndarray) -> np.ndarray:
    s, c = d.signals(theta)
    return np.arctan2(s * np.cos(theta) - c * np.sin(theta), c * np.cos(theta) + s * np.sin(theta))


def wrapped_gap(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(np.angle(np.exp(1j * (a - b))))))


def test_registry_holds_every_claim_in_order():
    assert list(paper.equation_ids()) == EXPECTED_IDS
    for entry in paper.EQUATIONS.values():
        assert entry.description
        assert entry.domain_text
        assert entry.symbols is not None


def test_unknown_id_names_value_and_choices():
    with pytest.raises(ValueError, match=r"'99'.*8, 12, 13"):
        paper.equation("99")
    assert paper.equation("(13)").id == "13"


def test_domain_error_states_the_domain():
    entry = paper.equation("13")
    with pytest.raises(paper.DomainError, match=r"k > 0.*-1\.0"):
        entry.printed(THETA, {"k": -1.0})
    assert issubclass(paper.DomainError, ValueError)
    with pytest.raises(paper.DomainError, match=r"\|A0/A1\| <= 1"):
        paper.equation("21b").corrected(THETA, {"A0": 1.5, "A1": 1.0})


@pytest.mark.parametrize("bad", [0, -3])
def test_n_terms_must_be_positive(bad):
    with pytest.raises(ValueError, match=f"n_terms.*{bad}"):
        paper.equation("13").printed(THETA, {"k": 2.0}, bad)


def test_n_terms_type_and_params_checked():
    with pytest.raises(TypeError, match="n_terms"):
        paper.equation("13").printed(THETA, {"k": 2.0}, 2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"missing \['A1'\].*takes: Delta_c, A1"):
        paper.equation("26").printed(THETA, {"Delta_c": 0.1})
    with pytest.raises(ValueError, match=r"unknown \['x'\]"):
        paper.equation("13").printed(THETA, {"k": 2.0, "x": 1.0})


def test_shapes_follow_the_signals_rule():
    entry = paper.equation("19")
    out = entry.printed(THETA[:5], {"phi_s": np.array([0.1, 0.2, 0.3]), "phi_c": 0.0}, 10)
    assert out.shape == (3, 5)
    assert entry.printed(0.3, {"phi_s": 0.1, "phi_c": 0.0}).shape == ()
    assert paper.equation("8").printed(THETA).shape == THETA.shape


def test_amplitude_series_matches_atan2():
    entry = paper.equation("13")
    for k in (0.2, 0.9, 3.0):
        got = entry.printed(THETA, {"k": k}, 200)
        assert wrapped_gap(got, atan2_error(entry.distortion({"k": k}), THETA)) < 1e-12


def test_equal_offsets_printed_wrong_corrected_right():
    entry = paper.equation("23b")
    params = {"A0": 0.3, "A1": 1.0}
    ref = atan2_error(Distortion(cos_offset=0.3, sin_offset=0.3), THETA)
    assert wrapped_gap(entry.corrected(THETA, params, 200), ref) < 1e-12
    assert wrapped_gap(entry.printed(THETA, params, 200), ref) > 0.1


def test_common_signal_printed_holds_only_for_unit_amplitude():
    entry = paper.equation("26")
    for a1, printed_ok in ((1.0, True), (2.0, False)):
        params = {"Delta_c": 0.4 * a1, "A1": a1}
        ref = atan2_error(entry.distortion(params), THETA)
        assert wrapped_gap(entry.corrected(THETA, params, 300), ref) < 1e-12
        assert (wrapped_gap(entry.printed(THETA, params, 300), ref) < 1e-12) is printed_ok


def test_phase_series_sums_to_theory_closed_form():
    # theory.md 3.7: sigma + atan2(t sin(2 theta + psi), 1 - t cos(2 theta + psi))
    ps, pc = 0.5, -0.2
    sigma, t, psi = (ps + pc) / 2, math.tan((ps - pc) / 2), math.pi / 2 + ps + pc
    closed = sigma + np.arctan2(t * np.sin(2 * THETA + psi), 1 - t * np.cos(2 * THETA + psi))
    got = paper.equation("19").printed(THETA, {"phi_s": ps, "phi_c": pc}, 200)
    assert wrapped_gap(got, closed) < 1e-12


def test_series_coefficients_by_order():
    coeffs = paper.equation("13").printed_coefficients({"k": 3.0}, 3)
    h = coeffs.harmonics(6)
    q = 0.5
    np.testing.assert_allclose(h[[1, 3, 5]], [q, q**2 / 2, q**3 / 3], atol=1e-15)
    np.testing.assert_array_equal(h[[0, 2, 4]], 0)


def test_printed_text_of_eq8_is_verbatim():
    # the paper prints sets, not intervals; the reading as open intervals is recorded as a typo
    text = paper.equation("8").printed_formula.text
    assert "theta in {0°, 180°}" in text
    assert "theta in {180°, 360°}" in text
    assert "intervals" in paper.equation("8").typos
