"""The sensor-diagnosis pipeline behind ``quaderr analyze``.

Recording -> estimates -> attribution -> calibration -> residual error, out of sample
(interleaved K-fold, :mod:`quaderr.sensor.crossval`) and in sample.

:func:`analyze_recording` is pure computation (numpy/scipy and the package's own modules; no
files, printing or plotting).  It returns a frozen :class:`SensorAnalysis` that the plotting
(:mod:`quaderr.sensor.plots`) and report (:mod:`quaderr.sensor.report`) modules present.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error, wrap
from quaderr.model.metrics import error_metrics
from quaderr.model.spectrum import error_spectrum
from quaderr.sensor.attribution import Attribution, attribute
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.crossval import DEFAULT_FOLDS, CrossValidation, cross_validate
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse
from quaderr.sensor.error_fit import ErrorFit, fit_error
from quaderr.sensor.frontend import detect_quantisation
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic
from quaderr.sensor.lstsq import fourier_fit
from quaderr.sensor.recording import Recording

__all__ = [
    "ErrorSummary",
    "NoiseFloor",
    "PredictedError",
    "SensorAnalysis",
    "analyze_recording",
    "angle_noise",
    "fourier_amplitudes",
    "rounding_noise",
]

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


@dataclass(frozen=True)
class PredictedError:
    """The angle error that a fitted distortion predicts, exactly (radians, about its mean).

    Attributes
    ----------
    peak : float
        ``max |eps - dc|`` over the turn.
    rms : float
        ``sqrt(mean (eps - dc)^2)``.
    peak_to_peak : float
        ``max eps - min eps``.
    dc : float
        ``mean eps`` (with the ellipse estimate it depends on the arbitrary zero of the angle).

    Notes
    -----
    From :func:`quaderr.error_metrics` (the exact extrema and Parseval's rms):
    ``peak = max(sup eps - dc, dc - inf eps)`` and ``rms = sqrt(rms_eps^2 - dc^2)``.  The mean
    is removed as in the measured figures: a constant is indistinguishable from the zero of the
    reference.
    """

    peak: float
    rms: float
    peak_to_peak: float
    dc: float

    @classmethod
    def of(cls, d: Distortion) -> PredictedError:
        """The exact figures of the single distortion ``d``."""
        m = error_metrics(d)
        dc = float(m.dc)
        rms = math.sqrt(max(float(m.rms) ** 2 - dc * dc, 0.0))
        peak = max(float(m.maximum) - dc, dc - float(m.minimum))
        return cls(peak=peak, rms=rms, peak_to_peak=float(m.peak_to_peak), dc=dc)


@dataclass(frozen=True)
class NoiseFloor:
    """The angle noise of a recording: what no correction of its signals can remove.

    Attributes
    ----------
    angle_rms : float
        The floor, radians rms of angle: ``max(residual_rms, quantisation_rms)``.
    method : str
        Which noise, and how it is projected onto the angle, in words.
    isotropic_angle_rms : float
        Per-channel noise over the mean amplitude: the floor if the noise were equally large in
        every direction of the (Cos, Sin) plane.
    along_curve_rms, across_curve_rms : float or None
        Residual noise along and across the fitted curve, recording units (along is None
        without a reference: the signals alone do not show it).
    channel_correlation : float or None
        Correlation of the Sin and Cos residuals (None without a reference).
    degrees_of_freedom : int
        Samples minus fitted coefficients per channel, the divisor of the mean square.
    residual_rms : float or None
        The fit residuals projected onto the angle (None: not set, then ``angle_rms``).  The
        residuals are those of the quantised samples, so this holds the rounding noise too.
    quantisation_rms : float or None
        The rounding noise of the ADC alone, ``Delta^2 / 12`` per channel projected onto the
        angle (None: no channel on a coarse ADC grid).
    adc_steps : tuple of float or None
        ``(Delta_sin, Delta_cos)`` used for ``quantisation_rms`` (0 for a channel that is on no
        coarse grid).
    """

    angle_rms: float
    method: str
    isotropic_angle_rms: float
    along_curve_rms: float | None
    across_curve_rms: float | None
    channel_correlation: float | None
    degrees_of_freedom: int
    residual_rms: float | None = None
    quantisation_rms: float | None = None
    adc_steps: tuple[float, float] | None = None

    @property
    def analog_rms(self) -> float | None:
        """The noise other than the rounding, ``sqrt(max(residual^2 - quantisation^2, 0))``.

        None without a quantisation term.
        """
        if self.quantisation_rms is None:
            return None
        residual = self.angle_rms if self.residual_rms is None else self.residual_rms
        return math.sqrt(max(residual * residual - self.quantisation_rms ** 2, 0.0))

    @property
    def rounding_undithered(self) -> bool:
        """Whether the analogue noise is below half an ADC step (not enough to dither it).

        In angle terms ``analog_rms < (sqrt(12) / 2) quantisation_rms``: ``Delta^2 / 12`` is the
        rounding's variance, so half a step is ``sqrt(12) / 2`` rounding rms.  Below it the
        rounding is a fixed function of the signal rather than random noise, and it can bias
        the fitted parameters beyond their standard errors (which assume random noise).
        """
        analog = self.analog_rms
        return (analog is not None and self.quantisation_rms is not None
                and analog < 0.5 * math.sqrt(12.0) * self.quantisation_rms)

    @property
    def raised_to_quantisation(self) -> bool:
        """Whether the floor is the rounding floor, the residuals being below it."""
        return (self.quantisation_rms is not None and self.residual_rms is not None
                and self.quantisation_rms > self.residual_rms)


def _curve(d: Distortion, theta: FloatArray) -> tuple[NDArray[np.complex128],
                                                        NDArray[np.complex128]]:
    """Model point ``z = Cos + i Sin`` and ``dz / d theta`` at the true angles ``theta``."""
    gamma = d.laurent_coefficients()
    order = (gamma.size - 1) // 2
    powers = np.arange(-order, order + 1)
    phases = np.exp(1j * np.outer(theta, powers))
    return phases @ gamma, phases @ (1j * powers * gamma)


def rounding_noise(d: Distortion, theta: FloatArray, sin_step: float, cos_step: float) -> float:
    """Angle noise (rad rms) that rounding each channel to its ADC step adds, on this curve.

    Parameters
    ----------
    d : Distortion
        The fitted distortion (the curve the samples lie on).
    theta : ndarray
        True angles of the samples (radians).
    sin_step, cos_step : float
        ADC steps ``Delta`` of the channels (0: not quantised).

    Notes
    -----
    The rounding error of a channel is uniform on ``(-Delta/2, Delta/2)``, variance
    ``Delta^2 / 12``, independent between the channels.  It moves the corrected angle by
    ``delta psi = Im(conj(z) r) / Im(conj(z) z') = (Cos r_Sin - Sin r_Cos) / Im(conj(z) z')``
    (the projection of :func:`angle_noise`), so its mean square over the samples is
    ``mean((Cos^2 Delta_s^2 + Sin^2 Delta_c^2) / 12 / Im(conj(z) z')^2)``.  For an ideal
    sensor of amplitude ``A`` and angles covering the turn this is
    ``(Delta_s^2 + Delta_c^2) / (24 A^2)``
    (:func:`quaderr.sensor.frontend.angle_quantisation_noise`).
    """
    z, dz = _curve(d, np.asarray(theta, dtype=np.float64))
    slope = (np.conj(z) * dz).imag
    variance = (z.real ** 2 * sin_step ** 2 + z.imag ** 2 * cos_step ** 2) / 12.0 / slope ** 2
    return float(math.sqrt(float(np.mean(variance))))


def _with_rounding(noise: NoiseFloor, rounding: float, steps: tuple[float, float]) -> NoiseFloor:
    """The floor with the ADC's rounding stated, and used when the residuals hold less."""
    residual = noise.angle_rms
    if rounding > residual:
        how = (f"; the residuals ({residual:.3g} rad) hold less than the ADC's rounding noise "
               f"alone (Delta^2/12 per channel, projected: {rounding:.3g} rad), so the model "
               "has followed part of the rounding pattern of these samples: the floor is the "
               "rounding noise")
    else:
        how = (f"; this includes the ADC's rounding noise (Delta^2/12 per channel, projected: "
               f"{rounding:.3g} rad), which is in the residuals of the quantised samples and "
               "is not added again")
    return dataclasses.replace(noise, angle_rms=max(residual, rounding),
                               method=noise.method + how, residual_rms=residual,
                               quantisation_rms=rounding, adc_steps=steps)


def angle_noise(fit: HarmonicFit, reference: FloatArray) -> NoiseFloor:
    """The noise floor of a harmonic fit: its residuals projected onto the angle.

    Parameters
    ----------
    fit : HarmonicFit
        From :func:`quaderr.fit_harmonic` (with its residuals).
    reference : ndarray
        The reference angle it was fitted against (radians, as recorded).

    Returns
    -------
    NoiseFloor

    Notes
    -----
    A residual ``r = r_Cos + i r_Sin`` at the model point ``z(theta)`` moves the corrected angle
    by ``delta psi = Im(conj(z) r) / Im(conj(z) z')`` to first order (``z' = dz/d theta``; the
    raw angle moves by ``Im(conj(z) r) / |z|^2`` and the correction divides by the slope
    ``d phi / d theta = Im(conj(z) z') / |z|^2``).  Only the component of ``r`` along the curve
    counts; the floor is ``sqrt(sum delta psi^2 / (N - p))`` with ``p = 2K + 1`` coefficients
    per channel.  The per-channel figure ``noise_rms / amplitude`` equals it only when the noise
    is isotropic; common-mode noise of the two channels (e.g. of the field strength) lies
    mostly across the curve and leaves the angle alone.
    """
    residuals = np.asarray(fit.residuals)
    if residuals.ndim != 2 or residuals.shape[1] != np.size(reference):
        raise ValueError(  # pragma: no cover - analyze always passes an array fit
            "the harmonic fit keeps no residuals for this reference (a chunked fit)"
        )
    theta = fit.true_angle(reference)
    z, dz = _curve(fit.distortion, theta)
    r = residuals[1] + 1j * residuals[0]
    cross = (np.conj(z) * r).imag
    delta = cross / (np.conj(z) * dz).imag
    n = theta.size
    dof = max(n - (2 * fit.harmonics + 1), 1)
    along = cross / np.abs(z)
    across = (np.conj(z) * r).real / np.abs(z)
    spread = float(np.std(residuals[0]) * np.std(residuals[1]))
    correlation = (
        float(np.mean((residuals[0] - residuals[0].mean()) * (residuals[1] - residuals[1].mean()))
              / spread)
        if spread > 0 else 0.0
    )
    return NoiseFloor(
        angle_rms=float(math.sqrt(float(delta @ delta) / dof)),
        method=(
            "angle noise: the residuals of the harmonic fit (Sin, Cos against the reference) "
            "projected onto the corrected angle, delta psi = Im(conj(z) r) / Im(conj(z) z'), "
            f"i.e. only their component along the model curve; rms with N - (2K + 1) = {dof} "
            "degrees of freedom"
        ),
        isotropic_angle_rms=float(fit.angle_noise_rms),
        along_curve_rms=float(math.sqrt(float(along @ along) / dof)),
        across_curve_rms=float(math.sqrt(float(across @ across) / dof)),
        channel_correlation=correlation,
        degrees_of_freedom=dof,
        residual_rms=float(math.sqrt(float(delta @ delta) / dof)),
    )


def _ellipse_noise(fit: EllipseFit, n_samples: int) -> NoiseFloor:
    """Noise floor without a reference: the noise across the ellipse, assumed isotropic."""
    return NoiseFloor(
        angle_rms=float(fit.angle_noise_rms),
        method=(
            "the noise normal to the fitted ellipse (orthogonal residuals, N - 5 degrees of "
            "freedom) over the mean amplitude; without a reference the noise along the curve, "
            "which is what moves the angle, cannot be seen, so this assumes noise of the same "
            "size in every direction"
        ),
        isotropic_angle_rms=float(fit.angle_noise_rms),
        along_curve_rms=None,
        across_curve_rms=float(fit.noise_rms),
        channel_correlation=None,
        degrees_of_freedom=max(n_samples - 5, 1),
        residual_rms=float(fit.angle_noise_rms),
    )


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
        Error after the calibration, in the same frame, in sample: the calibration fitted on
        all samples corrects those same samples (needs a reference).
    sensor_error : ndarray or None
        ``wrap(sensor_angle - reference)``, the sensor's own output error, if recorded.
    before, predicted, after : ErrorSummary or None
        Summaries of the measured, predicted and corrected (in-sample) errors.
    out_of_sample : CrossValidation or None
        The corrected error out of sample (interleaved K-fold) and in sample; needs a reference.
    predicted_exact : PredictedError
        The error that ``distortion`` predicts, exactly (peak and rms about the mean).
    prediction_rms : float or None
        rms of ``wrap(measured - predicted)``.
    noise : NoiseFloor
        The angle noise and how it was obtained (see :func:`angle_noise`), with the rounding
        noise of a coarse ADC stated as its own component (``noise.quantisation_rms``).
    noise_floor : float
        ``noise.angle_rms``, radians rms: the fit residuals projected onto the angle (which
        hold the rounding noise of a quantised recording as well as the analogue noise), or
        the ADC's rounding noise alone when the residuals hold less than that.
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
    out_of_sample: CrossValidation | None
    predicted_exact: PredictedError
    prediction_rms: float | None
    noise: NoiseFloor
    spectrum_before: FloatArray
    spectrum_after: FloatArray
    spectrum_predicted: FloatArray
    n_harmonics: int
    warnings: tuple[str, ...]

    @property
    def noise_floor(self) -> float:
        """The angle noise floor, radians rms (``noise.angle_rms``)."""
        return self.noise.angle_rms

    @property
    def improvement(self) -> float | None:
        """Rms error before over rms error after calibration, out of sample (None: no reference)."""
        if self.before is None or self.out_of_sample is None:
            return None
        after = self.out_of_sample.rms_out_of_sample
        return self.before.rms / after if after > 0 else math.inf

    @property
    def improvement_in_sample(self) -> float | None:
        """The same ratio with the in-sample corrected error (None without a reference)."""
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


def _adc_steps(recording: Recording,
               adc_steps: Literal["auto"] | tuple[float, float] | None
               ) -> tuple[float, float] | None:
    """The channels' ADC steps (None: no channel on a coarse grid, or none asked for)."""
    if adc_steps is None:
        return None
    if isinstance(adc_steps, str):
        if adc_steps != "auto":
            raise InputError(f"adc_steps must be 'auto', None or (sin_step, cos_step), got "
                             f"{adc_steps!r}")
        grids = [detect_quantisation(values) for values in (recording.sin, recording.cos)]
        if not any(g.coarse for g in grids):
            return None
        return (grids[0].step if grids[0].coarse else 0.0,
                grids[1].step if grids[1].coarse else 0.0)
    try:
        steps = tuple(float(v) for v in adc_steps)
    except (TypeError, ValueError):
        raise InputError(f"adc_steps must be 'auto', None or (sin_step, cos_step), got "
                         f"{adc_steps!r}") from None
    if len(steps) != 2 or not all(math.isfinite(v) and v >= 0 for v in steps):
        raise InputError(f"adc_steps must be two finite steps >= 0, got {adc_steps!r}")
    return steps[0], steps[1]


def analyze_recording(
    recording: Recording,
    *,
    harmonics: Literal["auto"] | int = "auto",
    n_harmonics: int = 10,
    folds: int = DEFAULT_FOLDS,
    adc_steps: Literal["auto"] | tuple[float, float] | None = "auto",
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
    folds : int
        Folds ``K`` of the out-of-sample assessment (interleaved K-fold, see
        :func:`quaderr.sensor.cross_validate`); it fits ``K`` more calibrations.
    adc_steps : "auto", (float, float) or None
        ADC steps ``(Delta_sin, Delta_cos)`` of the channels (recording units, 0 for one not
        quantised).  ``"auto"`` detects a coarse grid in each channel
        (:func:`quaderr.sensor.frontend.detect_quantisation`, at most 4096 levels); None
        states no rounding noise.

    Returns
    -------
    SensorAnalysis

    Notes
    -----
    The noise floor and the rounding of a coarse ADC.  A sample is ``Q(x) = x + e`` with the
    rounding error ``e``.  With analogue noise of about half a step or more, ``e`` is uniform
    and independent of the signal, variance ``Delta^2 / 12``, and the fit residuals hold
    ``sigma^2 + Delta^2 / 12``; with less, ``e`` is a deterministic saw-tooth of the signal,
    far above the fitted harmonics, and the residuals again hold about ``Delta^2 / 12``.
    Either way the residual floor already contains the rounding, so ``Delta^2 / 12`` is never
    added on top of it: it is stated as its own component, ``noise.quantisation_rms``
    (:func:`rounding_noise`: per channel, projected onto the angle as the residuals are), with
    the analogue rest ``noise.analog_rms = sqrt(floor^2 - quantisation^2)``.  Only when the
    residual floor falls below the rounding floor (the model has followed part of the
    rounding pattern, e.g. with many harmonics) is the floor raised to the rounding floor.
    """
    if not isinstance(recording, Recording):
        raise TypeError(
            f"recording must be a quaderr.sensor.Recording, got {type(recording).__name__}"
        )
    steps = _adc_steps(recording, adc_steps)
    caught: list[str] = []
    # the class of each caught warning, re-emitted with it (a PeakUncertaintyWarning stays one)
    category: dict[str, type[Warning]] = {}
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
        out_of_sample = None
        if harmonic is not None:
            try:
                out_of_sample = cross_validate(recording, folds=folds, model="harmonic",
                                               harmonics=harmonics, calibration=calibration)
            except ValueError as exc:  # a fold's model cannot be fitted or inverted
                caught.append(f"no out-of-sample assessment: {exc}")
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
            category.setdefault(str(item.message), item.category)
        else:  # pragma: no cover - pass foreign warnings on
            warnings.warn_explicit(item.message, item.category, item.filename, item.lineno)
    for message in dict.fromkeys(caught):
        warnings.warn(message, category.get(message, QuaderrWarning), stacklevel=2)
    raw = np.arctan2(recording.sin, recording.cos)
    if harmonic is not None and recording.reference is not None:
        distortion = harmonic.distortion
        theta = harmonic.true_angle(recording.reference)
        measured: FloatArray | None = np.asarray(wrap(raw - theta))
        psi = calibration.correct(recording.sin, recording.cos)
        corrected: FloatArray | None = np.asarray(
            wrap(harmonic.direction * (psi - recording.reference))
        )
        noise = angle_noise(harmonic, recording.reference)
    else:
        distortion = ellipse.distortion
        theta = calibration.correct(recording.sin, recording.cos)
        measured = None
        corrected = None
        noise = _ellipse_noise(ellipse, recording.n_samples)
    if steps is not None:
        noise = _with_rounding(noise, rounding_noise(distortion, theta, *steps), steps)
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
        out_of_sample=out_of_sample,
        predicted_exact=PredictedError.of(distortion),
        prediction_rms=(
            float(math.sqrt(np.mean(wrap(measured - predicted_error) ** 2)))
            if measured is not None else None
        ),
        noise=noise,
        spectrum_before=measured_spectrum(measured) if measured is not None else zeros,
        spectrum_after=measured_spectrum(corrected) if corrected is not None else zeros,
        spectrum_predicted=spectrum_predicted,
        n_harmonics=count,
        warnings=tuple(dict.fromkeys(caught)),
    )
