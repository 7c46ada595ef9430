"""quaderr: the exact angle error of atan2 on distorted quadrature signals."""

from quaderr._version import __version__
from quaderr._warnings import QuaderrWarning
from quaderr.distortion import Distortion

__all__ = [
    "Distortion",
    "QuaderrWarning",
    "__version__",
]

# --- exports added by other modules (keep one block per module) ---
