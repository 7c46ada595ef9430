"""Least-squares fits of candidate function families to the course of one harmonic.

This is the second half of the paper's method: sweep one distortion, read a harmonic's
amplitude, phase or offset against the swept value (its *course*), then find the function family
that describes that course best.  :func:`fit_course` fits every requested family and ranks the
fits by their sum of squared errors (SSE).

Families (``families=`` accepts these spellings)::

    "linear"          y = c0 + c1 x
    "polynomial:d"    y = sum_{j<=d} c_j x^j
    "rational:p/q"    y = (sum_{j<=p} a_j x^j) / (1 + sum_{1<=j<=q} b_j x^j)
    "tangent"         y = a tan(b x + c) + d
    "arctangent"      y = a atan(b x + c) + d
    "power"           y = a x^b + c            (x > 0 only)

Fits that are numerically exact (SSE below the ``exact_tolerance`` level) tie, and ties go to the
family with fewer parameters, so that an exactly rational course is reported as ``rational:1/1``
and not as a rational of higher degree that contains it.
"""

from __future__ import annotations

import math
import re
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning

__all__ = ["DEFAULT_FAMILIES", "CourseFit", "FamilyFit", "IllConditionedFitWarning", "fit_course"]

FloatArray = NDArray[np.float64]

DEFAULT_FAMILIES: tuple[str, ...] = (
    "linear",
    "polynomial:2",
    "polynomial:3",
    "rational:1/1",
    "rational:1/2",
    "rational:2/2",
    "tangent",
    "arctangent",
    "power",
)

_FAMILY_FORMS = "'linear', 'polynomial:d', 'rational:p/q', 'tangent', 'arctangent', 'power'"

#: Budget of model evaluations per Levenberg-Marquardt refinement.
MAX_EVALUATIONS = 150

#: Singular-value ratio above which a fit's covariance is called ill-conditioned.
CONDITION_LIMIT = 1e12


class IllConditionedFitWarning(QuaderrWarning):
    """The best fit's Jacobian is (nearly) rank deficient; its covariance is unreliable."""


@dataclass(frozen=True)
class FamilyFit:
    """One fitted family.

    Attributes
    ----------
    family : str
        Canonical family name, e.g. ``"rational:1/1"``.
    parameter_names : tuple of str
    parameters : ndarray, shape ``(p,)``
    covariance : ndarray, shape ``(p, p)``
        ``s^2 (J^T J)^+`` with ``s^2 = SSE / (n - p)``.
    sse : float
        Sum of squared residuals, in the squared unit of ``y``.
    n_points : int
    condition_number : float
        Ratio of the largest to the smallest singular value of the column-scaled Jacobian.
    """

    family: str
    parameter_names: tuple[str, ...]
    parameters: FloatArray
    covariance: FloatArray
    sse: float
    n_points: int
    condition_number: float

    @property
    def n_parameters(self) -> int:
        """Number of fitted parameters."""
        return len(self.parameter_names)

    @property
    def ill_conditioned(self) -> bool:
        """True when the covariance is unreliable (see :data:`CONDITION_LIMIT`)."""
        return not self.condition_number < CONDITION_LIMIT

    @property
    def standard_errors(self) -> FloatArray:
        """Square roots of the covariance diagonal."""
        return np.sqrt(np.clip(np.diag(self.covariance), 0.0, None))

    def predict(self, x: ArrayLike) -> FloatArray:
        """Evaluate the fitted function."""
        return _spec(self.family).model(np.asarray(x, dtype=np.float64), self.parameters)

    def expression(self, *, digits: int = 6) -> str:
        """The fitted function as text, e.g. ``(-1 + 1 x) / (1 + 1 x)``."""
        p = [f"{v:.{digits}g}" for v in self.parameters]
        kind, *rest = self.family.split(":")
        if kind in ("linear", "polynomial"):
            return _poly_text(p)
        if kind == "rational":
            num, _den = (int(s) for s in rest[0].split("/"))
            return f"({_poly_text(p[: num + 1])}) / ({_poly_text(['1', *p[num + 1 :]])})"
        if kind == "tangent":
            return f"{p[0]} tan({p[1]} x + {p[2]}) + {p[3]}"
        if kind == "arctangent":
            return f"{p[0]} atan({p[1]} x + {p[2]}) + {p[3]}"
        return f"{p[0]} x^{p[1]} + {p[2]}"


def _poly_text(coeffs: Sequence[str]) -> str:
    terms = []
    for power, c in enumerate(coeffs):
        terms.append(c if power == 0 else (f"{c} x" if power == 1 else f"{c} x^{power}"))
    return " + ".join(terms).replace("+ -", "- ")


@dataclass(frozen=True)
class CourseFit:
    """All fits of one course, best first.

    Attributes
    ----------
    fits : tuple of FamilyFit
        Ranked by SSE; numerically exact fits tie and the one with fewer parameters wins.
    skipped : tuple of (family, reason)
        Families that could not be fitted (e.g. ``power`` with ``x <= 0``).
    exact_level : float
        The SSE below which a fit counts as numerically exact for the ranking.
    """

    fits: tuple[FamilyFit, ...]
    skipped: tuple[tuple[str, str], ...]
    exact_level: float

    @property
    def best(self) -> FamilyFit:
        """The best-ranked fit."""
        return self.fits[0]

    def get(self, family: str) -> FamilyFit:
        """The fit of one family (canonical or user spelling)."""
        name = _spec(family).name
        for fit in self.fits:
            if fit.family == name:
                return fit
        raise InputError(
            f"family {family!r} was not fitted; fitted: {', '.join(f.family for f in self.fits)}"
        )


# ---------------------------------------------------------------- family specifications
@dataclass(frozen=True)
class _Spec:
    name: str
    names: tuple[str, ...]
    model: Callable[[FloatArray, FloatArray], FloatArray]
    start: Callable[[FloatArray, FloatArray], list[FloatArray]]
    linear: bool = False


def _poly_model(x: FloatArray, p: FloatArray) -> FloatArray:
    return np.asarray(np.polynomial.polynomial.polyval(x, p), dtype=np.float64)


def _poly_spec(degree: int, name: str) -> _Spec:
    def start(x: FloatArray, y: FloatArray) -> list[FloatArray]:
        basis = np.vander(x, degree + 1, increasing=True)
        return [np.asarray(np.linalg.lstsq(basis, y, rcond=None)[0], dtype=np.float64)]

    return _Spec(name, tuple(f"c{j}" for j in range(degree + 1)), _poly_model, start, True)


def _rational_spec(num: int, den: int) -> _Spec:
    def model(x: FloatArray, p: FloatArray) -> FloatArray:
        numerator = np.polynomial.polynomial.polyval(x, p[: num + 1])
        denominator = np.polynomial.polynomial.polyval(x, np.concatenate([[1.0], p[num + 1 :]]))
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.asarray(numerator / denominator)

    def start(x: FloatArray, y: FloatArray) -> list[FloatArray]:
        # Linearised problem  y Q(x) = P(x):  y = P(x) - y sum_j b_j x^j.
        left = np.vander(x, num + 1, increasing=True)
        right = -y[:, None] * np.vander(x, den + 1, increasing=True)[:, 1:]
        solution = np.linalg.lstsq(np.hstack([left, right]), y, rcond=None)[0]
        return [np.asarray(solution, dtype=np.float64)]

    names = tuple(f"a{j}" for j in range(num + 1)) + tuple(f"b{j}" for j in range(1, den + 1))
    return _Spec(f"rational:{num}/{den}", names, model, start)


def _projected_starts(
    x: FloatArray,
    y: FloatArray,
    inner: Callable[[FloatArray], FloatArray],
    spans: FloatArray,
) -> list[FloatArray]:
    """Starts for ``a f(b x + c) + d``: scan the inner range ``[u0, u1]``, solve a, d linearly."""
    x_lo, x_hi = float(np.min(x)), float(np.max(x))
    width = x_hi - x_lo
    scored: list[tuple[float, FloatArray]] = []
    for i, u0 in enumerate(spans):
        for u1 in spans[i + 1 :]:
            b = (u1 - u0) / width
            c = u0 - b * x_lo
            f = inner(b * x + c)
            basis = np.column_stack([f, np.ones_like(x)])
            coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
            sse = float(np.sum((basis @ coef - y) ** 2))
            if math.isfinite(sse):
                scored.append((sse, np.array([coef[0], b, c, coef[1]])))
    scored.sort(key=lambda item: item[0])
    return [p for _, p in scored[:2]]


def _tangent_model(x: FloatArray, p: FloatArray) -> FloatArray:
    return np.asarray(p[0] * np.tan(p[1] * x + p[2]) + p[3])


def _arctangent_model(x: FloatArray, p: FloatArray) -> FloatArray:
    return np.asarray(p[0] * np.arctan(p[1] * x + p[2]) + p[3])


def _power_model(x: FloatArray, p: FloatArray) -> FloatArray:
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return np.asarray(p[0] * np.power(x, p[1]) + p[2])


def _tangent_start(x: FloatArray, y: FloatArray) -> list[FloatArray]:
    return _projected_starts(x, y, np.tan, np.linspace(-1.5, 1.5, 31))


def _arctangent_start(x: FloatArray, y: FloatArray) -> list[FloatArray]:
    return _projected_starts(x, y, np.arctan, np.sinh(np.linspace(-4.0, 4.0, 33)))


def _power_start(x: FloatArray, y: FloatArray) -> list[FloatArray]:
    scored: list[tuple[float, FloatArray]] = []
    for b in np.linspace(-3.0, 3.0, 61):
        if b == 0.0:
            continue
        basis = np.column_stack([np.power(x, b), np.ones_like(x)])
        coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
        scored.append((float(np.sum((basis @ coef - y) ** 2)), np.array([coef[0], b, coef[1]])))
    scored.sort(key=lambda item: item[0])
    return [p for _, p in scored[:2]]


def _spec(family: str) -> _Spec:
    if not isinstance(family, str):
        raise TypeError(f"families entries must be strings like {_FAMILY_FORMS}, got {family!r}")
    text = family.strip().lower().replace(" ", "")
    if text == "linear":
        return _poly_spec(1, "linear")
    if text in ("tangent", "tan"):
        return _Spec("tangent", ("a", "b", "c", "d"), _tangent_model, _tangent_start)
    if text in ("arctangent", "atan", "arctan"):
        return _Spec("arctangent", ("a", "b", "c", "d"), _arctangent_model, _arctangent_start)
    if text in ("power", "powerlaw", "power-law", "power_law"):
        return _Spec("power", ("a", "b", "c"), _power_model, _power_start)
    match = re.fullmatch(r"polynomial:(\d+)", text)
    if match and 0 <= int(match.group(1)) <= 12:
        return _poly_spec(int(match.group(1)), f"polynomial:{int(match.group(1))}")
    match = re.fullmatch(r"rational:(\d+)/(\d+)", text)
    if match and int(match.group(2)) >= 1 and int(match.group(1)) + int(match.group(2)) <= 12:
        return _rational_spec(int(match.group(1)), int(match.group(2)))
    raise InputError(
        f"unknown fit family {family!r}; valid families are {_FAMILY_FORMS} "
        "(polynomial degree 0..12, rational p/q with q >= 1 and p + q <= 12)"
    )


# ---------------------------------------------------------------- fitting
def _refine(spec: _Spec, x: FloatArray, y: FloatArray, starts: list[FloatArray]) -> FloatArray:
    best: FloatArray | None = None
    best_sse = math.inf
    for start in starts:
        def residual(p: FloatArray) -> FloatArray:
            r = spec.model(x, p) - y
            return np.where(np.isfinite(r), r, 1e150)

        try:
            result = least_squares(
                residual, start, method="lm", xtol=1e-15, ftol=1e-15, gtol=1e-15,
                max_nfev=MAX_EVALUATIONS,
            )
            candidate = np.asarray(result.x, dtype=np.float64)
        except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - scipy edge cases
            candidate = np.asarray(start, dtype=np.float64)
        for p in (candidate, np.asarray(start, dtype=np.float64)):
            sse = float(np.sum((spec.model(x, p) - y) ** 2))
            if math.isfinite(sse) and sse < best_sse:
                best, best_sse = p, sse
    if best is None:
        raise ValueError(f"{spec.name}: no finite fit")
    return best


def _jacobian(spec: _Spec, x: FloatArray, p: FloatArray) -> FloatArray:
    columns = []
    for j in range(p.size):
        h = 1e-6 * max(abs(float(p[j])), 1e-3)
        up, down = p.copy(), p.copy()
        up[j] += h
        down[j] -= h
        columns.append((spec.model(x, up) - spec.model(x, down)) / (2 * h))
    return np.column_stack(columns)


def _fit_one(spec: _Spec, x: FloatArray, y: FloatArray) -> FamilyFit:
    starts = spec.start(x, y)
    params = starts[0] if spec.linear else _refine(spec, x, y, starts)
    residual = spec.model(x, params) - y
    sse = float(np.sum(residual**2))
    if not math.isfinite(sse):
        raise ValueError(f"{spec.name}: the fitted function is not finite on the data")
    jac = _jacobian(spec, x, params)
    scale = np.linalg.norm(jac, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    singular = np.linalg.svd(jac / scale, compute_uv=False)
    condition = float(singular[0] / singular[-1]) if singular[-1] > 0 else math.inf
    dof = x.size - params.size
    s2 = sse / dof if dof > 0 else math.inf
    covariance = np.asarray(s2 * np.linalg.pinv(jac.T @ jac), dtype=np.float64)
    return FamilyFit(
        family=spec.name,
        parameter_names=spec.names,
        parameters=params,
        covariance=covariance,
        sse=sse,
        n_points=int(x.size),
        condition_number=condition,
    )


def fit_course(
    x: ArrayLike,
    y: ArrayLike,
    *,
    families: Sequence[str] = DEFAULT_FAMILIES,
    exact_tolerance: float = 1e-10,
) -> CourseFit:
    """Fit candidate families to a harmonic's course ``y(x)`` by least squares and rank them.

    Parameters
    ----------
    x, y : array_like, shape ``(n,)``
        Swept parameter values and the course (an amplitude, phase or offset; any unit).
    families : sequence of str
        Family specifications (see the module docstring).  Unknown ones raise ValueError.
    exact_tolerance : float
        Relative level below which a fit counts as numerically exact: fits whose RMS residual
        is below ``exact_tolerance * max|y|`` tie, and the tie goes to fewer parameters.

    Returns
    -------
    CourseFit
        The fits ranked by SSE (with the tie rule above), plus the families skipped and why.

    Notes
    -----
    Linear families are solved directly (``lstsq``); the rational family starts from the
    linearised problem ``y Q(x) = P(x)``; ``a f(b x + c) + d`` families (tangent, arctangent)
    start from a scan of the inner argument's range with ``a, d`` solved linearly (variable
    projection); all nonlinear fits are then refined by Levenberg-Marquardt.  The covariance is
    ``SSE/(n-p) (J^T J)^+``.  If the best fit is ill-conditioned an
    :class:`IllConditionedFitWarning` is issued.
    """
    xs = np.asarray(x, dtype=np.float64)
    ys = np.asarray(y, dtype=np.float64)
    if xs.ndim != 1 or ys.shape != xs.shape:
        raise InputError(
            f"x and y must be 1-D of equal length, got shapes {xs.shape} and {ys.shape}"
        )
    if xs.size < 3:
        raise InputError(f"fit_course needs at least 3 points, got {xs.size}")
    if not (np.all(np.isfinite(xs)) and np.all(np.isfinite(ys))):
        raise InputError("x and y must be finite")
    if np.ptp(xs) == 0:
        raise InputError("x must not be constant")
    if isinstance(families, str):
        families = (families,)
    specs = [_spec(f) for f in families]
    if not specs:
        raise InputError(f"families must not be empty; valid families are {_FAMILY_FORMS}")
    if not (isinstance(exact_tolerance, int | float) and exact_tolerance >= 0):
        raise InputError(f"exact_tolerance must be a number >= 0, got {exact_tolerance!r}")
    fits: list[FamilyFit] = []
    skipped: list[tuple[str, str]] = []
    for spec in specs:
        if any(f.family == spec.name for f in fits):
            continue
        if xs.size <= len(spec.names):
            skipped.append((spec.name, f"needs more than {len(spec.names)} points"))
            continue
        if spec.name == "power" and np.any(xs <= 0):
            skipped.append((spec.name, "needs x > 0"))
            continue
        try:
            fits.append(_fit_one(spec, xs, ys))
        except (ValueError, np.linalg.LinAlgError) as exc:
            skipped.append((spec.name, str(exc)))
    if not fits:
        raise InputError(f"no family could be fitted: {skipped}")
    level = xs.size * (exact_tolerance * float(np.max(np.abs(ys)))) ** 2
    fits.sort(key=lambda f: (max(f.sse, level), f.n_parameters, f.sse))
    if fits[0].ill_conditioned:
        warnings.warn(
            f"best fit {fits[0].family} is ill-conditioned (condition number "
            f"{fits[0].condition_number:.3g}); its covariance is unreliable",
            IllConditionedFitWarning,
            stacklevel=2,
        )
    return CourseFit(fits=tuple(fits), skipped=tuple(skipped), exact_level=level)
