"""The inverse of a fitted signal model: the affine frame, the lookup table and the kernel.

:func:`build_frame` gives the affine map applied before ``atan2`` (Heydemann's ellipse inversion
in complex form) and the Laurent coefficients of the ellipse-corrected model;
:func:`build_table` tabulates the exact inverse of the remaining harmonics (Newton on the exact
error, :func:`_invert`) as ``G_j phi + H_j`` per cell, with its seam kept inside
``(-pi, pi]`` (:func:`_nudge_seam`) and its own error measured; :func:`check_monotone`
refuses a model whose corrected angle does not wind once.  :class:`Inverse` holds the frame
and the table of a :class:`~quaderr.sensor.calibration.Calibration` and applies them to
samples chunk by chunk (:meth:`Inverse.apply`), or in one compiled pass when the optional
numba kernels are chosen (:func:`quaderr.model._kernels.compiled`; the kernels
``correct_ellipse`` / ``correct_table`` live in :mod:`quaderr.model._numba_kernels`).  Imports
only numpy and scipy (and the package's own model).
"""

from __future__ import annotations

import math
import numbers
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.linalg.blas import drotm

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.model._kernels import compiled
from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, sincos

__all__ = [
    "CHUNK",
    "DEFAULT_TABLE_TOLERANCE",
    "MAX_TABLE_TOLERANCE",
    "Frame",
    "Inverse",
    "Table",
    "build_frame",
    "build_table",
    "check_finite",
    "check_monotone",
    "check_table_size",
    "check_tolerance",
    "table_lookup",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

TWO_PI = 2.0 * math.pi

#: Samples per chunk in :meth:`Inverse.apply`: 2^14 float64 = 128 KiB per buffer.
CHUNK = 1 << 14
#: The compiled kernel of :meth:`Inverse.apply` (numba, optional; :mod:`quaderr.model._kernels`).
_COMPILED = "quaderr.model._numba_kernels"

#: Default bound on the lookup table's own interpolation error, radians (5.7e-6 deg).
DEFAULT_TABLE_TOLERANCE = 1e-7
#: The largest table error accepted: 1e-3 deg, in radians.
MAX_TABLE_TOLERANCE = math.radians(1e-3)
#: Table sizes tried (powers of two).
_MIN_TABLE_SIZE = 1 << 8
_MAX_TABLE_SIZE = 1 << 20
#: Above this gain of the correction on angle noise, warn.
_HIGH_GAIN = 4.0


def _laurent_horner(
    gamma: ComplexArray, psi: FloatArray
) -> tuple[ComplexArray, ComplexArray, FloatArray]:
    """``P(u)``, ``u P'(u)`` and ``u`` for ``z(psi) = u^{-K} P(u)``, ``u = e^{i psi}``.

    ``P(u) = sum_j gamma_{j-K} u^j``; both by Horner's rule, with ``cos psi`` and ``sin psi``
    from one half-angle tangent.
    """
    cos, sin = sincos(np.asarray(psi, dtype=np.float64))
    u = cos + 1j * sin
    degree = gamma.size - 1
    value = np.full(u.shape, gamma[degree], dtype=np.complex128)
    deriv = np.zeros(u.shape, dtype=np.complex128)
    for j in range(degree - 1, -1, -1):
        deriv *= u
        deriv += value
        value *= u
        value += gamma[j]
    return value, deriv * u, u


def _laurent_eval(gamma: ComplexArray, psi: FloatArray) -> tuple[ComplexArray, ComplexArray]:
    """``z(psi) = sum_k gamma_k e^{ik psi}`` and its derivative ``z'(psi)`` (Horner in ``u``).

    Notes
    -----
    ``z = u^{-K} P(u)`` and ``z' = i u^{-K} (u P'(u) - K P(u))``.
    """
    order = (gamma.size - 1) // 2
    value, u_deriv, u = _laurent_horner(gamma, psi)
    back = np.conj(u) ** order  # u^{-K} on the unit circle
    return value * back, 1j * back * (u_deriv - order * value)


def _arg_and_slope(gamma: ComplexArray, psi: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``arg P(u(psi))`` and the slope ``d arg z / d psi`` of ``z = u^{-K} P(u)``.

    Returns ``arg P(u(psi))`` (so ``arg z = arg P - K psi``) and
    ``d arg z / d psi = Re(u P' / P) - K``.
    """
    order = (gamma.size - 1) // 2
    value, u_deriv, _ = _laurent_horner(gamma, psi)
    return np.angle(value), (u_deriv / value).real - order


@dataclass(frozen=True)
class Frame:
    """The affine map applied before ``atan2`` and the ellipse-corrected model it produces."""

    cos_offset: float
    sin_offset: float
    matrix: tuple[float, float, float, float]  # h11, h21, h12, h22 (BLAS drotm order)
    laurent: ComplexArray  # of the pre-atan2 signal as a function of the output angle psi


def build_frame(d: Distortion, direction: int, reference_offset: float, rotation: float) -> Frame:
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
        raise InputError(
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
    return Frame(float(z0.real), float(z0.imag), matrix, laurent)


def phase_error(psi: FloatArray, model: Distortion) -> FloatArray:
    """``phi(psi) - psi``: the angle error of the ellipse-corrected model (core definition)."""
    return angle_error(psi, model)


def _invert(
    targets: FloatArray,
    model: Distortion,
    gamma: ComplexArray,
    max_iter: int = 40,
    start: FloatArray | None = None,
) -> FloatArray:
    """Solve ``psi + eps(psi) = target (mod 2 pi)`` by Newton's method (all targets at once).

    Notes
    -----
    ``phi(psi) = arg z(psi)`` with ``d phi / d psi = Im(z' / z)``.  The iteration evaluates
    ``z = u^{-K} P(u)`` by Horner's rule (:func:`_arg_and_slope`); the converged result is
    checked against ``eps`` of the ellipse-corrected model from :func:`quaderr.angle_error`
    (the core definition).  The default start ``psi_0 = t - eps(t)`` (``eps`` by Horner too) is
    already first-order accurate; ``start`` may give a better one (e.g. a table's value).
    """
    order = (gamma.size - 1) // 2
    if start is None:
        arg, _ = _arg_and_slope(gamma, targets)
        eps = arg - (order + 1) * targets  # arg z(t) - t
        psi = targets - (eps - TWO_PI * np.rint(eps / TWO_PI))
    else:
        psi = np.array(start)
    previous = math.inf
    for _ in range(max_iter):
        arg, slope = _arg_and_slope(gamma, psi)
        residual = arg - order * psi - targets
        residual -= TWO_PI * np.rint(residual / TWO_PI)
        step = residual / slope
        psi = psi - step
        largest = float(np.max(np.abs(step)))
        # Newton converges quadratically: after a step of 1e-9 the error left is of order
        # 1e-18 (times |phi''/phi'|), below the rounding of psi itself; and a step that no
        # longer shrinks is the rounding floor (K psi costs ~K ulps).
        if largest < 1e-9 or (largest < 1e-12 and largest > 0.1 * previous):
            break
        previous = largest
    residual = (psi + phase_error(psi, model) - targets + math.pi) % TWO_PI - math.pi
    worst = float(np.max(np.abs(residual)))
    if worst > 1e-12:
        raise InputError(
            f"the inversion of the fitted signal model did not converge (residual {worst:.3g} "
            "rad); the model is too strongly distorted to correct"
        )
    return psi


@dataclass(frozen=True)
class Table:
    """The table ``psi = G_j phi + H_j`` per cell ``j`` (see :func:`build_table`)."""

    size: int
    slope: FloatArray  # G_j, (size + 1,)
    intercept: FloatArray  # H_j, (size + 1,)
    error: float
    max_gain: float  # max G_j = d psi / d phi: the correction's gain on angle noise


def table_lookup(phi: FloatArray, table: Table) -> FloatArray:
    """Reference (unchunked) evaluation of the table, the same operations as ``correct``."""
    scale = table.size / TWO_PI
    shift = table.size / 2.0
    f = phi * scale
    f = f + shift
    index = np.clip(f.astype(np.intp), 0, table.size)
    out = phi * table.slope[index]
    return out + table.intercept[index]


def build_table(frame: Frame, size: int) -> Table:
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
    table = Table(size, slope, intercept, 0.0, max_gain)
    _nudge_seam(table)
    # The table's own error: compared with the exact inverse at 3 points inside every cell,
    # and bounded by h^2/8 max|T''| (second differences), whichever is larger.
    inner = (-math.pi + h * (np.arange(size)[:, None] + np.array([0.25, 0.5, 0.75]))).ravel()
    exact = _invert(inner, model, frame.laurent, start=table_lookup(inner, table))
    sampled = float(
        np.max(np.abs((table_lookup(inner, table) - exact + math.pi) % TWO_PI - math.pi))
    )
    periodic = np.concatenate([t[-2:-1], t])
    bound = float(np.max(np.abs(np.diff(periodic, 2)))) / 8.0
    return Table(size, slope, intercept, max(sampled, bound) + 1e-15, max_gain)


def _nudge_seam(table: Table) -> None:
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
        if np.all(table_lookup(low, table) > -math.pi):
            break
        table.intercept[0] = start_low + (k + 1) * step
    for k in range(64):
        if np.all(table_lookup(high, table) <= math.pi):
            break
        table.intercept[table.size - 1] = table.intercept[table.size] = start_high - (k + 1) * step
    if not (
        np.all(table_lookup(low, table) > -math.pi)
        and np.all(table_lookup(high, table) <= math.pi)
    ):  # pragma: no cover - a few ulps always suffice
        raise RuntimeError("could not keep the table output inside (-pi, pi]")


def check_monotone(frame: Frame, samples: int) -> float:
    """Slope ``d phi / d psi`` of the ellipse-corrected angle: must stay positive, wind once."""
    psi = -math.pi + TWO_PI * np.arange(samples) / samples
    z, dz = _laurent_eval(frame.laurent, psi)
    if float(np.min(np.abs(z))) <= 1e-12 * float(np.max(np.abs(z))):
        raise InputError(
            "the fitted signal model passes through the origin; its angle cannot be inverted"
        )
    slope = (dz / z).imag
    winding = float(np.mean(slope))
    worst = float(np.min(slope))
    if worst <= 0.0 or abs(winding - 1.0) > 1e-3:
        where = float(psi[int(np.argmin(slope))])
        raise InputError(
            "the fitted signal model is not invertible: after the ellipse correction its angle "
            f"is not monotone in the true angle (slope {worst:.3g} at {math.degrees(where):.1f}"
            f" deg, winding {winding:.3f}); the harmonics are too large for a unique correction"
        )
    return worst


def check_finite(name: str, value: Any) -> float:
    """``value`` as a finite float; TypeError or ValueError naming ``name`` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise InputError(f"{name} must be finite, got {number!r}")
    return number


def check_tolerance(tolerance: Any) -> float:
    """A table tolerance in ``(0, 1e-3 deg]`` (radians)."""
    value = check_finite("table_tolerance", tolerance)
    if not 0.0 < value <= MAX_TABLE_TOLERANCE:
        raise InputError(
            f"table_tolerance must be in (0, {MAX_TABLE_TOLERANCE:.4g}] rad (1e-3 deg), "
            f"got {value!r}"
        )
    return value


def check_table_size(size: Any) -> int | None:
    """None or an even table size in ``[16, 2^20]``."""
    if size is None:
        return None
    if isinstance(size, bool | np.bool_) or not isinstance(size, numbers.Integral):
        raise TypeError(f"table_size must be an integer or None, got {size!r}")
    size = int(size)
    if size < 16 or size > _MAX_TABLE_SIZE or size % 2:
        raise InputError(
            f"table_size must be an even integer in [16, {_MAX_TABLE_SIZE}], got {size}"
        )
    return size


def make_table(frame: Frame, size: int | None, tolerance: float) -> Table:
    """The table of ``size`` cells, or of the smallest power of two that meets ``tolerance``."""
    if size is not None:
        table = build_table(frame, size)
        if table.error > tolerance:
            raise InputError(
                f"table_size={size} gives a table error of {table.error:.3g} rad, above "
                f"table_tolerance={tolerance:.3g} rad; use a larger table_size or None"
            )
        return table
    # Estimate the size from the curvature of a first table, then verify (and grow).
    probe = build_table(frame, 1 << 10)
    curvature = (probe.error - 1e-15) / (TWO_PI / (1 << 10)) ** 2 * 8.0  # max |T''|
    # a probe error at its 1e-15 floor means no measurable curvature: the smallest table
    needed = TWO_PI * math.sqrt(max(curvature, 0.0) / (8.0 * tolerance))
    size = _MIN_TABLE_SIZE
    while size < needed * 1.1 and size < _MAX_TABLE_SIZE:
        size *= 2
    table = probe if size == 1 << 10 else build_table(frame, size)
    while table.error > tolerance and size < _MAX_TABLE_SIZE:
        size *= 2
        table = build_table(frame, size)
    if table.error > tolerance:
        raise InputError(
            f"no table of up to {_MAX_TABLE_SIZE} cells reaches table_tolerance="
            f"{tolerance:.3g} rad (best {table.error:.3g} rad); the model is too strongly "
            "distorted"
        )
    return table


@dataclass(frozen=True, eq=False)
class Inverse:
    """The correction kernel: the affine frame, and the table of the harmonic model (or None)."""

    frame: Frame
    table: Table | None

    def __post_init__(self) -> None:
        # BLAS drotm with flag -1 applies the full matrix [[h11, h12], [h21, h22]].
        object.__setattr__(self, "_drotm", np.array([-1.0, *self.frame.matrix]))
        frame = self.frame
        affine = np.array([frame.cos_offset, frame.sin_offset, *frame.matrix])
        object.__setattr__(self, "_affine", affine)
        if self.table is not None:  # (G_0, H_0, G_1, H_1, ...) for the compiled kernel
            pairs = np.stack([self.table.slope, self.table.intercept], axis=1).ravel()
            object.__setattr__(self, "_pairs", pairs)

    @classmethod
    def build(
        cls,
        d: Distortion,
        direction: int,
        reference_offset: float,
        *,
        harmonic: bool,
        size: int | None,
        tolerance: float,
    ) -> Inverse:
        """The inverse of ``d`` in the output frame ``psi = direction * (theta - offset)``.

        The harmonic model rotates the atan2 frame so that its seam ``phi = +-pi`` maps onto
        ``psi = +-pi``, checks that the corrected angle winds once, builds the table and warns
        (QuaderrWarning) when the correction amplifies angle noise more than 4-fold.
        """
        if not harmonic:
            return cls(build_frame(d, direction, reference_offset, 0.0), None)
        frame0 = build_frame(d, direction, reference_offset, 0.0)
        seam = float(phase_error(np.array([math.pi]), Distortion.from_laurent(frame0.laurent))[0])
        frame = build_frame(d, direction, reference_offset, seam)
        min_slope = check_monotone(frame, 1 << 14)  # d phi / d psi
        table = make_table(frame, size, tolerance)
        gain = max(table.max_gain, 1.0 / min_slope)
        if gain > _HIGH_GAIN:
            warnings.warn(
                "the harmonic correction is steep: it amplifies angle noise up to "
                f"{gain:.1f}-fold where the model's angle "
                "changes slowly",
                QuaderrWarning,
                stacklevel=4,
            )
        table.slope.setflags(write=False)
        table.intercept.setflags(write=False)
        return cls(frame, table)

    def apply(self, sin: ArrayLike, cos: ArrayLike, out: FloatArray | None) -> FloatArray:
        """Corrected angles of ``(sin, cos)`` (see :meth:`Calibration.correct`), in chunks."""
        s_arr = np.asarray(sin)
        c_arr = np.asarray(cos)
        for name, arr in (("sin", s_arr), ("cos", c_arr)):
            if arr.dtype.kind not in "iuf":
                raise TypeError(f"{name} must be real numbers, got dtype {arr.dtype}")
        if s_arr.shape != c_arr.shape:
            raise InputError(
                f"sin and cos must have the same shape, got {s_arr.shape} and {c_arr.shape}"
            )
        if out is None:
            result = np.empty(s_arr.shape, dtype=np.float64)
        else:
            if not isinstance(out, np.ndarray) or out.dtype != np.float64:
                raise TypeError("out must be a float64 numpy array")
            if out.shape != s_arr.shape:
                raise InputError(f"out must have shape {s_arr.shape}, got {out.shape}")
            result = out
        if s_arr.size == 0:
            return result
        s2 = s_arr.reshape(1, -1) if s_arr.ndim <= 1 else s_arr
        c2 = c_arr.reshape(1, -1) if c_arr.ndim <= 1 else c_arr
        o2 = result.reshape(1, -1) if result.ndim <= 1 else result
        fast = compiled(_COMPILED, s_arr.size)
        if fast is not None:
            for row in np.ndindex(s2.shape[:-1]):
                self._apply_compiled(fast, s2[row], c2[row], o2[row])
            return result
        n = s2.shape[-1]
        width = min(CHUNK, n)
        x = np.empty(width)
        y = np.empty(width)
        index = np.empty(width, dtype=np.intp) if self.table is not None else None
        for row in np.ndindex(s2.shape[:-1]):
            s_row, c_row, o_row = s2[row], c2[row], o2[row]
            for start in range(0, n, width):
                stop = min(start + width, n)
                self._apply_chunk(
                    s_row[start:stop], c_row[start:stop], o_row[start:stop], x, y, index, start
                )
        return result

    def _apply_compiled(
        self, fast: Any, s: NDArray[Any], c: NDArray[Any], o: FloatArray
    ) -> None:
        """One row by the compiled kernel: whole if float64 and contiguous, else in chunks."""
        table = self.table
        affine = self._affine  # type: ignore[attr-defined]

        def run(s_part: FloatArray, c_part: FloatArray, o_part: FloatArray) -> int:
            if table is None:
                return int(fast.correct_ellipse(s_part, c_part, affine, o_part))
            pairs = self._pairs  # type: ignore[attr-defined]
            return int(fast.correct_table(s_part, c_part, affine, pairs, o_part))

        plain = all(
            a.dtype == np.float64 and a.flags.c_contiguous for a in (s, c, o)
        )
        if plain:
            if run(s, c, o):
                _raise_non_finite(s, c, 0)
            return
        n = s.shape[0]
        width = min(CHUNK, n)
        s_buf, c_buf, o_buf = np.empty(width), np.empty(width), np.empty(width)
        for start in range(0, n, width):
            stop = min(start + width, n)
            m = stop - start
            np.copyto(s_buf[:m], s[start:stop], casting="unsafe")
            np.copyto(c_buf[:m], c[start:stop], casting="unsafe")
            if run(s_buf[:m], c_buf[:m], o_buf[:m]):
                _raise_non_finite(s[start:stop], c[start:stop], start)
            o[start:stop] = o_buf[:m]

    def _apply_chunk(
        self,
        s: NDArray[Any],
        c: NDArray[Any],
        o: FloatArray,
        x_buf: FloatArray,
        y_buf: FloatArray,
        index_buf: NDArray[np.intp] | None,
        start: int,
    ) -> None:
        frame = self.frame
        m = o.shape[0]
        x, y = x_buf[:m], y_buf[:m]
        np.subtract(c, frame.cos_offset, out=x, dtype=np.float64)
        np.subtract(s, frame.sin_offset, out=y, dtype=np.float64)
        x, y = drotm(x, y, self._drotm, overwrite_x=True, overwrite_y=True)  # type: ignore[attr-defined]
        # Any NaN or inf input makes x NaN or inf (0 * inf is NaN): one reduction detects it.
        if not math.isfinite(float(np.add.reduce(x))):
            _raise_non_finite(s, c, start)
        np.arctan2(y, x, out=o)
        table = self.table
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


def _raise_non_finite(s: NDArray[Any], c: NDArray[Any], start: int) -> None:
    for name, arr in (("sin", s), ("cos", c)):
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise InputError(
                f"{name} must be finite, got {arr[bad[0]]!r} at sample {start + int(bad[0])}"
            )
    raise InputError(  # pragma: no cover - finite inputs cannot overflow for sane signals
        f"sin/cos near sample {start} are too large to correct (overflow)"
    )

