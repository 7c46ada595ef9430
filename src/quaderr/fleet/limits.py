"""Pass/fail limits on per-unit figures, read from TOML.

The format::

    [limits]
    error_after_peak_deg = { max = 0.2 }
    amplitude_ratio = { min = 0.95, max = 1.05 }
    phase_difference_deg = { min = -1.0, max = 1.0 }

Any numeric figure of the per-unit table (see :mod:`quaderr.fleet.table`) may carry a limit:
those in :data:`~quaderr.fleet.table.FIGURE_COLUMNS`, ``n_samples``, the harmonic terms
``{cos,sin}_harmonic_<k>_{amplitude,phase_deg}`` (k >= 2) and the standard error of any
parameter (``<name>_stderr``).  A figure is within its limit when ``min <= value <= max``.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quaderr._errors import InputError
from quaderr.fleet.table import FIGURE_COLUMNS

__all__ = ["Limit", "Limits", "apply_limits", "load_limits", "parse_limits", "valid_names"]

_HARMONIC = re.compile(r"^(cos|sin)_harmonic_([2-9]|[1-9]\d+)_(amplitude|phase_deg)$")
_OTHER = ("n_samples", "harmonics")


def valid_names() -> list[str]:
    """The figure names a limit may use (harmonic and standard-error names as patterns)."""
    return [*FIGURE_COLUMNS, *_OTHER, "cos_harmonic_<k>_amplitude", "cos_harmonic_<k>_phase_deg",
            "sin_harmonic_<k>_amplitude", "sin_harmonic_<k>_phase_deg", "<figure>_stderr"]


def _is_valid(name: str) -> bool:
    base = name.removesuffix("_stderr")
    if name.endswith("_stderr"):
        return (base in FIGURE_COLUMNS and not base.startswith("error_")
                and base not in ("noise_rms", "angle_noise_rms_deg")) or bool(_HARMONIC.match(base))
    return name in FIGURE_COLUMNS or name in _OTHER or bool(_HARMONIC.match(name))


@dataclass(frozen=True)
class Limit:
    """``minimum <= figure <= maximum`` (either bound may be None, not both)."""

    figure: str
    minimum: float | None = None
    maximum: float | None = None

    def passes(self, value: float | None) -> bool:
        """Whether ``value`` is within the limit (a missing or NaN value fails)."""
        if value is None or math.isnan(value):
            return False
        if self.minimum is not None and value < self.minimum:
            return False
        return not (self.maximum is not None and value > self.maximum)

    def describe(self) -> str:
        """``"0.95 <= amplitude_ratio <= 1.05"``."""
        left = f"{self.minimum:g} <= " if self.minimum is not None else ""
        right = f" <= {self.maximum:g}" if self.maximum is not None else ""
        return f"{left}{self.figure}{right}"


@dataclass(frozen=True)
class Limits:
    """A set of limits, one per figure, in the order given."""

    items: tuple[Limit, ...] = ()

    @property
    def names(self) -> tuple[str, ...]:
        """The limited figures."""
        return tuple(limit.figure for limit in self.items)

    def __len__(self) -> int:
        return len(self.items)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{figure: {"min": .., "max": ..}}`` (the TOML table)."""
        return {limit.figure: {key: value for key, value in (("min", limit.minimum),
                                                             ("max", limit.maximum))
                               if value is not None} for limit in self.items}


def _number(where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise InputError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def parse_limits(data: Mapping[str, Any] | str, *, source: str = "limits") -> Limits:
    """Limits from TOML text or its parsed dictionary (with a ``[limits]`` table).

    Raises
    ------
    InputError
        Malformed TOML, a missing ``[limits]`` table, an unknown figure (the message lists the
        valid names), a bound that is not a finite number, an unknown key, or ``min > max``.
    """
    if isinstance(data, str):
        try:
            data = tomllib.loads(data)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"{source}: not valid TOML: {exc}") from None
    unknown_tables = [key for key in data if key != "limits"]
    if unknown_tables:
        raise InputError(f"{source}: unknown table or key {unknown_tables[0]!r}; "
                         "expected only [limits]")
    table = data.get("limits")
    if not isinstance(table, Mapping):
        raise InputError(f"{source}: needs a [limits] table of figure = {{ min = .., max = .. }}")
    items = []
    for name, spec in table.items():
        if not _is_valid(name):
            raise InputError(f"{source}: unknown figure {name!r} in [limits]; valid names: "
                             + ", ".join(valid_names()))
        if not isinstance(spec, Mapping):
            raise InputError(f"{source}: limits.{name} must be a table like {{ max = 0.2 }}, "
                             f"got {spec!r}")
        extra = [key for key in spec if key not in ("min", "max")]
        if extra:
            raise InputError(f"{source}: limits.{name} has unknown key {extra[0]!r}; "
                             "use min and/or max")
        if not spec:
            raise InputError(f"{source}: limits.{name} needs min and/or max")
        low = _number(f"{source}: limits.{name}.min", spec["min"]) if "min" in spec else None
        high = _number(f"{source}: limits.{name}.max", spec["max"]) if "max" in spec else None
        if low is not None and high is not None and low > high:
            raise InputError(f"{source}: limits.{name} has min {low:g} > max {high:g}")
        items.append(Limit(name, low, high))
    return Limits(tuple(items))


def load_limits(path: str | Path) -> Limits:
    """:func:`parse_limits` of a TOML file."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"limits file {str(file)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"limits file {str(file)!r} cannot be read: {exc}") from None
    return parse_limits(text, source=str(file))


def _value(row: Mapping[str, Any], figure: str) -> float | None:
    value = row.get(figure)
    if value is None and _HARMONIC.match(figure) and figure.endswith("_amplitude"):
        return 0.0  # a harmonic above the unit's K is not in its model: amplitude 0
    return None if value is None else float(value)


def apply_limits(row: dict[str, Any], limits: Limits | Sequence[Limit]) -> dict[str, Any]:
    """Add ``limit_<figure>``, ``verdict`` and ``failed_limits`` to an ok row (in place)."""
    items = limits.items if isinstance(limits, Limits) else tuple(limits)
    if row.get("status") != "ok":
        for limit in items:
            row[f"limit_{limit.figure}"] = None
        row["verdict"] = None
        row["failed_limits"] = None
        return row
    failed = []
    for limit in items:
        ok = limit.passes(_value(row, limit.figure))
        row[f"limit_{limit.figure}"] = ok
        if not ok:
            failed.append(limit.figure)
    row["verdict"] = "fail" if failed else "pass"
    row["failed_limits"] = ", ".join(failed) or None
    return row
