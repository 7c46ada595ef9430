"""Computed audit of the paper: every equation against the exact model and brute-force atan2.

Nothing here is typed in by hand: each verdict and each diagnosis follows from deviations
computed at run time.  Angles are radians; the ``*_deg`` fields hold degrees for display.

How a formula is tested (theory.md section 0):

* **pointwise** where the series converges geometrically (ratio ``|r| <= 0.99``): the series is
  summed (by default until its terms fall below 1e-18) at ``N_THETA`` angles and compared,
  modulo 2 pi, with :func:`~quaderr.model.error.exact_error` and with brute-force
  :func:`~quaderr.model.error.angle_error`;
* **coefficient by coefficient** where it converges only conditionally (``~1/n`` terms: the
  limit cases, the ``2 - |x|^-n`` branches and domain boundaries): DC and harmonics up to order
  64 against :func:`~quaderr.model.spectrum.error_spectrum` and against a jump-aware FFT of
  brute-force atan2 (:func:`~quaderr.paper.reference.brute_force_coefficients`).

A formula PASSes when its largest deviation is below :data:`PASS_DEG` degrees.  A failing one gets
a diagnosis computed from the ratio of its series terms to the true harmonics.

The references and the comparison are in :mod:`~quaderr.paper.reference`, the diagnosis in
:mod:`~quaderr.paper.diagnosis`; the numerical claims (truncation, Fig. 7, the courses of the
paper's method) in :mod:`~quaderr.paper.claims`, the figures' data in
:mod:`~quaderr.paper.figure_data`, and everything at once in :mod:`~quaderr.paper.audit`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, exact_error, wrap
from quaderr.model.spectrum import error_spectrum
from quaderr.paper.diagnosis import diagnose
from quaderr.paper.equations import EQUATIONS, equation
from quaderr.paper.formula import PaperEquation
from quaderr.paper.reference import (
    ANGLE_PARAMS,
    DEG,
    N_BRUTE,
    N_ORDERS,
    N_THETA,
    POINTWISE_RATIO,
    TOL,
    ComplexArray,
    FloatArray,
    batch_distortion,
    brute_force_coefficients,
    fmt_value,
    geometric_terms,
    pointwise_deviation,
    series_coefficients,
    subset,
)

__all__ = [
    "Deviation",
    "EquationCheck",
    "verify_equation",
    "verify_paper",
]

# ================================================================= grids
def _geom(lo: float, hi: float, count: int) -> FloatArray:
    return np.geomspace(lo, hi, count)


def _pairs(first: FloatArray, second: FloatArray) -> tuple[FloatArray, FloatArray]:
    a, b = np.meshgrid(first, second, indexing="ij")
    return a.ravel(), b.ravel()


_AMPS = np.array([0.5, 1.0, 2.0])


def _ratio_grid(
    ratios: FloatArray, names: tuple[str, str], amplitudes: FloatArray = _AMPS
) -> dict[str, FloatArray]:
    r, a = _pairs(ratios, amplitudes)
    return {names[0]: r * a, names[1]: a}


def _grid(entry: PaperEquation) -> dict[str, FloatArray]:
    """Parameter sets spanning the entry's stated domain (interior and boundary)."""
    key = entry.id
    if not entry.parameters:
        return {}
    if key == "13":
        return {"k": _geom(0.05, 20.0, 25)}
    if key == "14":
        r, a = _pairs(np.concatenate([[0.0], _geom(0.05, 20.0, 12)]), _AMPS)
        return {"B1": r * a, "A1": a}
    if key == "19":
        angles = np.radians(np.arange(-180.0, 181.0, 30.0))
        ps, pc = _pairs(angles, angles)
        inside = np.abs(ps - pc) <= math.radians(85.0)
        edge = np.radians(np.array([[90, 0], [0, 90], [-90, 0], [0, -90], [45, -45], [-45, 45],
                                    [60, -30], [-30, 60], [75, 0], [-40, 40], [50, -35],
                                    [-10, 79]], dtype=float))
        return {
            "phi_s": np.concatenate([ps[inside], edge[:, 0]]),
            "phi_c": np.concatenate([pc[inside], edge[:, 1]]),
        }
    outer_neg = np.array([-1.0, -1.2, -1.5, -2.0, -3.0, -5.0, -10.0])
    inner = np.concatenate([np.linspace(-0.95, 0.95, 11), [-1.0, 1.0]])
    if key in ("21a", "21b", "21c"):
        ratios = {"21a": outer_neg, "21b": inner, "21c": -outer_neg}[key]
        return _ratio_grid(ratios, ("A0", "A1"))
    if key in ("22a", "22b", "22c"):
        ratios = {"22a": outer_neg, "22b": inner, "22c": -outer_neg}[key]
        return _ratio_grid(ratios, ("B0", "B1"))
    if key in ("23a", "23b", "23c"):
        h = math.sqrt(0.5)
        ratios = {"23a": h * outer_neg, "23b": h * inner, "23c": -h * outer_neg}[key]
        return _ratio_grid(ratios, ("A0", "A1"))
    deltas = np.array([-0.9, -0.7, -0.5, -0.3, -0.1, 0.0, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0])
    if key in ("25", "26"):
        return _ratio_grid(deltas, ("Delta_c", "A1"))
    if key == "27":
        return _ratio_grid(deltas, ("Delta_s", "A1"))
    raise ValueError(f"no test grid for eq. {key}")  # pragma: no cover - registry guard


def _describe_grid(params: Mapping[str, FloatArray], limit: str | None) -> str:
    if not params:
        return f"limit {limit}" if limit else "no parameters"
    parts = []
    for name, values in params.items():
        shown = np.degrees(values) if name in ANGLE_PARAMS else values
        unit = "°" if name in ANGLE_PARAMS else ""
        distinct = np.unique(np.round(shown, 12))
        if distinct.size <= 4:
            parts.append(f"{name} ∈ {{{', '.join(fmt_value(v) + unit for v in distinct)}}}")
        else:
            parts.append(
                f"{name} ∈ [{fmt_value(distinct[0])}{unit}, {fmt_value(distinct[-1])}{unit}] "
                f"({distinct.size} values)"
            )
    count = len(next(iter(params.values())))
    return f"{'; '.join(parts)}; {count} sets"


# ================================================================= results
@dataclass(frozen=True)
class Deviation:
    """Deviation of one formula (printed or corrected) over the test grid.

    Attributes
    ----------
    max_deg : float
        Largest deviation from either reference, degrees (``inf`` if the formula is not
        finite somewhere on the grid).
    vs_exact_deg, vs_brute_deg : float
        The same against the exact model alone and against brute-force atan2 alone.
    passed : bool
        ``max_deg < PASS_DEG``.
    diagnosis : str
        Empty when passed; otherwise computed from the deviation.
    worst : dict
        The parameter set of the largest deviation.
    """

    max_deg: float
    vs_exact_deg: float
    vs_brute_deg: float
    passed: bool
    diagnosis: str
    worst: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class EquationCheck:
    """The audit of one registry entry."""

    eq_id: str
    number: str
    description: str
    domain_text: str
    domain_tested: str
    method: str
    n_terms: str
    printed: Deviation
    corrected: Deviation | None

    @property
    def verdict(self) -> Literal["PASS", "FAIL"]:
        """Verdict of the printed formula."""
        return "PASS" if self.printed.passed else "FAIL"

    @property
    def corrected_verdict(self) -> Literal["PASS", "FAIL"] | None:
        """Verdict of the corrected formula (None when the registry holds no correction)."""
        if self.corrected is None:
            return None
        return "PASS" if self.corrected.passed else "FAIL"


# ================================================================= core comparison
@dataclass(frozen=True)
class _Split:
    pointwise: NDArray[np.bool_]
    params: dict[str, FloatArray]
    distortion: Distortion | None


def verify_equation(
    eq_id: str | PaperEquation, *, n_terms: int | None = None
) -> EquationCheck:
    """Test one entry, printed and corrected, over its grid (see the module docstring).

    Parameters
    ----------
    eq_id : str or PaperEquation
        Registry id (``"13"``, ``"21a"``, ...) or an entry.
    n_terms : int, optional
        Truncate every series to this many terms.  Default: pointwise series are summed until
        their terms fall below 1e-18, coefficient tests compare orders up to 64.
    """
    entry = eq_id if isinstance(eq_id, PaperEquation) else equation(eq_id)
    if n_terms is not None:
        if isinstance(n_terms, bool) or not isinstance(n_terms, int) or n_terms < 1:
            raise InputError(f"n_terms must be an integer >= 1, got {n_terms!r}")
    params = _grid(entry)
    count = len(next(iter(params.values()))) if params else 1
    if entry.convergence == "closed":
        pointwise = np.ones(count, dtype=bool)
    elif entry.convergence == "conditional":
        pointwise = np.zeros(count, dtype=bool)
    else:
        ratio = entry.series_ratio(params or None)
        pointwise = np.broadcast_to(ratio, (count,)) <= POINTWISE_RATIO
    step = entry.step
    theta = 2 * math.pi * (np.arange(N_THETA) + 0.5) / N_THETA
    results: dict[str, Deviation] = {}
    kinds = ["printed", "corrected"] if entry.has_correction else ["printed"]
    methods = []
    if np.any(pointwise):
        methods.append("pointwise")
    if np.any(~pointwise):
        methods.append("coefficients")
    # --- references, shared by printed and corrected
    p_params = subset(params, pointwise)
    c_params = subset(params, ~pointwise)
    n_point = int(np.sum(pointwise))
    n_coef = count - n_point
    point_ref: tuple[FloatArray, FloatArray] | None = None
    point_d: Distortion | None = None
    auto_terms = 1
    if n_point:
        point_d = batch_distortion(entry, p_params, n_point)
        th = np.broadcast_to(theta, (n_point, N_THETA))
        point_ref = (exact_error(th, point_d), angle_error(th, point_d))
        if entry.convergence == "geometric":
            auto_terms = geometric_terms(float(np.max(entry.series_ratio(p_params or None))))
    orders = N_ORDERS if n_terms is None else step * n_terms
    coef_terms = orders // step
    coef_ref: tuple[tuple[FloatArray, ComplexArray], tuple[FloatArray, ComplexArray]] | None = None
    if n_coef:
        coef_d = batch_distortion(entry, c_params, n_coef)
        exact = error_spectrum(coef_d, orders)
        brute = brute_force_coefficients(coef_d, orders, n_samples=max(N_BRUTE, 8 * orders))
        coef_ref = ((np.asarray(exact.dc), np.asarray(exact.harmonics)), brute)
    used_terms = auto_terms if n_terms is None else n_terms
    for kind in kinds:
        dev_exact = np.zeros(count)
        dev_brute = np.zeros(count)
        if n_point and point_ref is not None and point_d is not None:
            e, b = pointwise_deviation(entry, kind, p_params, used_terms, theta, point_ref)
            dev_exact[pointwise], dev_brute[pointwise] = e, b
        if n_coef and coef_ref is not None:
            coeffs = series_coefficients(entry, kind, c_params, coef_terms)
            h_f = coeffs.harmonics(orders)
            for slot, (dc_r, h_r) in enumerate(coef_ref):
                with np.errstate(invalid="ignore"):
                    dev = np.maximum(
                        np.abs(wrap(coeffs.dc - dc_r)), np.max(np.abs(h_f - h_r), axis=-1)
                    )
                dev = np.where(np.isfinite(dev), dev, np.inf)
                (dev_exact if slot == 0 else dev_brute)[~pointwise] = dev
        worst_dev = np.maximum(dev_exact, dev_brute)
        passed = bool(np.max(worst_dev) < TOL)
        worst_index = int(np.argmax(worst_dev))
        worst = {k: float(v[worst_index]) for k, v in params.items()}
        diagnosis = ""
        if not passed:
            diagnosis = diagnose(
                entry, kind, params, pointwise, worst_dev, coef_ref, coef_terms, step,
                n_terms, auto_terms, theta, point_ref, p_params, point_d,
            )
        results[kind] = Deviation(
            max_deg=float(np.max(worst_dev) * DEG),
            vs_exact_deg=float(np.max(dev_exact) * DEG),
            vs_brute_deg=float(np.max(dev_brute) * DEG),
            passed=passed,
            diagnosis=diagnosis,
            worst=worst,
        )
    if entry.convergence == "closed":
        terms_text = "closed form"
    else:
        parts = []
        if n_point:
            parts.append(f"{used_terms} terms" + (" (auto)" if n_terms is None else ""))
        if n_coef:
            parts.append(f"orders 1..{orders}")
        terms_text = ", ".join(parts)
    return EquationCheck(
        eq_id=entry.id,
        number=entry.number,
        description=entry.description,
        domain_text=entry.domain_text,
        domain_tested=_describe_grid(params, entry.limit),
        method=" + ".join(methods),
        n_terms=terms_text,
        printed=results["printed"],
        corrected=results.get("corrected"),
    )


def verify_paper(
    *,
    n_terms: int | None = None,
    ids: Iterable[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[EquationCheck, ...]:
    """Audit every registry entry (or those in ``ids``); ``progress`` is called with each id."""
    keys = list(EQUATIONS) if ids is None else [equation(i).id for i in ids]
    out = []
    for key in keys:
        out.append(verify_equation(key, n_terms=n_terms))
        if progress is not None:
            progress(key)
    return tuple(out)


