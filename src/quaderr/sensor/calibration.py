"""Correction of a distorted quadrature sensor: invert a fitted signal model, export it to C.

A :class:`Calibration` turns raw ``(sin, cos)`` samples into a corrected angle.  It is built from
a fitted :class:`~quaderr.Distortion` (:meth:`Calibration.fit` runs the estimators of
:mod:`quaderr.sensor.estimate` on a recording; :meth:`Calibration.from_distortion` takes a known one)
plus the frame of the output angle (counting direction and zero of the reference).

Two models:

``"ellipse"``
    Removes the offsets and maps the fitted fundamental ellipse exactly onto the unit circle
    (Heydemann's ellipse inversion, written as one affine map), then takes ``atan2``.  Exact for
    signals that follow the fundamental model; input harmonics are not corrected.
``"harmonic"``
    The same affine map, then a lookup table that removes what the signal harmonics leave.  The
    table is the exact inverse of the fitted signal model, tabulated on a uniform grid of the
    ellipse-corrected angle and interpolated linearly.  Its own interpolation error is computed
    when it is built (:attr:`Calibration.table_error`) and is kept below a tolerance
    (default ``1e-7`` rad, far below the required ``1e-3`` deg).

Output convention
-----------------
:meth:`Calibration.correct` returns radians wrapped to ``(-pi, pi]``, in the frame of the
reference the calibration was fitted against: ``psi = direction * (theta - reference_offset)``
where ``theta`` is the angle of the signal model (``distortion.signals(theta)`` reproduces the
samples).  Without a reference (an ellipse fit of the signals alone) ``direction = +1`` and
``reference_offset = 0``: the output is the angle ``theta`` of the fitted model itself.

This module imports only numpy and scipy (the pure numerical core).
"""

from __future__ import annotations

import json
import math
import numbers
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.blas import drotm

from quaderr._version import __version__
from quaderr._warnings import QuaderrWarning
from quaderr.model.distortion import SCALAR_FIELDS, Distortion
from quaderr.model.error import angle_error

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.sensor.recording import Recording

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_VERSION",
    "CHUNK",
    "DEFAULT_TABLE_TOLERANCE",
    "MAX_TABLE_TOLERANCE",
    "Calibration",
    "CorrectionAssessment",
    "export_c",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
CalibrationModel = Literal["ellipse", "harmonic"]

TWO_PI = 2.0 * math.pi

#: Samples per chunk in :meth:`Calibration.correct`: 2^14 float64 = 128 KiB per buffer.
CHUNK = 1 << 14

#: ``"format"`` field of a calibration file.
CALIBRATION_FORMAT = "quaderr-calibration"
#: Version written by :meth:`Calibration.to_json`.
CALIBRATION_VERSION = 1

#: Default bound on the lookup table's own interpolation error, radians (5.7e-6 deg).
DEFAULT_TABLE_TOLERANCE = 1e-7
#: The largest table error accepted: 1e-3 deg, in radians.
MAX_TABLE_TOLERANCE = math.radians(1e-3)
#: Table sizes tried (powers of two).
_MIN_TABLE_SIZE = 1 << 8
_MAX_TABLE_SIZE = 1 << 20
#: Above this gain of the correction on angle noise, warn.
_HIGH_GAIN = 4.0


# ============================================================================ the signal model
def _single(d: Distortion, name: str = "distortion") -> Distortion:
    if not isinstance(d, Distortion):
        raise TypeError(f"{name} must be a Distortion, got {type(d).__name__}")
    if d.batch_shape != ():
        raise ValueError(
            f"{name} must be a single distortion, got a batch of shape {d.batch_shape}"
        )
    return d


def _laurent_eval(gamma: ComplexArray, psi: FloatArray) -> tuple[ComplexArray, ComplexArray]:
    """``z(psi) = sum_k gamma_k e^{ik psi}`` and its derivative ``z'(psi)`` (Horner in ``u``)."""
    order = (gamma.size - 1) // 2
    u = np.exp(1j * psi)
    powers = np.arange(-order, order + 1)
    # numpy.polyval wants the highest power first.
    z = np.polyval(gamma[::-1], u) * u ** (-order)
    dz = np.polyval((1j * powers * gamma)[::-1], u) * u ** (-order)
    return z, dz


@dataclass(frozen=True)
class _Frame:
    """The affine map applied before ``atan2`` and the ellipse-corrected model it produces."""

    cos_offset: float
    sin_offset: float
    matrix: tuple[float, float, float, float]  # h11, h21, h12, h22 (BLAS drotm order)
    laurent: ComplexArray  # of the pre-atan2 signal as a function of the output angle psi


def _build_frame(d: Distortion, direction: int, reference_offset: float, rotation: float) -> _Frame:
    """Affine map ``(Cos, Sin) -> (x, y)`` with ``atan2(y, x) = psi`` on the fundamental model.

    Notes
    -----
    With ``z = Cos + i Sin``, ``z0 = gamma_0``, ``alpha = gamma_1``, ``beta = gamma_-1`` and
    ``w = z - z0``, the fundamental ellipse ``w = alpha u + beta conj(u)`` (``u = e^{i theta}``)
    is inverted exactly by::

        u = (conj(alpha) w - beta conj(w)) / (|alpha|^2 - |beta|^2)

    (Heydemann's ellipse correction in complex form).  The output frame is
    ``e^{i psi} = u e^{-i offset}`` for ``direction = +1`` and ``conj(u e^{-i offset})`` for
    ``direction = -1``; a further rotation ``e^{-i rotation}`` aligns the table's seam.  The
    map is real-linear in ``w``; its matrix is read off from the images of ``1`` and ``i``.
    The Laurent coefficients of the mapped model signal (all harmonics included) as a function
    of ``psi`` are computed exactly by a DFT of ``4K + 8`` samples of the trig polynomial.
    """
    gamma = d.laurent_coefficients()
    order = (gamma.size - 1) // 2
    z0, alpha, beta = gamma[order], gamma[order + 1], gamma[order - 1]
    det = abs(alpha) ** 2 - abs(beta) ** 2
    if not abs(det) > 1e-9 * max(abs(alpha), abs(beta)) ** 2:
        raise ValueError(
            "the fundamental ellipse of the distortion is degenerate (|alpha| = |beta|: the "
            f"signals trace a line segment), got |alpha| = {abs(alpha):.6g}, "
            f"|beta| = {abs(beta):.6g}; it cannot be inverted"
        )
    turn = complex(np.exp(-1j * (reference_offset + direction * rotation)))

    def linear(w: ComplexArray) -> ComplexArray:
        u = (np.conj(alpha) * w - beta * np.conj(w)) / det
        v = u * turn
        return v if direction == 1 else np.conj(v)

    one, unit_i = linear(np.array([1.0 + 0j, 1j]))
    matrix = (float(one.real), float(one.imag), float(unit_i.real), float(unit_i.imag))
    # Exact Laurent coefficients of L(z(theta(psi)) - z0), theta = offset + direction * psi.
    m = 4 * order + 8
    psi = TWO_PI * np.arange(m) / m
    theta = reference_offset + direction * psi
    sin_s, cos_s = d.signals(theta)
    mapped = linear((cos_s - z0.real) + 1j * (sin_s - z0.imag))
    spectrum = np.fft.fft(mapped) / m
    laurent = np.concatenate([spectrum[m - order :], spectrum[: order + 1]])
    return _Frame(float(z0.real), float(z0.imag), matrix, laurent)


def _phase_error(psi: FloatArray, model: Distortion) -> FloatArray:
    """``phi(psi) - psi``: the angle error of the ellipse-corrected model (core definition)."""
    return angle_error(psi, model)


def _invert(
    targets: FloatArray, model: Distortion, gamma: ComplexArray, max_iter: int = 40
) -> FloatArray:
    """Solve ``psi + eps(psi) = target (mod 2 pi)`` by Newton's method (all targets at once).

    Notes
    -----
    ``phi(psi) = arg z(psi)`` with ``d phi / d psi = Im(z' / z)``; ``eps`` is the exact error
    of the ellipse-corrected model from :func:`quaderr.angle_error`.  The start
    ``psi_0 = t - eps(t)`` is already first-order accurate.
    """
    psi = targets - _phase_error(targets, model)
    for _ in range(max_iter):
        residual = (psi + _phase_error(psi, model) - targets + math.pi) % TWO_PI - math.pi
        z, dz = _laurent_eval(gamma, psi)
        slope = (dz / z).imag
        step = residual / slope
        psi = psi - step
        if float(np.max(np.abs(step))) < 1e-15:
            break
    residual = (psi + _phase_error(psi, model) - targets + math.pi) % TWO_PI - math.pi
    worst = float(np.max(np.abs(residual)))
    if worst > 1e-12:
        raise ValueError(
            f"the inversion of the fitted signal model did not converge (residual {worst:.3g} "
            "rad); the model is too strongly distorted to correct"
        )
    return psi


@dataclass(frozen=True)
class _Table:
    size: int
    slope: FloatArray  # G_j, (size + 1,)
    intercept: FloatArray  # H_j, (size + 1,)
    error: float
    max_gain: float  # max G_j = d psi / d phi: the correction's gain on angle noise


def _table_lookup(phi: FloatArray, table: _Table) -> FloatArray:
    """Reference (unchunked) evaluation of the table, the same operations as ``correct``."""
    scale = table.size / TWO_PI
    shift = table.size / 2.0
    f = phi * scale
    f = f + shift
    index = np.clip(f.astype(np.intp), 0, table.size)
    out = phi * table.slope[index]
    return out + table.intercept[index]


def _build_table(frame: _Frame, size: int) -> _Table:
    """Tabulate ``psi(phi)`` on ``phi_j = -pi + j h``, ``h = 2 pi / size``, as ``G_j, H_j``.

    Notes
    -----
    With ``T_j = psi(phi_j) - phi_j`` and ``D_j = T_{j+1} - T_j``, linear interpolation in cell
    ``j`` is ``psi = phi + T_j + D_j (phi + pi - j h) / h = G_j phi + H_j`` with
    ``G_j = 1 + D_j / h`` and ``H_j = T_j + D_j (size/2 - j)``; the runtime cost is two table
    reads, one multiply and one add.  The seam ``phi = +-pi`` maps onto ``psi = +-pi``
    (``T_0 = T_size = 0``), so the output needs no wrap; the end cells are nudged by a few ulps
    so that the output stays in ``(-pi, pi]``.
    """
    model = Distortion.from_laurent(frame.laurent)
    h = TWO_PI / size
    nodes: FloatArray = -math.pi + h * np.arange(size + 1, dtype=np.float64)
    psi = _invert(nodes, model, frame.laurent)
    t = (psi - nodes + math.pi) % TWO_PI - math.pi
    if abs(t[0]) > 1e-12 or abs(t[-1]) > 1e-12:  # pragma: no cover - guaranteed by the rotation
        raise RuntimeError(f"table seam misaligned: T_0 = {t[0]!r}, T_N = {t[-1]!r}")
    t[0] = t[-1] = 0.0
    diff = np.diff(t)
    slope = np.empty(size + 1)
    intercept = np.empty(size + 1)
    slope[:size] = 1.0 + diff / h
    intercept[:size] = t[:size] + diff * (size / 2.0 - np.arange(size))
    slope[size] = slope[size - 1]
    intercept[size] = intercept[size - 1]
    max_gain = float(np.max(slope[:size]))
    table = _Table(size, slope, intercept, 0.0, max_gain)
    _nudge_seam(table)
    # The table's own error: compared with the exact inverse at 3 points inside every cell,
    # and bounded by h^2/8 max|T''| (second differences), whichever is larger.
    inner = (-math.pi + h * (np.arange(size)[:, None] + np.array([0.25, 0.5, 0.75]))).ravel()
    exact = _invert(inner, model, frame.laurent)
    sampled = float(
        np.max(np.abs((_table_lookup(inner, table) - exact + math.pi) % TWO_PI - math.pi))
    )
    periodic = np.concatenate([t[-2:-1], t])
    bound = float(np.max(np.abs(np.diff(periodic, 2)))) / 8.0
    return _Table(size, slope, intercept, max(sampled, bound) + 1e-15, max_gain)


def _nudge_seam(table: _Table) -> None:
    """Move the end cells by a few ulps of pi so that the output stays inside ``(-pi, pi]``.

    ``phi = -pi`` (from ``atan2(-0.0, x < 0)``) must give ``> -pi`` and ``phi = pi`` at most
    ``pi``; the shift is a few 1e-16 rad and is included in the stated table error.
    """
    low = np.array([-math.pi, np.nextafter(-math.pi, 0.0)])
    high = np.array([math.pi, np.nextafter(math.pi, 0.0)])
    step = float(np.spacing(math.pi)) / 2.0
    start_low = float(table.intercept[0])
    start_high = float(table.intercept[table.size])
    for k in range(64):
        if np.all(_table_lookup(low, table) > -math.pi):
            break
        table.intercept[0] = start_low + (k + 1) * step
    for k in range(64):
        if np.all(_table_lookup(high, table) <= math.pi):
            break
        table.intercept[table.size - 1] = table.intercept[table.size] = start_high - (k + 1) * step
    if not (
        np.all(_table_lookup(low, table) > -math.pi)
        and np.all(_table_lookup(high, table) <= math.pi)
    ):  # pragma: no cover - a few ulps always suffice
        raise RuntimeError("could not keep the table output inside (-pi, pi]")


def _check_monotone(frame: _Frame, samples: int) -> float:
    """Slope ``d phi / d psi`` of the ellipse-corrected angle: must stay positive, wind once."""
    psi = -math.pi + TWO_PI * np.arange(samples) / samples
    z, dz = _laurent_eval(frame.laurent, psi)
    if float(np.min(np.abs(z))) <= 1e-12 * float(np.max(np.abs(z))):
        raise ValueError(
            "the fitted signal model passes through the origin; its angle cannot be inverted"
        )
    slope = (dz / z).imag
    winding = float(np.mean(slope))
    worst = float(np.min(slope))
    if worst <= 0.0 or abs(winding - 1.0) > 1e-3:
        where = float(psi[int(np.argmin(slope))])
        raise ValueError(
            "the fitted signal model is not invertible: after the ellipse correction its angle "
            f"is not monotone in the true angle (slope {worst:.3g} at {math.degrees(where):.1f}"
            f" deg, winding {winding:.3f}); the harmonics are too large for a unique correction"
        )
    return worst


# ============================================================================ assessment
@dataclass(frozen=True)
class CorrectionAssessment:
    """Angle error against a reference before and after correction (radians).

    Attributes
    ----------
    n_samples : int
        Number of samples compared.
    mean_before, mean_after : float
        Circular mean of the wrapped error.
    rms_before, rms_after : float
        Rms of the wrapped error about its circular mean.
    peak_to_peak_before, peak_to_peak_after : float
        Peak-to-peak of the wrapped error about its circular mean.
    improvement : float
        ``rms_before / rms_after``.

    Notes
    -----
    ``before = wrap(direction (atan2(Sin, Cos) - reference_offset) - reference)`` is the raw
    atan2 angle in the calibration's output frame; ``after = wrap(correct(Sin, Cos) - reference)``.
    The mean is removed because a constant is indistinguishable from the reference's zero.
    """

    n_samples: int
    mean_before: float
    mean_after: float
    rms_before: float
    rms_after: float
    peak_to_peak_before: float
    peak_to_peak_after: float
    improvement: float


class _Spread:
    """Circular mean of a wrapped error, and its rms and peak-to-peak about it, over chunks.

    Notes
    -----
    One pass accumulates ``sum exp(i e)`` and, for ``c = wrap(e - m0)`` about a provisional
    centre ``m0`` (the first chunk's circular mean, or ``centre``), ``sum c``, ``sum c^2``,
    ``min c`` and ``max c``.  With the final mean ``m`` and ``s = wrap(m - m0)``,
    ``wrap(e - m) = c - s`` for every sample when ``min c - s >= -pi`` and
    ``max c - s < pi``; then ``mean((c - s)^2) = mean(c^2) - 2 s mean(c) + s^2`` and the
    peak-to-peak is ``max c - min c``.  Otherwise :meth:`result` returns None and a second pass
    about ``m`` (``s = 0``) is exact.  A single chunk gives ``s = 0`` at once.
    """

    def __init__(self, centre: float | None = None) -> None:
        self.centre = centre
        self.total = 0j
        self.n = 0
        self.s1 = 0.0
        self.s2 = 0.0
        self.low = math.inf
        self.high = -math.inf

    def add(self, error: FloatArray) -> None:
        if error.size == 0:
            return
        z = np.exp(1j * error)
        if self.centre is None:
            self.centre = float(np.angle(np.mean(z)))
        self.total += complex(np.sum(z))
        centred = (error - self.centre + math.pi) % TWO_PI - math.pi
        self.s1 += float(np.sum(centred))
        self.s2 += float(np.dot(centred, centred))
        self.low = min(self.low, float(np.min(centred)))
        self.high = max(self.high, float(np.max(centred)))
        self.n += error.size

    def mean(self) -> float:
        return float(np.angle(self.total / self.n))

    def result(self) -> tuple[float, float, float] | None:
        """``(mean, rms, peak_to_peak)``, or None when a second pass about the mean is needed."""
        mean = self.mean()
        shift = (mean - (self.centre or 0.0) + math.pi) % TWO_PI - math.pi
        if not (self.low - shift >= -math.pi and self.high - shift < math.pi):
            return None
        square = self.s2 / self.n - 2.0 * shift * self.s1 / self.n + shift * shift
        return mean, math.sqrt(max(square, 0.0)), self.high - self.low


ChunkSource = Callable[[], Iterable[Any]]


def _triple(item: Any, index: int) -> tuple[Any, Any, Any]:
    """``(sin, cos, reference or None)`` of one chunk: a Recording or a tuple of 2 or 3 arrays."""
    if hasattr(item, "sin") and hasattr(item, "cos"):
        return item.sin, item.cos, getattr(item, "reference", None)
    if isinstance(item, tuple | list) and len(item) in (2, 3):
        return item[0], item[1], item[2] if len(item) == 3 else None
    raise TypeError(
        f"chunk {index} must be a quaderr.sensor.recording.Recording or a tuple (sin, cos[, reference]), got "
        f"{type(item).__name__}"
    )


def _check_source(make_chunks: Any) -> None:
    if not callable(make_chunks):
        raise TypeError(
            "make_chunks must be a callable returning a fresh iterable of chunks, got "
            f"{type(make_chunks).__name__}"
        )


class _Counted:
    """Passes over a chunk source as triples, counting the samples of the last pass."""

    def __init__(self, make_chunks: ChunkSource, need_reference: bool) -> None:
        self._make = make_chunks
        self._need_reference = need_reference
        self.n = 0

    def triples(self) -> Iterator[tuple[Any, Any, Any]]:
        self.n = 0
        for index, item in enumerate(self._make()):
            s, c, r = _triple(item, index)
            if self._need_reference and r is None:
                raise ValueError(f"chunk {index} has no reference angle, the first one had")
            self.n += int(np.size(s))
            yield s, c, r

    def pairs(self) -> Iterator[tuple[Any, Any]]:
        for s, c, _ in self.triples():
            yield s, c


# ============================================================================ calibration
def _check_direction(direction: Any) -> int:
    if isinstance(direction, bool | np.bool_) or direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    return int(direction)


def _check_finite(name: str, value: Any) -> float:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")
    return number


def _check_tolerance(tolerance: Any) -> float:
    value = _check_finite("table_tolerance", tolerance)
    if not 0.0 < value <= MAX_TABLE_TOLERANCE:
        raise ValueError(
            f"table_tolerance must be in (0, {MAX_TABLE_TOLERANCE:.4g}] rad (1e-3 deg), "
            f"got {value!r}"
        )
    return value


def _check_table_size(size: Any) -> int | None:
    if size is None:
        return None
    if isinstance(size, bool | np.bool_) or not isinstance(size, numbers.Integral):
        raise TypeError(f"table_size must be an integer or None, got {size!r}")
    size = int(size)
    if size < 16 or size > _MAX_TABLE_SIZE or size % 2:
        raise ValueError(
            f"table_size must be an even integer in [16, {_MAX_TABLE_SIZE}], got {size}"
        )
    return size


@dataclass(frozen=True, eq=False)
class Calibration:
    """A correction ``(sin, cos) -> angle`` built from a fitted signal model.

    Build one with :meth:`fit` (from a recording), :meth:`fit_chunks` (from a recording too large
    for memory, in chunks) or :meth:`from_distortion`; apply it with :meth:`correct`; check it
    with :meth:`assess` or :meth:`assess_chunks`; store it with :meth:`to_json` /
    :meth:`from_json`; export it to C with :func:`export_c`.

    Parameters
    ----------
    model : {"ellipse", "harmonic"}
        ``"ellipse"``: exact inversion of the fundamental ellipse (offsets, amplitudes, phases,
        common terms), then atan2.  ``"harmonic"``: the same, then a lookup table that inverts
        the input harmonics of ``distortion`` exactly (to :attr:`table_error`).
    distortion : Distortion
        The fitted signal model: ``distortion.signals(theta)`` reproduces the samples.
    direction : {+1, -1}
        Counting direction of the output frame: ``theta = direction * reference + offset``.
    reference_offset : float
        ``offset`` above, radians.
    table_tolerance : float
        Bound on the lookup table's own error, radians (harmonic model); at most 1e-3 deg.
    table_size : int or None
        Number of table cells; ``None`` chooses the smallest power of two that meets
        ``table_tolerance``.
    info : mapping
        Facts about the fit (estimator, noise, chosen K, standard errors, source); JSON-safe
        values only.  Not used by the correction.

    Attributes
    ----------
    table_error : float
        The lookup table's own interpolation error, radians (0 for the ellipse model): the
        larger of the maximum deviation from the exact inverse at three points in every cell and
        the bound ``h^2/8 max|T''|``.
    noise_gain : float
        Maximum of ``d psi / d phi`` (1 for the ellipse model): the worst-case gain of the
        table on angle noise of the ellipse-corrected angle.

    Notes
    -----
    Per sample, the ellipse model computes ``x = h11 (Cos - A0) + h12 (Sin - B0)``,
    ``y = h21 (Cos - A0) + h22 (Sin - B0)`` and ``psi = atan2(y, x)``; the harmonic model
    then computes ``j = floor((psi + pi) N / 2 pi)`` and returns ``G_j psi + H_j``.
    """

    model: CalibrationModel
    distortion: Distortion
    direction: int = 1
    reference_offset: float = 0.0
    table_tolerance: float = DEFAULT_TABLE_TOLERANCE
    table_size: int | None = None
    info: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.model not in ("ellipse", "harmonic"):
            raise ValueError(f"model must be 'ellipse' or 'harmonic', got {self.model!r}")
        d = _single(self.distortion)
        direction = _check_direction(self.direction)
        offset = _check_finite("reference_offset", self.reference_offset)
        tolerance = _check_tolerance(self.table_tolerance)
        size = _check_table_size(self.table_size)
        if self.model == "ellipse" and d.max_order > 1:
            raise ValueError(
                "model='ellipse' inverts the fundamental ellipse only, but the distortion has "
                f"input harmonics of orders {sorted({*d.cos_harmonics, *d.sin_harmonics})}; "
                "use model='harmonic'"
            )
        object.__setattr__(self, "direction", direction)
        object.__setattr__(self, "reference_offset", offset)
        object.__setattr__(self, "table_tolerance", tolerance)
        object.__setattr__(self, "info", dict(self.info))
        if self.model == "ellipse":
            frame = _build_frame(d, direction, offset, 0.0)
            table: _Table | None = None
            object.__setattr__(self, "table_size", None)
        else:
            frame0 = _build_frame(d, direction, offset, 0.0)
            # Rotate the atan2 frame so that its seam phi = +-pi maps onto psi = +-pi.
            seam = float(
                _phase_error(np.array([math.pi]), Distortion.from_laurent(frame0.laurent))[0]
            )
            frame = _build_frame(d, direction, offset, seam)
            min_slope = _check_monotone(frame, 1 << 14)  # d phi / d psi
            table = self._make_table(frame, size, tolerance)
            object.__setattr__(self, "table_size", table.size)
            gain = max(table.max_gain, 1.0 / min_slope)
            if gain > _HIGH_GAIN:
                warnings.warn(
                    "the harmonic correction is steep: it amplifies angle noise up to "
                    f"{gain:.1f}-fold where the model's angle "
                    "changes slowly",
                    QuaderrWarning,
                    stacklevel=3,
                )
        if table is not None:
            table.slope.setflags(write=False)
            table.intercept.setflags(write=False)
        object.__setattr__(self, "_frame", frame)
        object.__setattr__(self, "_table", table)
        # BLAS drotm with flag -1 applies the full matrix [[h11, h12], [h21, h22]].
        object.__setattr__(self, "_drotm", np.array([-1.0, *frame.matrix]))

    @staticmethod
    def _make_table(frame: _Frame, size: int | None, tolerance: float) -> _Table:
        if size is not None:
            table = _build_table(frame, size)
            if table.error > tolerance:
                raise ValueError(
                    f"table_size={size} gives a table error of {table.error:.3g} rad, above "
                    f"table_tolerance={tolerance:.3g} rad; use a larger table_size or None"
                )
            return table
        # Estimate the size from the curvature of a first table, then verify (and grow).
        probe = _build_table(frame, 1 << 10)
        curvature = (probe.error - 1e-15) / (TWO_PI / (1 << 10)) ** 2 * 8.0  # max |T''|
        needed = TWO_PI * math.sqrt(max(curvature, 1e-300) / (8.0 * tolerance))
        size = _MIN_TABLE_SIZE
        while size < needed * 1.1 and size < _MAX_TABLE_SIZE:
            size *= 2
        table = probe if size == 1 << 10 else _build_table(frame, size)
        while table.error > tolerance and size < _MAX_TABLE_SIZE:
            size *= 2
            table = _build_table(frame, size)
        if table.error > tolerance:
            raise ValueError(
                f"no table of up to {_MAX_TABLE_SIZE} cells reaches table_tolerance="
                f"{tolerance:.3g} rad (best {table.error:.3g} rad); the model is too strongly "
                "distorted"
            )
        return table

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_distortion(
        cls,
        distortion: Distortion,
        *,
        model: CalibrationModel | None = None,
        direction: int = 1,
        reference_offset: float = 0.0,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
        info: Mapping[str, Any] | None = None,
    ) -> Calibration:
        """Calibration that inverts a known distortion.

        Parameters
        ----------
        distortion : Distortion
            The signal model, ``distortion.signals(theta)``.
        model : {"ellipse", "harmonic"} or None
            ``None``: ``"harmonic"`` if the distortion has input harmonics, else ``"ellipse"``.
        direction, reference_offset : int, float
            Output frame ``psi = direction * (theta - reference_offset)``.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.
        info : mapping, optional
            Facts to carry along (JSON-safe).
        """
        d = _single(distortion)
        if model is None:
            model = "harmonic" if d.max_order > 1 else "ellipse"
        return cls(
            model=model,
            distortion=d,
            direction=direction,
            reference_offset=reference_offset,
            table_tolerance=table_tolerance,
            table_size=table_size,
            info=dict(info or {}),
        )

    @classmethod
    def fit(
        cls,
        recording: Recording,
        model: Literal["auto", "ellipse", "harmonic"] = "auto",
        harmonics: int | Literal["auto"] = "auto",
        *,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
    ) -> Calibration:
        """Fit a calibration to a recording.

        Parameters
        ----------
        recording : quaderr.sensor.recording.Recording
            Samples ``sin``, ``cos`` and optionally a ``reference`` angle (radians).
        model : {"auto", "ellipse", "harmonic"}
            ``"auto"`` picks the model the recording supports best: ``"harmonic"`` with an
            automatic number of harmonics when it has a reference angle, ``"ellipse"`` when it
            has none (the reason is stored in ``info["model_reason"]``).  ``"harmonic"`` needs a
            reference angle.
        harmonics : int or "auto"
            Highest harmonic order K of the harmonic model (``"auto"``: chosen by
            :func:`quaderr.sensor.estimate.fit_harmonic`).  The ellipse model takes ``"auto"`` or 1.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.

        Returns
        -------
        Calibration

        Notes
        -----
        Harmonic: :func:`quaderr.sensor.estimate.fit_harmonic` gives the distortion, the direction and
        the reference offset (``theta = direction * reference + offset``).  Ellipse:
        :func:`quaderr.sensor.estimate.fit_ellipse` gives the distortion from the signals alone; with a
        reference the output frame is then aligned to it: the direction is the sign ``s`` that
        maximises ``|mean exp(i (phi - s ref))|`` and the offset is that mean's argument, where
        ``phi`` is the ellipse-corrected angle.  This runs the same code as :meth:`fit_chunks`
        with the recording as a single chunk (the chunked estimators
        :func:`quaderr.sensor.estimate.fit_harmonic_chunks` and
        :func:`quaderr.sensor.estimate.fit_ellipse_chunks`, equal to the array ones to rounding).
        """
        for name in ("sin", "cos"):
            if not hasattr(recording, name):
                raise TypeError(
                    f"recording must be a quaderr.sensor.recording.Recording, got {type(recording).__name__}"
                )
        return cls._fit(
            lambda: [recording],
            getattr(recording, "reference", None) is not None,
            model,
            harmonics,
            table_tolerance,
            table_size,
            str(getattr(recording, "source", "<memory>")),
        )

    @classmethod
    def fit_chunks(
        cls,
        make_chunks: ChunkSource,
        model: Literal["auto", "ellipse", "harmonic"] = "auto",
        harmonics: int | Literal["auto"] = "auto",
        *,
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
        source: str = "<chunks>",
    ) -> Calibration:
        """:meth:`fit` over a recording held in chunks, in bounded memory.

        Parameters
        ----------
        make_chunks : callable
            Returns a fresh iterable of the recording's chunks on every call, e.g.
            ``lambda: quaderr.sensor.recording.iter_recording(path)``.  A chunk is a
            :class:`~quaderr.sensor.recording.Recording` or a tuple ``(sin, cos)`` / ``(sin, cos,
            reference)``; the first chunk decides whether there is a reference angle.
            Passes: one to look at the first chunk, one for the harmonic model (at least three
            for the ellipse model, plus one to align it to a reference).
        model, harmonics, table_tolerance, table_size
            As for :meth:`fit`.
        source : str
            Stored as ``info["source"]``.

        Returns
        -------
        Calibration
            The same calibration as :meth:`fit` on the concatenated chunks, to rounding:
            both run :func:`quaderr.sensor.estimate.fit_harmonic_chunks` or
            :func:`quaderr.sensor.estimate.fit_ellipse_chunks` and the same alignment.
        """
        _check_source(make_chunks)
        first = next(iter(make_chunks()), None)
        if first is None:
            raise ValueError("make_chunks returned no chunks: the recording is empty")
        has_reference = _triple(first, 0)[2] is not None
        return cls._fit(
            make_chunks, has_reference, model, harmonics, table_tolerance, table_size, source
        )

    @classmethod
    def _fit(
        cls,
        make_chunks: ChunkSource,
        has_reference: bool,
        model: Literal["auto", "ellipse", "harmonic"],
        harmonics: int | Literal["auto"],
        table_tolerance: float,
        table_size: int | None,
        source: str,
    ) -> Calibration:
        from quaderr.sensor import estimate  # local import: estimate imports nothing from here

        if model not in ("auto", "ellipse", "harmonic"):
            raise ValueError(f"model must be 'auto', 'ellipse' or 'harmonic', got {model!r}")
        if not (
            harmonics == "auto"
            or (isinstance(harmonics, numbers.Integral) and not isinstance(harmonics, bool))
        ):
            raise TypeError(f"harmonics must be an integer or 'auto', got {harmonics!r}")
        if model == "auto":
            chosen: CalibrationModel = "harmonic" if has_reference else "ellipse"
            reason = (
                "chosen automatically: the recording has a reference angle"
                + ("; K chosen automatically" if harmonics == "auto" else f"; K = {harmonics}")
                if has_reference
                else "chosen automatically: the recording has no reference angle (signals only)"
            )
        else:
            chosen = model
            reason = "requested" + (
                "; K chosen automatically"
                if model == "harmonic" and harmonics == "auto"
                else ""
            )
        if chosen == "harmonic" and not has_reference:
            raise ValueError(
                "model='harmonic' needs a reference angle, but the recording "
                f"{source!r} has none; use model='ellipse'"
            )
        if chosen == "ellipse" and harmonics not in ("auto", 1):
            raise ValueError(
                f"model='ellipse' has no harmonics to choose, got harmonics={harmonics!r}"
            )
        counted = _Counted(make_chunks, need_reference=chosen == "harmonic")
        fitted: estimate.HarmonicFit | estimate.EllipseFit
        if chosen == "harmonic":
            fitted = estimate.fit_harmonic_chunks(counted.triples(), harmonics=harmonics)
        else:
            fitted = estimate.fit_ellipse_chunks(counted.pairs)
        calibration = cls.from_fit(
            fitted,
            n_samples=counted.n,
            reason=reason,
            source=source,
            table_tolerance=table_tolerance,
            table_size=table_size,
        )
        if chosen == "ellipse" and has_reference:
            calibration = calibration._aligned_to_chunks(make_chunks)
        return calibration

    @classmethod
    def from_fit(
        cls,
        fitted: Any,
        *,
        n_samples: int,
        reason: str = "built from a given fit",
        source: str = "<memory>",
        table_tolerance: float = DEFAULT_TABLE_TOLERANCE,
        table_size: int | None = None,
    ) -> Calibration:
        """Calibration from a fit already made (no second fit of the same data).

        Parameters
        ----------
        fitted : quaderr.HarmonicFit or quaderr.EllipseFit
            A harmonic fit gives the harmonic model in the reference's frame
            (``theta = direction * reference + offset``); an ellipse fit gives the ellipse model
            in its own frame (use :meth:`fit` to align it to a reference).
        n_samples : int
            Samples the fit used (stored in ``info``).
        reason, source : str
            Stored as ``info["model_reason"]`` and ``info["source"]``.
        table_tolerance, table_size : float, int or None
            See :class:`Calibration`.
        """
        from quaderr.sensor import estimate  # local import: estimate imports nothing from here

        if isinstance(fitted, estimate.HarmonicFit):
            model: CalibrationModel = "harmonic"
            direction, offset = int(fitted.direction), float(fitted.reference_offset)
            fit_info: dict[str, Any] = dict(
                estimator="fit_harmonic",
                harmonics=int(fitted.harmonics),
                criterion=_json_safe(getattr(fitted, "criterion", None)),
            )
        elif isinstance(fitted, estimate.EllipseFit):
            model, direction, offset = "ellipse", 1, 0.0
            fit_info = dict(estimator="fit_ellipse", harmonics=1)
        else:
            raise TypeError(
                f"fitted must be a HarmonicFit or an EllipseFit, got {type(fitted).__name__}"
            )
        info: dict[str, Any] = {
            "model_reason": reason,
            "source": source,
            "n_samples": int(n_samples),
            **fit_info,
            "noise_rms": float(fitted.noise_rms),
            "fit_warnings": [str(w) for w in (getattr(fitted, "warnings", ()) or ())],
            "stderr": _named(fitted.parameter_names, fitted.stderr),
        }
        return cls(
            model=model,
            distortion=fitted.distortion,
            direction=direction,
            reference_offset=offset,
            table_tolerance=table_tolerance,
            table_size=table_size,
            info=info,
        )

    def _aligned_to(self, sin: ArrayLike, cos: ArrayLike, reference: ArrayLike) -> Calibration:
        """Same correction with the output frame aligned to a reference (ellipse fits)."""
        return self._aligned_to_chunks(lambda: [(sin, cos, reference)])

    def _aligned_to_chunks(self, make_chunks: ChunkSource) -> Calibration:
        """:meth:`_aligned_to` over chunks: one pass of sums of ``exp(i (phi -+ ref))``."""
        same_sum = flipped_sum = 0j
        count = 0
        for index, item in enumerate(make_chunks()):
            s, c, r = _triple(item, index)
            phi = self.correct(s, c)
            ref = np.asarray(r, dtype=np.float64)
            same_sum += complex(np.sum(np.exp(1j * (phi - ref))))
            flipped_sum += complex(np.sum(np.exp(1j * (phi + ref))))
            count += phi.size
        same, flipped = same_sum / count, flipped_sum / count
        direction = 1 if abs(same) >= abs(flipped) else -1
        strength = max(abs(same), abs(flipped))
        mean = same if direction == 1 else flipped
        if strength < 0.5:
            warnings.warn(
                f"the reference angle does not follow the signals (coherence {strength:.2f}); "
                "the output frame of the ellipse calibration is unreliable",
                QuaderrWarning,
                stacklevel=3,
            )
        # phi = theta_e ~ direction * ref + offset (the frame convention of fit_harmonic).
        offset = self.direction * float(np.angle(mean)) + self.reference_offset
        info = dict(self.info)
        info["frame"] = "aligned to the reference angle (circular mean)"
        return Calibration(
            model=self.model,
            distortion=self.distortion,
            direction=direction * self.direction,
            reference_offset=offset,
            table_tolerance=self.table_tolerance,
            table_size=self.table_size,
            info=info,
        )

    # ------------------------------------------------------------------ properties
    @property
    def harmonics(self) -> int:
        """Highest harmonic order of the inverted model (1 for the ellipse model)."""
        return self.distortion.max_order if self.model == "harmonic" else 1

    @property
    def table_error(self) -> float:
        """The lookup table's own error bound, radians (0 for the ellipse model)."""
        table: _Table | None = self._table  # type: ignore[attr-defined]
        return 0.0 if table is None else table.error

    @property
    def noise_gain(self) -> float:
        """Largest slope ``d psi / d phi`` of the table: its gain on angle noise (1: ellipse)."""
        table: _Table | None = self._table  # type: ignore[attr-defined]
        return 1.0 if table is None else table.max_gain

    @property
    def affine(self) -> tuple[float, float, float, float, float, float]:
        """``(A0, B0, h11, h21, h12, h22)`` of the map before atan2 (see Notes of the class)."""
        frame: _Frame = self._frame  # type: ignore[attr-defined]
        return (frame.cos_offset, frame.sin_offset, *frame.matrix)

    def table(self) -> tuple[FloatArray, FloatArray] | None:
        """Copies of the table ``(G, H)``, each ``(table_size + 1,)``; None for the ellipse."""
        table: _Table | None = self._table  # type: ignore[attr-defined]
        return None if table is None else (table.slope.copy(), table.intercept.copy())

    # ------------------------------------------------------------------ correction
    def correct(
        self, sin: ArrayLike, cos: ArrayLike, *, out: FloatArray | None = None
    ) -> FloatArray:
        """Corrected angle of samples ``(sin, cos)``, radians in ``(-pi, pi]``.

        Parameters
        ----------
        sin, cos : array_like, same shape
            The raw channels (any real dtype; not copied, converted chunk by chunk).
        out : ndarray, optional
            float64 array of the same shape to write into.

        Returns
        -------
        ndarray, float64, shape of ``sin``
            ``psi = direction * (theta - reference_offset)`` wrapped to ``(-pi, pi]``, where
            ``theta`` is the model angle that produces the samples.

        Notes
        -----
        Works in chunks of :data:`CHUNK` samples with preallocated buffers; apart from the
        output, memory use is a few chunk-sized buffers whatever the input size.  The ellipse
        model costs two subtractions, one fused 2x2 map (BLAS ``drotm``) and one ``atan2`` per
        sample; the harmonic model adds two table reads, a multiply and an add.
        """
        s_arr = np.asarray(sin)
        c_arr = np.asarray(cos)
        for name, arr in (("sin", s_arr), ("cos", c_arr)):
            if arr.dtype.kind not in "iuf":
                raise TypeError(f"{name} must be real numbers, got dtype {arr.dtype}")
        if s_arr.shape != c_arr.shape:
            raise ValueError(
                f"sin and cos must have the same shape, got {s_arr.shape} and {c_arr.shape}"
            )
        if out is None:
            result = np.empty(s_arr.shape, dtype=np.float64)
        else:
            if not isinstance(out, np.ndarray) or out.dtype != np.float64:
                raise TypeError("out must be a float64 numpy array")
            if out.shape != s_arr.shape:
                raise ValueError(f"out must have shape {s_arr.shape}, got {out.shape}")
            result = out
        if s_arr.size == 0:
            return result
        s2 = s_arr.reshape(1, -1) if s_arr.ndim <= 1 else s_arr
        c2 = c_arr.reshape(1, -1) if c_arr.ndim <= 1 else c_arr
        o2 = result.reshape(1, -1) if result.ndim <= 1 else result
        n = s2.shape[-1]
        width = min(CHUNK, n)
        x = np.empty(width)
        y = np.empty(width)
        index = np.empty(width, dtype=np.intp) if self._table is not None else None  # type: ignore[attr-defined]
        for row in np.ndindex(s2.shape[:-1]):
            s_row, c_row, o_row = s2[row], c2[row], o2[row]
            for start in range(0, n, width):
                stop = min(start + width, n)
                self._correct_chunk(
                    s_row[start:stop], c_row[start:stop], o_row[start:stop], x, y, index, start
                )
        return result

    def _correct_chunk(
        self,
        s: NDArray[Any],
        c: NDArray[Any],
        o: FloatArray,
        x_buf: FloatArray,
        y_buf: FloatArray,
        index_buf: NDArray[np.intp] | None,
        start: int,
    ) -> None:
        frame: _Frame = self._frame  # type: ignore[attr-defined]
        m = o.shape[0]
        x, y = x_buf[:m], y_buf[:m]
        np.subtract(c, frame.cos_offset, out=x, dtype=np.float64)
        np.subtract(s, frame.sin_offset, out=y, dtype=np.float64)
        x, y = drotm(x, y, self._drotm, overwrite_x=True, overwrite_y=True)  # type: ignore[attr-defined]
        # Any NaN or inf input makes x NaN or inf (0 * inf is NaN): one reduction detects it.
        if not math.isfinite(float(np.add.reduce(x))):
            _raise_non_finite(s, c, start)
        np.arctan2(y, x, out=o)
        table: _Table | None = self._table  # type: ignore[attr-defined]
        if table is None or index_buf is None:
            # atan2 gives -pi for y = -0 or y tiny negative with x < 0: map it to +pi.
            if np.minimum.reduce(o) <= -math.pi:
                o[o <= -math.pi] = math.pi
            return
        i = index_buf[:m]
        np.multiply(o, table.size / TWO_PI, out=x)
        np.add(x, table.size / 2.0, out=x)
        np.copyto(i, x, casting="unsafe")
        np.take(table.slope, i, out=y, mode="clip")
        np.multiply(o, y, out=o)
        np.take(table.intercept, i, out=x, mode="clip")
        np.add(o, x, out=o)

    def assess(self, sin: ArrayLike, cos: ArrayLike, reference: ArrayLike) -> CorrectionAssessment:
        """Angle error against ``reference`` (radians, as recorded) before and after correction.

        See :class:`CorrectionAssessment` for the definitions.
        """
        return self.assess_chunks(lambda: [(sin, cos, reference)])

    def assess_chunks(
        self,
        make_chunks: ChunkSource,
        *,
        on_chunk: Callable[[Any, FloatArray], None] | None = None,
    ) -> CorrectionAssessment:
        """:meth:`assess` over a recording held in chunks, in bounded memory.

        Parameters
        ----------
        make_chunks : callable
            Returns a fresh iterable of chunks (a :class:`~quaderr.sensor.recording.Recording` or a tuple
            ``(sin, cos, reference)``) on every call; called once, and a second time only when
            the errors spread so widely that the one-pass statistics cannot be exact (see
            :class:`_Spread`).
        on_chunk : callable, optional
            Called on the first pass as ``on_chunk(chunk, corrected)`` with each chunk and its
            corrected angle (radians), e.g. to write the corrected angles out.

        Returns
        -------
        CorrectionAssessment
            The same figures as :meth:`assess` on the concatenated chunks, to rounding.
        """
        _check_source(make_chunks)

        def errors(make: ChunkSource, first: bool) -> Iterator[tuple[FloatArray, FloatArray]]:
            for index, item in enumerate(make()):
                s, c, r = _triple(item, index)
                ref = self._checked_reference(s, r)
                corrected = self.correct(s, c)
                if first and on_chunk is not None:
                    on_chunk(item, corrected)
                raw = np.arctan2(np.asarray(s, dtype=np.float64), np.asarray(c, dtype=np.float64))
                before = self.direction * (raw - self.reference_offset) - ref
                yield before, corrected - ref

        spreads = (_Spread(), _Spread())
        for before, after in errors(make_chunks, True):
            spreads[0].add(before)
            spreads[1].add(after)
        if spreads[0].n == 0:
            raise ValueError("make_chunks returned no samples to assess")
        results = [spread.result() for spread in spreads]
        if results[0] is None or results[1] is None:
            spreads = (_Spread(spreads[0].mean()), _Spread(spreads[1].mean()))
            for before, after in errors(make_chunks, False):
                spreads[0].add(before)
                spreads[1].add(after)
            results = [spread.result() for spread in spreads]
        # on the second pass s = 0 exactly, so both results exist
        assert results[0] is not None
        assert results[1] is not None
        (mb, rb, pb), (ma, ra, pa) = results[0], results[1]
        return CorrectionAssessment(
            n_samples=spreads[0].n,
            mean_before=mb,
            mean_after=ma,
            rms_before=rb,
            rms_after=ra,
            peak_to_peak_before=pb,
            peak_to_peak_after=pa,
            improvement=rb / ra if ra > 0 else math.inf,
        )

    @staticmethod
    def _checked_reference(sin: Any, reference: Any) -> FloatArray:
        if reference is None:
            raise ValueError("reference must be an array of angles, got None")
        ref = np.asarray(reference)
        if ref.dtype.kind not in "iuf":
            raise TypeError(f"reference must be real numbers, got dtype {ref.dtype}")
        ref = ref.astype(np.float64, copy=False)
        shape = np.shape(sin)
        if ref.shape != shape:
            raise ValueError(f"reference must have the shape of sin {shape}, got {ref.shape}")
        if not np.all(np.isfinite(ref)):
            raise ValueError("reference must be finite")
        return ref

    # ------------------------------------------------------------------ persistence
    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary (format ``quaderr-calibration``, version 1)."""
        return {
            "format": CALIBRATION_FORMAT,
            "version": CALIBRATION_VERSION,
            "quaderr_version": __version__,
            "model": self.model,
            "harmonics": self.harmonics,
            "direction": self.direction,
            "reference_offset": self.reference_offset,
            "angle_unit": "rad",
            "output": "direction * (theta - reference_offset), wrapped to (-pi, pi]",
            "distortion": self.distortion.describe(),
            "table_size": self.table_size,
            "table_tolerance": self.table_tolerance,
            "table_error": self.table_error,
            "info": _json_safe(self.info),
        }

    def to_json(self) -> str:
        """The calibration as JSON text (see :meth:`from_json` for the format)."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_json(cls, text: str | bytes) -> Calibration:
        """Load a calibration written by :meth:`to_json`, of this or an older format version.

        Notes
        -----
        The file is a JSON object with ``"format": "quaderr-calibration"`` and an integer
        ``"version"``.  Older versions are upgraded step by step through the migration table
        (``version -> function`` giving the next version); version 1 is the first, so the table
        is still empty.  A version newer than this quaderr knows raises ``ValueError``.
        Required fields: ``model``, ``distortion``.  Missing optional fields take these
        defaults: ``direction = 1``, ``reference_offset = 0.0``, ``table_size = None``
        (chosen again from the tolerance), ``table_tolerance = 1e-7`` rad, ``info = {}``.
        ``table_error``, ``harmonics`` and the other informational fields are recomputed.
        """
        if isinstance(text, bytes):
            try:
                text = text.decode("utf-8")
            except UnicodeDecodeError as exc:
                raise ValueError(
                    f"text must be UTF-8 encoded JSON; byte {exc.start} is 0x{text[exc.start]:02x}"
                ) from None
        if not isinstance(text, str):
            raise TypeError(f"text must be str or bytes, got {type(text).__name__}")
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ValueError(f"calibration is not valid JSON: {exc}") from None
        return cls.from_dict(data)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Calibration:
        """Build from the dictionary of :meth:`to_dict` (any supported version)."""
        if not isinstance(data, Mapping):
            raise ValueError(f"calibration must be a JSON object, got {type(data).__name__}")
        if data.get("format") != CALIBRATION_FORMAT:
            raise ValueError(
                f"not a quaderr calibration: format is {data.get('format')!r}, expected "
                f"{CALIBRATION_FORMAT!r}"
            )
        version = data.get("version")
        if isinstance(version, bool) or not isinstance(version, int) or version < 1:
            raise ValueError(f"calibration version must be an integer >= 1, got {version!r}")
        if version > CALIBRATION_VERSION:
            raise ValueError(
                f"calibration version {version} is newer than this quaderr {__version__} "
                f"supports (up to {CALIBRATION_VERSION}); upgrade quaderr to read it"
            )
        record = dict(data)
        while record["version"] < CALIBRATION_VERSION:
            record = _MIGRATIONS[record["version"]](record)
        unknown = sorted(set(record) - _KNOWN_FIELDS)
        if unknown:
            raise ValueError(
                f"calibration has unknown field(s) {unknown} for version {CALIBRATION_VERSION}"
            )
        for name in ("model", "distortion"):
            if name not in record:
                raise ValueError(f"calibration lacks the required field {name!r}")
        values = {**_DEFAULTS, **{k: record[k] for k in _DEFAULTS if k in record}}
        return cls(
            model=record["model"],
            distortion=_distortion_from_dict(record["distortion"]),
            direction=values["direction"],
            reference_offset=values["reference_offset"],
            table_tolerance=values["table_tolerance"],
            table_size=values["table_size"],
            info=values["info"],
        )

    def __repr__(self) -> str:
        table = (
            f", table_size={self.table_size}, table_error={self.table_error:.2g}"
            if self.model == "harmonic"
            else ""
        )
        return (
            f"Calibration(model={self.model!r}, harmonics={self.harmonics}, "
            f"direction={self.direction:+d}, reference_offset={self.reference_offset:.6g}{table})"
        )


#: Defaults of optional fields missing from an (older) file; see :meth:`Calibration.from_json`.
_DEFAULTS: dict[str, Any] = {
    "direction": 1,
    "reference_offset": 0.0,
    "table_size": None,
    "table_tolerance": DEFAULT_TABLE_TOLERANCE,
    "info": {},
}
_KNOWN_FIELDS = {
    "format",
    "version",
    "quaderr_version",
    "model",
    "harmonics",
    "angle_unit",
    "output",
    "distortion",
    "table_error",
    *_DEFAULTS,
}
#: Migration table: ``version -> function`` that upgrades a record to ``version + 1``.
#: Version 1 is the first format, so there is nothing to migrate yet.
_MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {}


def _distortion_from_dict(data: Any) -> Distortion:
    if not isinstance(data, Mapping):
        raise ValueError(f"calibration 'distortion' must be an object, got {data!r}")
    unknown = sorted(set(data) - {*SCALAR_FIELDS, "cos_harmonics", "sin_harmonics"})
    if unknown:
        raise ValueError(f"calibration 'distortion' has unknown field(s) {unknown}")
    values: dict[str, Any] = {name: data[name] for name in SCALAR_FIELDS if name in data}
    for name in ("cos_harmonics", "sin_harmonics"):
        raw = data.get(name, {}) or {}
        if not isinstance(raw, Mapping):
            raise ValueError(f"calibration 'distortion.{name}' must be an object, got {raw!r}")
        try:
            values[name] = {int(k): tuple(v) for k, v in raw.items()}
        except (TypeError, ValueError):
            raise ValueError(
                f"calibration 'distortion.{name}' must map orders to [amplitude, phase], "
                f"got {raw!r}"
            ) from None
    try:
        return Distortion(**values)
    except TypeError as exc:
        raise ValueError(f"calibration 'distortion' is invalid: {exc}") from None


def _json_safe(value: Any) -> Any:
    """Convert numpy scalars/arrays and tuples into plain JSON values."""
    if isinstance(value, Mapping):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)


def _named(names: Any, values: Any) -> dict[str, float | None]:
    """Standard errors as ``{parameter name: value}`` (a mapping or an array aligned to names)."""
    if isinstance(values, Mapping):
        pairs = list(values.items())
    else:
        flat = np.ravel(np.asarray(values, dtype=np.float64))
        labels = [str(n) for n in (names or ())]
        if len(labels) != flat.size:
            return {}
        pairs = list(zip(labels, flat, strict=True))
    out: dict[str, float | None] = {}
    for name, value in pairs:
        number = float(value)
        out[str(name)] = number if math.isfinite(number) else None
    return out


def _raise_non_finite(s: NDArray[Any], c: NDArray[Any], start: int) -> None:
    for name, arr in (("sin", s), ("cos", c)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(
                f"{name} must be finite, got {arr[bad[0]]!r} at sample {start + int(bad[0])}"
            )
    raise ValueError(  # pragma: no cover - finite inputs cannot overflow for sane signals
        f"sin/cos near sample {start} are too large to correct (overflow)"
    )


# ============================================================================ C export
def _c_double(value: float) -> str:
    text = repr(float(value))
    if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
        text += ".0"
    return text


def _c_identifier(prefix: str) -> str:
    if not isinstance(prefix, str) or not prefix.isidentifier() or not prefix.isascii():
        raise ValueError(f"prefix must be a C identifier, got {prefix!r}")
    return prefix


def export_c(calibration: Calibration, *, prefix: str = "quaderr") -> str:
    """C99 header with the calibration's coefficients (and table) and a reference function.

    Parameters
    ----------
    calibration : Calibration
        The calibration to export.
    prefix : str
        Prefix of every identifier; the function is ``<prefix>_correct``.

    Returns
    -------
    str
        The header text.  It declares ``static double <prefix>_correct(double sin_signal,
        double cos_signal)``, returning the corrected angle in radians in ``(-pi, pi]`` exactly
        as :meth:`Calibration.correct` computes it (same operations in the same order).

    Notes
    -----
    Numbers are written with 17 significant digits, which round-trips IEEE double exactly.
    Compile with ``-ffp-contract=off`` (the default of ``-std=c99``) to keep the operation
    order; results then agree with Python to a few ulps of ``atan2``.
    """
    if not isinstance(calibration, Calibration):
        raise TypeError(f"calibration must be a Calibration, got {type(calibration).__name__}")
    p = _c_identifier(prefix)
    upper = p.upper()
    a0, b0, h11, h21, h12, h22 = calibration.affine
    table = calibration.table()
    lines = [
        f"/* {p}_calibration.h -- generated by quaderr {__version__}; do not edit.",
        " *",
        f" * Angle correction for a quadrature sensor: model '{calibration.model}'"
        + (f", harmonics up to K = {calibration.harmonics}" if table is not None else "")
        + ".",
        " * Output: radians in (-pi, pi], direction * (theta - reference_offset) with",
        f" * direction = {calibration.direction:+d}, reference_offset = "
        f"{_c_double(calibration.reference_offset)} rad.",
    ]
    if table is not None:
        lines += [
            f" * Lookup table: {calibration.table_size} cells, linear interpolation; its own",
            f" * error is at most {calibration.table_error:.3g} rad "
            f"({math.degrees(calibration.table_error):.3g} deg). Size "
            f"{2 * (calibration.table_size or 0) + 2} doubles.",
        ]
    lines += [
        " * Compile as C99 with IEEE double; keep -ffp-contract=off (the -std=c99 default).",
        " */",
        f"#ifndef {upper}_CALIBRATION_H",
        f"#define {upper}_CALIBRATION_H",
        "",
        "#include <math.h>",
        "",
        f"static const double {p}_cos_offset = {_c_double(a0)};",
        f"static const double {p}_sin_offset = {_c_double(b0)};",
        f"static const double {p}_h11 = {_c_double(h11)};",
        f"static const double {p}_h12 = {_c_double(h12)};",
        f"static const double {p}_h21 = {_c_double(h21)};",
        f"static const double {p}_h22 = {_c_double(h22)};",
    ]
    if table is not None:
        size = calibration.table_size or 0
        lines += [
            f"#define {upper}_TABLE_SIZE {size}",
            f"static const double {p}_index_scale = {_c_double(size / TWO_PI)};",
            f"static const double {p}_index_shift = {_c_double(size / 2.0)};",
        ]
        for name, values in (("slope", table[0]), ("intercept", table[1])):
            lines.append(f"static const double {p}_{name}[{upper}_TABLE_SIZE + 1] = {{")
            for start in range(0, values.size, 4):
                chunk = ", ".join(_c_double(v) for v in values[start : start + 4])
                lines.append(f"    {chunk},")
            lines.append("};")
    lines += [
        "",
        "/* Corrected angle in radians, (-pi, pi], from one sample of the two channels. */",
        f"static inline double {p}_correct(double sin_signal, double cos_signal)",
        "{",
        f"    const double x0 = cos_signal - {p}_cos_offset;",
        f"    const double y0 = sin_signal - {p}_sin_offset;",
        f"    const double x = x0 * {p}_h11 + y0 * {p}_h12;",
        f"    const double y = x0 * {p}_h21 + y0 * {p}_h22;",
        "    const double phi = atan2(y, x);",
    ]
    if table is None:
        lines += ["    return phi;"]
    else:
        lines += [
            f"    double f = phi * {p}_index_scale;",
            "    long j;",
            f"    f = f + {p}_index_shift;",
            "    j = (long)f;",
            "    if (j < 0) j = 0;",
            f"    if (j > {upper}_TABLE_SIZE) j = {upper}_TABLE_SIZE;",
            f"    return phi * {p}_slope[j] + {p}_intercept[j];",
        ]
    lines += ["}", "", f"#endif /* {upper}_CALIBRATION_H */", ""]
    return "\n".join(lines)
