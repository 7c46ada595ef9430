"""Front ends of real sensors: rail-referenced and differential signals, coarse ADCs.

Three facts about how the signals reach the recording, each found from the samples:

- :func:`detect_bias`: a centre far from zero (signals around mid-supply) is a *front-end bias*,
  not a sensor distortion.  It is found by the ellipse fit and removed with
  :func:`remove_bias` before the distortion is attributed; :func:`shift_calibration` puts it
  back into a calibration so that :meth:`~quaderr.sensor.calibration.Calibration.correct`
  works on the raw signals.
- :func:`differential`: ``sin = sin_p - sin_n``, ``cos = cos_p - cos_n`` and the common mode of
  each pair (its mean and its ripple at each harmonic of the angle, with standard errors);
  :func:`read_differential` reads the four columns of a file.
- :func:`detect_quantisation`: a coarse ADC (few distinct levels on a grid), its step and the
  angle noise its rounding adds.

Pure computation apart from :func:`read_differential`, which reads through
:func:`quaderr.sensor.recording.read_recording`.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.ellipse import EllipseFit, fit_ellipse
from quaderr.sensor.harmonic import HarmonicFit, fit_harmonic
from quaderr.sensor.lstsq import as_signal
from quaderr.sensor.recording import Recording, read_recording

__all__ = [
    "DIFFERENTIAL_ROLES",
    "BiasDetection",
    "CommonMode",
    "DifferentialSignals",
    "Quantisation",
    "angle_quantisation_noise",
    "bias_of_fit",
    "detect_bias",
    "detect_quantisation",
    "differential",
    "read_differential",
    "remove_bias",
    "shift_calibration",
]

FloatArray = NDArray[np.float64]

#: Column roles of a differential recording (the four pair members).
DIFFERENTIAL_ROLES: tuple[str, ...] = ("sin_p", "sin_n", "cos_p", "cos_n")

#: Offsets above this fraction of the amplitude are a front-end bias (the issue's "about half").
BIAS_RATIO = 0.5

#: Gaps within this fraction of a step of a whole number of steps lie on the grid (values
#: printed with few digits, or scaled by a calibration gain, are not exact multiples).
_GRID_TOLERANCE = 0.05

#: A grid of more steps than this is not an ADC grid (24 bits).
_MAX_GRID = float(2**24)


def _signal(name: str, value: ArrayLike) -> FloatArray:
    array = as_signal(name, value)
    if array.size < 16:
        raise InputError(f"{name} must have at least 16 samples, got {array.size}")
    return array


def _same_length(**arrays: FloatArray) -> int:
    sizes = {name: a.size for name, a in arrays.items()}
    if len(set(sizes.values())) != 1:
        raise InputError(f"the signals must have equal lengths, got {sizes}")
    return next(iter(sizes.values()))


# =========================================================================== bias
@dataclass(frozen=True)
class BiasDetection:
    """The centre of the Lissajous figure and whether it is a front-end bias.

    Attributes
    ----------
    cos_centre, sin_centre : float
        Fitted centre ``(A0, B0)`` (recording units) and its standard errors.
    cos_centre_stderr, sin_centre_stderr : float
    cos_amplitude, sin_amplitude : float
        Fitted amplitudes ``A1, B1``.
    offset_ratio : float
        ``max(|A0| / A1, |B0| / B1)``.
    origin_inside : bool
        Whether the zero point, about which ``atan2`` measures, lies inside the fitted curve.
    is_bias : bool
        ``not origin_inside or offset_ratio > threshold``.
    reason : str
        One line: the centre found and why it is (or is not) treated as a bias.
    """

    cos_centre: float
    sin_centre: float
    cos_centre_stderr: float
    sin_centre_stderr: float
    cos_amplitude: float
    sin_amplitude: float
    offset_ratio: float
    origin_inside: bool
    is_bias: bool
    reason: str


def _winding_number(cos_curve: FloatArray, sin_curve: FloatArray) -> int:
    """Turns of the closed curve ``(cos, sin)`` about the origin."""
    angle = np.unwrap(np.arctan2(sin_curve, cos_curve))
    closing = math.remainder(float(angle[0] - angle[-1]), 2 * math.pi)
    return round((float(angle[-1] - angle[0]) + closing) / (2 * math.pi))


def detect_bias(
    sin: ArrayLike,
    cos: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    harmonics: Literal["auto"] | int = "auto",
    threshold: float = BIAS_RATIO,
) -> BiasDetection:
    """Find the centre of the Lissajous figure and decide whether it is a front-end bias.

    Parameters
    ----------
    sin, cos : array_like, shape ``(n,)``
        The raw channels.
    reference : array_like, optional
        Reference angle (radians).  With it the centre is the harmonic fit's ``(A0, B0)``
        (:func:`quaderr.sensor.harmonic.fit_harmonic` with ``harmonics``), so that the
        centred signals have no offset left in that model; without it, the ellipse fit's.
    harmonics : "auto" or int
        Signal harmonics of the harmonic fit.
    threshold : float
        Offsets above ``threshold`` times the amplitude are a bias (default 0.5).

    Returns
    -------
    BiasDetection

    Notes
    -----
    The centre is the ``(A0, B0)`` of the harmonic fit (with a reference) or of the ellipse fit
    (:func:`quaderr.sensor.ellipse.fit_ellipse`).  The origin lies inside the curve when the
    winding number of the fitted fundamental ellipse
    ``(A0 + A1 cos(t + phi_c), B0 + B1 sin(t + phi_s))``, ``t`` on 1024 points, about
    ``(0, 0)`` is non-zero; outside it, ``atan2`` of the raw signals does not turn once per
    period and every error figure is dominated by the offsets.
    """
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold > 0):
        raise InputError(f"threshold must be a positive finite number, got {threshold!r}")
    s = _signal("sin", sin)
    c = _signal("cos", cos)
    _same_length(sin=s, cos=c)
    fit: EllipseFit | HarmonicFit
    if reference is None:
        fit = fit_ellipse(s, c)
    else:
        ref = _signal("reference", reference)
        _same_length(sin=s, reference=ref)
        fit = fit_harmonic(s, c, ref, harmonics=harmonics)
    return bias_of_fit(fit.distortion, fit.stderr, threshold=threshold)


def bias_of_fit(
    distortion: Distortion,
    stderr: Mapping[str, float] | None = None,
    *,
    threshold: float = BIAS_RATIO,
) -> BiasDetection:
    """The bias decision of :func:`detect_bias` for a distortion already fitted.

    Parameters
    ----------
    distortion : Distortion
        Fitted to the raw signals (its ``cos_offset, sin_offset`` are the centre).
    stderr : mapping, optional
        Standard errors by parameter name (``cos_offset``, ``sin_offset``); NaN if missing.
    threshold : float
        Offsets above ``threshold`` times the amplitude are a bias.

    Returns
    -------
    BiasDetection
        Exactly what :func:`detect_bias` returns for the fit that gave ``distortion``
        (``quaderr fleet`` uses it on each unit's own calibration fit, with no second fit).
    """
    if not isinstance(distortion, Distortion):
        raise TypeError(f"distortion must be a Distortion, got {type(distortion).__name__}")
    if not (isinstance(threshold, int | float) and math.isfinite(threshold) and threshold > 0):
        raise InputError(f"threshold must be a positive finite number, got {threshold!r}")
    d = distortion
    errors = dict(stderr or {})
    a0, b0 = float(d.cos_offset), float(d.sin_offset)
    a1, b1 = float(d.cos_amplitude), float(d.sin_amplitude)
    t = np.linspace(0.0, 2 * math.pi, 1024, endpoint=False)
    s_curve, c_curve = dataclasses.replace(d, cos_harmonics={}, sin_harmonics={}).signals(t)
    inside = _winding_number(np.asarray(c_curve), np.asarray(s_curve)) != 0
    ratio = max(abs(a0) / a1, abs(b0) / b1)
    is_bias = (not inside) or ratio > threshold
    centre = f"centre (cos {a0:.4g}, sin {b0:.4g})"
    if not inside:
        reason = (f"{centre} treated as a front-end bias: the zero point lies outside the "
                  f"Lissajous curve (offsets {ratio:.2f} x the amplitude)")
    elif is_bias:
        reason = (f"{centre} treated as a front-end bias: the offsets are {ratio:.2f} x the "
                  f"amplitude, above {threshold:g}")
    else:
        reason = (f"{centre} kept as a sensor offset: {ratio:.3f} x the amplitude, the zero "
                  "point inside the curve")
    return BiasDetection(
        cos_centre=a0, sin_centre=b0,
        cos_centre_stderr=float(errors.get("cos_offset", math.nan)),
        sin_centre_stderr=float(errors.get("sin_offset", math.nan)),
        cos_amplitude=a1, sin_amplitude=b1, offset_ratio=float(ratio),
        origin_inside=bool(inside), is_bias=bool(is_bias), reason=reason,
    )


def remove_bias(recording: Recording, bias: BiasDetection) -> Recording:
    """The recording with the centre subtracted from both channels (a new Recording).

    ``metadata["front_end_bias"]`` holds the centre removed, ``(cos, sin)``.
    """
    if not isinstance(recording, Recording):
        raise TypeError(f"recording must be a Recording, got {type(recording).__name__}")
    if not isinstance(bias, BiasDetection):
        raise TypeError(f"bias must be a BiasDetection, got {type(bias).__name__}")
    return dataclasses.replace(
        recording,
        sin=recording.sin - bias.sin_centre,
        cos=recording.cos - bias.cos_centre,
        metadata={**recording.metadata,
                  "front_end_bias": (bias.cos_centre, bias.sin_centre)},
    )


def shift_calibration(calibration: Calibration, bias: BiasDetection) -> Calibration:
    """A calibration of the centred signals turned into one of the raw signals.

    The centre is added to the distortion's offsets, so ``correct(raw_sin, raw_cos)`` equals
    ``calibration.correct(raw_sin - B0, raw_cos - A0)`` to rounding.
    """
    if not isinstance(calibration, Calibration):
        raise TypeError(f"calibration must be a Calibration, got {type(calibration).__name__}")
    d = calibration.distortion
    shifted = dataclasses.replace(
        d,
        cos_offset=float(d.cos_offset) + bias.cos_centre,
        sin_offset=float(d.sin_offset) + bias.sin_centre,
    )
    info = {**calibration.info, "front_end_bias": {"cos": bias.cos_centre, "sin": bias.sin_centre,
                                                   "reason": bias.reason}}
    return dataclasses.replace(calibration, distortion=shifted, info=info)


# =========================================================================== differential
@dataclass(frozen=True)
class CommonMode:
    """The common mode ``(p + n) / 2`` of one differential pair.

    Attributes
    ----------
    mean, mean_stderr : float
        Its mean and the standard error of the mean (white-noise residuals).
    ripple, ripple_stderr : ndarray, shape ``(n_harmonics,)``
        Amplitude of its harmonic ``k = 1..n_harmonics`` of the angle, and standard errors.
    noise_rms : float
        Residual rms after the harmonics.
    """

    mean: float
    mean_stderr: float
    ripple: FloatArray
    ripple_stderr: FloatArray
    noise_rms: float

    def significant(self, k_sigma: float = 3.0) -> tuple[int, ...]:
        """Harmonic orders whose ripple exceeds ``k_sigma`` standard errors.

        A ripple below 1e-9 of the common mode's level is rounding, not a ripple, whatever
        its standard error (noise-free data).
        """
        floor = 1e-9 * (abs(self.mean) + float(np.max(self.ripple)))
        big = (self.ripple > k_sigma * self.ripple_stderr) & (self.ripple > floor)
        return tuple(int(k) + 1 for k in np.flatnonzero(big))


@dataclass(frozen=True, eq=False)
class DifferentialSignals:
    """Differences of two pairs and their common modes.

    Attributes
    ----------
    sin, cos : ndarray
        ``sin_p - sin_n`` and ``cos_p - cos_n``.
    sin_common, cos_common : CommonMode
    angle_source : str
        ``"reference"`` or ``"ellipse"``: the angle the ripple harmonics are taken against.
    """

    sin: FloatArray
    cos: FloatArray
    sin_common: CommonMode
    cos_common: CommonMode
    angle_source: str

    def diagnosis(self, k_sigma: float = 3.0) -> str:
        """One line: whether a common-mode ripple points at a wiring or supply fault."""
        parts = []
        for name, cm in (("sin", self.sin_common), ("cos", self.cos_common)):
            orders = cm.significant(k_sigma)
            if orders:
                shown = ", ".join(f"{k}: {cm.ripple[k - 1]:.3g}" for k in orders)
                parts.append(f"{name} pair ripples at harmonic(s) {shown}")
        if not parts:
            return (f"common mode flat (means sin {self.sin_common.mean:.4g}, "
                    f"cos {self.cos_common.mean:.4g}); no ripple above {k_sigma:g} sigma")
        return "; ".join(parts) + ": a common-mode ripple points at a wiring or supply fault"


def _harmonic_amplitudes(
    angle: FloatArray, values: FloatArray, n_harmonics: int
) -> tuple[float, float, FloatArray, FloatArray, float, FloatArray]:
    """Mean, amplitudes ``|c_k|`` of ``values ~ m + sum a_k cos k angle + b_k sin k angle``.

    Returns the mean and its stderr, the amplitudes and theirs, the residual rms and the
    coefficients ``[m, a_1, b_1, ...]``.
    """
    columns = [np.ones_like(angle)]
    for k in range(1, n_harmonics + 1):
        columns += [np.cos(k * angle), np.sin(k * angle)]
    design = np.stack(columns, axis=1)
    # normal equations: the Fourier columns of an angle covering the turn are well conditioned
    gram_inv = np.linalg.inv(design.T @ design)
    coef = gram_inv @ (design.T @ values)
    resid = values - design @ coef
    dof = max(values.size - design.shape[1], 1)
    s2 = float(resid @ resid) / dof
    cov = s2 * gram_inv
    a, b = coef[1::2], coef[2::2]
    amp = np.hypot(a, b)
    va, vb = np.diag(cov)[1::2], np.diag(cov)[2::2]
    cab = np.array([cov[1 + 2 * i, 2 + 2 * i] for i in range(n_harmonics)])
    safe = np.where(amp > 0, amp, 1.0)
    var_amp = np.where(amp > 0, (a * a * va + b * b * vb + 2 * a * b * cab) / safe**2,
                       0.5 * (va + vb))
    return (float(coef[0]), float(math.sqrt(cov[0, 0])), amp, np.sqrt(var_amp),
            float(math.sqrt(s2)), np.asarray(coef, dtype=np.float64))


def differential(
    sin_p: ArrayLike,
    sin_n: ArrayLike,
    cos_p: ArrayLike,
    cos_n: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    n_harmonics: int = 4,
) -> DifferentialSignals:
    """Differences and common modes of two differential pairs.

    Parameters
    ----------
    sin_p, sin_n, cos_p, cos_n : array_like, shape ``(n,)``
        The four pair members.
    reference : array_like, optional
        Angle (radians) to take the ripple harmonics against; without it the angle of the
        ellipse-corrected differences is used.
    n_harmonics : int
        Ripple harmonics reported.

    Returns
    -------
    DifferentialSignals

    Notes
    -----
    ``Sin = sin_p - sin_n``, ``CM_sin = (sin_p + sin_n) / 2`` (likewise cos).  Each common mode
    is fitted by linear least squares ``CM = m + sum_k (a_k cos k t + b_k sin k t)``; the ripple
    at ``k`` is ``sqrt(a_k^2 + b_k^2)`` with its standard error by the delta method from
    ``s^2 (X^T X)^{-1}``.  A ripple that follows the angle means the pair is not balanced
    (a wiring fault, an unequal load or supply coupling).
    """
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int) or n_harmonics < 1:
        raise InputError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
    arrays = {name: _signal(name, v) for name, v in
              (("sin_p", sin_p), ("sin_n", sin_n), ("cos_p", cos_p), ("cos_n", cos_n))}
    n = _same_length(**arrays)
    if n < 4 * n_harmonics + 8:
        raise InputError(f"n_harmonics={n_harmonics} needs at least {4 * n_harmonics + 8} "
                         f"samples, got {n}")
    s = arrays["sin_p"] - arrays["sin_n"]
    c = arrays["cos_p"] - arrays["cos_n"]
    if reference is not None:
        angle = _signal("reference", reference)
        _same_length(sin=s, reference=angle)
        source = "reference"
    else:
        fit = fit_ellipse(s, c)
        calibration = Calibration.from_fit(fit, n_samples=n)
        angle = calibration.correct(s, c)
        source = "ellipse"
    modes = []
    for p, q in (("sin_p", "sin_n"), ("cos_p", "cos_n")):
        mean, mean_se, amp, amp_se, noise, _ = _harmonic_amplitudes(
            angle, 0.5 * (arrays[p] + arrays[q]), n_harmonics)
        modes.append(CommonMode(mean=mean, mean_stderr=mean_se, ripple=amp,
                                ripple_stderr=amp_se, noise_rms=noise))
    return DifferentialSignals(sin=s, cos=c, sin_common=modes[0], cos_common=modes[1],
                               angle_source=source)


def read_differential(
    path: str | os.PathLike[str],
    *,
    columns: Mapping[str, str | int],
    n_harmonics: int = 4,
    **options: Any,
) -> tuple[Recording, DifferentialSignals]:
    """Read a recording of two differential pairs: the differences and the common modes.

    Parameters
    ----------
    path : path-like
    columns : mapping
        ``{role: column}`` with all of ``sin_p, sin_n, cos_p, cos_n`` and optionally
        ``reference``, ``sensor_angle``, ``time``.
    n_harmonics : int
        Common-mode ripple harmonics.
    **options
        Passed to :func:`quaderr.sensor.recording.read_recording` (units, preset, format...).

    Returns
    -------
    (Recording, DifferentialSignals)
        The recording holds the differences as ``sin`` and ``cos``;
        ``metadata["differential"]`` names the four columns.

    Notes
    -----
    The file is read twice (the p members with the other roles, then the n members), so that
    the reader is reused unchanged; with ``skip_invalid=True`` both reads must skip the same
    rows, else an error says so.
    """
    if not isinstance(columns, Mapping):
        raise TypeError(f"columns must be a mapping {{role: column}}, got {columns!r}")
    missing = [role for role in DIFFERENTIAL_ROLES if role not in columns]
    if missing:
        raise InputError(f"columns must name all of {DIFFERENTIAL_ROLES}, missing {missing}")
    if "sin" in columns or "cos" in columns:
        raise InputError("columns: give either sin/cos or sin_p/sin_n/cos_p/cos_n, not both")
    others = {r: k for r, k in columns.items() if r not in DIFFERENTIAL_ROLES}
    positive = read_recording(path, columns={"sin": columns["sin_p"], "cos": columns["cos_p"],
                                             **others}, **options)
    negative = read_recording(path, columns={"sin": columns["sin_n"], "cos": columns["cos_n"]},
                              **options)
    if positive.n_samples != negative.n_samples:
        raise InputError(
            f"{path}: the p and n columns keep different rows ({positive.n_samples} and "
            f"{negative.n_samples} samples after skipping invalid rows)"
        )
    signals = differential(positive.sin, negative.sin, positive.cos, negative.cos,
                           reference=positive.reference, n_harmonics=n_harmonics)
    recording = dataclasses.replace(
        positive, sin=signals.sin, cos=signals.cos,
        metadata={**positive.metadata,
                  "differential": {r: columns[r] for r in DIFFERENTIAL_ROLES}},
    )
    return recording, signals


# =========================================================================== quantisation
@dataclass(frozen=True)
class Quantisation:
    """The ADC grid of one channel.

    Attributes
    ----------
    coarse : bool
        Few distinct values on a regular grid (a coarse ADC).
    step : float
        Grid step ``Delta`` (recording units); NaN when the values lie on no grid.
    levels_used : int
        Distinct values in the channel.
    levels_spanned : int
        Grid points between its minimum and maximum, ``ptp / Delta + 1``.
    noise_rms : float
        ``Delta / sqrt(12)``: the rms rounding error of a uniform quantiser.
    """

    coarse: bool
    step: float
    levels_used: int
    levels_spanned: int
    noise_rms: float


def detect_quantisation(values: ArrayLike, *, max_levels: int = 4096) -> Quantisation:
    """Detect whether a channel comes from a coarse ADC and find its step.

    Parameters
    ----------
    values : array_like, shape ``(n,)``
    max_levels : int
        A grid spanning at most this many levels is *coarse* (default 4096, 12 bits).

    Notes
    -----
    The step is the mean of the gaps between sorted distinct values that are below 1.5 times
    the smallest; the values lie on the grid when every gap is a whole number of steps to
    5 % of a step and the span is at most 2^24 steps.
    A float recording with continuous values has no grid (``step`` NaN, not coarse).
    """
    x = _signal("values", values)
    if isinstance(max_levels, bool) or not isinstance(max_levels, int) or max_levels < 2:
        raise InputError(f"max_levels must be an integer >= 2, got {max_levels!r}")
    distinct = np.unique(x)
    if distinct.size < 2:
        raise InputError("values are constant; no ADC grid can be found")
    gaps = np.diff(distinct)
    smallest = float(gaps.min())
    step = float(np.mean(gaps[gaps < 1.5 * smallest]))  # the unit gaps, rounding averaged
    multiples = gaps / step
    span = float(distinct[-1] - distinct[0])
    on_grid = bool(span / step <= _MAX_GRID and np.all(
        np.abs(multiples - np.round(multiples)) < _GRID_TOLERANCE))
    if not on_grid:
        return Quantisation(coarse=False, step=math.nan, levels_used=int(distinct.size),
                            levels_spanned=int(distinct.size), noise_rms=0.0)
    spanned = round(span / step) + 1
    return Quantisation(coarse=spanned <= max_levels, step=step,
                        levels_used=int(distinct.size), levels_spanned=int(spanned),
                        noise_rms=step / math.sqrt(12.0))


def angle_quantisation_noise(
    sin_step: float, cos_step: float, sin_amplitude: float, cos_amplitude: float
) -> float:
    """Angle noise (rad rms) of rounding each channel to its ADC step.

    Notes
    -----
    With ``psi = atan2(S, C)``, ``d psi = (C dS - S dC) / (S^2 + C^2)``; for independent
    rounding errors of variance ``Delta^2 / 12`` per channel and ``psi`` uniform over the turn
    the angle variance is ``(Delta_s^2 / B1^2 + Delta_c^2 / A1^2) / 24``.
    """
    for name, v in (("sin_step", sin_step), ("cos_step", cos_step)):
        if not (math.isfinite(v) and v >= 0):
            raise InputError(f"{name} must be a finite number >= 0, got {v!r}")
    for name, v in (("sin_amplitude", sin_amplitude), ("cos_amplitude", cos_amplitude)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be a positive finite number, got {v!r}")
    return math.sqrt((sin_step**2 / sin_amplitude**2 + cos_step**2 / cos_amplitude**2) / 24.0)
