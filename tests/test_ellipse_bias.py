"""The O(sigma^2) bias correction of the ellipse fit (issue 13, coverage at large N)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quaderr.sensor.ellipse import fit_ellipse, fit_ellipse_chunks

A0, B0, A1, B1 = 0.02, -0.015, 1.0, 1.03
PHI_C, PHI_S = 0.1, 0.1 + math.radians(9.0)


def _signals(seed: int, n: int, sigma: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 6 * np.pi, n, endpoint=False) + rng.uniform(0, 2 * np.pi)
    c = A0 + A1 * np.cos(t + PHI_C) + sigma * rng.standard_normal(n)
    s = B0 + B1 * np.sin(t + PHI_S) + sigma * rng.standard_normal(n)
    return s, c


def _z_scores(seeds: int, n: int, sigma: float, correct: bool, foot_steps: int = 0) -> np.ndarray:
    rows = []
    for seed in range(seeds):
        s, c = _signals(seed, n, sigma)
        fit = fit_ellipse(s, c, bias_correction=correct, foot_steps=foot_steps)
        assert fit.bias_corrected is correct
        d, se = fit.distortion, fit.stderr
        difference = math.remainder(d.sin_phase - d.cos_phase - (PHI_S - PHI_C), 2 * math.pi)
        rows.append([
            (d.cos_amplitude - A1) / se["cos_amplitude"],
            (d.sin_amplitude - B1) / se["sin_amplitude"],
            (d.sin_amplitude / d.cos_amplitude - B1 / A1) / se["amplitude_ratio"],
            difference / se["phase_difference"],
            (d.cos_offset - A0) / se["cos_offset"],
        ])
    return np.mean(rows, axis=0)


@pytest.mark.parametrize("foot_steps", [0, 1])
def test_correction_removes_the_bias_at_large_sigma_sqrt_n(foot_steps: int) -> None:
    # sigma sqrt(N) = 11: the uncorrected amplitudes sit ~3 standard errors high and the phase
    # difference ~1.9 low (mean over 30 seeds, standard error of the mean 0.18).
    seeds, n, sigma = 30, 50_000, 0.05
    before = _z_scores(seeds, n, sigma, False, foot_steps)
    after = _z_scores(seeds, n, sigma, True, foot_steps)
    assert before[0] > 2.0
    assert before[1] > 2.0
    if foot_steps == 0:
        assert before[3] < -1.0
    assert np.all(np.abs(after) < 0.6), after


def test_correction_is_the_circle_radius_bias() -> None:
    # circle of radius R with isotropic noise: the geometric radius is high by sigma^2 / (2 R)
    rng = np.random.default_rng(3)
    n, sigma, radius = 20_000, 0.05, 2.0
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    c = radius * np.cos(t) + sigma * rng.standard_normal(n)
    s = radius * np.sin(t) + sigma * rng.standard_normal(n)
    raw = fit_ellipse(s, c, bias_correction=False)
    corrected = fit_ellipse(s, c)
    shift = raw.distortion.cos_amplitude - corrected.distortion.cos_amplitude
    expected = raw.noise_rms**2 / (2 * radius)
    assert shift == pytest.approx(expected, rel=0.02)
    assert raw.distortion.sin_amplitude - corrected.distortion.sin_amplitude == pytest.approx(
        expected, rel=0.02)
    for name, value in raw.stderr.items():  # evaluated at the moved p: O(sigma^2) relative
        assert corrected.stderr[name] == pytest.approx(value, rel=1e-3)


def test_chunks_apply_the_same_correction() -> None:
    s, c = _signals(1, 30_000, 0.02)
    whole = fit_ellipse(s, c)
    chunked = fit_ellipse_chunks(lambda: ((s[i:i + 7000], c[i:i + 7000])
                                          for i in range(0, s.size, 7000)))
    assert chunked.bias_corrected
    for name in ("cos_amplitude", "sin_amplitude", "sin_phase"):
        assert getattr(chunked.distortion, name) == pytest.approx(
            getattr(whole.distortion, name), abs=1e-10)


def test_bias_correction_must_be_a_bool() -> None:
    s, c = _signals(0, 100, 0.01)
    with pytest.raises(TypeError, match="bias_correction"):
        fit_ellipse(s, c, bias_correction="yes")  # type: ignore[arg-type]
