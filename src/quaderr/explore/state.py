"""The explorer's state: what the page shows, as plain values, and its URL query form.

The state is the distortion in the page's units (angles in degrees, names ending in ``_deg``)
plus two display options.  It converts to and from a :class:`~quaderr.model.Distortion`, to a
URL query string (shareable: the page restores it on open), to the equivalent
``quaderr error ...`` command line and to the distortion as JSON.  Nothing here imports Panel,
so all of it is tested without a browser.

Query keys are the Distortion field names, with ``_deg`` for the angles, and
``cos_harmonic_K_amplitude`` / ``cos_harmonic_K_phase_deg`` (likewise ``sin_``) for the input
harmonics; ``unit`` (deg, arcmin, arcsec) and ``brute_force`` (0 or 1) are the display options.
Fields at their default value are left out of the query.
"""

from __future__ import annotations

import json
import math
import re
import shlex
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Literal
from urllib.parse import parse_qsl, urlencode

from quaderr._errors import InputError
from quaderr.model import Distortion

__all__ = [
    "DEFAULTS",
    "MAX_ORDER",
    "SCALAR_KEYS",
    "UNITS",
    "ExplorerState",
    "Harmonic",
    "check_harmonics",
    "check_value",
    "parse_query",
    "restore_query",
]

Channel = Literal["cos", "sin"]
#: A query as text (``"?a=1&b=2"``) or as a web server's mapping ``{key: [values]}``.
Query = str | Mapping[str, str | bytes | Sequence[str | bytes]]
Unit = Literal["deg", "arcmin", "arcsec"]

#: Query keys of the scalar fields, in the order of the page, with their defaults.
DEFAULTS: dict[str, float] = {
    "cos_offset": 0.0,
    "sin_offset": 0.0,
    "cos_amplitude": 1.0,
    "sin_amplitude": 1.0,
    "cos_phase_deg": 0.0,
    "sin_phase_deg": 0.0,
    "common_cos": 0.0,
    "common_sin": 0.0,
}
SCALAR_KEYS: tuple[str, ...] = tuple(DEFAULTS)

#: Highest input-harmonic order the page accepts: the per-change work grows with the order
#: (about 40 ms at K = 10, 0.2 s at K = 20, 3 s at K = 64), and a typo must not stall the server.
MAX_ORDER = 20

#: Multiply radians by this factor to get the unit.
UNITS: dict[str, float] = {
    "deg": 180.0 / math.pi,
    "arcmin": 60.0 * 180.0 / math.pi,
    "arcsec": 3600.0 * 180.0 / math.pi,
}

#: Option of ``quaderr error`` for each scalar key.
_CLI_OPTIONS: dict[str, str] = {key: "--" + key.replace("_", "-") for key in SCALAR_KEYS}

_HARMONIC_KEY = re.compile(r"^(cos|sin)_harmonic_([^_]+)_(amplitude|phase_deg)$")


def check_value(name: str, value: object) -> float:
    """A finite real number, or InputError naming ``name`` and the value.

    Text is parsed as a float (``"nan"``, ``"inf"`` and ``"1e999"`` are refused as not finite).
    """
    if isinstance(value, bool):
        raise InputError(f"{name} must be a number, got {value!r}")
    if isinstance(value, str):
        try:
            number = float(value.strip())
        except ValueError:
            raise InputError(f"{name} must be a number, got {value!r}") from None
    elif isinstance(value, int | float):
        number = float(value)
    else:
        raise InputError(f"{name} must be a number, got {value!r}")
    if not math.isfinite(number):
        raise InputError(f"{name} must be finite, got {value!r}")
    return number


def _check_order(name: str, value: object) -> int:
    if isinstance(value, bool):
        raise InputError(f"{name} must be an integer >= 2, got {value!r}")
    if isinstance(value, str):
        text = value.strip()
        if not re.fullmatch(r"[+-]?\d+", text):
            raise InputError(f"{name} must be an integer >= 2, got {value!r}")
        order = int(text)
    elif isinstance(value, int):
        order = value
    elif isinstance(value, float) and value.is_integer():
        order = int(value)
    else:
        raise InputError(f"{name} must be an integer >= 2, got {value!r}")
    if order < 2:
        raise InputError(f"{name} must be an integer >= 2, got {value!r}")
    if order > MAX_ORDER:
        raise InputError(f"{name} must be at most {MAX_ORDER} (the page draws 2048 points), "
                         f"got {value!r}")
    return order


@dataclass(frozen=True)
class Harmonic:
    """One input harmonic: ``amplitude cos(k theta + phase)`` in Cos or ``... sin ...`` in Sin.

    Attributes
    ----------
    channel : {"cos", "sin"}
    order : int
        ``k >= 2``.
    amplitude : float
        ``a_k`` or ``b_k``.
    phase_deg : float
        ``alpha_k`` or ``beta_k`` in degrees.
    """

    channel: Channel
    order: int
    amplitude: float = 0.0
    phase_deg: float = 0.0

    def __post_init__(self) -> None:
        if self.channel not in ("cos", "sin"):
            raise InputError(f"harmonic channel must be 'cos' or 'sin', got {self.channel!r}")
        label = f"{self.channel} harmonic order"
        object.__setattr__(self, "order", _check_order(label, self.order))
        prefix = f"{self.channel}_harmonic_{self.order}"
        object.__setattr__(self, "amplitude", check_value(f"{prefix}_amplitude", self.amplitude))
        object.__setattr__(self, "phase_deg", check_value(f"{prefix}_phase_deg", self.phase_deg))


def check_harmonics(harmonics: Iterable[Harmonic]) -> tuple[Harmonic, ...]:
    """The harmonics sorted by channel and order; a repeated (channel, order) raises InputError."""
    seen: set[tuple[str, int]] = set()
    out = []
    for item in harmonics:
        if not isinstance(item, Harmonic):
            raise InputError(f"harmonics must hold Harmonic items, got {item!r}")
        key = (item.channel, item.order)
        if key in seen:
            raise InputError(
                f"{item.channel} harmonic order {item.order} is given twice; each order may "
                "appear once per channel"
            )
        seen.add(key)
        out.append(item)
    return tuple(sorted(out, key=lambda h: (h.channel, h.order)))


@dataclass(frozen=True)
class ExplorerState:
    """Everything the page shows, in the page's units.

    Attributes
    ----------
    values : mapping
        ``{key: value}`` for every key of :data:`SCALAR_KEYS` (angles in degrees).
    harmonics : tuple of Harmonic
        Input harmonics, sorted, each (channel, order) once.
    unit : {"deg", "arcmin", "arcsec"}
        Unit of the displayed error.
    brute_force : bool
        Whether the brute-force atan2 error is overlaid.
    """

    values: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULTS))
    harmonics: tuple[Harmonic, ...] = ()
    unit: Unit = "deg"
    brute_force: bool = False

    def __post_init__(self) -> None:
        unknown = sorted(set(self.values) - set(SCALAR_KEYS))
        if unknown:
            raise InputError(f"unknown field(s) {unknown}; fields are {list(SCALAR_KEYS)}")
        merged = {key: check_value(key, self.values.get(key, DEFAULTS[key]))
                  for key in SCALAR_KEYS}
        object.__setattr__(self, "values", merged)
        object.__setattr__(self, "harmonics", check_harmonics(self.harmonics))
        if self.unit not in UNITS:
            raise InputError(f"unit must be one of {', '.join(UNITS)}, got {self.unit!r}")
        if not isinstance(self.brute_force, bool):
            raise InputError(f"brute_force must be True or False, got {self.brute_force!r}")

    # ------------------------------------------------------------------ changes
    def with_value(self, key: str, value: object) -> ExplorerState:
        """A copy with one scalar field changed (validated)."""
        if key not in DEFAULTS:
            raise InputError(f"unknown field {key!r}; fields are {list(SCALAR_KEYS)}")
        return replace(self, values={**self.values, key: check_value(key, value)})

    def with_harmonics(self, harmonics: Iterable[Harmonic]) -> ExplorerState:
        """A copy with the input harmonics replaced (validated)."""
        return replace(self, harmonics=check_harmonics(harmonics))

    # ------------------------------------------------------------------ the model
    def distortion(self) -> Distortion:
        """The :class:`Distortion` of this state (radians)."""
        v = self.values
        cos_h = {h.order: (h.amplitude, math.radians(h.phase_deg))
                 for h in self.harmonics if h.channel == "cos"}
        sin_h = {h.order: (h.amplitude, math.radians(h.phase_deg))
                 for h in self.harmonics if h.channel == "sin"}
        return Distortion(
            cos_offset=v["cos_offset"],
            sin_offset=v["sin_offset"],
            cos_amplitude=v["cos_amplitude"],
            sin_amplitude=v["sin_amplitude"],
            cos_phase=math.radians(v["cos_phase_deg"]),
            sin_phase=math.radians(v["sin_phase_deg"]),
            common_cos=v["common_cos"],
            common_sin=v["common_sin"],
            cos_harmonics=cos_h,
            sin_harmonics=sin_h,
        )

    @classmethod
    def from_distortion(
        cls, d: Distortion, *, unit: Unit = "deg", brute_force: bool = False
    ) -> ExplorerState:
        """The state showing a single distortion ``d`` (phases converted to degrees)."""
        if not isinstance(d, Distortion):
            raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
        if d.batch_shape:
            raise InputError(f"d must be a single Distortion, got batch shape {d.batch_shape}")
        values = {
            "cos_offset": float(d.cos_offset),
            "sin_offset": float(d.sin_offset),
            "cos_amplitude": float(d.cos_amplitude),
            "sin_amplitude": float(d.sin_amplitude),
            "cos_phase_deg": math.degrees(float(d.cos_phase)),
            "sin_phase_deg": math.degrees(float(d.sin_phase)),
            "common_cos": float(d.common_cos),
            "common_sin": float(d.common_sin),
        }
        harmonics = [Harmonic("cos", k, float(a), math.degrees(float(p)))
                     for k, (a, p) in d.cos_harmonics.items()]
        harmonics += [Harmonic("sin", k, float(a), math.degrees(float(p)))
                      for k, (a, p) in d.sin_harmonics.items()]
        return cls(values=values, harmonics=tuple(harmonics), unit=unit, brute_force=brute_force)

    # ------------------------------------------------------------------ sharing
    def query(self) -> dict[str, str]:
        """The URL query parameters of this state (defaults left out), as text."""
        out = {key: repr(value) for key, value in self.values.items()
               if value != DEFAULTS[key]}
        for h in self.harmonics:
            prefix = f"{h.channel}_harmonic_{h.order}"
            out[f"{prefix}_amplitude"] = repr(h.amplitude)
            if h.phase_deg != 0.0:
                out[f"{prefix}_phase_deg"] = repr(h.phase_deg)
        if self.unit != "deg":
            out["unit"] = self.unit
        if self.brute_force:
            out["brute_force"] = "1"
        return out

    def query_string(self) -> str:
        """``"?key=value&..."``, or ``""`` for the default state."""
        text = urlencode(self.query())
        return f"?{text}" if text else ""

    def command_line(self) -> str:
        """The equivalent ``quaderr error ...`` command (same distortion, same unit)."""
        args = ["quaderr", "error"]
        for key, value in self.values.items():
            if value != DEFAULTS[key]:
                args.append(f"{_CLI_OPTIONS[key]}={value!r}")
        for h in self.harmonics:
            args.append(f"--{h.channel}-harmonic={h.order}:{h.amplitude!r}:{h.phase_deg!r}")
        if len(args) == 2:
            # Without any distortion option `quaderr error` runs its example; state the default.
            args.append("--cos-offset=0.0")
        args.append(f"--unit={self.unit}")
        return shlex.join(args)

    def distortion_json(self) -> str:
        """The distortion as JSON (radians; the ``distortion`` object of a calibration file)."""
        return json.dumps(self.distortion().describe(), indent=2)


def _items(query: Query) -> list[tuple[str, str]]:
    if isinstance(query, str):
        return parse_qsl(query.lstrip("?"), keep_blank_values=True)
    items: list[tuple[str, str]] = []
    for key, value in query.items():
        if isinstance(value, str | bytes):
            values: Sequence[str | bytes] = [value]
        else:
            values = list(value)
        for item in values:
            items.append((key, item.decode("utf-8", "replace") if isinstance(item, bytes)
                          else str(item)))
    return items


def restore_query(
    query: Query,
) -> tuple[ExplorerState, tuple[str, ...]]:
    """The state a URL query describes, and a message for each parameter that was refused.

    Parameters
    ----------
    query : str or mapping
        ``"?cos_offset=0.1&..."`` or ``{key: value or [values]}`` (as a web server gives it).

    Returns
    -------
    state : ExplorerState
        Built from the acceptable parameters; the refused ones keep their defaults.
    problems : tuple of str
        One message per refused parameter (unknown key, key given twice, value not a finite
        number, harmonic order not an integer >= 2, an order given twice for a channel).
    """
    problems: list[str] = []
    values: dict[str, float] = {}
    terms: dict[tuple[str, int], dict[str, float]] = {}
    term_keys: dict[tuple[str, int], dict[str, str]] = {}
    unit: Unit = "deg"
    brute_force = False
    seen: set[str] = set()
    for key, text in _items(query):
        if key in seen:
            problems.append(f"query parameter {key} is given twice")
            continue
        seen.add(key)
        try:
            if key in DEFAULTS:
                values[key] = check_value(key, text)
            elif key == "unit":
                if text not in UNITS:
                    raise InputError(f"unit must be one of {', '.join(UNITS)}, got {text!r}")
                unit = text  # type: ignore[assignment]
            elif key == "brute_force":
                if text not in ("0", "1"):
                    raise InputError(f"brute_force must be 0 or 1, got {text!r}")
                brute_force = text == "1"
            else:
                match = _HARMONIC_KEY.match(key)
                if match is None:
                    raise InputError(f"unknown query parameter {key!r}")
                channel, order_text, part = match.groups()
                order = _check_order(f"{channel} harmonic order in {key}", order_text)
                slot = (channel, order)
                if part in term_keys.get(slot, {}):
                    raise InputError(
                        f"{channel} harmonic order {order} is given twice "
                        f"({term_keys[slot][part]} and {key})"
                    )
                number = check_value(key, text)
                terms.setdefault(slot, {})[part] = number
                term_keys.setdefault(slot, {})[part] = key
        except InputError as exc:
            problems.append(str(exc))
    harmonics = [
        Harmonic(channel, order, parts.get("amplitude", 0.0),  # type: ignore[arg-type]
                 parts.get("phase_deg", 0.0))
        for (channel, order), parts in terms.items()
    ]
    state = ExplorerState(values={**DEFAULTS, **values}, harmonics=tuple(harmonics), unit=unit,
                          brute_force=brute_force)
    return state, tuple(problems)


def parse_query(query: Query) -> ExplorerState:
    """The state a URL query describes; InputError naming the first refused parameter."""
    state, problems = restore_query(query)
    if problems:
        raise InputError(problems[0])
    return state
