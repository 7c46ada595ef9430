"""The tolerance-budget specification: a nominal distortion, tolerances, a metric and a target.

The TOML format (issue 9; other tools read it, so it is fixed)::

    metric = "peak"                   # "peak" | "peak_to_peak" | "rms"
    target_deg = 0.5
    [nominal]                          # Distortion fields; angles in degrees end in _deg
    sin_amplitude = 1.0
    cos_harmonic_3_amplitude = 0.002   # input harmonic k of Cos: _amplitude, _phase_deg
    [tolerances]
    cos_offset = { uniform = [-0.01, 0.01] }
    sin_amplitude = { normal = 0.005 }
    sin_phase_deg = { truncnormal = [0.1, 0.3] }
    cos_harmonic_3_phase_deg = { uniform = [-180, 180] }

plus the optional ``correlations = [["cos_offset", "sin_offset", 0.5], ...]`` (a list of key
pairs with a coefficient; ``{pair = [a, b], coefficient = r}`` tables work too) and the
optional ``courses = "courses.json"`` (a file that ``quaderr budget-sweep`` writes, relative to
the spec): its quantity, e.g. ``displacement_um``, becomes a key of the spec.

Keys (the *spec keys*): ``cos_offset``, ``sin_offset``, ``cos_amplitude``, ``sin_amplitude``,
``cos_phase_deg``, ``sin_phase_deg``, ``common_cos``, ``common_sin`` and, for an input harmonic
of order ``k >= 2``, ``cos_harmonic_<k>_amplitude``, ``cos_harmonic_<k>_phase_deg`` (and the
``sin_`` pair).  Values in the spec are in the key's units (degrees for ``_deg`` keys);
:meth:`BudgetSpec.distortion` converts to the radians of :class:`~quaderr.model.Distortion`.

A spec may also carry *quantities*: physical parameters (e.g. ``displacement_um``) that map
onto distortion fields through fitted courses (see :mod:`quaderr.budget.sweep`).  They are
passed to :func:`parse_spec` as ``quantities=`` (or named by ``courses =`` in the TOML); their
keys are then valid spec keys, and the fields they set default to their course at the
quantity's nominal value.
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import special

from quaderr._errors import InputError
from quaderr.budget.courses import CourseMap
from quaderr.budget.tolerance import (
    Tolerance,
    number,
    parse_correlations,
    parse_tolerance,
    psd_sqrt,
)
from quaderr.model import Distortion

__all__ = [
    "METRICS",
    "BudgetSpec",
    "Quantity",
    "Tolerance",
    "load_spec",
    "parse_spec",
    "spec_key_kind",
]

FloatArray = NDArray[np.float64]
Metric = Literal["peak", "peak_to_peak", "rms"]
METRICS: tuple[str, ...] = ("peak", "peak_to_peak", "rms")

#: Plain scalar keys and the Distortion field each sets (phases in degrees in the spec).
_SCALAR_KEYS: dict[str, str] = {
    "cos_offset": "cos_offset",
    "sin_offset": "sin_offset",
    "cos_amplitude": "cos_amplitude",
    "sin_amplitude": "sin_amplitude",
    "cos_phase_deg": "cos_phase",
    "sin_phase_deg": "sin_phase",
    "common_cos": "common_cos",
    "common_sin": "common_sin",
}
_DEFAULTS: dict[str, float] = {"cos_amplitude": 1.0, "sin_amplitude": 1.0}
_HARMONIC = re.compile(r"^(cos|sin)_harmonic_(\d+)_(amplitude|phase_deg)$")
_TOP_LEVEL = ("metric", "target_deg", "nominal", "tolerances", "correlations", "courses")


class Quantity(Protocol):
    """A physical quantity mapped onto distortion fields (e.g. a fitted sweep's courses).

    ``fields`` are the spec keys it sets; ``evaluate(x)`` returns their values (spec units)
    for an array of quantity values ``x``, each of ``x``'s shape.
    """

    @property
    def fields(self) -> tuple[str, ...]:  # pragma: no cover - protocol
        """Spec keys the quantity sets."""
        ...

    def evaluate(self, x: ArrayLike) -> dict[str, FloatArray]:  # pragma: no cover - protocol
        """Values of the fields (spec units) at the quantity values ``x``."""
        ...


def spec_key_kind(key: str) -> tuple[str, int, str] | None:
    """Classify a distortion spec key: ``(field, order, part)`` or None if it is not one.

    ``order`` is 1 for the scalar fields (``part`` is then ``"value"``) and ``k`` for an
    input harmonic (``field`` is ``"cos_harmonics"``/``"sin_harmonics"``, ``part`` is
    ``"amplitude"`` or ``"phase"``).
    """
    if key in _SCALAR_KEYS:
        return _SCALAR_KEYS[key], 1, "value"
    match = _HARMONIC.match(key)
    if match is None:
        return None
    order = int(match.group(2))
    if order < 2:
        return None
    part = "amplitude" if match.group(3) == "amplitude" else "phase"
    return f"{match.group(1)}_harmonics", order, part


def _is_angle(key: str) -> bool:
    return key.endswith("_deg")


@dataclass(frozen=True)
class BudgetSpec:
    """A tolerance budget: nominal distortion, tolerances, metric and target.

    Attributes
    ----------
    metric : "peak", "peak_to_peak" or "rms"
        The figure of the wrapped error over one turn that the budget bounds.
    target_deg : float
        The target for the metric, degrees (> 0).
    nominal : mapping
        Spec key -> nominal value (spec units).  Every key that appears in the spec is here;
        keys left out default to the undistorted pair (amplitudes 1, the rest 0).
    tolerances : mapping
        Toleranced spec key -> :class:`Tolerance` (offsets from nominal).
    keys : tuple of str
        The toleranced keys in the spec's order.
    correlations : tuple
        ``(key, key, coefficient)`` of the Gaussian copula (see :meth:`sample`).
    quantities : mapping
        Physical quantities (``key -> Quantity``) that map onto distortion fields.
    source : str
        Where the spec came from (for messages).
    """

    metric: Metric
    target_deg: float
    nominal: Mapping[str, float]
    tolerances: Mapping[str, Tolerance]
    keys: tuple[str, ...]
    correlations: tuple[tuple[str, str, float], ...] = ()
    quantities: Mapping[str, Quantity] = field(default_factory=dict)
    source: str = "<spec>"
    _correlation: FloatArray | None = field(default=None, repr=False, compare=False)

    @property
    def target(self) -> float:
        """The target in radians."""
        return math.radians(self.target_deg)

    @property
    def correlation_matrix(self) -> FloatArray:
        """Correlation matrix of the copula's latent normals over :attr:`keys`."""
        if self._correlation is None:
            return np.eye(len(self.keys))
        return self._correlation

    def with_tolerances(self, tolerances: Mapping[str, Tolerance]) -> BudgetSpec:
        """A copy with other tolerances (same keys or a subset; correlations kept if valid)."""
        keys = tuple(k for k in self.keys if k in tolerances)
        extra = sorted(set(tolerances) - set(self.keys))
        if extra:
            raise InputError(f"tolerances: {extra[0]!r} is not a toleranced key of the spec")
        pairs = tuple(p for p in self.correlations if p[0] in keys and p[1] in keys)
        _, matrix = parse_correlations([list(p) for p in pairs] or None, keys)
        return BudgetSpec(
            metric=self.metric,
            target_deg=self.target_deg,
            nominal=self.nominal,
            tolerances={k: tolerances[k] for k in keys},
            keys=keys,
            correlations=pairs,
            quantities=self.quantities,
            source=self.source,
            _correlation=matrix,
        )

    def with_target(self, target_deg: float) -> BudgetSpec:
        """A copy with another target (degrees, > 0)."""
        value = number(target_deg, "target_deg")
        if value <= 0:
            raise InputError(f"target_deg must be > 0, got {value!r}")
        return BudgetSpec(
            self.metric, value, self.nominal, self.tolerances, self.keys, self.correlations,
            self.quantities, self.source, self._correlation,
        )

    # ------------------------------------------------------------------ sampling
    def sample(
        self, n: int, *, rng: np.random.Generator | int | None = None
    ) -> dict[str, FloatArray]:
        """Draw ``n`` units: offsets from nominal per toleranced key, spec units.

        Parameters
        ----------
        n : int
            Number of units (>= 0).
        rng : Generator, int or None
            Seed or generator (``np.random.default_rng(rng)``).

        Returns
        -------
        dict
            Key -> array of shape ``(n,)``, in :attr:`keys` order.

        Notes
        -----
        ``normal`` is sampled untruncated, ``truncnormal`` truncated at ``+-limit``,
        ``uniform`` on ``[lo, hi]``.  Correlations act through a Gaussian copula: latent
        ``z ~ N(0, R)`` with ``R`` the correlation matrix, ``u = Phi(z)``, and each offset is
        ``F^{-1}(u)`` of its own distribution.  For two ``normal`` keys the offsets then have
        exactly the correlation ``R``; for other distributions ``R`` is the latent (normal
        scores) correlation.  Without correlations the keys are independent.
        """
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 0:
            raise InputError(f"n must be an integer >= 0, got {n!r}")
        generator = np.random.default_rng(rng)
        m = len(self.keys)
        z = generator.standard_normal((int(n), m))
        if self._correlation is not None:
            z = z @ psd_sqrt(self._correlation).T
        out: dict[str, FloatArray] = {}
        for j, key in enumerate(self.keys):
            tol = self.tolerances[key]
            if tol.kind == "normal":
                out[key] = tol.sigma * z[:, j]
            else:
                # ndtr(z) loses nothing here: ppf below is accurate on (0, 1)
                u = np.clip(special.ndtr(z[:, j]), 1e-300, 1.0 - 2.0**-53)
                out[key] = np.asarray(tol.ppf(u), dtype=np.float64)
        return out

    # ------------------------------------------------------------------ the model
    def values(self, offsets: Mapping[str, ArrayLike] | None = None) -> dict[str, Any]:
        """Absolute values (spec units) of every key at nominal + ``offsets``, quantities mapped.

        Quantities are evaluated at nominal + offset; each field a quantity sets gets
        ``quantity(x) - quantity(x_nominal)`` added to its own nominal + offset.
        """
        offsets = {} if offsets is None else dict(offsets)
        unknown = [k for k in offsets if k not in self.nominal]
        if unknown:
            raise InputError(
                f"offsets: unknown key {unknown[0]!r}; keys of this spec: {sorted(self.nominal)}"
            )
        arrays = {k: np.asarray(v, dtype=np.float64) for k, v in offsets.items()}
        for key, value in arrays.items():
            if not np.all(np.isfinite(value)):
                raise InputError(f"offsets[{key!r}] must be finite")
        values: dict[str, Any] = {}
        for key, nominal in self.nominal.items():
            if key in self.quantities:
                continue
            values[key] = nominal + arrays[key] if key in arrays else nominal
        for key, quantity in self.quantities.items():
            if key not in arrays:
                continue
            x0 = self.nominal[key]
            moved = quantity.evaluate(x0 + arrays[key])
            base = quantity.evaluate(np.asarray(x0))
            for name, course in moved.items():
                values[name] = values.get(name, 0.0) + (course - base[name])
        return values

    def distortion(self, offsets: Mapping[str, ArrayLike] | None = None) -> Distortion:
        """The Distortion at nominal + ``offsets`` (spec units); arrays of offsets give a batch.

        Parameters
        ----------
        offsets : mapping, optional
            Key -> offset from nominal (a number or an array; arrays broadcast to one batch
            shape).  Keys left out stay at nominal.

        Returns
        -------
        Distortion
            Radians (``_deg`` keys converted); input harmonics as ``{k: (amplitude, phase)}``.
        """
        values = self.values(offsets)
        scalars: dict[str, Any] = {}
        harmonics: dict[str, dict[int, list[Any]]] = {"cos_harmonics": {}, "sin_harmonics": {}}
        for key, value in values.items():
            kind = spec_key_kind(key)
            if kind is None:  # pragma: no cover - validated at parse time
                raise InputError(f"{key!r} is not a distortion key")
            name, order, part = kind
            converted = np.radians(value) if _is_angle(key) else value
            if order == 1:
                scalars[name] = converted
            else:
                term = harmonics[name].setdefault(order, [0.0, 0.0])
                term[0 if part == "amplitude" else 1] = converted
        try:
            return Distortion(
                **scalars,
                cos_harmonics={k: (a, p) for k, (a, p) in harmonics["cos_harmonics"].items()},
                sin_harmonics={k: (a, p) for k, (a, p) in harmonics["sin_harmonics"].items()},
            )
        except (TypeError, ValueError) as exc:
            raise InputError(f"offsets do not give a valid distortion: {exc}") from None

    def describe(self) -> dict[str, Any]:
        """Plain-Python form of the spec (the TOML's tables), for JSON and reports."""
        out: dict[str, Any] = {
            "metric": self.metric,
            "target_deg": self.target_deg,
            "nominal": dict(self.nominal),
            "tolerances": {k: self.tolerances[k].describe() for k in self.keys},
        }
        if self.correlations:
            out["correlations"] = [list(p) for p in self.correlations]
        return out


def _check_key(key: Any, where: str, quantities: Mapping[str, Quantity]) -> str:
    if not isinstance(key, str):
        raise InputError(f"{where}: keys must be strings, got {key!r}")
    if key in quantities or spec_key_kind(key) is not None:
        return key
    extra = f", quantities {sorted(quantities)}" if quantities else ""
    raise InputError(
        f"{where}.{key}: unknown field; valid keys are {sorted(_SCALAR_KEYS)}, "
        f"(cos|sin)_harmonic_<k>_amplitude and (cos|sin)_harmonic_<k>_phase_deg (k >= 2){extra}"
    )


def parse_spec(
    mapping: Mapping[str, Any],
    *,
    source: str = "<spec>",
    quantities: Mapping[str, Quantity] | None = None,
) -> BudgetSpec:
    """Validate a spec given as a mapping (the parsed TOML) and build the :class:`BudgetSpec`.

    Parameters
    ----------
    mapping : mapping
        ``metric``, ``target_deg``, ``[nominal]``, ``[tolerances]``, optional ``correlations``.
    source : str
        Name used in messages.
    quantities : mapping, optional
        Physical quantities (key -> :class:`Quantity`) that the spec may use as keys.

    Raises
    ------
    InputError
        Naming the offending key: an unknown field, a negative sigma, ``lo > hi``, a target
        ``<= 0``, a bad metric, a correlation of unknown keys, ...
    """
    if not isinstance(mapping, Mapping):
        raise InputError(f"{source}: a spec must be a table, got {type(mapping).__name__}")
    quantities = dict(quantities or {})
    for key in mapping:
        if key not in _TOP_LEVEL:
            raise InputError(f"{key}: unknown field; a spec has {', '.join(_TOP_LEVEL)}")
    metric = mapping.get("metric", "peak")
    if metric not in METRICS:
        raise InputError(f"metric must be one of {', '.join(METRICS)}, got {metric!r}")
    if "target_deg" not in mapping:
        raise InputError("target_deg: missing (the target for the metric, degrees)")
    target = number(mapping["target_deg"], "target_deg")
    if target <= 0:
        raise InputError(f"target_deg must be > 0, got {target!r}")
    if "courses" in mapping and not quantities:
        raise InputError("courses: a file of courses is read by load_spec (give a path there)")
    raw_nominal = mapping.get("nominal", {})
    if not isinstance(raw_nominal, Mapping):
        raise InputError(f"nominal must be a table, got {raw_nominal!r}")
    raw_tol = mapping.get("tolerances", {})
    if not isinstance(raw_tol, Mapping):
        raise InputError(f"tolerances must be a table, got {raw_tol!r}")
    if not raw_tol:
        raise InputError("tolerances: the spec tolerances no key (give at least one)")
    nominal: dict[str, float] = {}
    for key, value in raw_nominal.items():
        _check_key(key, "nominal", quantities)
        nominal[key] = number(value, f"nominal.{key}")
    tolerances: dict[str, Tolerance] = {}
    for key, value in raw_tol.items():
        _check_key(key, "tolerances", quantities)
        tolerances[key] = parse_tolerance(key, value)
    for key, quantity in quantities.items():
        if key in tolerances:
            nominal.setdefault(key, 0.0)
        if key not in nominal:
            continue
        # the fields a quantity sets default to their course at the quantity's nominal (also
        # when they are toleranced themselves: their offsets are then offsets from the course)
        at_nominal = quantity.evaluate(np.asarray(nominal[key]))
        for name in quantity.fields:
            if name not in nominal:
                nominal[name] = float(at_nominal[name])
    for key in tolerances:
        nominal.setdefault(key, _DEFAULTS.get(key, 0.0))
    keys = tuple(tolerances)
    pairs, matrix = parse_correlations(mapping.get("correlations"), keys)
    spec = BudgetSpec(
        metric=metric,
        target_deg=target,
        nominal=nominal,
        tolerances=tolerances,
        keys=keys,
        correlations=pairs,
        quantities={k: q for k, q in quantities.items() if k in nominal},
        source=source,
        _correlation=matrix,
    )
    try:
        spec.distortion()
    except InputError as exc:
        raise InputError(f"nominal: {exc}") from None
    return spec


def load_spec(
    path: str | Path,
    *,
    quantities: Mapping[str, Quantity] | None = None,
) -> BudgetSpec:
    """Read and validate a TOML spec (standard-library ``tomllib``).

    Parameters
    ----------
    path : str or Path
        The ``.toml`` file.
    quantities : mapping, optional
        As for :func:`parse_spec`.

    Raises
    ------
    InputError
        For a malformed file (with the TOML parser's position) or an invalid spec.
    OSError
        When the file cannot be read.
    """
    file = Path(path)
    try:
        text = file.read_bytes()
    except OSError as exc:
        raise OSError(exc.errno, f"cannot read spec {str(file)!r}: {exc.strerror}") from None
    try:
        mapping = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{file}: not valid TOML: {exc}") from None
    extra = dict(quantities or {})
    if "courses" in mapping:
        courses = _load_courses(file.parent, mapping["courses"])
        extra[courses.quantity] = courses
    return parse_spec(mapping, source=str(file), quantities=extra)


def _load_courses(folder: Path, value: Any) -> CourseMap:
    """The :class:`~quaderr.budget.courses.CourseMap` of a spec's ``courses = "file.json"``."""
    if not isinstance(value, str):
        raise InputError(f"courses must be the path of a courses.json file, got {value!r}")
    path = folder / value
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"courses: cannot read {str(path)!r}: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"courses: {str(path)!r} is not JSON: {exc}") from None
    if not isinstance(data, dict):
        raise InputError(f"courses: {str(path)!r} is not a courses file from budget-sweep")
    return CourseMap.from_json(data, source=str(path))
