"""The calibration file: its JSON schema, the defaults of optional fields, and its migrations.

A file is a JSON object with ``"format": "quaderr-calibration"`` and an integer ``"version"``.
:func:`to_record` writes the current version from a
:class:`~quaderr.sensor.calibration.Calibration`;
:func:`from_record` reads this or an older version, upgrading it step by step through
:data:`_MIGRATIONS` (``version -> function`` giving the next version; version 1 is the first,
1 -> 2 adds ``"kind"``), and returns the constructor arguments.  A version newer than this
quaderr knows raises ValueError.

Version 2 has three kinds (field ``"kind"``):

``"static"``
    One :class:`~quaderr.sensor.calibration.Calibration` (the version-1 fields plus ``kind``).
``"periodic"``
    Many signal periods per turn
    (:class:`~quaderr.sensor.calibration_periodic.PeriodicCalibration`): a per-period
    (electrical) calibration under ``"electrical"`` (the static fields) and a per-turn
    mechanical correction under ``"mechanical"``.
``"windowed"``
    Drifting parameters (:class:`~quaderr.sensor.calibration_windowed.WindowedCalibration`):
    window centres and one parameter set per window, interpolated linearly between centres.

:func:`upgrade` checks and migrates any record; :func:`from_record` reads the static kind;
:func:`quaderr.sensor.calibration_load.load_calibration` reads any kind.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from quaderr._errors import InputError
from quaderr._version import __version__
from quaderr.model.distortion import SCALAR_FIELDS, Distortion
from quaderr.sensor.inverse_table import DEFAULT_TABLE_TOLERANCE

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.sensor.calibration import Calibration

__all__ = [
    "CALIBRATION_FORMAT",
    "CALIBRATION_KINDS",
    "CALIBRATION_VERSION",
    "decode_json",
    "distortion_from_dict",
    "from_record",
    "header",
    "json_safe",
    "named_values",
    "static_arguments",
    "static_body",
    "to_record",
    "upgrade",
]

#: ``"format"`` field of a calibration file.
CALIBRATION_FORMAT = "quaderr-calibration"
#: Version written by :meth:`Calibration.to_json`.
CALIBRATION_VERSION = 2
#: The kinds of calibration a version-2 file holds (field ``"kind"``).
CALIBRATION_KINDS = ("static", "periodic", "windowed")


def header(kind: str) -> dict[str, Any]:
    """The fields every file starts with: format, version, kind, quaderr version."""
    return {
        "format": CALIBRATION_FORMAT,
        "version": CALIBRATION_VERSION,
        "kind": kind,
        "quaderr_version": __version__,
    }


def to_record(calibration: Calibration) -> dict[str, Any]:
    """JSON-ready dictionary of ``calibration`` (format ``quaderr-calibration``, this version)."""
    return {**header("static"), **static_body(calibration)}


def static_body(calibration: Calibration) -> dict[str, Any]:
    """The fields of one static calibration (also nested in the periodic kind)."""
    return {
        "model": calibration.model,
        "harmonics": calibration.harmonics,
        "direction": calibration.direction,
        "reference_offset": calibration.reference_offset,
        "angle_unit": "rad",
        "output": "direction * (theta - reference_offset), wrapped to (-pi, pi]",
        "distortion": calibration.distortion.describe(),
        "table_size": calibration.table_size,
        "table_tolerance": calibration.table_tolerance,
        "table_error": calibration.table_error,
        "info": json_safe(calibration.info),
    }


def decode_json(text: str | bytes) -> Any:
    """The JSON value of ``text`` (UTF-8 bytes or str); ValueError when it is not JSON."""
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError(
                f"text must be UTF-8 encoded JSON; byte {exc.start} is 0x{text[exc.start]:02x}"
            ) from None
    if not isinstance(text, str):
        raise TypeError(f"text must be str or bytes, got {type(text).__name__}")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise InputError(f"calibration is not valid JSON: {exc}") from None
    return data


def from_record(data: Mapping[str, Any]) -> dict[str, Any]:
    """Constructor arguments of :class:`Calibration` from a record of any supported version.

    Required fields: ``model``, ``distortion``.  Missing optional fields take these defaults:
    ``direction = 1``, ``reference_offset = 0.0``, ``table_size = None`` (chosen again from the
    tolerance), ``table_tolerance = 1e-7`` rad, ``info = {}``.  ``table_error``, ``harmonics``
    and the other informational fields are recomputed by the Calibration.  A record of another
    kind raises InputError naming it.
    """
    record = upgrade(data)
    if record["kind"] != "static":
        raise InputError(
            f"calibration is of kind {record['kind']!r}, not a single static calibration; "
            "load it with quaderr.sensor.load_calibration"
        )
    del record["kind"]
    return static_arguments(record)


def upgrade(data: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` checked (format, version) and migrated to this version, as a new dict."""
    if not isinstance(data, Mapping):
        raise InputError(f"calibration must be a JSON object, got {type(data).__name__}")
    if data.get("format") != CALIBRATION_FORMAT:
        raise InputError(
            f"not a quaderr calibration: format is {data.get('format')!r}, expected "
            f"{CALIBRATION_FORMAT!r}"
        )
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise InputError(f"calibration version must be an integer >= 1, got {version!r}")
    if version > CALIBRATION_VERSION:
        raise InputError(
            f"calibration version {version} is newer than this quaderr {__version__} "
            f"supports (up to {CALIBRATION_VERSION}); upgrade quaderr to read it"
        )
    record = dict(data)
    while record["version"] < CALIBRATION_VERSION:
        record = _MIGRATIONS[record["version"]](record)
    if record.get("kind") not in CALIBRATION_KINDS:
        raise InputError(
            f"calibration kind must be one of {list(CALIBRATION_KINDS)}, got "
            f"{record.get('kind')!r}"
        )
    return record


def static_arguments(record: Mapping[str, Any], where: str = "calibration") -> dict[str, Any]:
    """Constructor arguments of :class:`Calibration` from the static fields of ``record``."""
    if not isinstance(record, Mapping):
        raise InputError(f"{where} must be a JSON object, got {type(record).__name__}")
    unknown = sorted(set(record) - _KNOWN_FIELDS)
    if unknown:
        raise InputError(
            f"{where} has unknown field(s) {unknown} for version {CALIBRATION_VERSION}"
        )
    for name in ("model", "distortion"):
        if name not in record:
            raise InputError(f"{where} lacks the required field {name!r}")
    values = {**_DEFAULTS, **{k: record[k] for k in _DEFAULTS if k in record}}
    return {
        "model": record["model"],
        "distortion": distortion_from_dict(record["distortion"]),
        **{name: values[name] for name in _DEFAULTS},
    }


#: Defaults of optional fields missing from an (older) file; see :func:`from_record`.
_DEFAULTS: dict[str, Any] = {
    "direction": 1,
    "reference_offset": 0.0,
    "table_size": None,
    "table_tolerance": DEFAULT_TABLE_TOLERANCE,
    "info": {},
}
_KNOWN_FIELDS = {
    "format",
    "version",
    "quaderr_version",
    "model",
    "harmonics",
    "angle_unit",
    "output",
    "distortion",
    "table_error",
    *_DEFAULTS,
}


def _v1_to_v2(record: dict[str, Any]) -> dict[str, Any]:
    """Version 1 held one static calibration: version 2 names it ``"kind": "static"``."""
    return {**record, "version": 2, "kind": "static"}


#: Migration table: ``version -> function`` that upgrades a record to ``version + 1``.
_MIGRATIONS: dict[int, Callable[[dict[str, Any]], dict[str, Any]]] = {1: _v1_to_v2}


def distortion_from_dict(data: Any) -> Distortion:
    """The :class:`~quaderr.Distortion` of a ``"distortion"`` object (``describe()``'s form)."""
    if not isinstance(data, Mapping):
        raise InputError(f"calibration 'distortion' must be an object, got {data!r}")
    unknown = sorted(set(data) - {*SCALAR_FIELDS, "cos_harmonics", "sin_harmonics"})
    if unknown:
        raise InputError(f"calibration 'distortion' has unknown field(s) {unknown}")
    values: dict[str, Any] = {name: data[name] for name in SCALAR_FIELDS if name in data}
    for name in ("cos_harmonics", "sin_harmonics"):
        raw = data.get(name, {}) or {}
        if not isinstance(raw, Mapping):
            raise InputError(f"calibration 'distortion.{name}' must be an object, got {raw!r}")
        try:
            values[name] = {int(k): tuple(v) for k, v in raw.items()}
        except (TypeError, ValueError):
            raise InputError(
                f"calibration 'distortion.{name}' must map orders to [amplitude, phase], "
                f"got {raw!r}"
            ) from None
    try:
        return Distortion(**values)
    except TypeError as exc:
        raise InputError(f"calibration 'distortion' is invalid: {exc}") from None


def json_safe(value: Any) -> Any:
    """Convert numpy scalars/arrays and tuples into plain JSON values."""
    if isinstance(value, Mapping):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        return json_safe(value.item())
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if value is None or isinstance(value, str | int | float | bool):
        return value
    return str(value)


def named_values(names: Any, values: Any) -> dict[str, float | None]:
    """Standard errors as ``{parameter name: value}`` (a mapping or an array aligned to names)."""
    if isinstance(values, Mapping):
        pairs = list(values.items())
    else:
        flat = np.ravel(np.asarray(values, dtype=np.float64))
        labels = [str(n) for n in (names or ())]
        if len(labels) != flat.size:
            return {}
        pairs = list(zip(labels, flat, strict=True))
    out: dict[str, float | None] = {}
    for name, value in pairs:
        number = float(value)
        out[str(name)] = number if math.isfinite(number) else None
    return out
