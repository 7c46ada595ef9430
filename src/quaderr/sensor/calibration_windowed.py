"""Time-varying calibration of drifting parameters: one signal model per window, interpolated.

A :class:`WindowedCalibration` holds the centres of the windows (in samples or seconds) and
one fitted signal model per window (a :class:`~quaderr.Distortion` and the output frame's
zero).  At a position ``t`` between two centres the signal model is the linear interpolation
of the two windows' models, written in the output frame as a Laurent series in the output
angle ``psi``::

    z_t(psi) = Cos + i Sin = sum_k g_k(t) e^{i k psi},
    g_k(t) = (1 - w) g_k(t_j) + w g_k(t_{j+1}),   w = (t - t_j) / (t_{j+1} - t_j);

beyond the first and the last centre the end segment's line continues for half its spacing
(``-1/2 <= w <= 3/2``: about the recording's ends, a last window may hold up to 1.5 W
periods) and is held constant from there
on.  The correction of a sample inverts ``z_t`` exactly: Heydemann's
ellipse inversion with the interpolated fundamental, then (harmonic model) Newton's method on
the remaining harmonics.  :class:`WindowStream` applies it chunk by chunk, carrying the sample
count.  Pure computation.
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.model.distortion import Distortion
from quaderr.sensor import calibration_schema as schema
from quaderr.sensor.drift_fit import segments
from quaderr.sensor.inverse_table import build_frame, check_monotone

__all__ = ["WindowStream", "WindowedCalibration"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
Axis = Literal["sample", "time"]
TWO_PI = 2.0 * math.pi

#: Newton iterations of the harmonic inversion stop when every step is below this (rad).
_NEWTON_TOLERANCE = 1e-14
_NEWTON_MAX = 30
#: Samples per block of the kernel (the interpolated coefficients are ``(block, 2K+1)``).
_BLOCK = 1 << 13

INTERPOLATION = (
    "linear in the position between neighbouring centres, of the signal model "
    "Cos + i Sin = sum_k g_k e^{i k psi} in the output frame (its Laurent coefficients g_k)"
)
EXTRAPOLATION = (
    "linear along the end segment for half its spacing beyond the first and the last centre "
    "(-1/2 <= w <= 3/2: about the recording's ends), constant beyond that"
)
#: Limits of the interpolation weight ``w`` on the end segments (see :data:`EXTRAPOLATION`).
_REACH = 0.5


def output_laurent(d: Distortion, direction: int, offset: float, order: int) -> ComplexArray:
    """Laurent coefficients ``g_{-K..K}`` of the model in the output angle, winding +1.

    ``theta = offset + direction psi``; for ``direction = -1`` the model is conjugated (and so
    is every sample), so that the fundamental is ``g_1`` in both cases.  Exact: a DFT of
    ``4K + 8`` samples of the trigonometric polynomial.
    """
    m = 4 * order + 8
    psi = TWO_PI * np.arange(m) / m
    s, c = d.signals(offset + direction * psi)
    z = c + 1j * s
    if direction == -1:
        z = np.conj(z)
    spectrum = np.fft.fft(z) / m
    return np.concatenate([spectrum[m - order:], spectrum[: order + 1]])


@dataclass(frozen=True, eq=False)
class WindowedCalibration:
    """A correction with the signal model interpolated linearly between window centres.

    Parameters
    ----------
    model : {"ellipse", "harmonic"}
        Model of every window.
    axis : {"sample", "time"}
        Unit of the centres: the sample index (0 at the recording's first sample) or the time
        column (s).
    centres : array_like, shape ``(w,)``
        Window centres, strictly increasing, ``w >= 2``.
    distortions : sequence of Distortion, length ``w``
        Each window's fitted signal model.
    direction : {+1, -1}
        Counting direction of the output frame (the same for every window).
    reference_offsets : array_like, shape ``(w,)``
        Each window's output-frame zero: ``theta = direction * psi + offset``.
    periods_per_window : int
        ``W`` (informational).
    info : mapping
        Facts about the fit (JSON-safe); not used by the correction.

    Notes
    -----
    See the module docstring for the interpolation.  Per sample, with ``g = g(t)`` and
    ``v = z - g_0``, ``u = (conj(g_1) v - g_{-1} conj(v)) / (|g_1|^2 - |g_{-1}|^2)`` and
    ``phi = arg u`` (the ellipse model returns ``phi``); the harmonic model solves
    ``arg M(psi) = phi`` with ``M`` the same map applied to ``z_t(psi) - g_0``, by Newton's
    method from ``psi = phi`` (steps ``wrap(arg M - phi) / Im(M' / M)`` until below 1e-14 rad).
    For constant parameters this is the exact inverse that the lookup table of
    :class:`~quaderr.sensor.calibration.Calibration` tabulates.
    """

    kind: ClassVar[str] = "windowed"

    model: Literal["ellipse", "harmonic"]
    axis: Axis
    centres: FloatArray
    distortions: tuple[Distortion, ...]
    direction: int
    reference_offsets: FloatArray
    periods_per_window: int = 1
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.model not in ("ellipse", "harmonic"):
            raise InputError(f"model must be 'ellipse' or 'harmonic', got {self.model!r}")
        if self.axis not in ("sample", "time"):
            raise InputError(f"axis must be 'sample' or 'time', got {self.axis!r}")
        centres = np.array(self.centres, dtype=np.float64).ravel()
        offsets = np.array(self.reference_offsets, dtype=np.float64).ravel()
        distortions = tuple(self.distortions)
        if centres.size < 2:
            raise InputError(
                f"a windowed calibration needs at least 2 windows, got {centres.size}"
            )
        if not (len(distortions) == centres.size == offsets.size):
            raise InputError(
                f"centres, distortions and reference_offsets must have equal lengths, got "
                f"{centres.size}, {len(distortions)}, {offsets.size}"
            )
        if not (np.all(np.isfinite(centres)) and np.all(np.diff(centres) > 0)):
            raise InputError("window centres must be finite and strictly increasing")
        if not np.all(np.isfinite(offsets)):
            raise InputError("reference_offsets must be finite")
        if isinstance(self.direction, bool) or self.direction not in (1, -1):
            raise InputError(f"direction must be +1 or -1, got {self.direction!r}")
        order = 1
        for index, d in enumerate(distortions):
            if not isinstance(d, Distortion) or d.batch_shape != ():
                raise InputError(f"distortions[{index}] must be a single Distortion")
            order = max(order, d.max_order)
        if self.model == "ellipse" and order > 1:
            raise InputError("the ellipse model takes distortions without input harmonics")
        gamma = np.stack([output_laurent(d, int(self.direction), float(o), order)
                          for d, o in zip(distortions, offsets, strict=True)])
        for index, (d, o) in enumerate(zip(distortions, offsets, strict=True)):
            try:  # every window must be invertible on its own
                check_monotone(build_frame(d, int(self.direction), float(o), 0.0), 64 * order)
            except InputError as exc:
                raise InputError(f"window {index}: {exc}") from None
        centres.flags.writeable = offsets.flags.writeable = False
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "reference_offsets", offsets)
        object.__setattr__(self, "distortions", distortions)
        object.__setattr__(self, "direction", int(self.direction))
        object.__setattr__(self, "_gamma", gamma)
        # per segment j: g(t) = start_j + w slope_j, stored as rows (orders) x segments
        object.__setattr__(self, "_start", np.ascontiguousarray(gamma[:-1].T))
        object.__setattr__(self, "_slope", np.ascontiguousarray((gamma[1:] - gamma[:-1]).T))
        object.__setattr__(self, "_order", order)

    @property
    def harmonics(self) -> int:
        """Highest harmonic order of the windows' model (1 for the ellipse model)."""
        return int(self._order)  # type: ignore[attr-defined]

    @property
    def n_windows(self) -> int:
        """Number of windows ``w``."""
        return int(self.centres.size)

    # ------------------------------------------------------------------ correction
    def laurent_at(self, position: ArrayLike) -> ComplexArray:
        """The interpolated coefficients ``g_{-K..K}(t)``, shape ``(n, 2K + 1)``."""
        return self._rows(position).T

    def _rows(self, position: ArrayLike) -> ComplexArray:
        """:meth:`laurent_at` as contiguous rows, shape ``(2K + 1, n)`` (the kernel's layout)."""
        j, w = segments(position, self.centres, _REACH)
        start: ComplexArray = self._start  # type: ignore[attr-defined]
        slope: ComplexArray = self._slope  # type: ignore[attr-defined]
        return start[:, j] + w * slope[:, j]

    def correct(self, sin: ArrayLike, cos: ArrayLike, position: ArrayLike) -> FloatArray:
        """Corrected angle (rad, ``(-pi, pi]``) of samples taken at ``position``.

        Parameters
        ----------
        sin, cos : array_like, shape ``(n,)``
        position : array_like, shape ``(n,)``
            Where each sample was taken, on the calibration's :attr:`axis`: the sample index
            (0 at the recording's first sample) or the time (s).
        """
        s = np.asarray(sin, dtype=np.float64)
        c = np.asarray(cos, dtype=np.float64)
        t = np.asarray(position, dtype=np.float64)
        if not (s.ndim == 1 and s.shape == c.shape == t.shape):
            raise InputError(f"sin, cos and position must be 1-D of equal length, got "
                             f"{s.shape}, {c.shape}, {t.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError("position must be finite")
        out = np.empty(s.shape)
        unconverged = 0
        for start in range(0, s.size, _BLOCK):
            stop = min(start + _BLOCK, s.size)
            z = c[start:stop] + 1j * s[start:stop]
            if self.direction == -1:
                z = np.conj(z)
            out[start:stop], missed = _invert(self._rows(t[start:stop]), z, self.harmonics)
            unconverged += missed
        if unconverged:
            warnings.warn(
                f"the windowed correction did not converge to {_NEWTON_TOLERANCE:g} rad for "
                f"{unconverged} samples in {_NEWTON_MAX} Newton steps (harmonics too large "
                "between windows?)", QuaderrWarning, stacklevel=2)
        return out

    def stream(self) -> WindowStream:
        """A :class:`WindowStream` over consecutive chunks of one recording."""
        return WindowStream(self)

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (format ``quaderr-calibration``, kind ``"windowed"``)."""
        return {
            **schema.header(self.kind),
            "model": self.model,
            "harmonics": self.harmonics,
            "direction": self.direction,
            "axis": self.axis,
            "axis_unit": "s" if self.axis == "time" else "sample index (0 at the first sample)",
            "periods_per_window": int(self.periods_per_window),
            "angle_unit": "rad",
            "output": "psi with z_t(psi) = the sample, wrapped to (-pi, pi]; theta = direction "
            "* psi + reference_offset(t)",
            "interpolation": INTERPOLATION,
            "extrapolation": EXTRAPOLATION,
            "centres": self.centres.tolist(),
            "windows": [
                {"reference_offset": float(o), "distortion": d.describe()}
                for d, o in zip(self.distortions, self.reference_offsets, strict=True)
            ],
            "info": schema.json_safe(self.info),
        }

    def to_json(self) -> str:
        """The calibration as JSON text."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> WindowedCalibration:
        """Build from :meth:`to_dict`'s dictionary (InputError naming a bad field)."""
        record = schema.upgrade(data)
        if record["kind"] != cls.kind:
            raise InputError(f"calibration is of kind {record['kind']!r}, not 'windowed'")
        known = {"format", "version", "kind", "quaderr_version", "model", "harmonics",
                 "direction", "axis", "axis_unit", "periods_per_window", "angle_unit", "output",
                 "interpolation", "extrapolation", "centres", "windows", "info"}
        unknown = sorted(set(record) - known)
        if unknown:
            raise InputError(f"windowed calibration has unknown field(s) {unknown}")
        for name in ("model", "direction", "axis", "centres", "windows"):
            if name not in record:
                raise InputError(f"windowed calibration lacks the required field {name!r}")
        windows = record["windows"]
        if not isinstance(windows, Sequence) or isinstance(windows, str):
            raise InputError("windowed calibration 'windows' must be a list of objects")
        distortions, offsets = [], []
        for index, window in enumerate(windows):
            if not isinstance(window, Mapping) or "distortion" not in window:
                raise InputError(
                    f"windowed calibration 'windows[{index}]' must be an object with a "
                    "'distortion'"
                )
            distortions.append(schema.distortion_from_dict(window["distortion"]))
            offsets.append(window.get("reference_offset", 0.0))
        try:
            centres = np.asarray(record["centres"], dtype=np.float64)
            offset_array = np.asarray(offsets, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(
                "windowed calibration 'centres' and 'reference_offset' must be numbers"
            ) from None
        return cls(record["model"], record["axis"], centres, tuple(distortions),
                   record["direction"], offset_array, record.get("periods_per_window", 1),
                   record.get("info", {}) or {})

    def __repr__(self) -> str:
        return (f"WindowedCalibration(model={self.model!r}, harmonics={self.harmonics}, "
                f"windows={self.n_windows}, axis={self.axis!r}, "
                f"direction={self.direction:+d})")


class WindowStream:
    """Corrects consecutive chunks of one recording: ``stream(sin, cos, time=None)``.

    On the ``"sample"`` axis the position is the count of samples seen so far (carried from
    chunk to chunk; :meth:`reset` starts again at 0); on the ``"time"`` axis ``time`` is
    required.
    """

    def __init__(self, calibration: WindowedCalibration) -> None:
        self._calibration = calibration
        self.reset()

    def reset(self) -> None:
        """Start again at the first sample."""
        self.count = 0

    def __call__(
        self, sin: ArrayLike, cos: ArrayLike, time: ArrayLike | None = None
    ) -> FloatArray:
        """Corrected angle of the next chunk."""
        cal = self._calibration
        s = np.asarray(sin, dtype=np.float64)
        if cal.axis == "time":
            if time is None:
                raise InputError(
                    "the calibration's window centres are times (s): the recording needs a "
                    "time column"
                )
            position = np.asarray(time, dtype=np.float64)
        else:
            position = np.arange(self.count, self.count + s.size, dtype=np.float64)
        self.count += s.size
        return cal.correct(s, cos, position)


def _invert(gamma: ComplexArray, z: ComplexArray, order: int) -> tuple[FloatArray, int]:
    """Angle ``psi`` of samples ``z`` under per-sample models ``gamma`` (see the class Notes).

    ``gamma`` has shape ``(2K + 1, n)``: row ``K + k`` holds ``g_k`` of every sample.

    Returns the angles (wrapped to ``(-pi, pi]``) and the number of samples whose last Newton
    step was above the tolerance.
    """
    g0, alpha, beta = gamma[order], gamma[order + 1], gamma[order - 1]
    det = alpha.real**2 + alpha.imag**2 - beta.real**2 - beta.imag**2
    if not np.all(det > 1e-12 * (np.abs(alpha) ** 2)):
        raise InputError(
            "the interpolated fundamental ellipse is degenerate (|g_1| <= |g_-1|): the "
            "signals trace a line segment or wind the wrong way"
        )
    a_conj = np.conj(alpha)

    def mapped(v: ComplexArray) -> ComplexArray:
        return (a_conj * v - beta * np.conj(v)) / det

    phi = np.angle(mapped(z - g0))
    if order == 1:
        return _wrapped(phi), 0
    psi = phi.copy()
    step = np.full(psi.shape, np.inf)
    for _ in range(_NEWTON_MAX):
        u = np.exp(1j * psi)
        h = np.zeros(psi.shape, dtype=np.complex128)
        dh = np.zeros(psi.shape, dtype=np.complex128)
        power = np.ones(psi.shape, dtype=np.complex128)
        for k in range(1, order + 1):
            power = power * u
            back = np.conj(power)  # e^{-i k psi} (|u| = 1)
            up, down = gamma[order + k] * power, gamma[order - k] * back
            h += up + down
            dh += 1j * k * (up - down)
        m, dm = mapped(h), mapped(dh)
        slope = (dm * np.conj(m)).imag / (m.real**2 + m.imag**2)
        miss = np.mod(np.angle(m) - phi + math.pi, TWO_PI) - math.pi
        step = miss / slope
        psi -= step
        if float(np.max(np.abs(step))) < _NEWTON_TOLERANCE:
            break
    return _wrapped(psi), int(np.count_nonzero(np.abs(step) >= _NEWTON_TOLERANCE))


def _wrapped(angle: FloatArray) -> FloatArray:
    """``angle`` wrapped to ``(-pi, pi]``."""
    out = np.mod(angle + math.pi, TWO_PI) - math.pi
    out[out == -math.pi] = math.pi
    return np.asarray(out)
