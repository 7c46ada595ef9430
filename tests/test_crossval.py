"""Out-of-sample assessment (interleaved K-fold): exact on clean data, honest on noisy data."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from quaderr import Distortion
from quaderr._errors import InputError
from quaderr.sensor import (
    Calibration,
    CrossValidation,
    Recording,
    cross_validate,
    read_recording,
)
from quaderr.sensor.crossval import fold_labels

DATA = Path(__file__).parent / "data" / "rm44"

DISTORTION = Distortion(
    cos_offset=0.02,
    sin_offset=-0.01,
    sin_amplitude=0.97,
    sin_phase=0.02,
    cos_harmonics={3: (0.01, 0.3)},
)


def synthetic(n: int, sigma: float, seed: int = 0) -> Recording:
    """``n`` samples on a uniform grid of one turn, isotropic noise ``sigma`` per channel.

    With unit amplitude the noise projected onto the angle is ``sigma`` rad rms.
    """
    rng = np.random.default_rng(seed)
    theta = -math.pi + 2 * math.pi * (np.arange(n) + 0.5) / n
    s, c = DISTORTION.signals(theta)
    return Recording(
        sin=s + sigma * rng.standard_normal(n),
        cos=c + sigma * rng.standard_normal(n),
        reference=theta,
    )


def test_fold_labels_interleave_and_cover_every_sample_once():
    labels = fold_labels(11, 3)
    assert labels.tolist() == [0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1]
    assert fold_labels(8, 2, block=2).tolist() == [0, 0, 1, 1, 0, 0, 1, 1]


def test_noise_free_recording_is_corrected_exactly_out_of_sample():
    # A noise-free K = 3 signal: every fold's fit is exact, so what is left is the lookup
    # table's own interpolation error (bounded by its tolerance, 1e-7 rad; 1e-8 measured).  A
    # sample corrected against another sample's reference would be off by ~0.02 rad.
    cv = cross_validate(synthetic(200, 0.0), folds=4, model="harmonic", harmonics=3)
    assert cv.folds == 4
    assert cv.fold_sizes == (50, 50, 50, 50)
    assert cv.fold_harmonics == (3, 3, 3, 3)
    assert cv.rms_out_of_sample < 1e-7
    assert cv.peak_out_of_sample < 1e-7
    assert cv.rms_in_sample < 1e-7
    assert "interleaved 4-fold" in cv.scheme


def test_out_of_sample_error_exposes_the_overfit_that_in_sample_hides():
    # K = 20 on N = 400: p = 41 coefficients per channel.  Linear least squares gives
    # rms_in^2 ~ sigma^2 (1 - p/N) and rms_out^2 ~ sigma^2 (1 + p/N_train), N_train = 320:
    # in / sigma ~ 0.947, out / sigma ~ 1.062, out / in ~ 1.121.  Over 12 seeds the measured
    # ratio was 1.130 +- 0.018 and each rms / sigma scattered by 0.03-0.04 (1/sqrt(2N) = 0.035);
    # the bounds below are about 3 of those spreads.
    sigma = 1e-3
    cv = cross_validate(synthetic(400, sigma, seed=3), folds=5, model="harmonic", harmonics=20)
    assert cv.fold_harmonics == (20,) * 5
    assert cv.rms_in_sample / sigma == pytest.approx(math.sqrt(1 - 41 / 400), abs=0.1)
    assert cv.rms_out_of_sample / sigma == pytest.approx(math.sqrt(1 + 41 / 320), abs=0.12)
    assert cv.optimism == pytest.approx(math.sqrt((1 + 41 / 320) / (1 - 41 / 400)), abs=0.055)
    assert cv.peak_out_of_sample > cv.rms_out_of_sample * 2
    assert len(cv.fold_rms) == 5
    assert max(cv.fold_rms) / min(cv.fold_rms) < 1.5


def test_with_the_right_model_the_two_figures_nearly_agree():
    # K = 3 (p = 7) on N = 2000: the optimism is sqrt((1 + 7/1600) / (1 - 7/2000)) = 1.004.
    sigma = 1e-3
    cv = cross_validate(synthetic(2000, sigma, seed=5), folds=5, model="harmonic", harmonics=3)
    assert 1.0 < cv.optimism < 1.02
    assert cv.rms_out_of_sample / sigma == pytest.approx(1.0, abs=0.05)


def test_in_sample_figure_is_the_calibrations_own_assessment():
    rec = synthetic(300, 1e-3, seed=1)
    calibration = Calibration.fit(rec, model="harmonic", harmonics=3)
    cv = cross_validate(rec, folds=3, model="harmonic", harmonics=3, calibration=calibration)
    assert isinstance(cv, CrossValidation)
    assessment = calibration.assess(rec.sin, rec.cos, rec.reference)
    assert cv.rms_in_sample == pytest.approx(assessment.rms_after, rel=1e-12)
    # peak about the mean lies between half the peak-to-peak and all of it
    assert assessment.peak_to_peak_after / 2 <= cv.peak_in_sample <= assessment.peak_to_peak_after
    assert cv.in_sample_harmonics == 3
    assert not cv.out_of_sample_error.flags.writeable
    assert cv.out_of_sample_error.shape == (300,)


def test_automatic_order_is_chosen_per_fold():
    # BIC finds K = 3 (the 3rd harmonic of Cos is 10 sigma per sample) on every training set.
    cv = cross_validate(synthetic(1000, 1e-3, seed=2), folds=5)
    assert cv.model == "harmonic"
    assert cv.fold_harmonics == (3,) * 5
    assert cv.in_sample_harmonics == 3


def test_packaged_recording_out_of_sample_is_above_in_sample():
    rec = read_recording(DATA / "xs_250u.csv", preset="rm44")
    cv = cross_validate(rec, folds=5)
    assert cv.rms_out_of_sample > cv.rms_in_sample
    # K = 6, p = 13, N = 1000: expected optimism 1.015; measured on this file 1.006
    assert cv.optimism < 1.03
    assert math.degrees(cv.rms_out_of_sample) == pytest.approx(0.084, abs=0.002)


def test_bad_input_is_named():
    rec = synthetic(100, 1e-3)
    no_reference = Recording(sin=rec.sin, cos=rec.cos)
    with pytest.raises(InputError, match="no reference"):
        cross_validate(no_reference)
    with pytest.raises(InputError, match="folds must be at least 2, got 1"):
        cross_validate(rec, folds=1)
    with pytest.raises(TypeError, match="folds must be an integer"):
        cross_validate(rec, folds=True)
    with pytest.raises(InputError, match="block must be at least 1, got 0"):
        cross_validate(rec, block=0)
    with pytest.raises(InputError, match="must not exceed the 100 samples"):
        cross_validate(rec, folds=5, block=30)
    with pytest.raises(TypeError, match="recording must be"):
        cross_validate((rec.sin, rec.cos))  # type: ignore[arg-type]
