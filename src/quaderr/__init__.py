"""quaderr: the exact angle error of atan2 on distorted quadrature signals."""

from quaderr import theory
from quaderr._version import __version__
from quaderr._warnings import QuaderrWarning
from quaderr.distortion import Distortion
from quaderr.error import angle_error, exact_error, wrap
from quaderr.metrics import ErrorMetrics, error_metrics
from quaderr.spectrum import Spectrum, error_spectrum, spectrum_of

__all__ = [
    "Distortion",
    "ErrorMetrics",
    "QuaderrWarning",
    "Spectrum",
    "__version__",
    "angle_error",
    "error_metrics",
    "error_spectrum",
    "exact_error",
    "spectrum_of",
    "theory",
    "wrap",
]

# --- exports added by other modules (keep one block per module) ---

# correct (issue 4, part B): calibration fitted from a recording, C export
from quaderr.correct import Calibration, CorrectionAssessment, export_c

__all__ += ["Calibration", "CorrectionAssessment", "export_c"]

# io / estimate / attribution (issue 4, part A): recordings, estimators, error attribution
from quaderr.attribution import Attribution, Contribution, attribute  # noqa: E402
from quaderr.estimate import (  # noqa: E402
    EllipseFit,
    ErrorFit,
    HarmonicFit,
    fit_ellipse,
    fit_error,
    fit_harmonic,
)
from quaderr.io import Recording, read_recording  # noqa: E402

__all__ += [
    "Attribution",
    "Contribution",
    "EllipseFit",
    "ErrorFit",
    "HarmonicFit",
    "Recording",
    "attribute",
    "fit_ellipse",
    "fit_error",
    "fit_harmonic",
    "read_recording",
]

# paper audit (issue 3): the paper's equations as data, sweep-and-fit
from quaderr import paper  # noqa: E402
from quaderr.fitting import CourseFit, FamilyFit, fit_course  # noqa: E402
from quaderr.sweep import SweepResult, sweep  # noqa: E402

__all__ += ["CourseFit", "FamilyFit", "SweepResult", "fit_course", "paper", "sweep"]
