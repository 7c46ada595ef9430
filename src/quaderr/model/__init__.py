"""The exact model: the forward model of the distorted signals and the exact error they give.

Data flow: :mod:`~quaderr.model.distortion` (the :class:`Distortion` value object and the
signals) -> :mod:`~quaderr.model.theory` (roots, winding class, jump points, exact harmonics)
-> :mod:`~quaderr.model.error` (the error pointwise), :mod:`~quaderr.model.spectrum` (its
Fourier series) and :mod:`~quaderr.model.metrics` (peak, peak-to-peak, rms, DC).
:mod:`~quaderr.model.plots` draws them and is imported by no compute module.

This wing imports only numpy and scipy.  Everything works in radians.
"""

from quaderr.model import theory
from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, exact_error, wrap
from quaderr.model.metrics import ErrorMetrics, error_metrics
from quaderr.model.spectrum import Spectrum, error_spectrum, spectrum_of

__all__ = [
    "Distortion",
    "ErrorMetrics",
    "Spectrum",
    "angle_error",
    "error_metrics",
    "error_spectrum",
    "exact_error",
    "spectrum_of",
    "theory",
    "wrap",
]
