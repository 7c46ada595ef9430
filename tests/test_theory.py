"""Claims of theory.md checked against brute-force atan2 (sections 2, 3.4, 3.5 and 3.7)."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, angle_error, error_spectrum, theory, wrap

THETA = np.linspace(0.0, 2 * np.pi, 2001)
DEG = 180 / np.pi


def _close(a: np.ndarray, b: np.ndarray, tol: float = 1e-12) -> None:
    assert np.max(np.abs(wrap(a - b))) < tol


@pytest.mark.parametrize("k", [0.2, 0.9, 1.1, 3.0, 40.0])
def test_amplitude_ratio_closed_form(k: float) -> None:
    q = (k - 1) / (k + 1)
    t = THETA
    expected = np.arctan2(q * np.sin(2 * t), 1 - q * np.cos(2 * t))
    _close(angle_error(t, Distortion(sin_amplitude=k)), expected)


@pytest.mark.parametrize(("phi_s", "phi_c"), [(0.3, 0.1), (-0.7, 0.4), (1.2, -0.2)])
def test_phase_closed_form(phi_s: float, phi_c: float) -> None:
    sigma = (phi_s + phi_c) / 2
    tt = np.tan((phi_s - phi_c) / 2)
    psi = np.pi / 2 + phi_s + phi_c
    x = 2 * THETA + psi
    expected = sigma + np.arctan2(tt * np.sin(x), 1 - tt * np.cos(x))
    _close(angle_error(THETA, Distortion(sin_phase=phi_s, cos_phase=phi_c)), expected)


@pytest.mark.parametrize("x", [-0.8, 0.3, 0.95])
def test_offset_closed_forms(x: float) -> None:
    t = THETA
    expected = -np.arctan2(x * np.sin(t), 1 + x * np.cos(t))
    _close(angle_error(t, Distortion(cos_offset=x)), expected)
    _close(angle_error(t, Distortion(sin_offset=x)), np.arctan2(x * np.cos(t), 1 + x * np.sin(t)))
    y = x / np.sqrt(2)
    _close(
        angle_error(t, Distortion(cos_offset=y, sin_offset=y)),
        np.arctan2(y * (np.cos(t) - np.sin(t)), 1 + y * (np.cos(t) + np.sin(t))),
    )


@pytest.mark.parametrize(("dc", "ds"), [(0.3, 0.0), (0.0, 0.4), (0.2, -0.5), (-0.3, 0.25)])
def test_both_common_signals_closed_form(dc: float, ds: float) -> None:
    # theory.md 2: eps = atan2(dc - ds, 2 A1 + dc + ds)
    #                    + atan2(rho sin(2t+psi), 1 - rho cos(2t+psi))
    a1 = 1.0
    alpha = a1 + (1 + 1j) * (dc - 1j * ds) / 2
    rho = np.sqrt((dc**2 + ds**2) / 2) / abs(alpha)
    psi = np.pi - (np.pi / 4 + np.arctan2(ds, dc)) + np.angle(alpha)
    x = 2 * THETA + psi
    expected = np.arctan2(dc - ds, 2 * a1 + dc + ds) + np.arctan2(
        rho * np.sin(x), 1 - rho * np.cos(x)
    )
    _close(angle_error(THETA, Distortion(common_cos=dc, common_sin=ds)), expected)


def test_newton_recursion_for_class_zero() -> None:
    # theory.md 3.4: H_n = conj(p_n)/n, p_n = -(z0/alpha) p_{n-1} - (beta/alpha) p_{n-2}
    d = Distortion(cos_offset=0.2, sin_offset=-0.1, sin_amplitude=0.8, sin_phase=0.3)
    gamma = d.laurent_coefficients()
    beta, z0, alpha = gamma
    p = [2.0 + 0j, -z0 / alpha]
    for _ in range(2, 13):
        p.append(-(z0 / alpha) * p[-1] - (beta / alpha) * p[-2])
    n = np.arange(1, 13)
    expected = np.conj(np.array(p[1:])) / n
    np.testing.assert_allclose(error_spectrum(d, 12).harmonics, expected, atol=1e-15)


def test_schur_cohn_class_test_matches_root_count() -> None:
    rng = np.random.default_rng(3)
    d = Distortion(
        cos_offset=rng.normal(0, 0.8, 400), sin_offset=rng.normal(0, 0.8, 400),
        sin_amplitude=rng.uniform(-1.5, 1.5, 400), sin_phase=rng.uniform(-2, 2, 400),
    )
    beta, z0, alpha = np.moveaxis(d.laurent_coefficients(), -1, 0)
    inside = (np.abs(beta) < np.abs(alpha)) & (
        np.abs(np.conj(alpha) * z0 - beta * np.conj(z0)) < np.abs(alpha) ** 2 - np.abs(beta) ** 2
    )
    assert np.array_equal(theory.winding_class(d) == 0, inside)


def test_dc_rule_for_origin_inside() -> None:
    # m = 0 and no crossing: C0 = arg(alpha) exactly, offsets never change it.
    d = Distortion(cos_offset=0.3, sin_offset=0.2, sin_phase=0.4, cos_phase=0.1)
    fac = theory.factorize(d)
    assert int(fac.winding) == 0
    alpha = d.laurent_coefficients()[2]
    assert float(error_spectrum(d, 1).dc) == pytest.approx(np.angle(alpha), abs=1e-15)


def test_printed_minus_one_power_in_eq21_is_a_typo() -> None:
    # x < -1: H_n = (2 - |x|^-n)/n without the printed (-1)^n (theory.md 3.5)
    x = -2.0
    n = np.arange(1, 7)
    h = error_spectrum(Distortion(cos_offset=x), 6).harmonics
    np.testing.assert_allclose(h, (2 - abs(x) ** -n) / n, atol=1e-15)
    assert not np.allclose(h, (-1.0) ** n * (2 - abs(x) ** -n) / n)


def test_equal_offsets_phases() -> None:
    # A0 = B0 = x: phases +135 deg * n for small x > 0 (not the printed -90 deg * n)
    x = 0.3
    spec = error_spectrum(Distortion(cos_offset=x, sin_offset=x), 4)
    n = np.arange(1, 5)
    expected = np.angle(np.exp(1j * np.radians(135) * n))
    np.testing.assert_allclose(spec.phase, expected, atol=1e-12)
    np.testing.assert_allclose(spec.amplitude, (np.sqrt(2) * x) ** n / n, atol=1e-15)
