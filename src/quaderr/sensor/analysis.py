"""The sensor-diagnosis pipeline behind ``quaderr analyze``.

Recording -> estimates -> attribution -> calibration -> residual error.

:func:`analyze_recording` is pure computation (numpy/scipy and the package's own modules; no
files, printing or plotting).  It returns a frozen :class:`SensorAnalysis` that the plotting
(:mod:`quaderr.sensor.plots`) and report (:mod:`quaderr.sensor.report`) modules present.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._warnings import QuaderrWarning
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error, wrap
from quaderr.model.spectrum import error_spectrum
from quaderr.sensor.attribution import Attribution, attribute
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse
from quaderr.sensor.error_fit import ErrorFit, fit_error
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic
from quaderr.sensor.lstsq import fourier_fit
from quaderr.sensor.recording import Recording

__all__ = ["ErrorSummary", "SensorAnalysis", "analyze_recording", "fourier_amplitudes"]

FloatArray = NDArray[np.float64]

#: fit_error (nonlinear, exact model) runs only up to this many samples.
_ERROR_FIT_LIMIT = 200_000


@dataclass(frozen=True)
class ErrorSummary:
    """Mean-removed rms and peak-to-peak of an angle-error waveform (radians)."""

    rms: float
    peak_to_peak: float
    mean: float

    @classmethod
    def of(cls, error: FloatArray) -> ErrorSummary:
        """Summary of the samples ``error``."""
        mean = float(np.mean(error))
        centred = error - mean
        return cls(rms=float(math.sqrt(np.mean(centred * centred))),
                   peak_to_peak=float(np.ptp(error)), mean=mean)


@dataclass(frozen=True, eq=False)
class SensorAnalysis:
    """Everything ``quaderr analyze`` reports about one recording (radians throughout).

    Attributes
    ----------
    recording : Recording
    ellipse : EllipseFit
        Signals-only estimate.
    harmonic : HarmonicFit or None
        Estimate against the reference (None without a reference).
    error_fit : ErrorFit or None
        Estimate from the sensor's own angle error alone (needs ``sensor_angle`` and a
        reference and at most 200 000 samples).
    distortion : Distortion
        The best estimate: ``harmonic.distortion`` if there is a reference, else the ellipse's.
    attribution : Attribution
        Of ``distortion``.
    calibration : Calibration
        Fitted with the model the recording supports best (harmonic with a reference).
    theta : ndarray
        True angle per sample: ``direction * reference + offset`` with a reference, else the
        ellipse-corrected angle (an estimate).
    measured_error : ndarray or None
        ``wrap(atan2(Sin, Cos) - theta)`` (needs a reference).
    predicted_error : ndarray
        ``exact_error(theta, distortion)``.
    corrected_error : ndarray or None
        Error after the calibration, in the same frame (needs a reference).
    sensor_error : ndarray or None
        ``wrap(sensor_angle - reference)``, the sensor's own output error, if recorded.
    before, predicted, after : ErrorSummary or None
        Summaries of the measured, predicted and corrected errors.
    prediction_rms : float or None
        rms of ``wrap(measured - predicted)``.
    noise_floor : float
        Angle noise (rad rms) inferred by the estimator used for ``distortion``.
    spectrum_before, spectrum_after, spectrum_predicted : ndarray
        Amplitudes ``C_n`` (rad) of harmonics ``n = 1..n_harmonics``; before/after from a
        least-squares Fourier fit on ``theta`` (non-uniform samples allowed), predicted from
        :func:`quaderr.error_spectrum` (exact).  Zeros without a reference; NaN when the
        samples cover too little of a turn for a Fourier fit (a warning says so).
    warnings : tuple of str
        Everything the estimators warned about.
    """

    recording: Recording
    ellipse: EllipseFit
    harmonic: HarmonicFit | None
    error_fit: ErrorFit | None
    distortion: Distortion
    attribution: Attribution
    calibration: Calibration
    theta: FloatArray
    measured_error: FloatArray | None
    predicted_error: FloatArray
    corrected_error: FloatArray | None
    sensor_error: FloatArray | None
    before: ErrorSummary | None
    predicted: ErrorSummary
    after: ErrorSummary | None
    prediction_rms: float | None
    noise_floor: float
    spectrum_before: FloatArray
    spectrum_after: FloatArray
    spectrum_predicted: FloatArray
    n_harmonics: int
    warnings: tuple[str, ...]

    @property
    def improvement(self) -> float | None:
        """Ratio of the rms error before to that after calibration (None without a reference)."""
        if self.before is None or self.after is None or self.after.rms == 0:
            return None
        return self.before.rms / self.after.rms

    @property
    def prediction_ratio(self) -> float | None:
        """``prediction_rms / noise_floor``: 1 means the model explains all but the noise."""
        if self.prediction_rms is None:
            return None
        return self.prediction_rms / self.noise_floor


def fourier_amplitudes(theta: FloatArray, values: FloatArray, n_harmonics: int) -> FloatArray:
    """Amplitudes ``C_n`` of ``values ~ c0 + sum C_n sin(n theta + phi_n)``, least squares.

    Works for non-uniform angles; for uniform samples over one turn it equals the FFT
    amplitudes of :func:`quaderr.spectrum_of`.
    """
    coef, _ = fourier_fit(theta, values, n_harmonics)
    return np.hypot(coef[1::2], coef[2::2])


def analyze_recording(
    recording: Recording,
    *,
    harmonics: Literal["auto"] | int = "auto",
    n_harmonics: int = 10,
) -> SensorAnalysis:
    """Diagnose a recording: estimate, attribute, calibrate, and compare.

    Parameters
    ----------
    recording : Recording
        At least ``sin`` and ``cos``; with a ``reference`` the full analysis runs.
    harmonics : "auto" or int
        Signal harmonics of the harmonic model (see :func:`quaderr.fit_harmonic`).
    n_harmonics : int
        Error harmonics in the spectra.

    Returns
    -------
    SensorAnalysis
    """
    if not isinstance(recording, Recording):
        raise TypeError(
            f"recording must be a quaderr.sensor.recording.Recording, got "
            f"{type(recording).__name__}"
        )
    caught: list[str] = []
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always", QuaderrWarning)
        ellipse = fit_ellipse(recording.sin, recording.cos)
        harmonic = None
        error_fit = None
        if recording.reference is not None:
            harmonic = fit_harmonic(recording.sin, recording.cos, recording.reference,
                                    harmonics=harmonics)
        # The calibration inverts the fit just made (no second fit of the same samples).
        calibration = Calibration.from_fit(
            harmonic if harmonic is not None else ellipse,
            n_samples=recording.n_samples,
            reason="harmonic model: the recording has a reference angle"
            if harmonic is not None
            else "ellipse model: the recording has no reference angle (signals only)",
            source=str(recording.source),
        )
        sensor_error = None
        if recording.reference is not None and recording.sensor_angle is not None:
            sensor_error = np.asarray(wrap(recording.sensor_angle - recording.reference))
            if recording.n_samples <= _ERROR_FIT_LIMIT:
                try:
                    error_fit = fit_error(sensor_error, recording.reference)
                except ValueError as exc:  # e.g. a reference covering too little of a turn
                    caught.append(f"no fit of the sensor's own angle error: {exc}")
    for item in seen:
        if issubclass(item.category, QuaderrWarning):
            caught.append(str(item.message))
        else:  # pragma: no cover - pass foreign warnings on
            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    for message in dict.fromkeys(caught):
        warnings.warn(message, QuaderrWarning, stacklevel=2)
    raw = np.arctan2(recording.sin, recording.cos)
    if harmonic is not None and recording.reference is not None:
        distortion = harmonic.distortion
        theta = harmonic.true_angle(recording.reference)
        measured: FloatArray | None = np.asarray(wrap(raw - theta))
        psi = calibration.correct(recording.sin, recording.cos)
        corrected: FloatArray | None = np.asarray(
            wrap(harmonic.direction * (psi - recording.reference))
        )
        noise_floor = harmonic.angle_noise_rms
    else:
        distortion = ellipse.distortion
        theta = calibration.correct(recording.sin, recording.cos)
        measured = None
        corrected = None
        noise_floor = ellipse.angle_noise_rms
    predicted_error = np.asarray(exact_error(theta, distortion))
    count = max(1, min(n_harmonics, recording.n_samples // 8))
    zeros = np.zeros(count)

    def measured_spectrum(values: FloatArray) -> FloatArray:
        try:
            return fourier_amplitudes(theta, values, count)
        except ValueError as exc:  # the samples cover too little of a turn
            message = f"no error spectrum (NaN in the results): {exc}"
            if message not in caught:
                caught.append(message)
                warnings.warn(message, QuaderrWarning, stacklevel=3)
            return np.full(count, np.nan)

    spectrum_predicted = np.asarray(error_spectrum(distortion, count).amplitude, dtype=np.float64)
    return SensorAnalysis(
        recording=recording,
        ellipse=ellipse,
        harmonic=harmonic,
        error_fit=error_fit,
        distortion=distortion,
        attribution=attribute(distortion),
        calibration=calibration,
        theta=theta,
        measured_error=measured,
        predicted_error=predicted_error,
        corrected_error=corrected,
        sensor_error=sensor_error,
        before=ErrorSummary.of(measured) if measured is not None else None,
        predicted=ErrorSummary.of(predicted_error),
        after=ErrorSummary.of(corrected) if corrected is not None else None,
        prediction_rms=(
            float(math.sqrt(np.mean(wrap(measured - predicted_error) ** 2)))
            if measured is not None else None
        ),
        noise_floor=float(noise_floor),
        spectrum_before=measured_spectrum(measured) if measured is not None else zeros,
        spectrum_after=measured_spectrum(corrected) if corrected is not None else zeros,
        spectrum_predicted=spectrum_predicted,
        n_harmonics=count,
        warnings=tuple(dict.fromkeys(caught)),
    )
