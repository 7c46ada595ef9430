"""Many signal periods per mechanical turn: encoder scales, multi-pole rings, motor poles.

With ``N`` periods per turn the signals follow the *electrical* angle ``theta_e = N theta_m``.
:func:`analyze_periods` fits the electrical distortion (one model for every period, against
``N`` times the reference), then looks at the error against the *mechanical* angle: its
spectrum with the harmonics at multiples of ``N`` (the electrical error: an offset shows at
``N``, a gain mismatch at ``2N``, a 3rd-harmonic signal distortion at ``4N``) and the rest,
the eccentricity (order 1) and the period-to-period spread.  Its calibrations are
:class:`~quaderr.sensor.calibration_periodic.PeriodicCalibration`: per period (the electrical
model) or per turn (adding the mechanical error series, which needs a reference that resolves
the turn).  Pure computation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.error import wrap
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.calibration_periodic import PeriodicCalibration
from quaderr.sensor.frontend import _harmonic_amplitudes
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic

__all__ = ["PeriodsAnalysis", "analyze_periods"]

FloatArray = NDArray[np.float64]
Mode = Literal["period", "turn"]


def _series(theta: FloatArray, coef: FloatArray) -> FloatArray:
    out = np.full(theta.shape, coef[0])
    for k in range(1, (coef.size - 1) // 2 + 1):
        out += coef[2 * k - 1] * np.cos(k * theta) + coef[2 * k] * np.sin(k * theta)
    return out


@dataclass(frozen=True, eq=False)
class PeriodsAnalysis:
    """Result of :func:`analyze_periods` (mechanical radians unless named electrical).

    Attributes
    ----------
    periods_per_turn : int
    electrical : HarmonicFit
        The per-period distortion (fitted against ``N`` times the reference).
    theta : ndarray
        Mechanical angle of each sample, ``theta_e / N``.
    mechanical_error : ndarray
        ``wrap(atan2(Sin, Cos) - theta_e) / N``: the raw error in mechanical radians.
    orders : ndarray of int
        Mechanical harmonic orders ``1..M`` of the spectrum.
    amplitude, amplitude_stderr : ndarray
        The spectrum of ``mechanical_error`` against ``theta`` and its standard errors.
    at_multiple : ndarray of bool
        Orders that are multiples of ``N`` (the electrical error).
    eccentricity, eccentricity_stderr : float
        Amplitude of order 1 (the mounting's eccentricity over the scale radius).
    spread_rms : float
        rms over the periods of the mean error of each period, order 1 removed: the
        period-to-period spread (pitch errors of the scale or ring).
    electrical_rms : float
        rms of the error at the multiples of ``N``.
    after_period, after_turn : float
        rms mechanical error after the per-period and the per-turn calibration.
    mechanical_part : ndarray
        The fitted series of ``mechanical_error`` at each sample over the orders that are not
        multiples of ``N``, constant removed: the eccentricity and period spread alone.  The
        sensor reads ``theta_e + N mechanical_part``, so the per-period analysis takes the
        reference ``r + direction * mechanical_part`` (see :meth:`electrical_reference`).
    """

    periods_per_turn: int
    electrical: HarmonicFit
    theta: FloatArray
    mechanical_error: FloatArray
    orders: NDArray[np.int64]
    amplitude: FloatArray
    amplitude_stderr: FloatArray
    at_multiple: NDArray[np.bool_]
    eccentricity: float
    eccentricity_stderr: float
    spread_rms: float
    electrical_rms: float
    after_period: float
    after_turn: float
    mechanical_part: FloatArray
    period_calibration: PeriodicCalibration
    turn_calibration: PeriodicCalibration

    def calibration(self, mode: Mode = "period") -> PeriodicCalibration:
        """The per-period or the per-turn calibration."""
        if mode not in ("period", "turn"):
            raise InputError(f"mode must be 'period' or 'turn', got {mode!r}")
        return self.period_calibration if mode == "period" else self.turn_calibration

    def electrical_reference(self, reference: ArrayLike) -> FloatArray:
        """``N (r + d m)``: the electrical reference with the mechanical error moved into it.

        ``d`` is the fit's counting direction and ``m`` :attr:`mechanical_part`.  Against it the
        per-period (electrical) analysis sees only the electrical error and the noise: the
        eccentricity and the period spread are the reference's, not noise.
        """
        r = np.asarray(reference, dtype=np.float64)
        if r.shape != self.mechanical_part.shape:
            raise InputError(f"reference has shape {r.shape}; the analysis has "
                             f"{self.mechanical_part.shape}")
        return self.periods_per_turn * (r + self.electrical.direction * self.mechanical_part)

    def marked(self) -> tuple[tuple[int, str], ...]:
        """Vendor-table labels of the multiples of ``N``: ``(order, cause)``."""
        n = self.periods_per_turn
        labels = {1: "offset", 2: "gain mismatch / quadrature", 3: "2nd-harmonic distortion",
                  4: "3rd-harmonic distortion"}
        return tuple((n * m, labels[m]) for m in labels if n * m <= int(self.orders[-1]))


def analyze_periods(
    sin: ArrayLike,
    cos: ArrayLike,
    reference: ArrayLike,
    *,
    periods_per_turn: int,
    harmonics: Literal["auto"] | int = "auto",
    max_order: int | None = None,
) -> PeriodsAnalysis:
    """Electrical and mechanical error of a sensor with ``N`` signal periods per turn.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
    reference : array_like, shape ``(n,)``
        Mechanical reference angle (radians), resolving the turn.
    periods_per_turn : int
        ``N``.
    harmonics : "auto" or int
        Signal harmonics of the electrical model.
    max_order : int, optional
        Highest mechanical order of the spectrum; default ``4 N + 2`` (capped at ``n / 8``).

    Notes
    -----
    The electrical fit is :func:`quaderr.sensor.harmonic.fit_harmonic` against ``N r``
    (``r`` the reference), giving ``theta_e = d N r + o``.  The mechanical error
    ``e_m = wrap(atan2(Sin, Cos) - theta_e) / N`` is fitted by least squares on the harmonics
    ``1..M`` of ``theta_m = theta_e / N``; amplitudes and standard errors by the delta method.
    The spread is the rms of the per-period means of ``e_m`` minus its order-1 part.  The
    per-turn calibration subtracts the series of the error left after the per-period one
    (orders ``1..M``, constant removed).
    """
    n = periods_per_turn
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InputError(f"periods_per_turn must be an integer >= 1, got {n!r}")
    s = np.asarray(sin, dtype=np.float64)
    c = np.asarray(cos, dtype=np.float64)
    ref = np.asarray(reference, dtype=np.float64)
    if not (s.ndim == 1 and s.shape == c.shape == ref.shape):
        raise InputError(f"sin, cos and reference must be 1-D of equal length, got {s.shape}, "
                         f"{c.shape}, {ref.shape}")
    top = 4 * n + 2 if max_order is None else max_order
    if isinstance(top, bool) or not isinstance(top, int) or top < 1:
        raise InputError(f"max_order must be an integer >= 1, got {max_order!r}")
    top = min(top, s.size // 8)
    if top < 1:
        raise InputError(f"{s.size} samples are too few for a mechanical spectrum")
    fit = fit_harmonic(s, c, n * ref, harmonics=harmonics)
    theta_e = fit.true_angle(n * ref)
    theta = theta_e / n
    error = np.asarray(wrap(np.arctan2(s, c) - theta_e)) / n
    _, _, amp, amp_se, _, coef = _harmonic_amplitudes(theta, error, top)
    orders = np.arange(1, top + 1)
    multiple = orders % n == 0
    electrical_coef = np.zeros_like(coef)
    for k in orders[multiple]:
        electrical_coef[2 * k - 1:2 * k + 1] = coef[2 * k - 1:2 * k + 1]
    electrical_part = _series(theta, electrical_coef)
    electrical_rms = float(np.std(electrical_part))
    order1 = coef[1] * np.cos(theta) + coef[2] * np.sin(theta)
    period = np.floor(np.mod(theta_e, 2 * math.pi * n) / (2 * math.pi)).astype(np.int64)
    rest = error - order1 - electrical_part
    # the mechanical error alone at each sample (orders not multiples of N, no constant): what
    # the per-turn calibration removes, and what a per-period (electrical) analysis must not
    # count as noise
    turn_coef = coef.copy()
    turn_coef[0] = 0.0
    for k in orders[multiple]:
        turn_coef[2 * k - 1:2 * k + 1] = 0.0
    mechanical_part = _series(theta, turn_coef)
    counts = np.bincount(period, minlength=n)
    means = np.bincount(period, weights=rest, minlength=n)[counts > 0] / counts[counts > 0]
    spread = float(np.std(means))
    cal_e = Calibration.from_fit(fit, n_samples=s.size,
                                 reason=f"harmonic model per period ({n} periods per turn)")
    per_turn = PeriodicCalibration.fit(s, c, ref, periods_per_turn=n, mode="turn",
                                       max_order=top, electrical=cal_e)
    per_period = PeriodicCalibration(cal_e, n, "period", info=per_turn.info)

    def rms_after(cal: PeriodicCalibration) -> float:
        e = cal.correct_coarse(s, c, ref) - ref
        e = e - np.mean(e)
        return float(math.sqrt(np.mean(e * e)))

    return PeriodsAnalysis(
        periods_per_turn=n, electrical=fit, theta=theta, mechanical_error=error,
        orders=orders, amplitude=amp, amplitude_stderr=amp_se, at_multiple=multiple,
        eccentricity=float(amp[0]), eccentricity_stderr=float(amp_se[0]),
        spread_rms=spread, electrical_rms=electrical_rms,
        after_period=rms_after(per_period), after_turn=rms_after(per_turn),
        mechanical_part=mechanical_part, period_calibration=per_period, turn_calibration=per_turn,
    )
