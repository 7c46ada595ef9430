"""Fitted courses of the distortion against a physical quantity, usable as a budget quantity.

A :class:`CourseMap` holds one fitted function (a :class:`quaderr.paper.FamilyFit`) per
*component* of the distortion, normalised by the Cos amplitude (``cos_amplitude = 1``; the
error does not depend on the scale):

* ``cos_offset``, ``sin_offset``, ``sin_amplitude`` (the amplitude ratio ``B1/A1``),
  ``cos_phase_deg``, ``sin_phase_deg``;
* per input harmonic ``k`` of a channel, its in-phase and quadrature parts
  ``cos_harmonic_k_inphase = a_k cos(alpha_k)`` and ``cos_harmonic_k_quadrature =
  a_k sin(alpha_k)`` (likewise ``sin_``): they have no wrap and no ill-defined phase where the
  amplitude is at the noise level, unlike amplitude and phase.

:meth:`CourseMap.evaluate` turns components back into spec keys (``_amplitude`` and
``_phase_deg`` for harmonics), so the map satisfies :class:`quaderr.budget.spec.Quantity`.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.paper import FamilyFit

__all__ = ["SCALAR_COMPONENTS", "CourseMap", "harmonic_components"]

FloatArray = NDArray[np.float64]

#: Scalar components (spec keys) a sweep fits; ``cos_amplitude`` is 1 by normalisation.
SCALAR_COMPONENTS: tuple[str, ...] = (
    "cos_offset",
    "sin_offset",
    "sin_amplitude",
    "cos_phase_deg",
    "sin_phase_deg",
)
_PART = re.compile(r"^(cos|sin)_harmonic_(\d+)_(inphase|quadrature)$")


def harmonic_components(channel: str, order: int) -> tuple[str, str]:
    """Names of the in-phase and quadrature components of one input harmonic."""
    return f"{channel}_harmonic_{order}_inphase", f"{channel}_harmonic_{order}_quadrature"


@dataclass(frozen=True)
class CourseMap:
    """Courses ``component(x)`` of a sweep: a physical quantity mapped onto spec keys.

    Attributes
    ----------
    quantity : str
        The quantity's key, e.g. ``"displacement_um"``.
    fits : mapping
        Component -> the fitted function of the quantity.
    x_range : tuple of float
        The measured range of the quantity (outside it the courses extrapolate).
    """

    quantity: str
    fits: Mapping[str, FamilyFit]
    x_range: tuple[float, float]

    def __post_init__(self) -> None:
        for name in self.fits:
            if name not in SCALAR_COMPONENTS and _PART.match(name) is None:
                raise InputError(f"courses: unknown component {name!r}")

    @property
    def orders(self) -> dict[str, tuple[int, ...]]:
        """Harmonic orders per channel (``"cos"``, ``"sin"``)."""
        out: dict[str, set[int]] = {"cos": set(), "sin": set()}
        for name in self.fits:
            match = _PART.match(name)
            if match:
                out[match.group(1)].add(int(match.group(2)))
        return {k: tuple(sorted(v)) for k, v in out.items()}

    @property
    def fields(self) -> tuple[str, ...]:
        """The spec keys the courses set."""
        keys = [k for k in SCALAR_COMPONENTS if k in self.fits]
        for channel, orders in self.orders.items():
            for k in orders:
                keys += [f"{channel}_harmonic_{k}_amplitude", f"{channel}_harmonic_{k}_phase_deg"]
        return tuple(keys)

    def components(self, x: ArrayLike) -> dict[str, FloatArray]:
        """Every component at the quantity values ``x``."""
        values = np.asarray(x, dtype=np.float64)
        return {name: np.asarray(fit.predict(values), dtype=np.float64)
                for name, fit in self.fits.items()}

    def evaluate(self, x: ArrayLike) -> dict[str, FloatArray]:
        """Spec keys (spec units: degrees for phases) at the quantity values ``x``."""
        parts = self.components(x)
        out = {k: parts[k] for k in SCALAR_COMPONENTS if k in parts}
        for channel, orders in self.orders.items():
            for k in orders:
                inphase, quadrature = harmonic_components(channel, k)
                re_, im_ = parts[inphase], parts[quadrature]
                out[f"{channel}_harmonic_{k}_amplitude"] = np.hypot(re_, im_)
                out[f"{channel}_harmonic_{k}_phase_deg"] = np.degrees(np.arctan2(im_, re_))
        return out

    # ------------------------------------------------------------------ JSON
    def to_json(self) -> dict[str, Any]:
        """Plain-Python form (the fitted functions with their parameters)."""
        return {
            "quantity": self.quantity,
            "x_range": list(self.x_range),
            "courses": {
                name: {
                    "family": fit.family,
                    "parameter_names": list(fit.parameter_names),
                    "parameters": [float(v) for v in fit.parameters],
                    "covariance": np.asarray(fit.covariance).tolist(),
                    "sse": fit.sse,
                    "n_points": fit.n_points,
                    "condition_number": _plain(fit.condition_number),
                    "expression": fit.expression(),
                }
                for name, fit in self.fits.items()
            },
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], *, source: str = "<courses>") -> CourseMap:
        """Rebuild from :meth:`to_json` (validated; problems raise InputError naming them)."""
        try:
            quantity = str(data["quantity"])
            lo, hi = (float(v) for v in data["x_range"])
            fits = {}
            for name, item in data["courses"].items():
                fit = FamilyFit(
                    family=str(item["family"]),
                    parameter_names=tuple(str(n) for n in item["parameter_names"]),
                    parameters=np.asarray(item["parameters"], dtype=np.float64),
                    covariance=np.asarray(item["covariance"], dtype=np.float64),
                    sse=float(item["sse"]),
                    n_points=int(item["n_points"]),
                    condition_number=float(item["condition_number"] or math.inf),
                )
                fit.predict(np.array([lo]))  # an unknown family or bad parameters fail here
                fits[str(name)] = fit
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"{source}: not a courses file from budget-sweep ({exc})") from None
        if not re.match(r"^[a-z][a-z0-9_]*$", quantity):
            raise InputError(f"{source}: quantity must be a lower-case name, got {quantity!r}")
        return cls(quantity, fits, (lo, hi))


def _plain(value: float) -> float | None:
    return float(value) if math.isfinite(value) else None
