"""Spectrum, spectrum_of and error_spectrum: conventions, batches and bad input."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr import Distortion, Spectrum, angle_error, error_spectrum, spectrum_of


def test_sine_convention_of_spectrum_of() -> None:
    n = 64
    theta = 2 * np.pi * np.arange(n) / n
    samples = 0.3 + 0.5 * np.sin(theta + 0.7) + 0.2 * np.sin(3 * theta - 2.0)
    spec = spectrum_of(samples, 5)
    assert spec.dc == pytest.approx(0.3)
    np.testing.assert_allclose(spec.amplitude, [0.5, 0, 0.2, 0, 0], atol=1e-15)
    assert spec.phase[0] == pytest.approx(0.7)
    assert spec.phase[2] == pytest.approx(-2.0)
    assert spec.phase[1] == 0.0  # no amplitude: phase reported as 0
    np.testing.assert_allclose(spec.evaluate(theta), samples, atol=1e-15)


def test_phase_range_is_half_open() -> None:
    n = 32
    theta = 2 * np.pi * np.arange(n) / n
    spec = spectrum_of(np.sin(theta + np.pi), 3)  # = -sin(theta)
    assert spec.phase[0] == pytest.approx(np.pi)


def test_spectrum_of_batch_on_last_axis() -> None:
    n = 128
    theta = 2 * np.pi * np.arange(n) / n
    samples = np.stack([np.sin(theta), 2 * np.sin(2 * theta)])
    spec = spectrum_of(samples, 4)
    assert spec.amplitude.shape == (2, 4)
    np.testing.assert_allclose(spec.amplitude[:, :2], [[1, 0], [0, 2]], atol=1e-14)
    assert spec.n_harmonics == 4
    np.testing.assert_array_equal(spec.orders, [1, 2, 3, 4])


def test_error_spectrum_reproduces_error_where_series_converges_fast() -> None:
    d = Distortion(sin_amplitude=1.05, cos_offset=0.02, sin_phase=0.01)
    theta = np.linspace(0, 2 * np.pi, 501)
    spec = error_spectrum(d, 30)
    np.testing.assert_allclose(spec.evaluate(theta), angle_error(theta, d), atol=1e-14)


def test_error_spectrum_known_closed_forms() -> None:
    # amplitude ratio k: harmonic 2n has amplitude q^n / n with q = (k-1)/(k+1) (eq. (13))
    k = 1.5
    q = (k - 1) / (k + 1)
    spec = error_spectrum(Distortion(sin_amplitude=k), 10)
    np.testing.assert_allclose(spec.amplitude[1::2], q ** np.arange(1, 6) / np.arange(1, 6))
    np.testing.assert_allclose(spec.amplitude[0::2], 0, atol=1e-16)
    # pure Cos offset beyond the amplitude: H_n = (-1)^n (2 - x^-n)/n for x > 1 (theory 3.5)
    x = 2.5
    n = np.arange(1, 9)
    spec = error_spectrum(Distortion(cos_offset=x), 8)
    np.testing.assert_allclose(spec.harmonics, (-1.0) ** n * (2 - x**-n) / n, atol=1e-15)
    assert float(spec.dc) == pytest.approx(0.0, abs=1e-15)


def test_error_spectrum_batch_shape() -> None:
    d = Distortion(sin_amplitude=np.linspace(0.5, 2, 6).reshape(2, 3))
    spec = error_spectrum(d, 7)
    assert spec.dc.shape == (2, 3)
    assert spec.amplitude.shape == (2, 3, 7)
    assert spec[1, 2].amplitude.shape == (7,)
    np.testing.assert_allclose(spec[1, 2].amplitude, error_spectrum(d[1, 2], 7).amplitude)
    assert error_spectrum(d, 0).amplitude.shape == (2, 3, 0)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="n_harmonics must be an integer >= 0, got -1"):
        error_spectrum(Distortion(), -1)
    with pytest.raises(TypeError, match="n_harmonics must be an integer"):
        error_spectrum(Distortion(), 2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_harmonics must be < N/2"):
        spectrum_of(np.zeros(8), 4)
    with pytest.raises(ValueError, match="finite"):
        spectrum_of(np.array([0.0, np.nan, 1.0, 2.0, 3.0]), 1)
    with pytest.raises(TypeError, match="d must be a Distortion"):
        error_spectrum("k=2", 3)  # type: ignore[arg-type]


def test_from_complex_roundtrip() -> None:
    h = np.array([1 + 1j, -2, 0, 1e-3j])
    spec = Spectrum.from_complex(0.1, h)
    np.testing.assert_allclose(spec.harmonics, h, atol=1e-16)
    assert np.all(spec.amplitude >= 0)
    assert np.all((spec.phase > -np.pi) & (spec.phase <= np.pi))
