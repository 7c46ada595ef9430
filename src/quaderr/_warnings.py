"""Warning classes of the package."""

from __future__ import annotations

__all__ = [
    "IllConditionedWarning",
    "JumpUncertaintyWarning",
    "ParsevalRoundingWarning",
    "PartialArcWarning",
    "PeakUncertaintyWarning",
    "QuaderrWarning",
]


class QuaderrWarning(UserWarning):
    """Numerical trouble that does not stop a computation (partial arc, ill-conditioned fit)."""


class JumpUncertaintyWarning(QuaderrWarning):
    """The ±360° jump positions are uncertain beyond the spectrum tolerance (near a tangency).

    The DC, the harmonics and the rms carry the uncertainty the message states; the pointwise
    error and the peaks do not depend on where exactly a jump lies, so a caller that uses only
    peaks may filter this class.
    """


class ParsevalRoundingWarning(QuaderrWarning):
    """The rms is uncertain beyond the spectrum tolerance from the rounding of its Parseval sum.

    It happens where components of the error nearly cancel next to the unit circle (an almost
    error-free curve with a root pair ``r``, ``1/conj r`` and ``|r|`` very near 1) and the direct
    sum of the harmonics is too long to take; the message states the bound.  The DC, the
    harmonics and the peaks are not concerned.
    """


class PeakUncertaintyWarning(QuaderrWarning):
    """The peak and the peak-to-peak are not given to the peak tolerance (1e-6 deg) by samples.

    Either float64 cannot decide them to that tolerance (stationary points of the error that
    rounding cannot separate, a curve through the origin that may be a near miss), and the
    message states the uncertainty ("uncertain by up to ... rad"), or they are exact suprema
    that the error reaches only inside a window narrower than the float64 resolution of theta,
    and the message gives the window's width.  The DC, the harmonics and the rms are not
    concerned, so a caller that uses only those may filter this class.
    """


class IllConditionedWarning(QuaderrWarning):
    """The samples do not determine the fit's parameters: an ill-conditioned design.

    The fit is returned, but some of its parameters (and their standard errors) are not
    trustworthy.  :class:`PartialArcWarning` is the most common cause.
    """


class PartialArcWarning(IllConditionedWarning):
    """The samples (or the reference angle) cover only part of a turn.

    Parameters that need the missing arc are poorly determined.
    """
