"""Counting the period index of a many-periods-per-turn sensor across the chunks of a recording.

:class:`PeriodStream` turns the electrical angle of a
:class:`~quaderr.sensor.calibration_periodic.PeriodicCalibration` into the mechanical angle,
chunk after chunk, with the period count carried between chunks; :class:`RawElectrical` is the
uncorrected ``atan2`` angle in the same frame (the "before" of an assessment).  Pure
computation.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.sensor.calibration import Calibration
    from quaderr.sensor.calibration_periodic import PeriodicCalibration

__all__ = ["PeriodStream", "RawElectrical"]

FloatArray = NDArray[np.float64]
TWO_PI = 2.0 * math.pi


class RawElectrical:
    """The raw ``atan2`` angle in the electrical calibration's output frame."""

    def __init__(self, electrical: Calibration) -> None:
        self.direction = electrical.direction
        self.offset = electrical.reference_offset

    def correct(self, sin: ArrayLike, cos: ArrayLike) -> FloatArray:
        """``wrap(direction (atan2(sin, cos) - reference_offset))``."""
        s = np.asarray(sin, dtype=np.float64)
        c = np.asarray(cos, dtype=np.float64)
        angle = self.direction * (np.arctan2(s, c) - self.offset)
        return np.asarray(np.mod(angle + math.pi, TWO_PI) - math.pi)


class PeriodStream:
    """Corrects consecutive chunks of one recording, counting the period index across them.

    Call it as ``stream(sin, cos, reference=None)`` chunk after chunk; :meth:`reset` starts
    again at the first sample.  Attributes after a call: ``slips``, the number of samples
    whose counted mechanical angle is more than half a period (``pi / N``) from the reference
    (0 when the count is right), and ``checked``, the number of samples compared.

    Notes
    -----
    With ``psi_j`` the electrical angle, ``K_j = K_{j-1} - round((psi_j - psi_{j-1}) / 2 pi)``
    (the unwrapping; it needs the electrical angle to move less than ``pi`` between samples),
    ``K_0`` the start index, and ``m_j = (psi_j + 2 pi (K_j mod N)) / N``.  The start index is
    ``start_period`` when given, else ``round((N r_0 - psi_0) / 2 pi) mod N`` from the first
    reference sample ``r_0``.
    """

    def __init__(
        self,
        calibration: PeriodicCalibration,
        *,
        start_period: int | None = None,
        electrical: Any = None,
        per_turn: bool = True,
    ) -> None:
        n = calibration.periods_per_turn
        if start_period is not None and (
            isinstance(start_period, bool)
            or not isinstance(start_period, int | np.integer)
            or not 0 <= start_period < n
        ):
            raise InputError(
                f"start_period must be an integer in 0..{n - 1} (the period of the turn the "
                f"first sample lies in), got {start_period!r}"
            )
        self._calibration = calibration
        self._electrical = calibration.electrical if electrical is None else electrical
        self._per_turn = per_turn
        self.start_period = None if start_period is None else int(start_period)
        self.reset()

    def reset(self) -> None:
        """Start again at the first sample of the recording."""
        self._last: float | None = None
        self._count = 0
        self.slips = 0
        self.checked = 0

    def __call__(
        self, sin: ArrayLike, cos: ArrayLike, reference: ArrayLike | None = None
    ) -> FloatArray:
        """The mechanical angle of the next chunk (rad, ``(-pi, pi]``)."""
        cal = self._calibration
        n = cal.periods_per_turn
        psi = np.asarray(self._electrical.correct(sin, cos), dtype=np.float64)
        ref = None if reference is None else np.asarray(reference, dtype=np.float64)
        if ref is not None and ref.shape != psi.shape:
            raise InputError(f"reference must have the shape of sin, got {ref.shape} and "
                             f"{psi.shape}")
        if psi.size == 0:
            return psi
        if self._last is None:
            if self.start_period is not None:
                self._count = self.start_period
            elif ref is not None:
                self._count = int(np.round((n * ref[0] - psi[0]) / TWO_PI)) % n
            else:
                raise InputError(
                    "the period index of the first sample is unknown: give start_period "
                    f"(0..{n - 1}, the period of the turn the first sample lies in) or a "
                    "reference angle to read it from"
                )
            previous = psi[0]
        else:
            previous = self._last
        steps = np.diff(psi, prepend=previous)
        counts = self._count - np.cumsum(np.round(steps / TWO_PI)).astype(np.int64)
        counts %= n
        self._count = int(counts[-1])
        self._last = float(psi[-1])
        m = (psi + TWO_PI * counts) / n
        if ref is not None:
            gap = np.mod(m - ref + math.pi, TWO_PI) - math.pi
            self.slips += int(np.count_nonzero(np.abs(gap) > math.pi / n))
            self.checked += m.size
        if self._per_turn and cal.mode == "turn":
            m = m - cal.mechanical_lookup(m)
        return np.asarray(np.mod(m + math.pi, TWO_PI) - math.pi)
