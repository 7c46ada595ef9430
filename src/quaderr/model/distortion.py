"""The distortion of a quadrature pair and its forward model.

The signal model (the project's contract, paper eqs. (1)-(4) combined, plus input harmonics)::

    Sin(theta) = B0 + B1 sin(theta + phi_s) + dc cos(theta) + ds sin(theta)
                 + sum_k b_k sin(k theta + beta_k)
    Cos(theta) = A0 + A1 cos(theta + phi_c) + dc cos(theta) + ds sin(theta)
                 + sum_k a_k cos(k theta + alpha_k)

All angles are in radians.  Every scalar field may be a numpy array; all fields of one
:class:`Distortion` broadcast to one common *batch shape*, and every function of the package
returns arrays with that leading batch shape.
"""

from __future__ import annotations

import cmath
import math
import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError

__all__ = ["SCALAR_FIELDS", "Distortion"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

#: Names of the scalar (batchable) fields, in declaration order.
SCALAR_FIELDS: tuple[str, ...] = (
    "cos_offset",
    "sin_offset",
    "cos_amplitude",
    "sin_amplitude",
    "cos_phase",
    "sin_phase",
    "common_cos",
    "common_sin",
)

Harmonics = Mapping[int, tuple[Any, Any]]


def _as_float_field(name: str, value: Any) -> float | FloatArray:
    """Validate one scalar field: real, finite, float64 (scalar stays a Python float)."""
    if isinstance(value, bool | np.bool_):
        raise TypeError(f"{name} must be a real number or array of them, got {value!r}")
    if isinstance(value, numbers.Real) and not isinstance(value, np.ndarray):
        number = float(value)
        if not math.isfinite(number):
            raise InputError(f"{name} must be finite, got {number!r}")
        return number
    try:
        array = np.asarray(value)
    except Exception as exc:  # pragma: no cover - exotic objects
        raise TypeError(f"{name} must be a real number or array, got {value!r}") from exc
    if array.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be a real number or array of them, got {value!r}")
    array = array.astype(np.float64)
    if not np.all(np.isfinite(array)):
        bad = float(array[~np.isfinite(array)].ravel()[0])
        raise InputError(f"{name} must be finite, got {bad!r} (in an array of shape {array.shape})")
    if array.ndim == 0:
        return float(array)
    array.setflags(write=False)
    return array


Field = float | FloatArray


def _as_harmonics(name: str, value: Any) -> dict[int, tuple[Field, Field]]:
    """Validate an input-harmonic mapping ``{order k >= 2: (amplitude, phase)}``."""
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise TypeError(f"{name} must be a mapping {{order: (amplitude, phase)}}, got {value!r}")
    result: dict[int, tuple[Field, Field]] = {}
    for order, term in value.items():
        if isinstance(order, bool | np.bool_) or not isinstance(order, numbers.Integral):
            raise TypeError(f"{name} order must be an integer >= 2, got {order!r}")
        if int(order) < 2:
            raise InputError(f"{name} order must be an integer >= 2, got {order!r}")
        try:
            amplitude, phase = term
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"{name}[{order}] must be a pair (amplitude, phase), got {term!r}"
            ) from exc
        result[int(order)] = (
            _as_float_field(f"{name}[{order}] amplitude", amplitude),
            _as_float_field(f"{name}[{order}] phase", phase),
        )
    return dict(sorted(result.items()))


@dataclass(frozen=True, eq=False)
class Distortion:
    """Distortions of a sine/cosine pair (radians throughout).

    Parameters
    ----------
    cos_offset : float or array
        DC offset of Cos, ``A0`` in eq. (2).
    sin_offset : float or array
        DC offset of Sin, ``B0`` in eq. (1).
    cos_amplitude : float or array
        Amplitude of Cos, ``A1`` in eq. (2).  Default 1.
    sin_amplitude : float or array
        Amplitude of Sin, ``B1`` in eq. (1).  Default 1.
    cos_phase : float or array
        Phase shift of Cos, ``phi_c`` in eq. (2), radians.
    sin_phase : float or array
        Phase shift of Sin, ``phi_s`` in eq. (1), radians.
    common_cos : float or array
        Amplitude ``Delta_c`` of the common signal ``Delta_c cos(theta)`` added to both
        channels, eqs. (3)-(4) read literally.
    common_sin : float or array
        Amplitude ``Delta_s`` of the common signal ``Delta_s sin(theta)`` added to both channels.
    cos_harmonics : mapping, optional
        ``{k: (a_k, alpha_k)}``: adds ``a_k cos(k theta + alpha_k)`` to Cos, ``k >= 2``.
    sin_harmonics : mapping, optional
        ``{k: (b_k, beta_k)}``: adds ``b_k sin(k theta + beta_k)`` to Sin, ``k >= 2``.

    Notes
    -----
    In complex form ``z = Cos + i Sin = sum_k gamma_k e^{i k theta}`` with
    (see :meth:`laurent_coefficients`)::

        gamma_0  = A0 + i B0
        gamma_1  = (A1 e^{i phi_c} + B1 e^{i phi_s}) / 2 + (1+i) dc / 2 + (1-i) ds / 2
        gamma_-1 = (A1 e^{-i phi_c} - B1 e^{-i phi_s}) / 2 + (1+i) dc / 2 - (1-i) ds / 2
        gamma_k  = (a_k e^{i alpha_k} + b_k e^{i beta_k}) / 2
        gamma_-k = (a_k e^{-i alpha_k} - b_k e^{-i beta_k}) / 2

    so that theory.md's ``alpha = gamma_1``, ``beta = gamma_-1`` and ``z0 = gamma_0``.
    """

    cos_offset: float | FloatArray = 0.0
    sin_offset: float | FloatArray = 0.0
    cos_amplitude: float | FloatArray = 1.0
    sin_amplitude: float | FloatArray = 1.0
    cos_phase: float | FloatArray = 0.0
    sin_phase: float | FloatArray = 0.0
    common_cos: float | FloatArray = 0.0
    common_sin: float | FloatArray = 0.0
    cos_harmonics: Mapping[int, tuple[Any, Any]] = field(default_factory=dict)
    sin_harmonics: Mapping[int, tuple[Any, Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in SCALAR_FIELDS:
            object.__setattr__(self, name, _as_float_field(name, getattr(self, name)))
        object.__setattr__(
            self, "cos_harmonics", _as_harmonics("cos_harmonics", self.cos_harmonics)
        )
        object.__setattr__(
            self, "sin_harmonics", _as_harmonics("sin_harmonics", self.sin_harmonics)
        )
        shapes = [np.shape(getattr(self, name)) for name in SCALAR_FIELDS]
        for mapping in (self.cos_harmonics, self.sin_harmonics):
            for amplitude, phase in mapping.values():
                shapes += [np.shape(amplitude), np.shape(phase)]
        try:
            batch_shape = np.broadcast_shapes(*shapes)
        except ValueError as exc:
            described = {
                name: np.shape(getattr(self, name))
                for name in SCALAR_FIELDS
                if np.shape(getattr(self, name))
            }
            raise InputError(
                f"Distortion fields must broadcast to one batch shape, got shapes {described} "
                "(harmonic terms included)"
            ) from exc
        object.__setattr__(self, "_batch_shape", batch_shape)

    # ------------------------------------------------------------------ structure
    @property
    def batch_shape(self) -> tuple[int, ...]:
        """Common broadcast shape of all fields (``()`` for a single distortion)."""
        return self._batch_shape  # type: ignore[attr-defined]

    @property
    def max_order(self) -> int:
        """Highest harmonic order ``K`` of the complex signal (1 without input harmonics)."""
        orders = [*self.cos_harmonics, *self.sin_harmonics]
        return max(orders, default=1)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Distortion):
            return NotImplemented
        if set(self.cos_harmonics) != set(other.cos_harmonics) or set(
            self.sin_harmonics
        ) != set(other.sin_harmonics):
            return False
        pairs = [(getattr(self, n), getattr(other, n)) for n in SCALAR_FIELDS]
        for mine, theirs in ((self.cos_harmonics, other.cos_harmonics),
                             (self.sin_harmonics, other.sin_harmonics)):
            for order in mine:
                pairs += [(mine[order][0], theirs[order][0]), (mine[order][1], theirs[order][1])]
        return all(np.array_equal(a, b) for a, b in pairs)

    __hash__ = None  # type: ignore[assignment]

    def replace(self, **changes: Any) -> Distortion:
        """Return a copy with some fields replaced (unknown names raise TypeError)."""
        valid = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - valid)
        if unknown:
            raise TypeError(
                f"unknown Distortion field(s) {unknown}; valid fields are {sorted(valid)}"
            )
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        values.update(changes)
        return Distortion(**values)

    def __getitem__(self, index: Any) -> Distortion:
        """Select members of a batch with numpy indexing."""
        shape = self.batch_shape

        def pick(value: Any) -> Any:
            return np.broadcast_to(value, shape)[index].copy()

        changes: dict[str, Any] = {name: pick(getattr(self, name)) for name in SCALAR_FIELDS}
        changes["cos_harmonics"] = {
            k: (pick(a), pick(p)) for k, (a, p) in self.cos_harmonics.items()
        }
        changes["sin_harmonics"] = {
            k: (pick(a), pick(p)) for k, (a, p) in self.sin_harmonics.items()
        }
        return Distortion(**changes)

    # ------------------------------------------------------------------ forward model
    def laurent_coefficients(self) -> ComplexArray:
        """Coefficients ``gamma_k`` of ``z = Cos + i Sin = sum_{k=-K}^{K} gamma_k e^{ik theta}``.

        Returns
        -------
        ndarray, complex, shape ``(*batch_shape, 2K + 1)``
            ``gamma[..., j]`` is ``gamma_{j-K}``.

        Notes
        -----
        Uses ``cos x = (e^{ix} + e^{-ix})/2`` and ``i sin x = (e^{ix} - e^{-ix})/2``; see the
        class docstring for the individual terms.
        """
        order = self.max_order
        shape = self.batch_shape
        if shape == ():
            return self._laurent_single(order)
        gamma = np.zeros((*shape, 2 * order + 1), dtype=np.complex128)
        a1 = np.asarray(self.cos_amplitude)
        b1 = np.asarray(self.sin_amplitude)
        e_c = np.exp(1j * np.asarray(self.cos_phase))
        e_s = np.exp(1j * np.asarray(self.sin_phase))
        dc = np.asarray(self.common_cos)
        ds = np.asarray(self.common_sin)
        gamma[..., order] = np.asarray(self.cos_offset) + 1j * np.asarray(self.sin_offset)
        gamma[..., order + 1] = (
            0.5 * (a1 * e_c + b1 * e_s) + (0.5 + 0.5j) * dc + (0.5 - 0.5j) * ds
        )
        gamma[..., order - 1] = (
            0.5 * (a1 * np.conj(e_c) - b1 * np.conj(e_s)) + (0.5 + 0.5j) * dc - (0.5 - 0.5j) * ds
        )
        for k, (amplitude, phase) in self.cos_harmonics.items():
            term = np.asarray(amplitude) * np.exp(1j * np.asarray(phase))
            gamma[..., order + k] += 0.5 * term
            gamma[..., order - k] += 0.5 * np.conj(term)
        for k, (amplitude, phase) in self.sin_harmonics.items():
            term = np.asarray(amplitude) * np.exp(1j * np.asarray(phase))
            gamma[..., order + k] += 0.5 * term
            gamma[..., order - k] -= 0.5 * np.conj(term)
        return gamma

    def _laurent_single(self, order: int) -> ComplexArray:
        """:meth:`laurent_coefficients` of a single distortion, in Python complex arithmetic.

        The same formulas term by term (every field is a Python float here), without the
        per-term cost of numpy on 0-d arrays.
        """
        gamma = [0j] * (2 * order + 1)
        a1, b1 = float(self.cos_amplitude), float(self.sin_amplitude)
        e_c = cmath.exp(1j * float(self.cos_phase))
        e_s = cmath.exp(1j * float(self.sin_phase))
        dc, ds = float(self.common_cos), float(self.common_sin)
        gamma[order] = complex(float(self.cos_offset), float(self.sin_offset))
        gamma[order + 1] = 0.5 * (a1 * e_c + b1 * e_s) + (0.5 + 0.5j) * dc + (0.5 - 0.5j) * ds
        gamma[order - 1] = (
            0.5 * (a1 * e_c.conjugate() - b1 * e_s.conjugate())
            + (0.5 + 0.5j) * dc - (0.5 - 0.5j) * ds
        )
        for k, (amplitude, phase) in self.cos_harmonics.items():
            term = float(amplitude) * cmath.exp(1j * float(phase))
            gamma[order + k] += 0.5 * term
            gamma[order - k] += 0.5 * term.conjugate()
        for k, (amplitude, phase) in self.sin_harmonics.items():
            term = float(amplitude) * cmath.exp(1j * float(phase))
            gamma[order + k] += 0.5 * term
            gamma[order - k] -= 0.5 * term.conjugate()
        return np.array(gamma, dtype=np.complex128)

    @classmethod
    def _trusted(
        cls,
        scalars: tuple[float, ...],
        cos_harmonics: dict[int, tuple[float, float]],
        sin_harmonics: dict[int, tuple[float, float]],
    ) -> Distortion:
        """A single Distortion from fields that already pass ``__post_init__`` unchanged.

        For internal constructors only.  The caller guarantees what the validation would
        establish: ``scalars`` are the :data:`SCALAR_FIELDS` in order, each a finite Python
        float; both mappings are dicts ``{int k >= 2: (finite float, finite float)}`` in
        increasing order of ``k``.  ``__post_init__`` would return every field as given and the
        batch shape ``()``, so it is skipped.
        """
        self = object.__new__(cls)
        for name, value in zip(SCALAR_FIELDS, scalars, strict=True):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "cos_harmonics", cos_harmonics)
        object.__setattr__(self, "sin_harmonics", sin_harmonics)
        object.__setattr__(self, "_batch_shape", ())
        return self

    @classmethod
    def from_laurent(cls, gamma: Mapping[int, complex] | ArrayLike) -> Distortion:
        """The single Distortion (no common signals) with the Laurent coefficients ``gamma``.

        Parameters
        ----------
        gamma : mapping or array_like
            ``{k: gamma_k}`` for ``k = -K..K`` (missing orders are zero), or an array of
            length ``2K + 1`` with ``gamma[j] = gamma_{j-K}`` as :meth:`laurent_coefficients`
            returns it.

        Notes
        -----
        Inverts :meth:`laurent_coefficients` (the common signals are indistinguishable from
        amplitude and phase changes, so they are set to zero)::

            A0 + i B0          = gamma_0
            A1 e^{i phi_c}     = gamma_1 + conj(gamma_-1)
            B1 e^{i phi_s}     = gamma_1 - conj(gamma_-1)
            a_k e^{i alpha_k}  = gamma_k + conj(gamma_-k)      (k >= 2)
            b_k e^{i beta_k}   = gamma_k - conj(gamma_-k)

        An order ``k >= 2`` appears in the harmonic mappings when ``gamma_k`` or
        ``gamma_-k`` is given (also when it is zero).
        """
        if isinstance(gamma, Mapping):
            g = {int(k): complex(v) for k, v in gamma.items()}
        else:
            array = np.asarray(gamma, dtype=np.complex128).ravel()
            if array.size % 2 != 1:
                raise InputError(f"gamma must have an odd length 2K + 1, got {array.size}")
            half = array.size // 2
            g = {j - half: complex(array[j]) for j in range(array.size)}
        order = max([abs(k) for k in g] + [1])
        z0 = g.get(0, 0j)
        cos_f = g.get(1, 0j) + g.get(-1, 0j).conjugate()
        sin_f = g.get(1, 0j) - g.get(-1, 0j).conjugate()
        cos_h: dict[int, tuple[float, float]] = {}
        sin_h: dict[int, tuple[float, float]] = {}
        for k in range(2, order + 1):
            if k not in g and -k not in g:
                continue
            a = g.get(k, 0j) + g.get(-k, 0j).conjugate()
            b = g.get(k, 0j) - g.get(-k, 0j).conjugate()
            cos_h[k] = (abs(a), math.atan2(a.imag, a.real))
            sin_h[k] = (abs(b), math.atan2(b.imag, b.real))
        scalars = (
            z0.real, z0.imag, abs(cos_f), abs(sin_f), math.atan2(cos_f.imag, cos_f.real),
            math.atan2(sin_f.imag, sin_f.real), 0.0, 0.0,
        )
        values = [*scalars, *(v for pair in (*cos_h.values(), *sin_h.values()) for v in pair)]
        if all(math.isfinite(v) for v in values):
            # Python floats, all finite; int orders >= 2 in increasing order: exactly what the
            # validation of __post_init__ returns unchanged, so it is skipped.
            return cls._trusted(scalars, cos_h, sin_h)
        return cls(  # not finite: the validation raises the usual error naming the field
            cos_offset=scalars[0],
            sin_offset=scalars[1],
            cos_amplitude=scalars[2],
            sin_amplitude=scalars[3],
            cos_phase=scalars[4],
            sin_phase=scalars[5],
            cos_harmonics=cos_h,
            sin_harmonics=sin_h,
        )

    def signals(self, theta: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Evaluate ``(Sin, Cos)`` at the angles ``theta`` (radians), eqs. (1)-(4).

        Parameters
        ----------
        theta : array_like, shape ``(..., n_samples)`` or scalar
            Angles in radians.  Samples lie on the last axis; the batch shape of the
            distortion broadcasts against the *leading* axes of ``theta``.

        Returns
        -------
        sin, cos : ndarray
            The two channels, shape ``broadcast(batch_shape + (1,), theta.shape)``; for a
            scalar ``theta`` the shape is ``batch_shape``.  A single distortion and a 1-D
            ``theta`` give arrays of ``theta``'s shape; a batch ``(B,)`` and ``theta`` of
            shape ``(n,)`` give ``(B, n)``; ``theta`` of shape ``(B, n)`` pairs row ``b``
            with member ``b``.
        """
        angles = _check_theta(theta)
        full = self.output_shape(angles.shape)
        expand = (..., None) if angles.ndim else (...,)

        def p(value: Any) -> Any:
            return np.asarray(value)[expand]

        sin = (
            p(self.sin_offset)
            + p(self.sin_amplitude) * np.sin(angles + p(self.sin_phase))
            + p(self.common_cos) * np.cos(angles)
            + p(self.common_sin) * np.sin(angles)
        )
        cos = (
            p(self.cos_offset)
            + p(self.cos_amplitude) * np.cos(angles + p(self.cos_phase))
            + p(self.common_cos) * np.cos(angles)
            + p(self.common_sin) * np.sin(angles)
        )
        for k, (amplitude, phase) in self.sin_harmonics.items():
            sin = sin + p(amplitude) * np.sin(k * angles + p(phase))
        for k, (amplitude, phase) in self.cos_harmonics.items():
            cos = cos + p(amplitude) * np.cos(k * angles + p(phase))
        return (
            np.broadcast_to(sin, full).astype(np.float64),
            np.broadcast_to(cos, full).astype(np.float64),
        )

    def output_shape(self, theta_shape: tuple[int, ...]) -> tuple[int, ...]:
        """Shape of a per-sample result for angles of shape ``theta_shape``.

        The batch shape broadcasts against the leading axes of ``theta``:
        ``broadcast(batch_shape + (1,), theta_shape)``, or ``batch_shape`` for a scalar.
        """
        if not theta_shape:
            return self.batch_shape
        try:
            return np.broadcast_shapes((*self.batch_shape, 1), tuple(theta_shape))
        except ValueError:
            raise InputError(
                f"theta of shape {tuple(theta_shape)} does not broadcast with the batch shape "
                f"{self.batch_shape} (the batch pairs with theta's leading axes; samples lie on "
                "the last axis)"
            ) from None

    def describe(self) -> dict[str, Any]:
        """Plain-Python dictionary of the fields (arrays become lists), for JSON output."""

        def plain(value: Any) -> Any:
            return np.asarray(value).tolist()

        out: dict[str, Any] = {name: plain(getattr(self, name)) for name in SCALAR_FIELDS}
        out["cos_harmonics"] = {
            str(k): [plain(a), plain(p)] for k, (a, p) in self.cos_harmonics.items()
        }
        out["sin_harmonics"] = {
            str(k): [plain(a), plain(p)] for k, (a, p) in self.sin_harmonics.items()
        }
        return out


def _check_theta(theta: ArrayLike, name: str = "theta") -> FloatArray:
    """Validate angles: real and finite, returned as float64."""
    raw = np.asarray(theta)
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be real numbers, got dtype {raw.dtype} ({theta!r:.80})")
    angles = raw.astype(np.float64, copy=False)
    # A finite sum proves every value finite (nan and inf propagate) without an n-sized mask;
    # only an infinite or nan sum (or an overflowing one) needs the elementwise look.
    if not np.isfinite(np.add.reduce(angles, axis=None)) and not np.all(np.isfinite(angles)):
        bad = float(angles[~np.isfinite(angles)].ravel()[0])
        raise InputError(f"{name} must be finite, got {bad!r}")
    return angles
