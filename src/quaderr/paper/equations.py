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

The types (:class:`~quaderr.paper.formula.PaperEquation`, its formulas and series) are in
:mod:`~quaderr.paper.formula`.  This module stays above the house limit of ~600 lines on
purpose: it is one registry, the paper's 20 claims in its order, each entry written next to
the series building blocks it uses (the sawtooth, offset, phase and common-signal series) with
its printed and corrected form, domain and typos in one place.  Splitting it would scatter one
claim of the paper across files; reading it top to bottom follows the paper.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.paper.formula import (
    Formula,
    PaperEquation,
    Params,
    SeriesCoefficients,
    SeriesFn,
)

__all__ = [
    "EQUATIONS",
    "equation",
    "equation_ids",
]

FloatArray = NDArray[np.float64]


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
        raise InputError(
            f"unknown equation id {eq_id!r}; valid ids are {', '.join(EQUATIONS)}"
        ) from None


def as_distortion_params(entry: PaperEquation, params: Params | None = None) -> dict[str, Any]:
    """The entry's symbols as plain floats/lists (for reports)."""
    values = entry.check_params(params)
    return {k: np.asarray(v).tolist() for k, v in values.items()}
