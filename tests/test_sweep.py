"""sweep(): exact vs FFT method, parameter forms, and bad input."""

import numpy as np
import pytest

from quaderr import Distortion, sweep


def test_exact_and_fft_agree_on_a_smooth_course():
    phi = np.radians(np.linspace(5, 60, 7))
    exact = sweep("sin_phase", phi, n_harmonics=6)
    fft = sweep("sin_phase", phi, n_harmonics=6, method="fft", n_samples=1024)
    # tan(30 deg)^512 aliasing is far below rounding: agree to k*N*eps
    np.testing.assert_allclose(fft.harmonics, exact.harmonics, atol=1e-12)
    np.testing.assert_allclose(fft.dc, exact.dc, atol=1e-12)
    np.testing.assert_allclose(exact.dc, phi / 2, atol=1e-13)  # eq. (19) DC


def test_ratio_parameter_and_course_components():
    k = np.array([0.5, 1.0, 2.0, 4.0])
    base = Distortion(cos_amplitude=2.0)
    result = sweep("sin_amplitude / cos_amplitude", k, base)
    np.testing.assert_allclose(result.distortions.sin_amplitude, 2.0 * k)
    np.testing.assert_allclose(result.course("sin", 2), (k - 1) / (k + 1), atol=1e-14)
    np.testing.assert_allclose(result.course("cos", 2), 0.0, atol=1e-14)
    assert result.course("dc").shape == (4,)


def test_input_harmonic_can_be_swept():
    result = sweep("cos_harmonics[3].amplitude", [0.0, 0.05], n_harmonics=4)
    assert result.distortions.cos_harmonics[3][0].tolist() == [0.0, 0.05]
    assert result.amplitude[0].max() < 1e-15 < result.amplitude[1].max()


def test_bad_input_names_value_and_choices():
    with pytest.raises(ValueError, match=r"'gain'.*cos_offset.*sin_amplitude / cos_amplitude"):
        sweep("gain", [1.0])
    with pytest.raises(ValueError, match="method"):
        sweep("sin_phase", [0.1], method="dft")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="single Distortion"):
        sweep("sin_phase", [0.1], Distortion(cos_offset=[0.0, 0.1]))
    with pytest.raises(ValueError, match="order"):
        sweep("sin_phase", [0.1], n_harmonics=2).course("amplitude", 3)


def test_ratio_with_zero_denominator_and_bad_n_samples_are_refused():
    # a zero denominator would silently sweep nothing (every value times 0)
    with pytest.raises(ValueError, match=r"sin_offset.*0"):
        sweep("cos_offset / sin_offset", [0.1, 0.2])
    with pytest.raises(ValueError, match=r"n_samples.*-3"):
        sweep("sin_phase", [0.1], n_harmonics=2, method="fft", n_samples=-3)
