"""Construction of the inverse of a fitted signal model: the affine frame and the lookup table.

:func:`build_frame` gives the affine map applied before ``atan2`` (Heydemann's ellipse inversion
in complex form) and the Laurent coefficients of the ellipse-corrected model;
:func:`build_table` tabulates the exact inverse of the remaining harmonics (Newton on the exact
error, :func:`_invert`) as ``G_j phi + H_j`` per cell, with its seam kept inside
``(-pi, pi]`` (:func:`_nudge_seam`) and its own error measured; :func:`check_monotone`
refuses a model whose corrected angle does not wind once; :func:`make_table` chooses the size.
The evaluation of the result on samples is :class:`quaderr.sensor.inverse_table.Inverse`.
Imports only numpy and scipy (and the package's own model).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import sincos

__all__ = [
    "DEFAULT_TABLE_TOLERANCE",
    "MAX_TABLE_TOLERANCE",
    "TWO_PI",
    "Forward",
    "Frame",
    "Table",
    "build_frame",
    "build_table",
    "check_finite",
    "check_monotone",
    "check_table_size",
    "check_tolerance",
    "forward_grid",
    "make_table",
    "rotated_frame",
    "seam_error",
    "table_lookup",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

TWO_PI = 2.0 * math.pi

#: Default bound on the lookup table's own interpolation error, radians (5.7e-6 deg).
DEFAULT_TABLE_TOLERANCE = 1e-7
#: The largest table error accepted: 1e-3 deg, in radians.
MAX_TABLE_TOLERANCE = math.radians(1e-3)
#: Table sizes tried (powers of two).
_MIN_TABLE_SIZE = 1 << 8
_MAX_TABLE_SIZE = 1 << 20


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
    of ``psi`` follow in closed form: ``w(psi) = sum_{k != 0} gamma_k e^{i k offset}
    e^{i k d psi}`` (``d = direction``), so with ``tau = e^{-i (offset + d rotation)}``,
    ``A = tau conj(alpha) / det`` and ``B = -tau beta / det`` the coefficient of
    ``e^{i m psi}`` in ``A w + B conj(w)`` is ``A gamma_{dm} e^{i d m offset} +
    B conj(gamma_{-dm} e^{-i d m offset})``; for ``d = -1`` the map then conjugates, which
    moves the conjugate of the coefficient of ``e^{-i m psi}`` to ``e^{i m psi}``.
    (A DFT of ``4K + 8`` samples of the mapped signal gives the same to rounding.)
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
    k = np.arange(-order, order + 1)
    w = gamma * np.exp(1j * reference_offset * k)  # coefficients of w in e^{i k theta'}
    w[order] = 0.0  # z - z0 has no constant term
    if direction == 1:  # coefficient of e^{i m psi}: k = m in w, k = -m in conj(w)
        laurent = (np.conj(alpha) * turn / det) * w - (beta * turn / det) * np.conj(w[::-1])
    else:  # k = -m in w, k = m in conj(w); then the whole map is conjugated
        mapped = (np.conj(alpha) * turn / det) * w[::-1] - (beta * turn / det) * np.conj(w)
        laurent = np.conj(mapped[::-1])
    return Frame(float(z0.real), float(z0.imag), matrix, laurent)


def rotated_frame(frame: Frame, rotation: float) -> Frame:
    """``frame`` with the output angle turned by ``-rotation``: ``build_frame(..., rotation)``.

    Notes
    -----
    The rotation enters :func:`build_frame` only as the factor ``e^{-i direction rotation}``
    of the map, which (for either direction, the conjugate included) multiplies the mapped
    signal, the images of ``1`` and ``i`` and so every Laurent coefficient by
    ``e^{-i rotation}``.
    """
    turn = complex(math.cos(rotation), -math.sin(rotation))
    h11, h21, h12, h22 = frame.matrix
    one = complex(h11, h21) * turn
    unit_i = complex(h12, h22) * turn
    matrix = (one.real, one.imag, unit_i.real, unit_i.imag)
    return Frame(frame.cos_offset, frame.sin_offset, matrix, frame.laurent * turn)


def seam_error(frame: Frame) -> float:
    """``phi(pi) - pi`` of the ellipse-corrected model of ``frame``, wrapped.

    Notes
    -----
    ``e^{i k pi} = (-1)^k``, so ``z(pi) = sum_k (-1)^k gamma_k``: one dot product.
    """
    order = (frame.laurent.size - 1) // 2
    signs = np.where(np.arange(-order, order + 1) % 2 == 0, 1.0, -1.0)
    z_pi = complex(np.dot(frame.laurent, signs))
    error = math.atan2(z_pi.imag, z_pi.real) - math.pi
    return (error + math.pi) % TWO_PI - math.pi


def phase_error(psi: FloatArray, gamma: ComplexArray) -> FloatArray:
    """``phi(psi) - psi`` of the model ``z(psi) = sum_k gamma_k e^{i k psi}``, by definition.

    Notes
    -----
    ``phi(psi) - psi = arg(z(psi) e^{-i psi}) = arg sum_k gamma_k e^{i (k - 1) psi}``, summed
    term by term: the powers ``e^{i (k - 1) psi}``, ``k = -K..K``, are ``e^{-i (K + 1) psi}``
    times the running products of ``e^{i psi}`` (both from ``exp``; a relative error of about
    ``2K`` ulps), then one matrix-vector product.  An evaluation independent of the Horner
    recurrence and its half-angle tangent (:func:`_laurent_horner`), for the check of the
    inversion; ``O(n K)`` work and memory, in blocks of 4096 points.
    """
    order = (gamma.size - 1) // 2
    out = np.empty(psi.shape)
    for start in range(0, psi.size, 4096):
        part = psi[start:start + 4096]
        powers = np.empty((part.size, gamma.size), dtype=np.complex128)
        powers[:, 0] = np.exp(-1j * (order + 1) * part)
        powers[:, 1:] = np.exp(1j * part)[:, None]
        np.cumprod(powers, axis=1, out=powers)
        out[start:start + 4096] = np.angle(powers @ gamma)
    return out


def _invert(
    targets: FloatArray,
    gamma: ComplexArray,
    max_iter: int = 40,
    start: FloatArray | None = None,
    verify: bool = True,
) -> FloatArray:
    """:func:`_invert_with_slope` without the slope."""
    return _invert_with_slope(targets, gamma, max_iter, start, verify)[0]


def _invert_with_slope(
    targets: FloatArray,
    gamma: ComplexArray,
    max_iter: int = 40,
    start: FloatArray | None = None,
    verify: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """Solve ``psi + eps(psi) = target (mod 2 pi)`` by Newton's method (all targets at once).

    Notes
    -----
    ``phi(psi) = arg z(psi)`` with ``d phi / d psi = Im(z' / z)``.  The iteration evaluates
    ``z = u^{-K} P(u)`` by Horner's rule (:func:`_arg_and_slope`); the converged result is
    checked against ``eps`` of the ellipse-corrected model summed by its definition, term by
    term (:func:`phase_error`, independent of the recurrence).  The default start
    ``psi_0 = t - eps(t)`` (``eps`` by Horner too) is already first-order accurate; ``start``
    may give a better one (e.g. a table's value).
    Also returns ``d phi / d psi`` at the last iterate but one (within 1e-9 of the result).
    Convergence is the stopping rule itself (a step below 1e-9, or one at the rounding floor);
    after it ``verify`` checks every ``ceil(n / 256)``-th result against the definition (the
    Horner evaluation is one formula for all points: a fault in it shows at any of them), and
    ``verify=False`` skips that (for points whose neighbours were checked already).  Without
    convergence every residual is checked, by the definition.
    """
    order = (gamma.size - 1) // 2
    if start is None:
        arg, _ = _arg_and_slope(gamma, targets)
        eps = arg - (order + 1) * targets  # arg z(t) - t
        psi = targets - (eps - TWO_PI * np.rint(eps / TWO_PI))
    else:
        psi = np.array(start)
    previous = math.inf
    converged = False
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
            converged = True
            break
        previous = largest
    if converged and not verify:
        return psi, slope
    stride = max(1, -(-psi.size // 256)) if converged else 1
    checked = psi[::stride]
    residual = (checked + phase_error(checked, gamma) - targets[::stride] + math.pi) % TWO_PI
    residual -= math.pi
    worst = float(np.max(np.abs(residual)))
    if worst > 1e-12:
        raise InputError(
            f"the inversion of the fitted signal model did not converge (residual {worst:.3g} "
            "rad); the model is too strongly distorted to correct"
        )
    return psi, slope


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
    index = np.minimum(np.maximum(f.astype(np.intp), 0), table.size)  # np.clip, less overhead
    out = phi * np.take(table.slope, index)
    return out + np.take(table.intercept, index)


@dataclass(frozen=True)
class Forward:
    """The ellipse-corrected angle on a uniform grid of the output angle ``psi``.

    ``psi_j = -pi + j 2 pi / M``; ``t`` holds ``psi_j - phi(psi_j)`` (wrapped), ``slope``
    ``d phi / d psi`` at ``psi_j``.  One Horner pass gives the monotonicity check, the size
    of the table (from the curvature) and the Newton start of its nodes (by interpolation).
    """

    psi: FloatArray
    t: FloatArray
    slope: FloatArray
    through_origin: bool  # min |z| <= 1e-12 max |z|: the model's angle is undefined somewhere

    def start(self, phi: FloatArray) -> FloatArray:
        """``psi(phi)`` by cubic Hermite interpolation of the grid (error ``~ (2 pi / M)^4``).

        Notes
        -----
        ``T = psi - phi`` has the values ``t_j`` and the slopes ``dT / dphi = 1 / phi' - 1`` at
        the grid's ``phi_j = psi_j - t_j``; in the cell ``[phi_j, phi_{j+1}]`` of width ``w``,
        with ``s = (phi - phi_j) / w``, ``T = (1 + 2 s)(1 - s)^2 t_j + s (1 - s)^2 w m_j +
        s^2 (3 - 2 s) t_{j+1} + s^2 (s - 1) w m_{j+1}``.  The error, of order ``w^4`` times
        the fourth derivative, is far below Newton's stopping step: one step converges.
        """
        grid = self.psi - self.t  # phi on the grid, increasing (the model is monotone)
        xp = np.concatenate([grid[-1:] - TWO_PI, grid, grid[:1] + TWO_PI])
        fp = np.concatenate([self.t[-1:], self.t, self.t[:1]])
        gain = 1.0 / self.slope - 1.0
        mp = np.concatenate([gain[-1:], gain, gain[:1]])
        # j + s (cell j, s in [0, 1]) by one linear interpolation of the cell numbers
        where = np.interp(phi, xp, np.arange(xp.size, dtype=np.float64))
        cell = np.minimum(where.astype(np.intp), xp.size - 2)
        s = where - cell
        after = cell + 1
        width = np.take(xp, after) - np.take(xp, cell)
        left, right = np.take(fp, cell), np.take(fp, after)
        rest = 1.0 - s
        value = (rest * rest) * ((1.0 + 2.0 * s) * left + (s * width) * np.take(mp, cell))
        value += (s * s) * ((3.0 - 2.0 * s) * right - (rest * width) * np.take(mp, after))
        return phi + value

    def curvature(self) -> float:
        """Largest ``|d^2 psi / d phi^2| = |phi''| / phi'^3`` on the grid (differences)."""
        step = TWO_PI / self.psi.size
        padded = np.concatenate([self.slope[-1:], self.slope, self.slope[:1]])
        second = (padded[2:] - padded[:-2]) / (2.0 * step)
        return float(np.max(np.abs(second) / self.slope**3))


def forward_grid(frame: Frame, samples: int) -> Forward:
    """The :class:`Forward` grid of ``samples`` points (``samples > 2 K``), by two FFTs.

    Notes
    -----
    On ``psi_j = -pi + 2 pi j / M``, ``e^{i k psi_j} = (-1)^k e^{2 pi i k j / M}``, so
    ``z(psi_j) = sum_k gamma_k (-1)^k e^{2 pi i k j / M}`` and ``z'`` (with ``i k gamma_k``) are
    inverse DFTs of the coefficients placed at ``k mod M``; ``d phi / d psi = Im(z' / z)``.
    """
    psi = -math.pi + TWO_PI * np.arange(samples) / samples
    gamma = frame.laurent
    order = (gamma.size - 1) // 2
    k = np.arange(-order, order + 1)
    spectrum = np.zeros((2, samples), dtype=np.complex128)
    signed = gamma * np.where(k % 2 == 0, 1.0, -1.0)
    spectrum[0, k % samples] = signed
    spectrum[1, k % samples] = 1j * k * signed
    values = np.fft.ifft(spectrum, axis=1) * samples
    z, dz = values[0], values[1]
    t = psi - np.angle(z)
    t -= TWO_PI * np.rint(t / TWO_PI)
    size = np.abs(z)
    return Forward(psi, t, (dz / z).imag,
                   bool(float(np.min(size)) <= 1e-12 * float(np.max(size))))


def build_table(frame: Frame, size: int, forward: Forward | None = None) -> Table:
    """Tabulate ``psi(phi)`` on ``phi_j = -pi + j h``, ``h = 2 pi / size``, as ``G_j, H_j``.

    Notes
    -----
    With ``T_j = psi(phi_j) - phi_j`` and ``D_j = T_{j+1} - T_j``, linear interpolation in cell
    ``j`` is ``psi = phi + T_j + D_j (phi + pi - j h) / h = G_j phi + H_j`` with
    ``G_j = 1 + D_j / h`` and ``H_j = T_j + D_j (size/2 - j)``; the runtime cost is two table
    reads, one multiply and one add.  The seam ``phi = +-pi`` maps onto ``psi = +-pi``
    (``T_0 = T_size = 0``), so the output needs no wrap; the end cells are nudged by a few ulps
    so that the output stays in ``(-pi, pi]``.  The nodes are found by Newton's method from
    the cubic Hermite interpolation of the ``forward`` grid when given (one step instead of four or
    five).  The
    table's own error is measured at the middle of every cell, where the error
    ``T'' (phi - phi_j) (phi_{j+1} - phi) / 2`` of linear interpolation is largest, and bounded
    by the second differences, whichever is larger.
    """
    h = TWO_PI / size
    nodes: FloatArray = -math.pi + h * np.arange(size + 1, dtype=np.float64)
    psi, dphi = _invert_with_slope(nodes, frame.laurent,
                                   start=None if forward is None else forward.start(nodes))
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
    # The table's own error: compared with the exact inverse at the middle of every cell, and
    # bounded by h^2/8 max|T''| (second differences), whichever is larger.
    # Newton from the cubic Hermite midpoint of the nodes (values psi_j, slopes 1 / phi'):
    # its error is of order h^4 times the fourth derivative, so one step or two.
    inner: FloatArray = -math.pi + h * (np.arange(size, dtype=np.float64) + 0.5)
    gain = 1.0 / dphi
    hermite = 0.5 * (psi[:-1] + psi[1:]) + (h / 8.0) * (gain[:-1] - gain[1:])
    hermite = inner + ((hermite - inner + math.pi) % TWO_PI - math.pi)
    exact = _invert(inner, frame.laurent, start=hermite, verify=False)
    sampled = float(
        np.max(np.abs((table_lookup(inner, table) - exact + math.pi) % TWO_PI - math.pi))
    )
    periodic = np.concatenate([t[-2:-1], t])
    bound = float(np.max(np.abs(np.diff(periodic, 2)))) / 8.0
    return Table(size, slope, intercept, max(sampled, bound) + 1e-15, max_gain)


def _lookup_scalar(phi: float, table: Table) -> float:
    """:func:`table_lookup` of one angle in Python floats (the same IEEE operations)."""
    f = phi * (table.size / TWO_PI)
    f = f + table.size / 2.0
    index = min(max(int(f), 0), table.size)  # int() truncates like astype(np.intp)
    return phi * float(table.slope[index]) + float(table.intercept[index])


def _nudge_seam(table: Table) -> None:
    """Move the end cells by a few ulps of pi so that the output stays inside ``(-pi, pi]``.

    ``phi = -pi`` (from ``atan2(-0.0, x < 0)``) must give ``> -pi`` and ``phi = pi`` at most
    ``pi``; the shift is a few 1e-16 rad and is included in the stated table error.  The four
    end points are looked up one by one in Python floats (:func:`_lookup_scalar`, the same
    operations as the correction; a 2-point numpy lookup costs more in call overhead).
    """
    low = (-math.pi, float(np.nextafter(-math.pi, 0.0)))
    high = (math.pi, float(np.nextafter(math.pi, 0.0)))
    step = float(np.spacing(math.pi)) / 2.0
    start_low = float(table.intercept[0])
    start_high = float(table.intercept[table.size])

    def low_ok() -> bool:
        return all(_lookup_scalar(phi, table) > -math.pi for phi in low)

    def high_ok() -> bool:
        return all(_lookup_scalar(phi, table) <= math.pi for phi in high)

    for k in range(64):
        if low_ok():
            break
        table.intercept[0] = start_low + (k + 1) * step
    for k in range(64):
        if high_ok():
            break
        table.intercept[table.size - 1] = table.intercept[table.size] = start_high - (k + 1) * step
    if not (low_ok() and high_ok()):  # pragma: no cover - a few ulps always suffice
        raise RuntimeError("could not keep the table output inside (-pi, pi]")


def check_monotone(frame: Frame, samples: int, forward: Forward | None = None) -> float:
    """Slope ``d phi / d psi`` of the ellipse-corrected angle: must stay positive, wind once.

    ``forward`` (a :func:`forward_grid` of the frame) supplies the slope when given.
    """
    if forward is None:
        psi = -math.pi + TWO_PI * np.arange(samples) / samples
        z, dz = _laurent_eval(frame.laurent, psi)
        if float(np.min(np.abs(z))) <= 1e-12 * float(np.max(np.abs(z))):
            raise InputError(
                "the fitted signal model passes through the origin; its angle cannot be "
                "inverted"
            )
        slope = (dz / z).imag
    else:
        psi, slope = forward.psi, forward.slope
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


def make_table(
    frame: Frame, size: int | None, tolerance: float, forward: Forward | None = None
) -> Table:
    """The table of ``size`` cells, or of the smallest power of two that meets ``tolerance``.

    Without ``size`` the size follows from the curvature ``max |T''|`` of the ``forward`` grid
    (the interpolation error of a table of ``N`` cells is ``(2 pi / N)^2 max |T''| / 8``) or,
    without one, of a first table of 1024 cells; the table built is then verified and grown
    until its measured error meets ``tolerance``.
    """
    if size is not None:
        table = build_table(frame, size, forward)
        if table.error > tolerance:
            raise InputError(
                f"table_size={size} gives a table error of {table.error:.3g} rad, above "
                f"table_tolerance={tolerance:.3g} rad; use a larger table_size or None"
            )
        return table
    # Estimate the size from the curvature, then verify (and grow).
    probe: Table | None = None
    if forward is None:
        probe = build_table(frame, 1 << 10)
        curvature = (probe.error - 1e-15) / (TWO_PI / (1 << 10)) ** 2 * 8.0  # max |T''|
    else:
        curvature = forward.curvature()
    # a curvature at the rounding floor means none measurable: the smallest table
    needed = TWO_PI * math.sqrt(max(curvature, 0.0) / (8.0 * tolerance))
    size = _MIN_TABLE_SIZE
    while size < needed * 1.1 and size < _MAX_TABLE_SIZE:
        size *= 2
    table = probe if probe is not None and size == 1 << 10 else build_table(frame, size, forward)
    while table.error > tolerance and size < _MAX_TABLE_SIZE:
        size *= 2
        table = build_table(frame, size, forward)
    if table.error > tolerance:
        raise InputError(
            f"no table of up to {_MAX_TABLE_SIZE} cells reaches table_tolerance="
            f"{tolerance:.3g} rad (best {table.error:.3g} rad); the model is too strongly "
            "distorted"
        )
    return table
