"""The types of the paper's registry: a formula (closed form or series), an equation, a domain.

:class:`PaperEquation` holds one claim of the paper as printed and, where that is wrong, as
corrected (each a :class:`Formula`: a closed form or a :class:`SeriesCoefficients` builder), its
domain and its mapping onto :class:`~quaderr.model.Distortion`; evaluating it outside its
domain raises :class:`DomainError`.  The entries themselves are in
:mod:`~quaderr.paper.equations`.
"""

from __future__ import annotations

import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion

__all__ = [
    "MAX_TERMS",
    "DomainError",
    "Formula",
    "PaperEquation",
    "SeriesCoefficients",
    "SeriesFn",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
Params = Mapping[str, ArrayLike]

#: Highest number of series terms any formula sums (guards against runaway memory).
MAX_TERMS = 100_000


class DomainError(InputError):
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
            raise InputError(
                f"eq. {self.id} params: {'; '.join(problems)}; it takes: {expected}"
            )
        out: dict[str, FloatArray] = {}
        for name in self.parameters:
            value = np.asarray(given[name])
            if value.dtype.kind not in "iuf":
                raise TypeError(f"eq. {self.id} parameter {name} must be real, got {given[name]!r}")
            value = value.astype(np.float64)
            if not np.all(np.isfinite(value)):
                raise InputError(
                    f"eq. {self.id} parameter {name} must be finite, got {given[name]!r}"
                )
            out[name] = value
        try:
            shape = np.broadcast_shapes(*(v.shape for v in out.values()))
        except ValueError:
            shapes = {k: v.shape for k, v in out.items()}
            raise InputError(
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
            raise InputError(f"eq. {self.id} is a closed formula in theta, not a series")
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
        raise InputError(f"n_terms must be an integer in [1, {MAX_TERMS}], got {n_terms!r}")
    return int(n_terms)


def _check_theta(theta: ArrayLike) -> FloatArray:
    angles = np.asarray(theta)
    if angles.dtype.kind not in "iuf":
        raise TypeError(f"theta must be real numbers, got dtype {angles.dtype}")
    angles = angles.astype(np.float64)
    if not np.all(np.isfinite(angles)):
        raise InputError("theta must be finite")
    return angles


# ---------------------------------------------------------------- building blocks
