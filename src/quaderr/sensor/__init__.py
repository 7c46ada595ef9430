"""The sensor: read a recording, identify its distortion, attribute and correct its error.

Data flow: :mod:`~quaderr.sensor.recording` (CSV, Parquet, NPZ; whole or in chunks) -> the
estimators (:mod:`~quaderr.sensor.estimate`: ellipse, harmonic, from the error; each with its
standard errors) -> :mod:`~quaderr.sensor.attribution` (the error split among its causes with
the exact model) and :mod:`~quaderr.sensor.calibration` (fit once, correct streams, JSON and C
export; :mod:`~quaderr.sensor.crossval` assesses it out of sample, interleaved K-fold) ->
:mod:`~quaderr.sensor.analysis` (the pipeline behind ``quaderr analyze``).
:mod:`~quaderr.sensor.report` and :mod:`~quaderr.sensor.plots` present an analysis; no compute
module imports them.

This wing uses the exact model (:mod:`quaderr.model`) and nothing of the other wings.
"""

from quaderr.sensor.attribution import Attribution, Contribution, attribute
from quaderr.sensor.calibration import Calibration, CorrectionAssessment, export_c
from quaderr.sensor.crossval import CrossValidation, cross_validate
from quaderr.sensor.estimate import (
    EllipseFit,
    ErrorFit,
    HarmonicFit,
    fit_ellipse,
    fit_ellipse_chunks,
    fit_error,
    fit_harmonic,
    fit_harmonic_chunks,
)
from quaderr.sensor.recording import Recording, RecordingError, iter_recording, read_recording

__all__ = [
    "Attribution",
    "Calibration",
    "Contribution",
    "CorrectionAssessment",
    "CrossValidation",
    "EllipseFit",
    "ErrorFit",
    "HarmonicFit",
    "Recording",
    "RecordingError",
    "attribute",
    "cross_validate",
    "export_c",
    "fit_ellipse",
    "fit_ellipse_chunks",
    "fit_error",
    "fit_harmonic",
    "fit_harmonic_chunks",
    "iter_recording",
    "read_recording",
]
