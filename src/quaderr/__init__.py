"""quaderr: the exact angle error of atan2 on distorted quadrature signals.

The data flow follows the modules: :mod:`~quaderr.distortion` (the forward model),
:mod:`~quaderr.error`, :mod:`~quaderr.theory`, :mod:`~quaderr.spectrum` and
:mod:`~quaderr.metrics` (the exact error), :mod:`~quaderr.paper`, :mod:`~quaderr.sweep` and
:mod:`~quaderr.fitting` (the paper's claims and method), :mod:`~quaderr.io`,
:mod:`~quaderr.estimate`, :mod:`~quaderr.attribution` and :mod:`~quaderr.correct` (diagnosis and
correction of a recorded sensor).  Everything works in radians.
"""

from quaderr import paper, theory
from quaderr._version import __version__
from quaderr._warnings import QuaderrWarning
from quaderr.attribution import Attribution, Contribution, attribute
from quaderr.correct import Calibration, CorrectionAssessment, export_c
from quaderr.distortion import Distortion
from quaderr.error import angle_error, exact_error, wrap
from quaderr.estimate import (
    EllipseFit,
    ErrorFit,
    HarmonicFit,
    fit_ellipse,
    fit_ellipse_chunks,
    fit_error,
    fit_harmonic,
    fit_harmonic_chunks,
)
from quaderr.fitting import CourseFit, FamilyFit, fit_course
from quaderr.io import Recording, read_recording
from quaderr.metrics import ErrorMetrics, error_metrics
from quaderr.spectrum import Spectrum, error_spectrum, spectrum_of
from quaderr.sweep import SweepResult, sweep

__all__ = [
    "Attribution",
    "Calibration",
    "Contribution",
    "CorrectionAssessment",
    "CourseFit",
    "Distortion",
    "EllipseFit",
    "ErrorFit",
    "ErrorMetrics",
    "FamilyFit",
    "HarmonicFit",
    "QuaderrWarning",
    "Recording",
    "Spectrum",
    "SweepResult",
    "__version__",
    "angle_error",
    "attribute",
    "error_metrics",
    "error_spectrum",
    "exact_error",
    "export_c",
    "fit_course",
    "fit_ellipse",
    "fit_ellipse_chunks",
    "fit_error",
    "fit_harmonic",
    "fit_harmonic_chunks",
    "paper",
    "read_recording",
    "spectrum_of",
    "sweep",
    "theory",
    "wrap",
]
