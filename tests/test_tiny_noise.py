"""Estimators on almost noise-free signals: no clamp hides the loss of digits.

The one-pass residual sum of squares ``Y'^T Y' - b^T G^{-1} b`` cancels to rounding once the
noise is about 1e-8 of the harmonics.  It used to be clamped at 1e-300 and used as it was: at
noise 1e-11 noise_rms came out 13x too large and at 1e-13 BIC chose K = 6 for a K = 3 signal.
Now the residuals are computed directly where the sums do not resolve them, and a one-pass
fit that cannot re-read its chunks says so.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from quaderr import Distortion, QuaderrWarning
from quaderr.sensor import Calibration, Recording, fit_harmonic, fit_harmonic_chunks
from quaderr.sensor.lstsq import fourier_fit

TRUTH = Distortion(cos_offset=0.01, sin_offset=-0.005, sin_amplitude=1.02,
                   cos_harmonics={3: (0.004, 0.3)}, sin_harmonics={2: (0.003, -1.0)})
N = 4000


def _signals(sigma: float, seed: int = 7) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    theta = rng.uniform(0, 2 * np.pi, N)
    s, c = TRUTH.signals(theta)
    return s + sigma * rng.standard_normal(N), c + sigma * rng.standard_normal(N), theta


@pytest.mark.parametrize("sigma", [1e-3, 1e-9, 1e-11, 1e-13])
def test_order_and_noise_are_right_down_to_tiny_noise(sigma):
    s, c, theta = _signals(sigma)
    fit = fit_harmonic(s, c, theta)
    assert fit.harmonics == 3, fit.bic
    # 1/sqrt(2 (N - 7)) = 1.1 % sampling spread of an rms over 4000 samples
    assert fit.noise_rms / sigma == pytest.approx(1.0, abs=0.05)
    assert fit.noise_rms_sin / sigma == pytest.approx(1.0, abs=0.06)


def test_one_pass_fit_says_when_its_sums_cannot_resolve_the_noise():
    s, c, theta = _signals(1e-11)
    chunks = [(s[i:i + 1000], c[i:i + 1000], theta[i:i + 1000]) for i in range(0, N, 1000)]
    with pytest.warns(QuaderrWarning, match="one-pass sums resolve"):
        blind = fit_harmonic_chunks(chunks)
    assert blind.harmonics == 3
    assert blind.noise_rms > 1e-11  # an upper bound, never an underestimate
    sighted = fit_harmonic_chunks(chunks, rescan=lambda: chunks)  # no warning
    assert sighted.noise_rms / 1e-11 == pytest.approx(1.0, abs=0.05)


def test_calibration_fit_re_reads_its_chunks_instead_of_warning():
    s, c, theta = _signals(1e-11)
    calibration = Calibration.fit(Recording(sin=s, cos=c, reference=theta))
    assert calibration.harmonics == 3
    assert calibration.info["noise_rms"] / 1e-11 == pytest.approx(1.0, abs=0.05)


def test_fourier_fit_rss_is_the_residuals_own():
    rng = np.random.default_rng(1)
    t = rng.uniform(0, 2 * np.pi, 2000)
    y = 1.0 + 0.5 * np.cos(t) - 0.25 * np.sin(2 * t) + 1e-12 * rng.standard_normal(t.size)
    coef, rss = fourier_fit(t, y, 2)
    np.testing.assert_allclose(coef, [1.0, 0.5, 0.0, 0.0, -0.25], atol=1e-12)
    assert math.sqrt(rss / t.size) / 1e-12 == pytest.approx(1.0, abs=0.06)
    # an exact fit scores as rounding (no log 0): n (eps max|y| / 2)^2
    _, exact = fourier_fit(t, 1.0 + 0.5 * np.cos(t), 1)
    assert 0 < exact < 1e-25
