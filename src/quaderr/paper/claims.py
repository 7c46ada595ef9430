"""The paper's numerical claims, computed: truncation limits, Fig. 7, and its method's courses.

:func:`truncation_studies` finds where a 15-term truncation exceeds a tolerance,
:func:`fig7_claim` recomputes the Fig. 7 figures, :func:`course_checks` runs the paper's
sweep-and-fit method (:mod:`~quaderr.paper.sweep`, :mod:`~quaderr.paper.fitting`) on each
course it plots and compares the recovered family with the formula, and :func:`sse_claims`
checks the SSE figures it quotes.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.optimize import brentq

from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, exact_error, wrap
from quaderr.model.spectrum import error_spectrum, spectrum_of
from quaderr.paper.equations import EQUATIONS
from quaderr.paper.fitting import CourseFit, fit_course
from quaderr.paper.formula import PaperEquation
from quaderr.paper.reference import (
    DEG,
    FloatArray,
)
from quaderr.paper.sweep import Quantity, SweepResult, sweep

__all__ = [
    "N_COURSE",
    "N_FFT",
    "CourseCheck",
    "SSEClaim",
    "TruncationStudy",
    "course_checks",
    "course_specs",
    "fig7_claim",
    "sse_claims",
    "truncation_studies",
]

# ================================================================= numerical claims
@dataclass(frozen=True)
class TruncationStudy:
    """How the error of a 15-term truncation grows with one distortion.

    Attributes
    ----------
    eq_id, parameter : str
        The series (corrected form) and the swept symbol; the other symbols are at A1 = 1.
    values : ndarray
        Swept values (radians for phases).
    error_deg : ndarray
        ``max_theta |series_15 - exact|`` in degrees, per value.
    tolerance_deg : float
    limits : tuple of float
        Values where ``error_deg`` crosses ``tolerance_deg`` (bisection), in order.
    n_terms : int
    """

    eq_id: str
    parameter: str
    values: FloatArray
    error_deg: FloatArray
    tolerance_deg: float
    limits: tuple[float, ...]
    n_terms: int


_ParamBuilder = Callable[[FloatArray], dict[str, FloatArray]]
_TRUNCATION_CASES: dict[str, tuple[str, _ParamBuilder, FloatArray]] = {
    "13": ("k", lambda v: {"k": v}, np.geomspace(0.02, 50.0, 161)),
    "19": ("phi_s", lambda v: {"phi_s": v, "phi_c": np.zeros_like(v)},
           np.radians(np.linspace(-89.5, 89.5, 161))),
    "21b": ("A0", lambda v: {"A0": v, "A1": np.ones_like(v)}, np.linspace(-0.99, 0.99, 161)),
    "22b": ("B0", lambda v: {"B0": v, "B1": np.ones_like(v)}, np.linspace(-0.99, 0.99, 161)),
    "23b": ("A0", lambda v: {"A0": v, "A1": np.ones_like(v)},
            math.sqrt(0.5) * np.linspace(-0.99, 0.99, 161)),
    "26": ("Delta_c", lambda v: {"Delta_c": v, "A1": np.ones_like(v)},
           np.linspace(-0.95, 20.0, 161)),
    "27": ("Delta_s", lambda v: {"Delta_s": v, "A1": np.ones_like(v)},
           np.linspace(-0.95, 20.0, 161)),
}


def _truncation_error(entry: PaperEquation, params: dict[str, FloatArray], n_terms: int,
                      theta: FloatArray) -> FloatArray:
    d = entry.distortion(params)
    values = entry.corrected(theta, params, n_terms)
    return np.asarray(np.max(np.abs(wrap(values - exact_error(theta, d))), axis=-1) * DEG)


def truncation_studies(
    *, n_terms: int = 15, tolerance_deg: float = 1e-3, ids: Iterable[str] | None = None
) -> tuple[TruncationStudy, ...]:
    """Truncation error of each geometric series against the distortion (Section 3 / Fig. 7)."""
    theta = 2 * math.pi * (np.arange(2048) + 0.5) / 2048
    out = []
    for key in ids or _TRUNCATION_CASES:
        name, build, values = _TRUNCATION_CASES[key]
        entry = EQUATIONS[key]
        errors = _truncation_error(entry, build(values), n_terms, theta)
        limits = []
        above = errors > tolerance_deg
        for i in np.flatnonzero(above[1:] != above[:-1]):
            def gap(v: float, _build: Callable[[FloatArray], dict[str, FloatArray]] = build,
                    _entry: PaperEquation = entry) -> float:
                # err / tol - 1 changes sign exactly where err crosses the tolerance; brentq
                # needs only the sign change and continuity (no logarithm, so an error of
                # exactly 0 at a bracket end needs no clamp).
                err = _truncation_error(_entry, _build(np.array([v])), n_terms, theta)[0]
                return float(err) / tolerance_deg - 1.0

            limits.append(float(brentq(gap, values[i], values[i + 1], xtol=1e-10)))
        out.append(TruncationStudy(key, name, values, errors, tolerance_deg, tuple(limits),
                                   n_terms))
    return tuple(out)


def fig7_claim(*, k: float = 1.1, n_terms: int = 15) -> tuple[float, float]:
    """Section 3: max |(13) with 15 terms - exact| (deg) and max |amplitude difference| (deg).

    The second number compares the FFT of the predicted error with the exact spectrum.
    """
    entry = EQUATIONS["13"]
    theta = 2 * math.pi * np.arange(4096) / 4096
    predicted = entry.printed(theta, {"k": k}, n_terms)
    d = entry.distortion({"k": k})
    actual = angle_error(theta, d)
    diff = float(np.max(np.abs(wrap(predicted - actual))) * DEG)
    amp_pred = spectrum_of(predicted, 40).amplitude
    amp_true = error_spectrum(d, 40).amplitude
    return diff, float(np.max(np.abs(amp_pred - amp_true)) * DEG)


# ----------------------------------------------------------------- courses and SSE
@dataclass(frozen=True)
class CourseCheck:
    """One course of the paper's method: sweep, FFT, fit (degrees for y, paper's x units).

    ``x`` is in the paper's unit (degrees for phase sweeps); ``y_fft_deg`` comes from the FFT
    method (``N_FFT`` samples, as the paper did), ``y_exact_deg`` from the exact spectrum and
    ``y_formula_deg`` from the corrected series of ``eq_id``.
    """

    label: str
    group: Literal["(1)-(2)", "(3)-(4)"]
    parameter: str
    x: FloatArray
    x_unit: str
    y_exact_deg: FloatArray
    y_fft_deg: FloatArray
    y_formula_deg: FloatArray
    paper_family: str | None
    fit_fft: CourseFit
    fit_exact: CourseFit
    eq_id: str

    @property
    def sse_formula_vs_exact(self) -> float:
        """SSE of the exact formula against the exact sweep (deg^2)."""
        return float(np.sum((self.y_formula_deg - self.y_exact_deg) ** 2))

    @property
    def sse_formula_vs_fft(self) -> float:
        """SSE of the exact formula against the FFT sweep (deg^2)."""
        return float(np.sum((self.y_formula_deg - self.y_fft_deg) ** 2))


@dataclass(frozen=True)
class _CourseSpec:
    label: str
    group: Literal["(1)-(2)", "(3)-(4)"]
    parameter: str
    values: FloatArray
    base: Distortion
    quantity: Quantity
    order: int
    paper_family: str | None
    eq_id: str
    params: Callable[[FloatArray], dict[str, FloatArray]]
    degrees_x: bool = False


N_FFT = 4096
N_COURSE = 101


def course_specs() -> tuple[_CourseSpec, ...]:
    """The courses of the paper's figures that :func:`course_checks` recomputes."""
    k = np.geomspace(0.1, 10.0, N_COURSE)
    phi = np.radians(np.linspace(1.0, 89.0, N_COURSE))
    a_in = np.linspace(-0.95, 0.95, N_COURSE)
    a_out = np.linspace(1.05, 5.0, N_COURSE)
    dc = np.linspace(-0.9, 5.0, N_COURSE)
    one = Distortion()
    phase_params = lambda v: {"phi_s": v, "phi_c": np.zeros_like(v)}  # noqa: E731
    cos_params = lambda v: {"A0": v, "A1": np.ones_like(v)}  # noqa: E731
    com_params = lambda v: {"Delta_c": v, "A1": np.ones_like(v)}  # noqa: E731
    return (
        _CourseSpec("C1 (sin 2θ coefficient) vs k", "(1)-(2)", "sin_amplitude / cos_amplitude",
                    k, one, "sin", 2, "rational", "13", lambda v: {"k": v}),
        _CourseSpec("C0 vs phi_s", "(1)-(2)", "sin_phase", phi, one, "dc", 1, "linear", "19",
                    phase_params, True),
        _CourseSpec("C1 (amplitude of 2θ) vs phi_s", "(1)-(2)", "sin_phase", phi, one,
                    "amplitude", 2, "tangent", "19", phase_params, True),
        _CourseSpec("phi_1 (phase of 2θ) vs phi_s", "(1)-(2)", "sin_phase", phi, one,
                    "unwrapped_phase", 2, "linear", "19", phase_params, True),
        _CourseSpec("C1 (sin θ coefficient) vs A0, |A0| < 1", "(1)-(2)", "cos_offset", a_in,
                    one, "sin", 1, None, "21b", cos_params),
        _CourseSpec("C1 (sin θ coefficient) vs A0, A0 > 1", "(1)-(2)", "cos_offset", a_out,
                    one, "sin", 1, None, "21c", cos_params),
        _CourseSpec("C0 vs Delta_c", "(3)-(4)", "common_cos", dc, one, "dc", 1, "arctangent",
                    "26", com_params),
        _CourseSpec("C1s (sin 2θ) vs Delta_c", "(3)-(4)", "common_cos", dc, one, "sin", 2,
                    "rational", "26", com_params),
        _CourseSpec("C1c (cos 2θ) vs Delta_c", "(3)-(4)", "common_cos", dc, one, "cos", 2,
                    "rational", "26", com_params),
    )


def _formula_course(spec: _CourseSpec) -> FloatArray:
    entry = EQUATIONS[spec.eq_id]
    coeffs = entry.corrected_coefficients(spec.params(spec.values), 64)
    if spec.quantity == "dc":
        return np.asarray(coeffs.dc)
    h = coeffs.harmonics(spec.order)[..., spec.order - 1]
    if spec.quantity == "amplitude":
        return np.abs(h)
    if spec.quantity in ("phase", "unwrapped_phase"):
        return np.unwrap(np.angle(h))
    return np.asarray(h.real if spec.quantity == "sin" else h.imag)


def _course_y(result: SweepResult, spec: _CourseSpec) -> FloatArray:
    return result.course(spec.quantity, spec.order)


def course_checks(
    *, progress: Callable[[str], None] | None = None
) -> tuple[CourseCheck, ...]:
    """Run the paper's method on its stated courses: sweep (exact and FFT), then fit."""
    out = []
    for spec in course_specs():
        exact = sweep(spec.parameter, spec.values, spec.base, n_harmonics=4, method="exact")
        fft = sweep(spec.parameter, spec.values, spec.base, n_harmonics=4, method="fft",
                    n_samples=N_FFT)
        y_exact = _course_y(exact, spec) * DEG
        y_fft = _course_y(fft, spec) * DEG
        y_formula = _formula_course(spec) * DEG
        if spec.quantity == "unwrapped_phase":
            # align the 2 pi branch of the unwrapped phases with the formula's
            y_exact = y_exact - 360.0 * np.round((y_exact[0] - y_formula[0]) / 360.0)
            y_fft = y_fft - 360.0 * np.round((y_fft[0] - y_formula[0]) / 360.0)
        x = np.degrees(spec.values) if spec.degrees_x else spec.values
        out.append(
            CourseCheck(
                label=spec.label,
                group=spec.group,
                parameter=spec.parameter,
                x=x,
                x_unit="deg" if spec.degrees_x else "",
                y_exact_deg=y_exact,
                y_fft_deg=y_fft,
                y_formula_deg=y_formula,
                paper_family=spec.paper_family,
                fit_fft=fit_course(x, y_fft),
                fit_exact=fit_course(x, y_exact),
                eq_id=spec.eq_id,
            )
        )
        if progress is not None:
            progress(spec.label)
    return tuple(out)


@dataclass(frozen=True)
class SSEClaim:
    """The paper's SSE bound for one group of parameters and what is achieved on our grid."""

    group: Literal["(1)-(2)", "(3)-(4)"]
    paper_bound: float
    fit_fft_max: float
    fit_exact_max: float
    formula_vs_fft_max: float
    formula_vs_exact_max: float
    n_courses: int


def sse_claims(courses: Iterable[CourseCheck]) -> tuple[SSEClaim, ...]:
    """Compare the paper's SSE bounds with the best fits and the exact formulas (deg^2)."""
    bounds: dict[Literal["(1)-(2)", "(3)-(4)"], float] = {"(1)-(2)": 1.21e-7, "(3)-(4)": 1.92e-5}
    items = list(courses)
    out = []
    for group, bound in bounds.items():
        chosen = [c for c in items if c.group == group]
        if not chosen:
            continue
        out.append(
            SSEClaim(
                group=group,
                paper_bound=bound,
                fit_fft_max=max(c.fit_fft.best.sse for c in chosen),
                fit_exact_max=max(c.fit_exact.best.sse for c in chosen),
                formula_vs_fft_max=max(c.sse_formula_vs_fft for c in chosen),
                formula_vs_exact_max=max(c.sse_formula_vs_exact for c in chosen),
                n_courses=len(chosen),
            )
        )
    return tuple(out)


