"""quaderr: the exact angle error of atan2 on distorted quadrature signals.

The package is organised in wings (see ``docs/architecture.md``): :mod:`quaderr.model` (the
forward model and the exact error, spectrum and metrics) at the bottom; :mod:`quaderr.paper`
(the paper's claims and method) and :mod:`quaderr.sensor` (diagnosis and correction of a
recorded sensor) on top of it; :mod:`quaderr.cli` on top of everything.  The public names are
re-exported here.  Everything works in radians.
"""

from quaderr import paper
from quaderr._errors import InputError
from quaderr._version import __version__
from quaderr._warnings import (
    IllConditionedWarning,
    JumpUncertaintyWarning,
    ParsevalRoundingWarning,
    PartialArcWarning,
    PeakUncertaintyWarning,
    QuaderrWarning,
)
from quaderr.model import (
    Distortion,
    ErrorMetrics,
    Spectrum,
    angle_error,
    error_metrics,
    error_spectrum,
    exact_error,
    spectrum_of,
    theory,
    wrap,
)
from quaderr.paper import CourseFit, FamilyFit, SweepResult, fit_course, sweep
from quaderr.sensor import (
    Attribution,
    Calibration,
    Contribution,
    CorrectionAssessment,
    EllipseFit,
    ErrorFit,
    HarmonicFit,
    Recording,
    attribute,
    export_c,
    fit_ellipse,
    fit_ellipse_chunks,
    fit_error,
    fit_harmonic,
    fit_harmonic_chunks,
    read_recording,
)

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
    "IllConditionedWarning",
    "InputError",
    "JumpUncertaintyWarning",
    "ParsevalRoundingWarning",
    "PartialArcWarning",
    "PeakUncertaintyWarning",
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
