"""The sensor: read a recording, identify its distortion, attribute and correct its error.

Data flow: :mod:`~quaderr.sensor.recording` (CSV, Parquet, NPZ; whole or in chunks) -> the
estimators, one module each with its in-memory and chunked forms (:mod:`~quaderr.sensor.ellipse`
from the signals alone, :mod:`~quaderr.sensor.harmonic` against a reference,
:mod:`~quaderr.sensor.error_fit` from the angle error; shared least squares and sufficient
statistics in :mod:`~quaderr.sensor.lstsq`, the ellipse's algebraic start in
:mod:`~quaderr.sensor.taubin`) -> :mod:`~quaderr.sensor.attribution` (the error split among its
causes with the exact model) and :mod:`~quaderr.sensor.calibration` (fit once, correct streams;
its inverse table in :mod:`~quaderr.sensor.inverse_table`, model choice in
:mod:`~quaderr.sensor.calibration_fit`, chunk plumbing in
:mod:`~quaderr.sensor.chunks`, before/after figures in :mod:`~quaderr.sensor.assessment`, the
file format in :mod:`~quaderr.sensor.calibration_schema`, the C header in
:mod:`~quaderr.sensor.export_c`) -> :mod:`~quaderr.sensor.analysis` (the pipeline behind
``quaderr analyze``).  Real front ends: :mod:`~quaderr.sensor.frontend` (rail-referenced and
differential signals, coarse ADCs), :mod:`~quaderr.sensor.resolver` (carrier demodulation),
:mod:`~quaderr.sensor.time_reference` (time as the reference), :mod:`~quaderr.sensor.periods`
(many periods per turn) and :mod:`~quaderr.sensor.drift` (parameters drifting over windows);
their calibrations are :mod:`~quaderr.sensor.calibration_periodic` (per period or per turn) and
:mod:`~quaderr.sensor.calibration_windowed` (interpolated between windows), and
:mod:`~quaderr.sensor.calibration_load` reads a calibration file of any kind.
:mod:`~quaderr.sensor.report` and :mod:`~quaderr.sensor.plots` present an
analysis; no compute module imports them.  :mod:`~quaderr.sensor.crossval` assesses a
calibration out of sample (interleaved K-fold).

This wing uses the exact model (:mod:`quaderr.model`) and nothing of the other wings.
"""

from quaderr.sensor.assessment import CorrectionAssessment
from quaderr.sensor.attribution import Attribution, Contribution, attribute
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.calibration_load import load_calibration
from quaderr.sensor.calibration_periodic import PeriodicCalibration
from quaderr.sensor.calibration_windowed import WindowedCalibration
from quaderr.sensor.crossval import CrossValidation, cross_validate
from quaderr.sensor.drift import WindowFits, displacement, fit_windows
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse, fit_ellipse_chunks
from quaderr.sensor.error_fit import ErrorFit, fit_error
from quaderr.sensor.export_c import export_c
from quaderr.sensor.frontend import (
    BiasDetection,
    DifferentialSignals,
    Quantisation,
    bias_of_fit,
    detect_bias,
    detect_quantisation,
    differential,
    read_differential,
    remove_bias,
    shift_calibration,
)
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic, fit_harmonic_chunks
from quaderr.sensor.periods import PeriodsAnalysis, analyze_periods
from quaderr.sensor.recording import Recording, RecordingError, iter_recording, read_recording
from quaderr.sensor.resolver import Demodulation, demodulate
from quaderr.sensor.time_reference import TimeReferenceFit, fit_time_reference

__all__ = [
    "Attribution",
    "BiasDetection",
    "Calibration",
    "Contribution",
    "CorrectionAssessment",
    "CrossValidation",
    "Demodulation",
    "DifferentialSignals",
    "EllipseFit",
    "ErrorFit",
    "HarmonicFit",
    "PeriodicCalibration",
    "PeriodsAnalysis",
    "Quantisation",
    "Recording",
    "RecordingError",
    "TimeReferenceFit",
    "WindowFits",
    "WindowedCalibration",
    "analyze_periods",
    "attribute",
    "bias_of_fit",
    "cross_validate",
    "demodulate",
    "detect_bias",
    "detect_quantisation",
    "differential",
    "displacement",
    "export_c",
    "fit_ellipse",
    "fit_ellipse_chunks",
    "fit_error",
    "fit_harmonic",
    "fit_harmonic_chunks",
    "fit_time_reference",
    "fit_windows",
    "iter_recording",
    "load_calibration",
    "read_differential",
    "read_recording",
    "remove_bias",
    "shift_calibration",
]
