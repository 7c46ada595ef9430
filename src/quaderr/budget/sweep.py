"""Installation tolerance from a measured sweep (``quaderr budget-sweep``).

The recordings of one sensor at several values of a physical quantity (the shared RM44 data:
the magnet shifted by 0 to 450 um) are fitted one by one with the harmonic estimator
(:func:`quaderr.sensor.fit_harmonic`, with its standard errors); the course of every distortion
component against the quantity is fitted with :func:`quaderr.paper.fit_course` and its ranked
families; the courses become a budget quantity (:class:`~quaderr.budget.courses.CourseMap`),
so that a tolerance on the quantity maps onto the distortion; the allowed tolerance on the
quantity for a target comes from the exact worst case (:func:`~quaderr.budget.allowed_alone`).
Leave-one-out over the recordings validates the prediction.
"""

from __future__ import annotations

import math
import re
import warnings
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import minimize_scalar

from quaderr._errors import InputError
from quaderr.budget.allowed import allowed_alone
from quaderr.budget.courses import SCALAR_COMPONENTS, CourseMap, harmonic_components
from quaderr.budget.evaluate import exact_metric
from quaderr.budget.spec import BudgetSpec, parse_spec
from quaderr.model import Distortion, wrap
from quaderr.paper import FamilyFit, fit_course
from quaderr.sensor import Recording, fit_harmonic

__all__ = [
    "CourseChoice",
    "InstallationTolerance",
    "LeaveOneOut",
    "SweepBudget",
    "SweepPoint",
    "fit_points",
    "sweep_budget",
]

FloatArray = NDArray[np.float64]
Metric = Literal["peak", "peak_to_peak", "rms"]
Progress = Callable[[str, int, int], None]


@dataclass(frozen=True)
class SweepPoint:
    """One recording of the sweep, fitted.

    Attributes
    ----------
    source : str
    value : float
        The quantity's value (e.g. displacement in um).
    components : dict
        Component -> value (normalised by the Cos amplitude; phases in degrees).
    stderr : dict
        Component -> standard error (delta method from the estimator's standard errors;
        amplitude-phase covariances of the harmonics neglected).
    harmonics : int
        Signal harmonics in the fit.
    metric : float
        The uncalibrated metric (radians) of the fitted distortion, exact.
    measured : float
        The same metric of the recorded error itself, ``wrap(atan2(Sin, Cos) - theta)`` at
        the samples (includes noise; a sampled maximum).
    """

    source: str
    value: float
    components: dict[str, float]
    stderr: dict[str, float]
    harmonics: int
    metric: float
    measured: float


@dataclass(frozen=True)
class CourseChoice:
    """The family chosen for one component's course.

    Attributes
    ----------
    component : str
    family : str
        Chosen by BIC, ``n ln(SSE/n) + p ln n``, among the fitted families (``fit_course``
        ranks by SSE alone, which always favours the largest family).
    expression : str
    ranking : tuple of (family, sse, bic)
        ``fit_course``'s SSE ranking with each family's BIC.
    chi2_dof : float
        ``SSE / (sigma^2 (n - p))`` of the chosen fit with ``sigma`` the mean standard error of
        the component: about 1 when the scatter is the estimator's noise, larger when the
        recordings scatter more than their noise (repositioning, drift).
    """

    component: str
    family: str
    expression: str
    ranking: tuple[tuple[str, float, float], ...]
    chi2_dof: float


@dataclass(frozen=True)
class LeaveOneOut:
    """Leave-one-out validation: each recording predicted from the courses of the others.

    Attributes
    ----------
    values : ndarray
        The quantity at each left-out recording.
    fitted : ndarray
        Metric of the left-out recording's own fitted distortion (radians).
    predicted : ndarray
        Metric predicted there by the courses fitted without it (radians).
    """

    values: FloatArray
    fitted: FloatArray
    predicted: FloatArray

    @property
    def errors(self) -> FloatArray:
        """``predicted - fitted`` (radians)."""
        return self.predicted - self.fitted

    @property
    def rms_error(self) -> float:
        """RMS prediction error (radians)."""
        return float(np.sqrt(np.mean(self.errors**2)))

    @property
    def max_error(self) -> float:
        """Largest absolute prediction error (radians)."""
        return float(np.max(np.abs(self.errors)))


@dataclass(frozen=True)
class InstallationTolerance:
    """How far the quantity may move from its best value for a target.

    Attributes
    ----------
    target_deg : float
    best_value : float
        The quantity where the predicted metric is smallest (within the measured range).
    best_metric : float
        That smallest metric (radians).
    half_width : float or None
        Largest ``t`` with the worst case over ``best +- t`` within the target (0 when the
        target cannot be met even at the best value; None when it holds up to the cap).
    extrapolated : bool
        ``best +- t`` leaves the measured range (the courses are extrapolated there).
    within_sweep : tuple of float or None
        The interval around the best value, inside the measured range, where the predicted
        metric stays within the target (None when there is none).
    """

    target_deg: float
    best_value: float
    best_metric: float
    half_width: float | None
    extrapolated: bool
    within_sweep: tuple[float, float] | None


@dataclass(frozen=True)
class SweepBudget:
    """The installation budget of one sweep."""

    quantity: str
    metric: Metric
    points: tuple[SweepPoint, ...]
    courses: CourseMap
    choices: tuple[CourseChoice, ...]
    loo: LeaveOneOut
    tolerances: tuple[InstallationTolerance, ...]
    families: tuple[str, ...] | None

    def predict(self, x: ArrayLike) -> FloatArray:
        """The metric (radians) the courses predict at quantity values ``x``, exact."""
        lo = self.courses.x_range[0]
        spec = _quantity_spec(self.courses, self.metric, 1.0, lo)
        values = np.asarray(x, dtype=np.float64)
        return _metric_of(spec.distortion({self.quantity: values - lo}), self.metric)

    def spec(self, target_deg: float, nominal: float, half_width: float) -> BudgetSpec:
        """A budget spec on the quantity alone: ``nominal +- half_width``."""
        return _quantity_spec(self.courses, self.metric, target_deg, nominal, half_width)


def _normalised_components(fit: Any, orders: Sequence[int]) -> tuple[dict[str, float],
                                                                      dict[str, float]]:
    d: Distortion = fit.distortion
    se = fit.stderr
    a1 = float(d.cos_amplitude)
    values = {
        "cos_offset": float(d.cos_offset) / a1,
        "sin_offset": float(d.sin_offset) / a1,
        "sin_amplitude": float(d.sin_amplitude) / a1,
        "cos_phase_deg": math.degrees(float(d.cos_phase)),
        "sin_phase_deg": math.degrees(float(d.sin_phase)),
    }
    errors = {
        "cos_offset": se.get("cos_offset", math.nan) / a1,
        "sin_offset": se.get("sin_offset", math.nan) / a1,
        "sin_amplitude": se.get("amplitude_ratio", math.nan),
        "cos_phase_deg": math.degrees(se.get("cos_phase", math.nan)),
        "sin_phase_deg": math.degrees(se.get("sin_phase", math.nan)),
    }
    for channel, mapping in (("cos", d.cos_harmonics), ("sin", d.sin_harmonics)):
        for k in orders:
            amplitude, phase = (float(v) for v in mapping.get(k, (0.0, 0.0)))
            inphase, quadrature = harmonic_components(channel, k)
            values[inphase] = amplitude * math.cos(phase) / a1
            values[quadrature] = amplitude * math.sin(phase) / a1
            sa = se.get(f"{channel}_harmonic_{k}_amplitude", math.nan) / a1
            sp = se.get(f"{channel}_harmonic_{k}_phase", math.nan) * amplitude / a1
            errors[inphase] = math.hypot(sa * math.cos(phase), sp * math.sin(phase))
            errors[quadrature] = math.hypot(sa * math.sin(phase), sp * math.cos(phase))
    return values, errors


def _metric_of(d: Distortion, metric: Metric) -> FloatArray:
    return exact_metric(d, metric)


def _sampled_metric(error: FloatArray, metric: Metric) -> float:
    if metric == "peak":
        return float(np.max(np.abs(error)))
    if metric == "peak_to_peak":
        return float(np.ptp(error))
    return float(np.sqrt(np.mean(error**2)))


def fit_points(
    recordings: Sequence[Recording],
    values: Sequence[float],
    *,
    harmonics: Literal["auto"] | int = "auto",
    metric: Metric = "peak",
    progress: Callable[[int], None] | None = None,
) -> tuple[SweepPoint, ...]:
    """Fit every recording with :func:`quaderr.sensor.fit_harmonic` at one common ``K``.

    With ``harmonics="auto"`` each recording first chooses its own ``K`` by BIC, and the most
    frequent choice (the larger one on a tie) is then used for all, so that every recording
    has the same components.
    """
    if len(recordings) != len(values):
        raise InputError(f"got {len(recordings)} recordings but {len(values)} values")
    if len(recordings) < 4:
        raise InputError(f"a sweep needs at least 4 recordings, got {len(recordings)}")
    for r in recordings:
        if r.reference is None:
            raise InputError(f"{r.source}: the sweep needs a reference angle column")
    references = [np.asarray(r.reference, dtype=np.float64) for r in recordings]
    if harmonics == "auto":
        chosen = [fit_harmonic(r.sin, r.cos, ref).harmonics
                  for r, ref in zip(recordings, references, strict=True)]
        counts = Counter(chosen)
        order = max(counts, key=lambda k: (counts[k], k))
    else:
        order = int(harmonics)
    points = []
    for r, ref, x in zip(recordings, references, values, strict=True):
        fit = fit_harmonic(r.sin, r.cos, ref, harmonics=order)
        comps, errors = _normalised_components(fit, range(2, order + 1))
        theta = fit.true_angle(ref)
        recorded = wrap(np.arctan2(r.sin, r.cos) - theta)
        points.append(SweepPoint(
            source=r.source, value=float(x), components=comps, stderr=errors,
            harmonics=order, metric=float(_metric_of(fit.distortion, metric)),
            measured=_sampled_metric(np.asarray(recorded), metric),
        ))
        if progress is not None:
            progress(1)
    return tuple(sorted(points, key=lambda p: p.value))


def _bic(fit: FamilyFit) -> float:
    n = fit.n_points
    sse = max(fit.sse, 1e-300)
    return n * math.log(sse / n) + fit.n_parameters * math.log(n)


def _fit_quiet(x: FloatArray, y: FloatArray, families: Sequence[str] | None) -> Any:
    with warnings.catch_warnings():
        # an ill-conditioned family still ranks; BIC then decides, and the choice is shown
        warnings.simplefilter("ignore", category=Warning)
        return fit_course(x, y) if families is None else fit_course(x, y, families=families)


def _has_pole(fit: FamilyFit, lo: float, hi: float) -> bool:
    """A pole of a rational or tangent fit within the range widened by half its width.

    The courses are used up to there when a tolerance reaches beyond the measured range.
    """
    margin = 0.5 * (hi - lo)
    a, b = lo - margin, hi + margin
    kind, *rest = fit.family.split(":")
    p = np.asarray(fit.parameters, dtype=np.float64)
    if kind == "rational":
        num = int(rest[0].split("/")[0])
        denominator = np.concatenate([[1.0], p[num + 1 :]])  # 1 + b1 x + ... (rising powers)
        roots = np.roots(denominator[::-1])
        real = roots[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))].real
        return bool(np.any((real >= a) & (real <= b)))
    if kind == "tangent":
        inner = np.sort([p[1] * a + p[2], p[1] * b + p[2]])
        first = math.ceil((inner[0] - math.pi / 2) / math.pi)
        return bool(first * math.pi + math.pi / 2 <= inner[1])
    return False


def _choose(component: str, x: FloatArray, y: FloatArray, sigma: float,
            families: Sequence[str] | None) -> tuple[FamilyFit, CourseChoice]:
    course = _fit_quiet(x, y, families)
    lo, hi = float(x.min()), float(x.max())
    usable = [f for f in course.fits
              if np.all(np.isfinite(f.predict(x))) and not _has_pole(f, lo, hi)]
    if not usable:
        raise InputError(f"no family fits the course of {component} without a pole")
    best = min(usable, key=_bic)
    dof = max(best.n_points - best.n_parameters, 1)
    chi2 = best.sse / (sigma * sigma * dof) if sigma > 0 and math.isfinite(sigma) else math.nan
    ranking = tuple((f.family, float(f.sse), _bic(f)) for f in course.fits)
    return best, CourseChoice(component, best.family, best.expression(digits=4), ranking, chi2)


def fit_courses(
    quantity: str, points: Sequence[SweepPoint], *, families: Sequence[str] | None = None
) -> tuple[CourseMap, tuple[CourseChoice, ...]]:
    """Fit the course of every component with ``fit_course``; choose each family by BIC."""
    x = np.array([p.value for p in points])
    fits: dict[str, FamilyFit] = {}
    choices = []
    for name in points[0].components:
        y = np.array([p.components[name] for p in points])
        sigma = float(np.nanmean([p.stderr[name] for p in points]))
        fit, choice = _choose(name, x, y, sigma, families)
        fits[name] = fit
        choices.append(choice)
    return CourseMap(quantity, fits, (float(x.min()), float(x.max()))), tuple(choices)


def _refit(courses: CourseMap, x: FloatArray, points: Sequence[SweepPoint]) -> CourseMap:
    """The same families refitted to other points (for leave-one-out)."""
    fits = {}
    for name, fit in courses.fits.items():
        y = np.array([p.components[name] for p in points])
        fits[name] = _fit_quiet(x, y, (fit.family,)).best
    return CourseMap(courses.quantity, fits, (float(x.min()), float(x.max())))


def _quantity_spec(courses: CourseMap, metric: str, target_deg: float,
                   nominal: float, half_width: float = 1.0) -> BudgetSpec:
    return parse_spec(
        {
            "metric": metric,
            "target_deg": target_deg,
            "nominal": {courses.quantity: nominal},
            "tolerances": {courses.quantity: {"uniform": [-half_width, half_width]}},
        },
        source=f"sweep of {courses.quantity}",
        quantities={courses.quantity: courses},
    )


def leave_one_out(
    courses: CourseMap, points: Sequence[SweepPoint], *, metric: Metric = "peak"
) -> LeaveOneOut:
    """Predict each recording's metric from the courses refitted without it.

    The families stay those chosen on all recordings (their parameters are refitted); the
    family choice itself is not repeated per fold.
    """
    x = np.array([p.value for p in points])
    predicted = np.empty(x.size)
    for i in range(x.size):
        keep = [p for j, p in enumerate(points) if j != i]
        fold = _refit(courses, x[np.arange(x.size) != i], keep)
        spec = _quantity_spec(fold, metric, 1.0, float(x[i]))
        predicted[i] = float(_metric_of(spec.distortion(), metric))
    return LeaveOneOut(x, np.array([p.metric for p in points]), predicted)


def installation_tolerance(
    courses: CourseMap, *, target_deg: float, metric: Metric = "peak", rel_tol: float = 1e-3
) -> InstallationTolerance:
    """Best value of the quantity and the symmetric tolerance around it for a target.

    Notes
    -----
    The best value minimises the predicted metric over the measured range (a 401-point scan,
    then a bounded Brent refinement).  The half-width is :func:`allowed_alone` on a spec whose
    only key is the quantity (exact worst case over ``best +- t``, bracketing and regula falsi
    to ``rel_tol``).  ``within_sweep`` is read from a 2001-point scan of the measured range.
    """
    lo, hi = courses.x_range
    spec0 = _quantity_spec(courses, metric, target_deg, lo)
    grid = np.linspace(lo, hi, 401)
    scan = _metric_of(spec0.distortion({courses.quantity: grid - lo}), metric)
    i = int(np.argmin(scan))
    a, b = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]

    def at(x: float) -> float:
        return float(_metric_of(spec0.distortion({courses.quantity: x - lo}), metric))

    if b > a:
        refined = minimize_scalar(at, bounds=(a, b), method="bounded",
                                  options={"xatol": 1e-6 * (hi - lo)})
        best, best_metric = (float(refined.x), float(refined.fun))
        if best_metric > scan[i]:
            best, best_metric = float(grid[i]), float(scan[i])
    else:
        best, best_metric = float(grid[i]), float(scan[i])
    # the search starts from +-10 % of the measured range
    spec = _quantity_spec(courses, metric, target_deg, best, 0.1 * (hi - lo))
    half = allowed_alone(spec, courses.quantity, rel_tol=rel_tol)
    extrapolated = half is None or best - half < lo or best + half > hi
    fine = np.linspace(lo, hi, 2001)
    values = _metric_of(spec0.distortion({courses.quantity: fine - lo}), metric)
    ok = values <= math.radians(target_deg)
    within: tuple[float, float] | None = None
    j = int(np.argmin(np.abs(fine - best)))
    if ok[j]:
        left = j
        while left > 0 and ok[left - 1]:
            left -= 1
        right = j
        while right < fine.size - 1 and ok[right + 1]:
            right += 1
        within = (float(fine[left]), float(fine[right]))
    return InstallationTolerance(target_deg, best, best_metric, half, extrapolated, within)


def sweep_budget(
    recordings: Sequence[Recording],
    values: Sequence[float],
    *,
    quantity: str,
    targets_deg: Sequence[float] = (0.5, 1.0),
    metric: Metric = "peak",
    harmonics: Literal["auto"] | int = "auto",
    families: Sequence[str] | None = None,
    progress: Progress | None = None,
) -> SweepBudget:
    """Fit the sweep, its courses, validate by leave-one-out, and find the tolerances.

    Parameters
    ----------
    recordings : sequence of Recording
        One recording per value of the quantity (with a reference angle).
    values : sequence of float
        The quantity at each recording.
    quantity : str
        Its key (lower case, e.g. ``"displacement_um"``).
    targets_deg : sequence of float
        Targets for the metric (degrees, > 0).
    metric : "peak", "peak_to_peak" or "rms"
        The uncalibrated metric.
    harmonics : "auto" or int
        Signal harmonics of the fits (see :func:`fit_points`).
    families : sequence of str, optional
        Families offered to ``fit_course`` (default: its own default set).
    progress : callable, optional
        ``progress(stage, done, total)``.
    """
    if not re.match(r"^[a-z][a-z0-9_]*$", quantity) or quantity in SCALAR_COMPONENTS:
        raise InputError(f"quantity must be a new lower-case name, got {quantity!r}")
    for t in targets_deg:
        if not (isinstance(t, int | float) and math.isfinite(t) and t > 0):
            raise InputError(f"targets_deg must be numbers > 0, got {t!r}")

    def tick(stage: str, total: int) -> Callable[[int], None]:
        done = [0]

        def step(n: int) -> None:
            done[0] += n
            if progress is not None:
                progress(stage, done[0], total)

        return step

    points = fit_points(recordings, values, harmonics=harmonics, metric=metric,
                        progress=tick("fitting", len(recordings)))
    if len({p.value for p in points}) < 4:
        raise InputError("a sweep needs at least 4 distinct values of the quantity")
    courses, choices = fit_courses(quantity, points, families=families)
    loo = leave_one_out(courses, points, metric=metric)
    step = tick("tolerance", len(targets_deg))
    tolerances = []
    for t in targets_deg:
        tolerances.append(installation_tolerance(courses, target_deg=float(t), metric=metric))
        step(1)
    return SweepBudget(quantity, metric, points, courses, choices, loo, tuple(tolerances),
                       None if families is None else tuple(families))
