"""quaderr: the exact angle error of atan2 on distorted quadrature signals."""

from quaderr._version import __version__
from quaderr.distortion import Distortion

__all__ = ["Distortion", "__version__"]
