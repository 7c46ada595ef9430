"""The equations of the paper, as data: each one as printed and, where that is wrong, corrected.

The paper is M. Alič, "The course of error due to distortion of input signal to the atan2
function" (a copy with provenance lives in ``docs/paper/`` of the repository).  Its error series
have the sine form of its eq. (7)::

    eps(theta) = C0 + sum_n C_n sin(s n theta + phi_n)

where ``s`` is 1 (odd and even harmonics) or 2 (even harmonics only).  Every formula here is a
function of the paper's own symbols (``k``, ``A0``, ``phi_s``, ``Delta_c``, ...) and returns the
error in **radians**: the paper's factor ``180/pi`` is dropped, and its ``90°`` and ``45°`` become
``pi/2`` and ``pi/4``.  Nothing in this module decides whether a formula is right; that is
computed by :mod:`quaderr.paper.verification` against the exact model.

Symbols map onto :class:`~quaderr.model.Distortion` as stated by each entry.  Eqs. (3)-(4)
are read literally with the amplitude ``A1`` kept: ``Sin = A1 sin(theta) + Delta_c cos(theta) +
Delta_s sin(theta)`` and ``Cos = A1 cos(theta) + Delta_c cos(theta) + Delta_s sin(theta)``, which
is the package's ``common_cos`` / ``common_sin`` (theory.md section 2 shows that this is the only
linear reading under which eq. (26) holds).

Conventions of every formula: parameters broadcast to a batch shape, ``theta`` carries the
samples on its last axis, and the result has shape ``broadcast(batch_shape + (1,), theta.shape)``
(``batch_shape`` for a scalar ``theta``), the same rule as :meth:`Distortion.signals`.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr.model.distortion import Distortion

__all__ = [
    "EQUATIONS",
    "DomainError",
    "PaperEquation",
    "SeriesCoefficients",
    "equation",
    "equation_ids",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
Params = Mapping[str, ArrayLike]

#: Highest number of series terms any formula sums (guards against runaway memory).
MAX_TERMS = 100_000


class DomainError(ValueError):
    """A formula was evaluated outside the validity domain the paper states for it."""


@dataclass(frozen=True)
class SeriesCoefficients:
    """DC and complex term coefficients of a series ``C0 + sum_n Im(H_n e^{i s n theta})``.

    Attributes
    ----------
    dc : ndarray, shape ``batch_shape``
        ``C0`` in radians.
    terms : ndarray, complex, shape ``(*batch_shape, n_terms)``
        ``terms[..., n-1] = H_n = C_n e^{i phi_n}`` of the ``n``-th term, which is the
        harmonic of order ``step * n``.
    step : int
        Harmonic order of the first term (1 or 2).
    """

    dc: FloatArray
    terms: ComplexArray
    step: int

    def harmonics(self, n_harmonics: int) -> ComplexArray:
        """Coefficients by harmonic *order* 1..n_harmonics (zeros where the series has none)."""
        shape = self.terms.shape[:-1]
        out = np.zeros((*shape, n_harmonics), dtype=np.complex128)
        n_used = min(self.terms.shape[-1], n_harmonics // self.step)
        if n_used:
            out[..., self.step - 1 : self.step * n_used : self.step] = self.terms[..., :n_used]
        return out

    def evaluate(self, theta: ArrayLike) -> FloatArray:
        """Sum the series at ``theta`` (samples on the last axis), radians."""
        angles = np.asarray(theta, dtype=np.float64)
        expand = (..., None) if angles.ndim else (...,)
        dc = np.asarray(self.dc)[expand]
        total = np.zeros(np.broadcast_shapes(np.shape(dc), angles.shape), dtype=np.complex128)
        base = np.exp(1j * self.step * angles)
        # Horner in w = e^{i s theta}: sum_n H_n w^n = w (H_1 + w (H_2 + ...)).
        with np.errstate(invalid="ignore", over="ignore"):
            for index in range(self.terms.shape[-1] - 1, -1, -1):
                term = self.terms[(..., index, *((None,) if angles.ndim else ()))]
                total = (total + term) * base
        return np.asarray(dc + total.imag, dtype=np.float64)


# ---------------------------------------------------------------- one formula
SeriesFn = Callable[[dict[str, FloatArray], int], SeriesCoefficients]
ClosedFn = Callable[[FloatArray, dict[str, FloatArray]], FloatArray]


@dataclass(frozen=True)
class Formula:
    """One formula: either a truncatable series or a closed expression in theta."""

    text: str
    series: SeriesFn | None = None
    closed: ClosedFn | None = None


@dataclass(frozen=True)
class PaperEquation:
    """One claim of the paper.

    Attributes
    ----------
    id : str
        Registry key, e.g. ``"13"``, ``"21a"`` (first branch of eq. (21)), ``"25"`` (the phase
        rule after eq. (25)).
    number : str
        How the paper labels it, e.g. ``"(21), A0/A1 <= -1"``.
    description : str
        One line.
    symbols : dict
        The paper's symbols mapped onto :class:`Distortion` fields, as text.
    parameters : tuple of str
        Names of the keys ``params`` must hold (empty for the limit cases).
    domain_text : str
        The validity domain in words; :class:`DomainError` messages quote it.
    convergence : {"geometric", "conditional", "closed"}
        ``geometric`` series converge like ``r^n`` inside the domain (``r = series_ratio``),
        except on its boundary ``r = 1``; ``conditional`` ones have ``~1/n`` coefficients (a
        jump in the error); ``closed`` is a formula in theta without a series.
    limit : str or None
        For limit cases, the limit taken (e.g. ``"k -> inf"``).
    typos : str
        Typographic slips of the print that do not change any value (kept as data).
    """

    id: str
    number: str
    description: str
    symbols: Mapping[str, str]
    parameters: tuple[str, ...]
    domain_text: str
    convergence: Literal["geometric", "conditional", "closed"]
    printed_formula: Formula
    corrected_formula: Formula | None
    _domain: Callable[[dict[str, FloatArray]], NDArray[np.bool_]] = field(repr=False)
    _distortion: Callable[[dict[str, FloatArray]], Distortion] = field(repr=False)
    _ratio: Callable[[dict[str, FloatArray]], FloatArray] | None = field(
        default=None, repr=False
    )
    limit: str | None = None
    typos: str = ""

    # ------------------------------------------------------------ parameters
    @property
    def has_correction(self) -> bool:
        """True when the registry holds a corrected formula (the printed one is suspect)."""
        return self.corrected_formula is not None

    @property
    def step(self) -> int:
        """Harmonic order of the first series term (2 for even-harmonic series)."""
        probe = self._probe()
        formula = self.printed_formula
        if formula.series is None:
            return 1
        return formula.series(probe, 1).step

    def _probe(self) -> dict[str, FloatArray]:
        return {name: np.asarray(1.0) for name in self.parameters}

    def check_params(self, params: Params | None) -> dict[str, FloatArray]:
        """Validate ``params``: exactly the entry's symbols, real and finite, broadcastable."""
        given = dict(params or {})
        missing = [name for name in self.parameters if name not in given]
        unknown = sorted(set(given) - set(self.parameters))
        if missing or unknown:
            expected = ", ".join(self.parameters) if self.parameters else "none (a limit case)"
            problems = []
            if missing:
                problems.append(f"missing {missing}")
            if unknown:
                problems.append(f"unknown {unknown}")
            raise ValueError(
                f"eq. {self.id} params: {'; '.join(problems)}; it takes: {expected}"
            )
        out: dict[str, FloatArray] = {}
        for name in self.parameters:
            value = np.asarray(given[name])
            if value.dtype.kind not in "iuf":
                raise TypeError(f"eq. {self.id} parameter {name} must be real, got {given[name]!r}")
            value = value.astype(np.float64)
            if not np.all(np.isfinite(value)):
                raise ValueError(
                    f"eq. {self.id} parameter {name} must be finite, got {given[name]!r}"
                )
            out[name] = value
        try:
            shape = np.broadcast_shapes(*(v.shape for v in out.values()))
        except ValueError:
            shapes = {k: v.shape for k, v in out.items()}
            raise ValueError(
                f"eq. {self.id} parameters must broadcast to one shape, got {shapes}"
            ) from None
        return {k: np.broadcast_to(v, shape) for k, v in out.items()}

    def in_domain(self, params: Params | None = None) -> NDArray[np.bool_]:
        """Boolean array: which parameter sets lie inside the stated validity domain."""
        values = self.check_params(params)
        return np.asarray(self._domain(values), dtype=bool)

    def _checked(self, params: Params | None) -> dict[str, FloatArray]:
        values = self.check_params(params)
        inside = np.asarray(self._domain(values), dtype=bool)
        if not np.all(inside):
            bad_index = tuple(np.argwhere(~inside)[0]) if inside.ndim else ()
            bad = {k: float(v[bad_index]) for k, v in values.items()}
            raise DomainError(
                f"eq. {self.id} is stated only for {self.domain_text}; got {bad}"
            )
        return values

    def distortion(self, params: Params | None = None) -> Distortion:
        """The :class:`Distortion` (batch) that the paper's symbols describe."""
        return self._distortion(self.check_params(params))

    def series_ratio(self, params: Params | None = None) -> FloatArray:
        """Geometric convergence ratio ``|r|`` of the (corrected) series; 1 for conditional ones."""
        values = self.check_params(params)
        shape = np.broadcast_shapes(*(v.shape for v in values.values())) if values else ()
        if self._ratio is None:
            return np.ones(shape)
        return np.broadcast_to(np.asarray(self._ratio(values), dtype=np.float64), shape)

    # ------------------------------------------------------------ evaluation
    def printed(
        self, theta: ArrayLike, params: Params | None = None, n_terms: int = 15
    ) -> FloatArray:
        """The formula exactly as printed (typos included), truncated to ``n_terms``; radians.

        Raises :class:`DomainError` outside the stated domain, ValueError for ``n_terms < 1``.
        """
        return self._evaluate(self.printed_formula, theta, params, n_terms)

    def corrected(
        self, theta: ArrayLike, params: Params | None = None, n_terms: int = 15
    ) -> FloatArray:
        """The right formula in the same series form (the printed one where it has no erratum)."""
        formula = self.corrected_formula or self.printed_formula
        return self._evaluate(formula, theta, params, n_terms)

    def printed_coefficients(self, params: Params | None, n_terms: int) -> SeriesCoefficients:
        """Series coefficients of the printed formula (series entries only)."""
        return self._coefficients(self.printed_formula, params, n_terms)

    def corrected_coefficients(self, params: Params | None, n_terms: int) -> SeriesCoefficients:
        """Series coefficients of the corrected formula (series entries only)."""
        return self._coefficients(self.corrected_formula or self.printed_formula, params, n_terms)

    def _coefficients(
        self, formula: Formula, params: Params | None, n_terms: int
    ) -> SeriesCoefficients:
        count = _check_terms(n_terms)
        values = self._checked(params)
        if formula.series is None:
            raise ValueError(f"eq. {self.id} is a closed formula in theta, not a series")
        return formula.series(values, count)

    def _evaluate(
        self, formula: Formula, theta: ArrayLike, params: Params | None, n_terms: int
    ) -> FloatArray:
        count = _check_terms(n_terms)
        values = self._checked(params)
        angles = _check_theta(theta)
        if formula.closed is not None:
            shape = np.broadcast_shapes(*(v.shape for v in values.values())) if values else ()
            expand = (..., None) if angles.ndim else (...,)
            full = np.broadcast_shapes((*shape, 1) if angles.ndim else shape, angles.shape)
            return np.broadcast_to(
                formula.closed(angles, {k: v[expand] for k, v in values.items()}), full
            ).astype(np.float64)
        assert formula.series is not None
        return formula.series(values, count).evaluate(angles)


def _check_terms(n_terms: object) -> int:
    if isinstance(n_terms, bool | np.bool_) or not isinstance(n_terms, numbers.Integral):
        raise TypeError(f"n_terms must be an integer >= 1, got {n_terms!r}")
    if not 1 <= int(n_terms) <= MAX_TERMS:
        raise ValueError(f"n_terms must be an integer in [1, {MAX_TERMS}], got {n_terms!r}")
    return int(n_terms)


def _check_theta(theta: ArrayLike) -> FloatArray:
    angles = np.asarray(theta)
    if angles.dtype.kind not in "iuf":
        raise TypeError(f"theta must be real numbers, got dtype {angles.dtype}")
    angles = angles.astype(np.float64)
    if not np.all(np.isfinite(angles)):
        raise ValueError("theta must be finite")
    return angles


# ---------------------------------------------------------------- building blocks
def _n(count: int) -> FloatArray:
    return np.arange(1, count + 1, dtype=np.float64)


def _series(
    dc: ArrayLike,
    magnitude: Callable[[FloatArray], ArrayLike],
    phase_per_term: ArrayLike,
    count: int,
    step: int,
    extra_phase: Callable[[FloatArray], ArrayLike] | None = None,
) -> SeriesCoefficients:
    """Build ``H_n = magnitude(n) e^{i (n phase_per_term + extra_phase(n))}`` on the batch."""
    n = _n(count)
    phase = np.asarray(phase_per_term, dtype=np.float64)[..., None] * n
    if extra_phase is not None:
        phase = phase + np.asarray(extra_phase(n))
    mag = np.asarray(magnitude(n), dtype=np.float64)
    with np.errstate(invalid="ignore"):
        terms = np.where(mag == 0.0, 0.0, mag * np.exp(1j * phase)).astype(np.complex128)
    shape = np.broadcast_shapes(np.shape(dc), terms.shape[:-1])
    return SeriesCoefficients(
        dc=np.broadcast_to(np.asarray(dc, dtype=np.float64), shape).copy(),
        terms=np.broadcast_to(terms, (*shape, count)).copy(),
        step=step,
    )


def _power(base: FloatArray, n: FloatArray) -> FloatArray:
    """``base[..., None] ** n`` with 0**n = 0 and overflow left to inf (flagged later)."""
    with np.errstate(over="ignore", invalid="ignore"):
        return np.asarray(np.asarray(base)[..., None] ** n, dtype=np.float64)


def _all(values: dict[str, FloatArray]) -> NDArray[np.bool_]:
    shape = np.broadcast_shapes(*(v.shape for v in values.values())) if values else ()
    return np.ones(shape, dtype=bool)


_HALF_PI = 0.5 * math.pi
_QUARTER_PI = 0.25 * math.pi
_SQRT_HALF = math.sqrt(0.5)

# ---------------------------------------------------------------- eq. (8), (12), (18), (20), (24)


def _eq8(theta: FloatArray, _: dict[str, FloatArray]) -> FloatArray:
    t = np.mod(theta, 2 * math.pi)
    return np.where(t < math.pi, _HALF_PI - t, 1.5 * math.pi - t)


def _sawtooth(dc: float, sign: float, phase: float, step: int) -> SeriesFn:
    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        return _series(dc, lambda n: sign * 1.0 / n, phase, count, step)

    return build


def _sawtooth2(dc: float, phase: float, step: int) -> SeriesFn:
    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        return _series(dc, lambda n: 2.0 / n, phase, count, step)

    return build


# ---------------------------------------------------------------- eq. (13), (14)
def _amplitude_series(q_of: Callable[[dict[str, FloatArray]], FloatArray]) -> SeriesFn:
    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        q = q_of(values)
        return _series(np.zeros(q.shape), lambda n: _power(q, n) / n, 0.0, count, 2)

    return build


def _q_k(v: dict[str, FloatArray]) -> FloatArray:
    return (v["k"] - 1.0) / (v["k"] + 1.0)


def _q_b1a1(v: dict[str, FloatArray]) -> FloatArray:
    return (v["B1"] - v["A1"]) / (v["B1"] + v["A1"])


# ---------------------------------------------------------------- eq. (19)
def _phase_series(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
    ps, pc = values["phi_s"], values["phi_c"]
    t = np.tan(0.5 * (ps - pc))
    return _series(0.5 * (ps + pc), lambda n: _power(t, n) / n, _HALF_PI + ps + pc, count, 2)


# ---------------------------------------------------------------- eq. (21)-(23)
def _offset_series(
    ratio_of: Callable[[dict[str, FloatArray]], FloatArray],
    kind: Literal["inner", "outer"],
    phase: float,
    alternating: bool = False,
) -> SeriesFn:
    """``sum (+-1)^n (1/n) f_n(x) sin(n theta + n phase)`` with ``f_n = x^n`` or ``2 - |x|^-n``."""

    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        x = ratio_of(values)

        def magnitude(n: FloatArray) -> FloatArray:
            if kind == "inner":
                mag = _power(x, n)
            else:
                with np.errstate(divide="ignore"):
                    mag = 2.0 - _power(np.abs(x), -n)
            sign = (-1.0) ** n if alternating else 1.0
            return np.asarray(sign * mag / n)

        return _series(np.zeros(x.shape), magnitude, phase, count, 1)

    return build


def _x_a(v: dict[str, FloatArray]) -> FloatArray:
    return v["A0"] / v["A1"]


def _y_b(v: dict[str, FloatArray]) -> FloatArray:
    return v["B0"] / v["B1"]


def _s_eq(v: dict[str, FloatArray]) -> FloatArray:
    return math.sqrt(2.0) * v["A0"] / v["A1"]


# ---------------------------------------------------------------- eq. (26), (27), phase rule
def _common_series(
    delta_name: str, *, square: bool, dc_sign: float, phase_sign: float
) -> SeriesFn:
    """Eqs. (26)/(27): ``dc + sum (1/n) rho^n sin(2n theta + n(90° + sign atan((D+A1)/A1)))``.

    ``square`` selects ``2 A1^2`` (right) or ``2 A1`` (printed) under the square root.
    """

    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        delta, a1 = values[delta_name], values["A1"]
        constant = 2.0 * a1**2 if square else 2.0 * a1
        with np.errstate(invalid="ignore"):
            rho = delta / np.sqrt(delta**2 + 2.0 * a1 * delta + constant)
        dc = np.arctan(dc_sign * delta / (delta + 2.0 * a1))
        psi = _HALF_PI + phase_sign * np.arctan((delta + a1) / a1)
        return _series(dc, lambda n: _power(rho, n) / n, psi, count, 2)

    return build


def _rho_common(delta_name: str) -> Callable[[dict[str, FloatArray]], FloatArray]:
    def ratio(v: dict[str, FloatArray]) -> FloatArray:
        delta, a1 = v[delta_name], v["A1"]
        return np.abs(delta) / np.sqrt((delta + a1) ** 2 + a1**2)

    return ratio


def _phase_rule(*, printed: bool) -> SeriesFn:
    """Eq. (25) and the sentence after it, applied to the Delta_c harmonics of eq. (26).

    The sine/cosine components ``C_ns = C_n cos(phi_n)``, ``C_nc = C_n sin(phi_n)`` are those of
    the corrected eq. (26); the amplitude is ``sqrt(C_ns^2 + C_nc^2)`` and the phase is
    ``atan(C_ns / C_ns)`` as printed, or ``atan2(C_nc, C_ns)`` corrected.
    """
    source = _common_series("Delta_c", square=True, dc_sign=1.0, phase_sign=1.0)

    def build(values: dict[str, FloatArray], count: int) -> SeriesCoefficients:
        exact = source(values, count)
        c_s, c_c = exact.terms.real, exact.terms.imag
        amplitude = np.hypot(c_s, c_c)
        with np.errstate(invalid="ignore", divide="ignore"):
            phase = np.arctan(c_s / c_s) if printed else np.arctan2(c_c, c_s)
        terms = np.where(amplitude == 0.0, 0.0, amplitude * np.exp(1j * phase))
        return SeriesCoefficients(dc=exact.dc, terms=terms.astype(np.complex128), step=2)

    return build


# ---------------------------------------------------------------- distortions
def _d_amplitude_k(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(sin_amplitude=v["k"], cos_amplitude=1.0)


def _d_amplitudes(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(sin_amplitude=v["B1"], cos_amplitude=v["A1"])


def _d_phases(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(sin_phase=v["phi_s"], cos_phase=v["phi_c"])


def _d_cos_offset(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(cos_offset=v["A0"], cos_amplitude=v["A1"], sin_amplitude=v["A1"])


def _d_sin_offset(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(sin_offset=v["B0"], sin_amplitude=v["B1"], cos_amplitude=v["B1"])


def _d_equal_offsets(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(
        cos_offset=v["A0"], sin_offset=v["A0"], cos_amplitude=v["A1"], sin_amplitude=v["A1"]
    )


def _d_common_cos(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(common_cos=v["Delta_c"], cos_amplitude=v["A1"], sin_amplitude=v["A1"])


def _d_common_sin(v: dict[str, FloatArray]) -> Distortion:
    return Distortion(common_sin=v["Delta_s"], cos_amplitude=v["A1"], sin_amplitude=v["A1"])


def _fixed(d: Distortion) -> Callable[[dict[str, FloatArray]], Distortion]:
    return lambda _v: d


# ---------------------------------------------------------------- the registry
def _entries() -> tuple[PaperEquation, ...]:
    amp = {"k": "sin_amplitude / cos_amplitude (cos_amplitude = 1)"}
    amps = {"B1": "sin_amplitude", "A1": "cos_amplitude"}
    phases = {"phi_s": "sin_phase", "phi_c": "cos_phase"}
    cos_off = {"A0": "cos_offset", "A1": "cos_amplitude = sin_amplitude"}
    sin_off = {"B0": "sin_offset", "B1": "sin_amplitude = cos_amplitude"}
    eq_off = {"A0": "cos_offset = sin_offset", "A1": "cos_amplitude = sin_amplitude"}
    com_c = {"Delta_c": "common_cos", "A1": "cos_amplitude = sin_amplitude"}
    com_s = {"Delta_s": "common_sin", "A1": "cos_amplitude = sin_amplitude"}
    x_a = "A0/A1"
    y_b = "B0/B1"
    pos_a1 = lambda v: v["A1"] > 0  # noqa: E731
    pos_b1 = lambda v: v["B1"] > 0  # noqa: E731
    # The limits are exact distortions: only the ratios matter, so k -> inf is A1 = 0.
    k_inf = Distortion(sin_amplitude=1.0, cos_amplitude=0.0)
    return (
        PaperEquation(
            id="8",
            number="(8)",
            description="error in the worst case k = B1/A1 -> inf (Fig. 1), piecewise linear",
            symbols={"k": "sin_amplitude / cos_amplitude -> inf"},
            parameters=(),
            domain_text="the limit k -> inf, theta not a multiple of 180° (the jumps)",
            convergence="closed",
            printed_formula=Formula(
                "eps = 90° - theta, theta in {0°, 180°}; 270° - theta, theta in "
                "{180°, 360°}",
                closed=_eq8,
            ),
            corrected_formula=None,
            _domain=_all,
            _distortion=_fixed(k_inf),
            limit="k -> inf",
            typos="the open intervals (0°, 180°), (180°, 360°) are printed as sets {0°, 180°}, "
            "{180°, 360°}",
        ),
        PaperEquation(
            id="12",
            number="(12)",
            description="Fourier series of the k -> inf error of Fig. 1",
            symbols={"k": "sin_amplitude / cos_amplitude -> inf"},
            parameters=(),
            domain_text="the limit k -> inf",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n sin(2n theta)", series=_sawtooth(0.0, 1.0, 0.0, 2)
            ),
            corrected_formula=None,
            _domain=_all,
            _distortion=_fixed(k_inf),
            limit="k -> inf",
        ),
        PaperEquation(
            id="13",
            number="(13)",
            description="amplitude ratio k = B1/A1: even harmonics q^n/n, q = (k-1)/(k+1)",
            symbols=amp,
            parameters=("k",),
            domain_text="k > 0",
            convergence="geometric",
            printed_formula=Formula(
                "eps(k) = (180/pi) sum 1/n ((k-1)/(k+1))^n sin(2n theta)",
                series=_amplitude_series(_q_k),
            ),
            corrected_formula=None,
            _domain=lambda v: v["k"] > 0,
            _distortion=_d_amplitude_k,
            _ratio=lambda v: np.abs(_q_k(v)),
        ),
        PaperEquation(
            id="14",
            number="(14)",
            description="eq. (13) with k written as the amplitude ratio B1/A1",
            symbols=amps,
            parameters=("B1", "A1"),
            domain_text=(
                "B1/A1 >= 0 (as printed), with A1 > 0 (an amplitude, positive in eqs. (1)-(2); "
                "with both amplitudes negative the printed series is off by 180 deg)"
            ),
            convergence="geometric",
            printed_formula=Formula(
                "eps = (180/pi) sum_r 1/n ((B1-A1)/(B1+A1))^n sin(2n theta)",
                series=_amplitude_series(_q_b1a1),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_a1(v) & (v["B1"] / v["A1"] >= 0),
            _distortion=_d_amplitudes,
            _ratio=lambda v: np.abs(_q_b1a1(v)),
            typos="the sum index is printed as r while the terms use n",
        ),
        PaperEquation(
            id="18",
            number="(18)",
            description="error in the limit phi_s -> 90° (Fig. 3)",
            symbols={"phi_s": "sin_phase -> 90°"},
            parameters=(),
            domain_text="the limit phi_s -> 90° (phi_c = 0)",
            convergence="conditional",
            printed_formula=Formula(
                "eps = 45° - (180/pi) sum 1/n sin(2n theta)",
                series=_sawtooth(_QUARTER_PI, -1.0, 0.0, 2),
            ),
            corrected_formula=Formula(
                "eps = 45° + (180/pi) sum 1/n sin(2n theta + 180° n)",
                series=_sawtooth(_QUARTER_PI, 1.0, math.pi, 2),
            ),
            _domain=_all,
            _distortion=_fixed(Distortion(sin_phase=_HALF_PI)),
            limit="phi_s -> 90°",
        ),
        PaperEquation(
            id="19",
            number="(19)",
            description="phase shifts phi_s, phi_c: DC (phi_s+phi_c)/2, even harmonics tan^n/n",
            symbols=phases,
            parameters=("phi_s", "phi_c"),
            domain_text="phi_s - phi_c in [-90°, 90°]",
            convergence="geometric",
            printed_formula=Formula(
                "eps = (phi_s+phi_c)/2 + (180/pi) sum 1/n tan^n((phi_s-phi_c)/2) "
                "sin(2n theta + n(90° + phi_s + phi_c))",
                series=_phase_series,
            ),
            corrected_formula=None,
            _domain=lambda v: np.abs(v["phi_s"] - v["phi_c"]) <= _HALF_PI * (1 + 1e-12),
            _distortion=_d_phases,
            _ratio=lambda v: np.abs(np.tan(0.5 * (v["phi_s"] - v["phi_c"]))),
        ),
        PaperEquation(
            id="20",
            number="(20)",
            description="error in the limit A0 -> inf (offset of Cos)",
            symbols={"A0": "cos_offset -> +inf"},
            parameters=(),
            domain_text="the limit A0/A1 -> +inf",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 2/n sin(n theta + 90° n)",
                series=_sawtooth2(0.0, _HALF_PI, 1),
            ),
            corrected_formula=Formula(
                "eps = (180/pi) sum 2/n sin(n theta + 180° n)",
                series=_sawtooth2(0.0, math.pi, 1),
            ),
            _domain=_all,
            _distortion=_fixed(Distortion(cos_offset=1.0, cos_amplitude=0.0, sin_amplitude=0.0)),
            limit="A0 -> +inf",
        ),
        PaperEquation(
            id="21a",
            number="(21), A0/A1 <= -1",
            description="offset A0 of Cos, outer branch A0/A1 <= -1",
            symbols=cos_off,
            parameters=("A0", "A1"),
            domain_text=f"{x_a} <= -1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum (-1)^n 1/n (2 - |A0/A1|^-n) sin(n theta)",
                series=_offset_series(_x_a, "outer", 0.0, alternating=True),
            ),
            corrected_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - |A0/A1|^-n) sin(n theta)",
                series=_offset_series(_x_a, "outer", 0.0),
            ),
            _domain=lambda v: pos_a1(v) & (_x_a(v) <= -1),
            _distortion=_d_cos_offset,
        ),
        PaperEquation(
            id="21b",
            number="(21), |A0/A1| <= 1",
            description="offset A0 of Cos, middle branch |A0/A1| <= 1",
            symbols=cos_off,
            parameters=("A0", "A1"),
            domain_text=f"|{x_a}| <= 1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="geometric",
            printed_formula=Formula(
                "eps = (180/pi) sum (-1)^n 1/n (A0/A1)^n sin(n theta)",
                series=_offset_series(_x_a, "inner", 0.0, alternating=True),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_a1(v) & (np.abs(_x_a(v)) <= 1),
            _distortion=_d_cos_offset,
            _ratio=lambda v: np.abs(_x_a(v)),
        ),
        PaperEquation(
            id="21c",
            number="(21), A0/A1 >= 1",
            description="offset A0 of Cos, outer branch A0/A1 >= 1",
            symbols=cos_off,
            parameters=("A0", "A1"),
            domain_text=f"{x_a} >= 1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum (-1)^n 1/n (2 - (A0/A1)^-n) sin(n theta)",
                series=_offset_series(_x_a, "outer", 0.0, alternating=True),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_a1(v) & (_x_a(v) >= 1),
            _distortion=_d_cos_offset,
        ),
        PaperEquation(
            id="22a",
            number="(22), B0/B1 <= -1",
            description="offset B0 of Sin, outer branch B0/B1 <= -1",
            symbols=sin_off,
            parameters=("B0", "B1"),
            domain_text=f"{y_b} <= -1 with amplitude B1 > 0",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - |B0/B1|^-n) sin(n theta - 90° n)",
                series=_offset_series(_y_b, "outer", -_HALF_PI),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_b1(v) & (_y_b(v) <= -1),
            _distortion=_d_sin_offset,
        ),
        PaperEquation(
            id="22b",
            number="(22), |B0/B1| <= 1",
            description="offset B0 of Sin, middle branch |B0/B1| <= 1",
            symbols=sin_off,
            parameters=("B0", "B1"),
            domain_text=f"|{y_b}| <= 1 with amplitude B1 > 0",
            convergence="geometric",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (B0/B1)^n sin(n theta + 90° n)",
                series=_offset_series(_y_b, "inner", _HALF_PI),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_b1(v) & (np.abs(_y_b(v)) <= 1),
            _distortion=_d_sin_offset,
            _ratio=lambda v: np.abs(_y_b(v)),
        ),
        PaperEquation(
            id="22c",
            number="(22), B0/B1 >= 1",
            description="offset B0 of Sin, outer branch B0/B1 >= 1",
            symbols=sin_off,
            parameters=("B0", "B1"),
            domain_text=f"{y_b} >= 1 with amplitude B1 > 0",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - (B0/B1)^-n) sin(n theta° + 90 n)",
                series=_offset_series(_y_b, "outer", _HALF_PI),
            ),
            corrected_formula=None,
            _domain=lambda v: pos_b1(v) & (_y_b(v) >= 1),
            _distortion=_d_sin_offset,
            typos="the argument is printed as 'n theta° + 90n' (degree sign misplaced)",
        ),
        PaperEquation(
            id="23a",
            number="(23), A0/A1 <= -sqrt(2)/2",
            description="equal offsets A0 = B0, outer branch A0/A1 <= -sqrt(2)/2",
            symbols=eq_off,
            parameters=("A0", "A1"),
            domain_text=f"{x_a} <= -sqrt(2)/2 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - |sqrt2 A0/A1|^-n) sin(n theta + 90° n)",
                series=_offset_series(_s_eq, "outer", _HALF_PI),
            ),
            corrected_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - |sqrt2 A0/A1|^-n) sin(n theta - 45° n)",
                series=_offset_series(_s_eq, "outer", -_QUARTER_PI),
            ),
            _domain=lambda v: pos_a1(v) & (_x_a(v) <= -_SQRT_HALF * (1 - 1e-12)),
            _distortion=_d_equal_offsets,
        ),
        PaperEquation(
            id="23b",
            number="(23), |A0/A1| <= sqrt(2)/2",
            description="equal offsets A0 = B0, middle branch |A0/A1| <= sqrt(2)/2",
            symbols=eq_off,
            parameters=("A0", "A1"),
            domain_text=f"|{x_a}| <= sqrt(2)/2 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="geometric",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (sqrt2 A0/A1)^n sin(n theta - 90° n)",
                series=_offset_series(_s_eq, "inner", -_HALF_PI),
            ),
            corrected_formula=Formula(
                "eps = (180/pi) sum 1/n (sqrt2 A0/A1)^n sin(n theta + 135° n)",
                series=_offset_series(_s_eq, "inner", 0.75 * math.pi),
            ),
            _domain=lambda v: pos_a1(v) & (np.abs(_x_a(v)) <= _SQRT_HALF * (1 + 1e-12)),
            _distortion=_d_equal_offsets,
            _ratio=lambda v: np.abs(_s_eq(v)),
        ),
        PaperEquation(
            id="23c",
            number="(23), A0/A1 >= sqrt(2)/2",
            description="equal offsets A0 = B0, outer branch A0/A1 >= sqrt(2)/2",
            symbols=eq_off,
            parameters=("A0", "A1"),
            domain_text=f"{x_a} >= sqrt(2)/2 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="conditional",
            printed_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - (sqrt2 A0/A1)^-n) sin(n theta - 90° n)",
                series=_offset_series(_s_eq, "outer", -_HALF_PI),
            ),
            corrected_formula=Formula(
                "eps = (180/pi) sum 1/n (2 - (sqrt2 A0/A1)^-n) sin(n theta + 135° n)",
                series=_offset_series(_s_eq, "outer", 0.75 * math.pi),
            ),
            _domain=lambda v: pos_a1(v) & (_x_a(v) >= _SQRT_HALF * (1 - 1e-12)),
            _distortion=_d_equal_offsets,
        ),
        PaperEquation(
            id="24",
            number="(24)",
            description="error in the limit Delta_c -> inf (common signal, eqs. (3)-(4))",
            symbols={"Delta_c": "common_cos -> +inf"},
            parameters=(),
            domain_text="the limit Delta_c/A1 -> +inf",
            convergence="conditional",
            printed_formula=Formula(
                "eps = 45° - (180/pi) sum 1/n sin(2n theta)",
                series=_sawtooth(_QUARTER_PI, -1.0, 0.0, 2),
            ),
            corrected_formula=Formula(
                "eps = 45° + (180/pi) sum 1/n sin(2n theta + 180° n)",
                series=_sawtooth(_QUARTER_PI, 1.0, math.pi, 2),
            ),
            _domain=_all,
            _distortion=_fixed(
                Distortion(common_cos=1.0, cos_amplitude=0.0, sin_amplitude=0.0)
            ),
            limit="Delta_c -> +inf",
        ),
        PaperEquation(
            id="25",
            number="phase rule after (25)",
            description="phase of C_ns sin + C_nc cos as one sine, applied to the Delta_c series",
            symbols=com_c,
            parameters=("Delta_c", "A1"),
            domain_text="Delta_c > -A1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="geometric",
            printed_formula=Formula(
                "C_n = sqrt(C_ns^2 + C_nc^2), phi_n = atan(C_ns / C_ns)",
                series=_phase_rule(printed=True),
            ),
            corrected_formula=Formula(
                "C_n = sqrt(C_ns^2 + C_nc^2), phi_n = atan2(C_nc, C_ns)",
                series=_phase_rule(printed=False),
            ),
            _domain=lambda v: pos_a1(v) & (v["Delta_c"] > -v["A1"]),
            _distortion=_d_common_cos,
            _ratio=_rho_common("Delta_c"),
        ),
        PaperEquation(
            id="26",
            number="(26)",
            description="common signal Delta_c cos(theta) in both channels (eqs. (3)-(4))",
            symbols=com_c,
            parameters=("Delta_c", "A1"),
            domain_text="Delta_c > -A1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="geometric",
            printed_formula=Formula(
                "eps = atand(Dc/(Dc+2A1)) + (180/pi) sum 1/n (Dc/sqrt(Dc^2+2A1 Dc+2A1))^n "
                "sin(2n theta + n(90° + atan((Dc+A1)/A1)))",
                series=_common_series("Delta_c", square=False, dc_sign=1.0, phase_sign=1.0),
            ),
            corrected_formula=Formula(
                "eps = atand(Dc/(Dc+2A1)) + (180/pi) sum 1/n (Dc/sqrt(Dc^2+2A1 Dc+2A1^2))^n "
                "sin(2n theta + n(90° + atan((Dc+A1)/A1)))",
                series=_common_series("Delta_c", square=True, dc_sign=1.0, phase_sign=1.0),
            ),
            _domain=lambda v: pos_a1(v) & (v["Delta_c"] > -v["A1"]),
            _distortion=_d_common_cos,
            _ratio=_rho_common("Delta_c"),
        ),
        PaperEquation(
            id="27",
            number="(27)",
            description="common signal Delta_s sin(theta) in both channels (eqs. (3)-(4))",
            symbols=com_s,
            parameters=("Delta_s", "A1"),
            domain_text="Delta_s > -A1 with A1 > 0 (an amplitude, positive in eq. (2))",
            convergence="geometric",
            printed_formula=Formula(
                "eps = atand(-Ds/(Ds+2A1)) + (180/pi) sum 1/n (Ds/sqrt(Ds^2+2A1 Ds+2A1))^n "
                "sin(2n theta + n(90° + atan((Ds+A1)/A1)))",
                series=_common_series("Delta_s", square=False, dc_sign=-1.0, phase_sign=1.0),
            ),
            corrected_formula=Formula(
                "eps = atand(-Ds/(Ds+2A1)) + (180/pi) sum 1/n (Ds/sqrt(Ds^2+2A1 Ds+2A1^2))^n "
                "sin(2n theta + n(90° - atan((Ds+A1)/A1)))",
                series=_common_series("Delta_s", square=True, dc_sign=-1.0, phase_sign=-1.0),
            ),
            _domain=lambda v: pos_a1(v) & (v["Delta_s"] > -v["A1"]),
            _distortion=_d_common_sin,
            _ratio=_rho_common("Delta_s"),
        ),
    )


#: The registry, keyed by equation id, in the paper's order.
EQUATIONS: dict[str, PaperEquation] = {entry.id: entry for entry in _entries()}


def equation_ids() -> tuple[str, ...]:
    """All registry keys in the paper's order."""
    return tuple(EQUATIONS)


def equation(eq_id: str | int) -> PaperEquation:
    """Look up one entry; an unknown id raises ValueError listing the valid ones."""
    key = str(eq_id).strip().strip("()")
    try:
        return EQUATIONS[key]
    except KeyError:
        raise ValueError(
            f"unknown equation id {eq_id!r}; valid ids are {', '.join(EQUATIONS)}"
        ) from None


def as_distortion_params(entry: PaperEquation, params: Params | None = None) -> dict[str, Any]:
    """The entry's symbols as plain floats/lists (for reports)."""
    values = entry.check_params(params)
    return {k: np.asarray(v).tolist() for k, v in values.items()}
