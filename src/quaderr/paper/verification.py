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
  brute-force atan2 (:func:`brute_force_coefficients`).

A formula PASSes when its largest deviation is below :data:`PASS_DEG` degrees.  A failing one gets
a diagnosis computed from the ratio of its series terms to the true harmonics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import angle_error, exact_error, wrap
from quaderr.model.spectrum import error_spectrum, spectrum_of
from quaderr.paper.equations import EQUATIONS, PaperEquation, SeriesCoefficients, equation
from quaderr.paper.fitting import CourseFit, fit_course
from quaderr.paper.sweep import Quantity, SweepResult, sweep

__all__ = [
    "AUDIT_STEPS",
    "PASS_DEG",
    "CourseCheck",
    "Curve",
    "Deviation",
    "EquationCheck",
    "FigureData",
    "PaperAudit",
    "SSEClaim",
    "TruncationStudy",
    "audit_paper",
    "brute_force_coefficients",
    "course_checks",
    "fig7_claim",
    "figure_data",
    "sse_claims",
    "truncation_studies",
    "verify_equation",
    "verify_paper",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

DEG = 180.0 / math.pi
#: Verdict threshold: PASS below this deviation, in degrees.
PASS_DEG = 1e-8
_TOL = PASS_DEG / DEG
#: Angles of the pointwise test (midpoints, so no sample sits on a jump at 0, 90°, 180° ...).
N_THETA = 512
#: Harmonic orders compared in the coefficient test (by default).
N_ORDERS = 64
#: Samples per period of the jump-aware brute-force FFT.
N_BRUTE = 2**14
#: Geometric series with a ratio above this are tested by coefficients instead.
POINTWISE_RATIO = 0.99
#: Terms of the diagnosis (term ratios printed / true).
N_DIAG = 8
_MAX_AUTO_TERMS = 6000


# ================================================================= brute-force reference
def brute_force_coefficients(
    d: Distortion, n_orders: int, n_samples: int = N_BRUTE, offset: float = 0.3183098861837907
) -> tuple[FloatArray, ComplexArray]:
    """DC and harmonics ``H_1..H_n`` of the wrapped error by a jump-aware FFT of atan2.

    Parameters
    ----------
    d : Distortion
        A batch of shape ``(P,)`` or a single distortion.
    n_orders : int
        Highest harmonic order.
    n_samples : int
        Samples per period; must exceed ``8 * n_orders``.
    offset : float
        Grid shift in grid steps (keeps samples off the simple jump points 0, 90°, ...).

    Returns
    -------
    dc : ndarray, shape ``batch_shape``
    harmonics : ndarray, complex, shape ``(*batch_shape, n_orders)``

    Notes
    -----
    theory.md section 0: sample ``eps = angle_error`` on ``theta_k = (k + offset) 2 pi / N``;
    where consecutive samples differ by more than ``0.75 pi`` locate the jump by 60 bisection
    steps on atan2 itself; its size ``J`` is the sample difference rounded to a multiple of
    ``pi``.  Subtract ``(J / 2 pi)(pi - ((theta - theta_j) mod 2 pi))``, FFT the smooth rest
    (``X = fft/N``, ``H_n = 2i X_n e^{-i n offset 2 pi/N}``) and add back the sawtooth's series
    ``H_n += (J / pi) e^{-i n theta_j} / n``.
    """
    if n_samples < 8 * n_orders:
        raise InputError(f"n_samples must be >= 8 * n_orders = {8 * n_orders}, got {n_samples}")
    single = d.batch_shape == ()
    batch = d if not single else d.replace(cos_offset=np.atleast_1d(d.cos_offset))
    count = int(np.prod(batch.batch_shape))
    flat = batch.replace(
        **{
            name: np.broadcast_to(getattr(batch, name), batch.batch_shape).reshape(count)
            for name in ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                         "cos_phase", "sin_phase", "common_cos", "common_sin")
        },
        cos_harmonics={
            k: tuple(np.broadcast_to(v, batch.batch_shape).reshape(count) for v in pair)
            for k, pair in batch.cos_harmonics.items()
        },
        sin_harmonics={
            k: tuple(np.broadcast_to(v, batch.batch_shape).reshape(count) for v in pair)
            for k, pair in batch.sin_harmonics.items()
        },
    )
    step = 2 * math.pi / n_samples
    theta = step * (np.arange(n_samples) + offset)
    orders = np.arange(1, n_orders + 1)
    dc_out = np.empty(count)
    h_out = np.empty((count, n_orders), dtype=np.complex128)
    for row in range(count):
        member = flat[row]
        eps = angle_error(theta, member)
        diff = np.diff(np.concatenate([eps, eps[:1]]))
        idx = np.flatnonzero(np.abs(diff) > 0.75 * math.pi)
        sizes = math.pi * np.round(diff[idx] / math.pi)
        lo = theta[idx].copy()
        hi = lo + step
        left = eps[idx]
        right = eps[(idx + 1) % n_samples]
        for _ in range(60):
            if not idx.size:
                break
            mid = 0.5 * (lo + hi)
            value = angle_error(mid, member)
            go_right = np.abs(value - left) < np.abs(value - right)
            lo = np.where(go_right, mid, lo)
            hi = np.where(go_right, hi, mid)
        jumps = 0.5 * (lo + hi)
        smooth = eps.copy()
        for theta_j, size in zip(jumps, sizes, strict=True):
            x = np.mod(theta - theta_j, 2 * math.pi)
            smooth -= size / (2 * math.pi) * (math.pi - x)
        spectrum = np.fft.rfft(smooth) / n_samples
        harmonics = 2j * spectrum[1 : n_orders + 1] * np.exp(-1j * orders * offset * step)
        for theta_j, size in zip(jumps, sizes, strict=True):
            harmonics += size / math.pi * np.exp(-1j * orders * theta_j) / orders
        dc_out[row] = spectrum[0].real
        h_out[row] = harmonics
    shape = batch.batch_shape
    if single:
        return dc_out[0].reshape(()), h_out[0]
    return dc_out.reshape(shape), h_out.reshape((*shape, n_orders))


def _lift_coefficients(d: Distortion, n_orders: int, n_samples: int = 1024) -> tuple[
    FloatArray, ComplexArray
]:
    """Fourier coefficients of the continuous lift (unwrapped error), batch ``(P,)``.

    Used by the diagnosis at pointwise-tested points, where every root is inside the unit
    circle and the lift is periodic; the DC is compared modulo 2 pi.
    """
    theta = 2 * math.pi * np.arange(n_samples) / n_samples
    lift = np.unwrap(angle_error(theta, d), axis=-1)
    spectrum = spectrum_of(lift, n_orders)
    return np.asarray(spectrum.dc), np.asarray(spectrum.harmonics)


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


_ANGLE_PARAMS = {"phi_s", "phi_c"}


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def _describe_grid(params: Mapping[str, FloatArray], limit: str | None) -> str:
    if not params:
        return f"limit {limit}" if limit else "no parameters"
    parts = []
    for name, values in params.items():
        shown = np.degrees(values) if name in _ANGLE_PARAMS else values
        unit = "°" if name in _ANGLE_PARAMS else ""
        distinct = np.unique(np.round(shown, 12))
        if distinct.size <= 4:
            parts.append(f"{name} ∈ {{{', '.join(_fmt(v) + unit for v in distinct)}}}")
        else:
            parts.append(
                f"{name} ∈ [{_fmt(distinct[0])}{unit}, {_fmt(distinct[-1])}{unit}] "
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


def _subset(params: Mapping[str, FloatArray], mask: NDArray[np.bool_]) -> dict[str, FloatArray]:
    return {k: v[mask] for k, v in params.items()}


def _auto_terms(ratio: float) -> int:
    if ratio <= 0:
        return 1
    # r^n / n < 1e-18  (with a margin of a few terms)
    return min(_MAX_AUTO_TERMS, math.ceil(math.log(1e-18) / math.log(ratio)) + 5)


def _pointwise_dev(
    entry: PaperEquation,
    kind: str,
    params: dict[str, FloatArray],
    n_terms: int,
    theta: FloatArray,
    refs: tuple[FloatArray, FloatArray],
) -> tuple[FloatArray, FloatArray]:
    """Per-set max |wrap(formula - reference)| against (exact, brute)."""
    evaluate = entry.printed if kind == "printed" else entry.corrected
    with np.errstate(all="ignore"):
        values = evaluate(theta, params or None, n_terms)
    values = np.broadcast_to(values, refs[0].shape)
    out = []
    for ref in refs:
        with np.errstate(invalid="ignore"):
            dev = np.abs(wrap(np.where(np.isfinite(values), values, 0.0) - ref))
        dev = np.where(np.isfinite(values), dev, np.inf)
        out.append(np.max(dev, axis=-1))
    return out[0], out[1]


def _coefficients(
    entry: PaperEquation, kind: str, params: dict[str, FloatArray], n_terms: int
) -> SeriesCoefficients:
    getter = entry.printed_coefficients if kind == "printed" else entry.corrected_coefficients
    with np.errstate(all="ignore"):
        return getter(params or None, n_terms)


def _batch(entry: PaperEquation, params: dict[str, FloatArray], count: int) -> Distortion:
    d = entry.distortion(params or None)
    if d.batch_shape == ():
        d = d.replace(cos_offset=np.full(count, float(d.cos_offset)))
    return d


def verify_equation(
    eq_id: str | PaperEquation, n_terms: int | None = None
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
    p_params = _subset(params, pointwise)
    c_params = _subset(params, ~pointwise)
    n_point = int(np.sum(pointwise))
    n_coef = count - n_point
    point_ref: tuple[FloatArray, FloatArray] | None = None
    point_d: Distortion | None = None
    auto_terms = 1
    if n_point:
        point_d = _batch(entry, p_params, n_point)
        th = np.broadcast_to(theta, (n_point, N_THETA))
        point_ref = (exact_error(th, point_d), angle_error(th, point_d))
        if entry.convergence == "geometric":
            auto_terms = _auto_terms(float(np.max(entry.series_ratio(p_params or None))))
    orders = N_ORDERS if n_terms is None else step * n_terms
    coef_terms = orders // step
    coef_ref: tuple[tuple[FloatArray, ComplexArray], tuple[FloatArray, ComplexArray]] | None = None
    if n_coef:
        coef_d = _batch(entry, c_params, n_coef)
        exact = error_spectrum(coef_d, orders)
        brute = brute_force_coefficients(coef_d, orders, max(N_BRUTE, 8 * orders))
        coef_ref = ((np.asarray(exact.dc), np.asarray(exact.harmonics)), brute)
    used_terms = auto_terms if n_terms is None else n_terms
    for kind in kinds:
        dev_exact = np.zeros(count)
        dev_brute = np.zeros(count)
        if n_point and point_ref is not None and point_d is not None:
            e, b = _pointwise_dev(entry, kind, p_params, used_terms, theta, point_ref)
            dev_exact[pointwise], dev_brute[pointwise] = e, b
        if n_coef and coef_ref is not None:
            coeffs = _coefficients(entry, kind, c_params, coef_terms)
            h_f = coeffs.harmonics(orders)
            for slot, (dc_r, h_r) in enumerate(coef_ref):
                with np.errstate(invalid="ignore"):
                    dev = np.maximum(
                        np.abs(wrap(coeffs.dc - dc_r)), np.max(np.abs(h_f - h_r), axis=-1)
                    )
                dev = np.where(np.isfinite(dev), dev, np.inf)
                (dev_exact if slot == 0 else dev_brute)[~pointwise] = dev
        worst_dev = np.maximum(dev_exact, dev_brute)
        passed = bool(np.max(worst_dev) < _TOL)
        worst_index = int(np.argmax(worst_dev))
        worst = {k: float(v[worst_index]) for k, v in params.items()}
        diagnosis = ""
        if not passed:
            diagnosis = _diagnose(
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
    n_terms: int | None = None,
    ids: Iterable[str] | None = None,
    progress: Callable[[str], None] | None = None,
) -> tuple[EquationCheck, ...]:
    """Audit every registry entry (or those in ``ids``); ``progress`` is called with each id."""
    keys = list(EQUATIONS) if ids is None else [equation(i).id for i in ids]
    out = []
    for key in keys:
        out.append(verify_equation(key, n_terms))
        if progress is not None:
            progress(key)
    return tuple(out)


# ================================================================= diagnosis
def _phase_text(value: float) -> str:
    deg = float(np.degrees(wrap(value)))
    return f"{deg:+.4g} deg"


def _conditions(params: Mapping[str, FloatArray]) -> list[tuple[str, NDArray[np.bool_]]]:
    out: list[tuple[str, NDArray[np.bool_]]] = []
    for name, values in params.items():
        shown = np.degrees(values) if name in _ANGLE_PARAMS else values
        unit = "°" if name in _ANGLE_PARAMS else ""
        distinct = np.unique(np.round(shown, 10))
        if distinct.size <= 12:
            for v in distinct:
                out.append((f"{name} = {_fmt(v)}{unit}", np.isclose(shown, v, atol=1e-10)))
        if np.any(values > 0) and np.any(values < 0):
            out.append((f"{name} > 0", values > 0))
            out.append((f"{name} < 0", values < 0))
    return out


def _holds_only(
    params: Mapping[str, FloatArray], ok: NDArray[np.bool_], defined: NDArray[np.bool_]
) -> str | None:
    """A simple condition on one parameter that matches exactly where a component is right."""
    if not np.any(ok & defined) or np.all(ok | ~defined):
        return None
    for text, mask in _conditions(params):
        if np.array_equal(mask & defined, ok & defined):
            return text
    return None


def _describe_component(
    name: str,
    errors: FloatArray,
    defined: NDArray[np.bool_],
    tol: float,
    params: Mapping[str, FloatArray],
    detail: str,
) -> str:
    ok = errors < tol
    only = _holds_only(params, ok, defined)
    if only is not None:
        return f"{name} holds only for {only} ({detail} elsewhere)"
    return f"{name}: {detail}"


def _term_findings(
    h_f: ComplexArray,
    h_r: ComplexArray,
    dc_f: FloatArray,
    dc_r: FloatArray,
    params: Mapping[str, FloatArray],
) -> list[str]:
    """Findings from term ratios ``R_n = H_printed / H_true`` (rows = parameter sets)."""
    findings: list[str] = []
    # --- DC
    d_dc = wrap(dc_f - dc_r)
    if np.any(~np.isfinite(d_dc)) or np.max(np.abs(np.nan_to_num(d_dc, nan=np.inf))) >= _TOL:
        finite = np.isfinite(d_dc)
        if np.all(finite) and np.ptp(d_dc) < 1e-9:
            findings.append(f"DC off by {_phase_text(float(np.mean(d_dc)))}")
        elif np.all(finite) and np.max(np.abs(dc_r)) > 1e-9 and np.max(
            np.abs(dc_f + dc_r)
        ) < _TOL:
            findings.append("sign of the DC term flipped")
        else:
            dc_err = np.abs(np.nan_to_num(d_dc, nan=np.inf))
            findings.append(
                _describe_component(
                    "DC", dc_err, np.ones(d_dc.shape, bool), _TOL, params,
                    f"off by up to {float(np.max(dc_err)) * DEG:.4g} deg",
                )
            )
    # --- terms
    big = np.abs(h_r) > 1e-9
    finite = np.isfinite(h_f)
    usable = big & finite
    if np.any(big & ~finite):
        rows = np.any(big & ~finite, axis=-1)
        findings.append(f"not finite (diverges) at {int(np.sum(rows))} of {rows.size} sets")
    if not np.any(usable):
        if np.max(np.abs(np.nan_to_num(h_f))) > _TOL:
            findings.append("has terms where the true harmonics vanish")
        return findings
    with np.errstate(all="ignore"):
        ratio = np.where(usable, h_f / np.where(big, h_r, 1.0), np.nan)
    mag = np.abs(ratio)
    n = np.arange(1, ratio.shape[-1] + 1)
    # magnitude
    mag_err = np.where(usable, np.abs(mag - 1.0), 0.0)
    if np.max(mag_err) > 1e-7:
        row_ok = np.all(mag_err < 1e-7, axis=-1)
        defined = np.any(usable, axis=-1)
        with np.errstate(all="ignore"):
            c = mag[:, :1]
            geometric = np.all(~usable | (np.abs(mag - c**n) < 1e-6 * np.maximum(1, c**n)),
                               axis=-1)
            constant = np.all(~usable | (np.abs(mag - c) < 1e-6 * np.maximum(1, c)), axis=-1)
        bad = defined & ~row_ok
        c_bad = c[bad, 0]
        span = (
            f"{np.nanmin(c_bad):.4g}" if np.nanmax(c_bad) - np.nanmin(c_bad) < 1e-6
            else f"{np.nanmin(c_bad):.4g} to {np.nanmax(c_bad):.4g}"
        )
        if np.all(constant[bad]):
            detail = f"amplitude differs by the factor {span}"
        elif np.all(geometric[bad]):
            detail = f"series ratio differs by the factor {span} (term n scaled by c^n)"
        else:
            detail = f"amplitudes differ by factors up to {float(np.nanmax(mag)):.4g}"
        findings.append(_describe_component("amplitude", np.where(row_ok, 0.0, 1.0), defined,
                                            0.5, params, detail))
    # phase
    phase_err = np.where(usable, np.abs(np.angle(np.where(usable, ratio, 1.0))), 0.0)
    if np.max(phase_err) > 1e-7:
        arg_f = np.angle(np.where(usable, h_f, 1.0))
        arg_r = np.angle(np.where(usable, h_r, 1.0))
        ratio_u = np.where(usable, ratio, 1.0)
        # linear in n: R_n = e^{i (a + b n)} with a, b the same everywhere
        if ratio.shape[-1] >= 2 and np.all(usable[:, :2] | ~np.any(usable, axis=-1)[:, None]):
            rows = np.any(usable, axis=-1)
            b = np.angle(ratio_u[rows, 1] / ratio_u[rows, 0])
            a = np.angle(ratio_u[rows, 0]) - b
            model = np.exp(1j * (a[:, None] + b[:, None] * n))
            fits = np.all(~usable[rows] | (np.abs(ratio_u[rows] / np.abs(ratio_u[rows]) - model)
                                          < 1e-7), axis=-1)
            if np.all(fits) and np.ptp(np.exp(1j * b)) < 1e-7 and np.ptp(np.exp(1j * a)) < 1e-7:
                a0, b0 = float(wrap(a[0])), float(wrap(b[0]))
                parts = []
                if abs(abs(a0) - math.pi) < 1e-7:
                    parts.append("sign of the series flipped")
                elif abs(a0) > 1e-7:
                    parts.append(f"phase off by {_phase_text(a0)}")
                if abs(b0) > 1e-7:
                    parts.append(f"phase off by {_phase_text(b0)} * n")
                findings.append(" and ".join(parts))
                return findings
        const_f = np.where(usable, np.abs(wrap(arg_f - arg_f[usable][0])), 0.0)
        if np.max(const_f) < 1e-9 and np.sum(usable) > 1:
            findings.append(
                f"phase is the constant {_phase_text(float(arg_f[usable][0]))} for every term "
                "and every parameter value"
            )
            return findings
        # mirrored: arg H_f + arg H_true = n c with one c everywhere
        total = np.exp(1j * (arg_f + arg_r))
        if np.any(usable[:, 0]):
            c_angle = float(np.angle(total[usable[:, 0], 0][0]))
            model = np.exp(1j * c_angle * n)
            if np.all(~usable | (np.abs(total - model) < 1e-7)):
                findings.append(
                    "phase mirrored: the parameter-dependent part of the phase has the wrong "
                    f"sign (printed + true = {_phase_text(c_angle)} * n)"
                )
                return findings
        row_ok = np.all(phase_err < 1e-7, axis=-1)
        defined = np.any(usable, axis=-1)
        detail = f"phase off by up to {float(np.max(phase_err)) * DEG:.4g} deg"
        findings.append(
            _describe_component("phase", np.where(row_ok, 0.0, 1.0), defined, 0.5, params, detail)
        )
    return findings


def _diagnose(
    entry: PaperEquation,
    kind: str,
    params: dict[str, FloatArray],
    pointwise: NDArray[np.bool_],
    worst_dev: FloatArray,
    coef_ref: tuple[tuple[FloatArray, ComplexArray], tuple[FloatArray, ComplexArray]] | None,
    coef_terms: int,
    step: int,
    n_terms: int | None,
    auto_terms: int,
    theta: FloatArray,
    point_ref: tuple[FloatArray, FloatArray] | None,
    p_params: dict[str, FloatArray],
    point_d: Distortion | None,
) -> str:
    """One line, computed from the deviation: truncation, or term-ratio findings."""
    # Truncation: the same formula with enough terms passes.
    if (
        n_terms is not None
        and entry.convergence == "geometric"
        and point_ref is not None
        and point_d is not None
        and n_terms < auto_terms
        and np.max(worst_dev[~pointwise], initial=0.0) < _TOL
    ):
        e, b = _pointwise_dev(entry, kind, p_params, auto_terms, theta, point_ref)
        if max(float(np.max(e)), float(np.max(b))) < _TOL:
            needed = auto_terms
            lo, hi = n_terms, auto_terms
            while hi - lo > 1:
                mid = (lo + hi) // 2
                e, b = _pointwise_dev(entry, kind, p_params, mid, theta, point_ref)
                if max(float(np.max(e)), float(np.max(b))) < _TOL:
                    hi = mid
                else:
                    lo = mid
            needed = hi
            return (
                f"truncation only: {n_terms} terms leave {float(np.max(worst_dev)) * DEG:.3g} "
                f"deg; {needed} terms pass"
            )
    if entry.convergence == "closed":
        assert point_ref is not None
        values = entry.printed(theta, None, 1) if kind == "printed" else entry.corrected(
            theta, None, 1
        )
        diff = wrap(values - point_ref[1])
        if np.ptp(diff) < _TOL:
            return f"offset by {_phase_text(float(np.mean(diff)))}"
        worst = int(np.argmax(np.abs(diff[0] if diff.ndim > 1 else diff)))
        return (
            f"off by up to {float(np.max(np.abs(diff))) * DEG:.4g} deg "
            f"(at theta = {math.degrees(float(theta[worst])):.4g} deg)"
        )
    rows_f: list[ComplexArray] = []
    rows_r: list[ComplexArray] = []
    dcs_f: list[FloatArray] = []
    dcs_r: list[FloatArray] = []
    subsets: list[dict[str, FloatArray]] = []
    n_diag = min(N_DIAG, coef_terms)
    if np.any(pointwise) and point_d is not None:
        coeffs = _coefficients(entry, kind, p_params, n_diag)
        dc_r, h_r = _lift_coefficients(point_d, step * n_diag)
        rows_f.append(coeffs.terms)
        rows_r.append(h_r[..., step - 1 :: step][..., :n_diag])
        dcs_f.append(coeffs.dc)
        dcs_r.append(dc_r)
        subsets.append(p_params)
    if np.any(~pointwise) and coef_ref is not None:
        c_params = _subset(params, ~pointwise)
        coeffs = _coefficients(entry, kind, c_params, n_diag)
        dc_r, h_r = coef_ref[0]
        rows_f.append(coeffs.terms)
        rows_r.append(h_r[..., step - 1 :: step][..., :n_diag])
        dcs_f.append(coeffs.dc)
        dcs_r.append(dc_r)
        subsets.append(c_params)
    merged = {k: np.concatenate([s[k] for s in subsets]) for k in params}
    h_f = np.concatenate([np.reshape(r, (-1, n_diag)) for r in rows_f])
    h_r = np.concatenate([np.reshape(r, (-1, n_diag)) for r in rows_r])
    dc_f = np.concatenate([np.reshape(x, (-1,)) for x in dcs_f])
    dc_r = np.concatenate([np.reshape(x, (-1,)) for x in dcs_r])
    findings = _term_findings(h_f, h_r, dc_f, dc_r, merged)
    divergent = ~np.isfinite(worst_dev)
    if np.any(divergent):
        example = {k: round(float(v[np.argmax(divergent)]), 6) for k, v in params.items()}
        findings.insert(
            0, f"diverges at {int(np.sum(divergent))} of {divergent.size} sets (e.g. {example})"
        )
    if not findings:
        return (
            f"deviation {float(np.max(worst_dev)) * DEG:.3g} deg beyond the first {n_diag} "
            "terms (no pattern in the leading terms)"
        )
    return "; ".join(findings)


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
    n_terms: int = 15, tolerance_deg: float = 1e-3, ids: Iterable[str] | None = None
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
                err = _truncation_error(_entry, _build(np.array([v])), n_terms, theta)[0]
                return math.log(max(float(err), 1e-300)) - math.log(tolerance_deg)

            limits.append(float(brentq(gap, values[i], values[i + 1], xtol=1e-10)))
        out.append(TruncationStudy(key, name, values, errors, tolerance_deg, tuple(limits),
                                   n_terms))
    return tuple(out)


def fig7_claim(k: float = 1.1, n_terms: int = 15) -> tuple[float, float]:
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


def _course_specs() -> tuple[_CourseSpec, ...]:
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


def course_checks(progress: Callable[[str], None] | None = None) -> tuple[CourseCheck, ...]:
    """Run the paper's method on its stated courses: sweep (exact and FFT), then fit."""
    out = []
    for spec in _course_specs():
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


# ================================================================= figure data
@dataclass(frozen=True)
class Curve:
    """One plotted line: ``role`` is printed / corrected / exact / brute / fft."""

    label: str
    x: FloatArray
    y: FloatArray
    role: Literal["printed", "corrected", "exact", "brute", "fft"]


@dataclass(frozen=True)
class Panel:
    """One axes: curves plus axis labels (y in degrees)."""

    ylabel: str
    curves: tuple[Curve, ...]
    xlabel: str = ""
    xscale: Literal["linear", "log"] = "linear"
    yscale: Literal["linear", "log"] = "linear"


@dataclass(frozen=True)
class FigureData:
    """Everything a paper figure shows, computed; ``panels`` share the x axis quantity."""

    number: int
    title: str
    panels: tuple[Panel, ...]

    def columns(self) -> dict[str, FloatArray]:
        """Flat columns for CSV: ``panel<i>.<label>.x`` / ``.y``."""
        out: dict[str, FloatArray] = {}
        for i, panel in enumerate(self.panels, start=1):
            for curve in panel.curves:
                out[f"p{i}:{curve.label} x"] = curve.x
                out[f"p{i}:{curve.label} y"] = curve.y
        return out


def _theta_deg(count: int = 1441) -> tuple[FloatArray, FloatArray]:
    deg = np.linspace(0.0, 360.0, count)
    return deg, np.radians(deg)


def _limit_figure(number: int, title: str, eq_closed: str | None, eq_series: str,
                  ) -> FigureData:
    deg, theta = _theta_deg()
    entry = EQUATIONS[eq_series]
    d = entry.distortion()
    curves = [Curve("brute-force atan2", deg, angle_error(theta, d) * DEG, "brute")]
    if eq_closed is not None:
        curves.append(Curve(f"({eq_closed}) printed", deg,
                            EQUATIONS[eq_closed].printed(theta) * DEG, "printed"))
    curves.append(Curve(f"({eq_series}) printed, 15 terms", deg,
                        entry.printed(theta, None, 15) * DEG, "printed"))
    if entry.has_correction:
        curves.append(Curve(f"({eq_series}) corrected, 15 terms", deg,
                            entry.corrected(theta, None, 15) * DEG, "corrected"))
    return FigureData(number, title, (Panel("error ε (deg)", tuple(curves), "θ (deg)"),))


def _phase_deg(phase: FloatArray) -> FloatArray:
    """Phase in degrees on [-90, 270), so that 180° (a negative coefficient) does not flicker."""
    return np.asarray(np.mod(np.degrees(phase) + 90.0, 360.0) - 90.0)


def figure_data() -> tuple[FigureData, ...]:
    """The data of Figures 1-7, each overlaying printed, corrected/exact and brute force."""
    figs = [
        _limit_figure(1, "Fig. 1: error ε in the limit k → ∞", "8", "12"),
    ]
    # Fig. 2: second harmonic vs k
    k = np.geomspace(0.05, 20.0, 121)
    e13 = EQUATIONS["13"]
    exact = sweep("sin_amplitude / cos_amplitude", k, n_harmonics=2)
    fft = sweep("sin_amplitude / cos_amplitude", k, n_harmonics=2, method="fft", n_samples=256)
    printed = np.abs(e13.printed_coefficients({"k": k}, 1).terms[:, 0])
    figs.append(FigureData(2, "Fig. 2: amplitude C1 of the second harmonic vs k", (Panel(
        "C1 (deg)",
        (Curve("(13) printed", k, printed * DEG, "printed"),
         Curve("exact spectrum", k, exact.amplitude[:, 1] * DEG, "exact"),
         Curve("FFT of brute-force atan2", k, fft.amplitude[:, 1] * DEG, "fft")),
        "k = B1/A1", "log"),)))
    figs.append(_limit_figure(3, "Fig. 3: error ε in the limit φs → 90°", None, "18"))
    # Fig. 4: C0, C1, phi1 vs phi_s
    phi_deg = np.linspace(0.0, 90.0, 91)
    phi = np.radians(phi_deg)
    e19 = EQUATIONS["19"]
    par = {"phi_s": phi, "phi_c": np.zeros_like(phi)}
    co = e19.printed_coefficients(par, 1)
    ex = sweep("sin_phase", phi, n_harmonics=2)
    ff = sweep("sin_phase", phi, n_harmonics=2, method="fft", n_samples=256)
    keep = phi_deg > 0  # the phase of a zero harmonic is undefined
    figs.append(FigureData(4, "Fig. 4: offset C0, amplitude C1 and phase φ1 of the second "
                              "harmonic vs φs", (
        Panel("C0 (deg)", (Curve("(19) printed", phi_deg, co.dc * DEG, "printed"),
                           Curve("exact spectrum", phi_deg, ex.dc * DEG, "exact"),
                           Curve("FFT of brute-force atan2", phi_deg, ff.dc * DEG, "fft"))),
        Panel("C1 (deg)", (Curve("(19) printed", phi_deg, np.abs(co.terms[:, 0]) * DEG,
                                 "printed"),
                           Curve("exact spectrum", phi_deg, ex.amplitude[:, 1] * DEG, "exact"),
                           Curve("FFT of brute-force atan2", phi_deg, ff.amplitude[:, 1] * DEG,
                                 "fft"))),
        Panel("φ1 (deg)", (
            Curve("(19) printed", phi_deg[keep], np.angle(co.terms[keep, 0]) * DEG, "printed"),
            Curve("exact spectrum", phi_deg[keep], ex.phase[keep, 1] * DEG, "exact"),
            Curve("FFT of brute-force atan2", phi_deg[keep], ff.phase[keep, 1] * DEG, "fft")),
            "φs (deg)"),
    )))
    # Fig. 5: first harmonic vs A0
    a0 = np.linspace(-3.0, 3.0, 241)
    ex5 = sweep("cos_offset", a0, n_harmonics=1)
    ff5 = sweep("cos_offset", a0, n_harmonics=1, method="fft", n_samples=256)
    pr_h = np.full(a0.shape, np.nan, dtype=np.complex128)
    co_h = np.full(a0.shape, np.nan, dtype=np.complex128)
    for key in ("21a", "21b", "21c"):
        entry = EQUATIONS[key]
        inside = entry.in_domain({"A0": a0, "A1": np.ones_like(a0)})
        par5 = {"A0": a0[inside], "A1": np.ones(int(np.sum(inside)))}
        pr_h[inside] = entry.printed_coefficients(par5, 1).terms[:, 0]
        co_h[inside] = entry.corrected_coefficients(par5, 1).terms[:, 0]
    figs.append(FigureData(5, "Fig. 5: first harmonic of the error vs offset A0 (A1 = B1 = 1)", (
        Panel("C1 (deg)", (Curve("(21) printed", a0, np.abs(pr_h) * DEG, "printed"),
                           Curve("(21) corrected", a0, np.abs(co_h) * DEG, "corrected"),
                           Curve("exact spectrum", a0, ex5.amplitude[:, 0] * DEG, "exact"),
                           Curve("FFT of brute-force atan2", a0, ff5.amplitude[:, 0] * DEG,
                                 "fft"))),
        Panel("φ1 (deg, in [-90°, 270°))", (
            Curve("(21) printed", a0, _phase_deg(np.angle(pr_h)), "printed"),
            Curve("(21) corrected", a0, _phase_deg(np.angle(co_h)), "corrected"),
            Curve("exact spectrum", a0, _phase_deg(ex5.phase[:, 0]), "exact"),
            Curve("FFT of brute-force atan2", a0, _phase_deg(ff5.phase[:, 0]), "fft")),
              "A0 / A1"),
    )))
    # Fig. 6: offset and second harmonic vs Delta_c
    dcv = np.linspace(-0.95, 10.0, 221)
    e26 = EQUATIONS["26"]
    par6 = {"Delta_c": dcv, "A1": np.ones_like(dcv)}
    pr6 = e26.printed_coefficients(par6, 1)
    ex6 = sweep("common_cos", dcv, n_harmonics=2)
    ff6 = sweep("common_cos", dcv, n_harmonics=2, method="fft", n_samples=256)
    h_ex = ex6.harmonics[:, 1]
    h_ff = ff6.harmonics[:, 1]
    figs.append(FigureData(6, "Fig. 6: offset C0 and second harmonic (C1s, C1c) vs Δc (A1 = 1)", (
        Panel("C0 (deg)", (Curve("(26) printed", dcv, pr6.dc * DEG, "printed"),
                           Curve("exact spectrum", dcv, ex6.dc * DEG, "exact"),
                           Curve("FFT of brute-force atan2", dcv, ff6.dc * DEG, "fft"))),
        Panel("C1s, C1c (deg)", (
            Curve("(26) printed C1s", dcv, pr6.terms[:, 0].real * DEG, "printed"),
            Curve("(26) printed C1c", dcv, pr6.terms[:, 0].imag * DEG, "printed"),
            Curve("exact C1s", dcv, h_ex.real * DEG, "exact"),
            Curve("exact C1c", dcv, h_ex.imag * DEG, "exact"),
            Curve("FFT C1s", dcv, h_ff.real * DEG, "fft"),
            Curve("FFT C1c", dcv, h_ff.imag * DEG, "fft")), "Δc / A1"),
    )))
    # Fig. 7: predicted (13) vs actual at k = 1.1
    deg, theta = _theta_deg()
    pred = e13.printed(theta, {"k": 1.1}, 15)
    actual = angle_error(theta, e13.distortion({"k": 1.1}))
    figs.append(FigureData(7, "Fig. 7: predicted (13), 15 terms, and actual error at k = 1.1", (
        Panel("error ε (deg)", (Curve("(13) printed, 15 terms", deg, pred * DEG, "printed"),
                                Curve("brute-force atan2", deg, actual * DEG, "brute"))),
        Panel("difference (deg)", (
            Curve("(13) - atan2", deg, wrap(pred - actual) * DEG, "printed"),), "θ (deg)"),
    )))
    return tuple(figs)


# ================================================================= everything at once
@dataclass(frozen=True)
class PaperAudit:
    """The complete computed audit: equations, numerical claims and the paper's method."""

    checks: tuple[EquationCheck, ...]
    truncation: tuple[TruncationStudy, ...]
    fig7_max_deg: float
    fig7_amplitude_deg: float
    courses: tuple[CourseCheck, ...]
    sse: tuple[SSEClaim, ...]
    n_terms: int | None


def audit_paper(
    n_terms: int | None = None, progress: Callable[[str], None] | None = None
) -> PaperAudit:
    """Run :func:`verify_paper`, the truncation study, the Fig. 7 claim and the course fits."""
    checks = verify_paper(n_terms, progress=progress)
    truncation = truncation_studies()
    if progress is not None:
        progress("truncation")
    fig7 = fig7_claim()
    courses = course_checks(progress)
    return PaperAudit(
        checks=checks,
        truncation=truncation,
        fig7_max_deg=fig7[0],
        fig7_amplitude_deg=fig7[1],
        courses=courses,
        sse=sse_claims(courses),
        n_terms=n_terms,
    )


#: Number of progress steps of :func:`audit_paper`.
AUDIT_STEPS = len(EQUATIONS) + 1 + len(_course_specs())
