"""What the recording readers share: the column roles, the presets, the error, the mapping.

A recording file has columns (CSV, Parquet) or arrays (NPZ); :func:`map_columns` turns the
caller's ``{role: column name or index}`` (or, without one, the default names) into column
indices for the readers in :mod:`~quaderr.sensor.recording_csv`,
:mod:`~quaderr.sensor.recording_parquet` and :mod:`~quaderr.sensor.recording_npz`.  The
entry points :func:`~quaderr.sensor.recording.read_recording` and
:func:`~quaderr.sensor.recording.iter_recording` live in :mod:`~quaderr.sensor.recording`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError

__all__ = [
    "PRESETS",
    "ROLES",
    "AngleUnit",
    "FloatArray",
    "Preset",
    "RecordingError",
    "map_columns",
]

FloatArray = NDArray[np.float64]
AngleUnit = Literal["turns", "deg", "rad"]

#: Roles a column can play; ``sin`` and ``cos`` are required.
ROLES: tuple[str, ...] = ("sin", "cos", "reference", "sensor_angle", "time")


class RecordingError(InputError):
    """A recording file that cannot be read; the message names the file, line and column."""


@dataclass(frozen=True)
class Preset:
    """How to read a known kind of recording file as it is.

    Parameters
    ----------
    name : str
        The preset's name (``--preset NAME``).
    columns : mapping
        ``{role: column name or index}``.
    reference_unit, sensor_unit : {"turns", "deg", "rad"}
        Units of the reference angle and of the sensor's angle.
    time_scale : float
        Seconds per unit of the time column.
    description : str
        One line shown in help texts and reports.
    """

    name: str
    columns: Mapping[str, str | int]
    reference_unit: AngleUnit
    sensor_unit: AngleUnit
    time_scale: float
    description: str


#: Known file layouts.  ``rm44`` reads the RLS RM44 recordings of the thesis
#: ``mitja1357/Magistrsko_delo`` (``Meritve/CSVfiles``) unchanged: ``y0003`` = Bsin,
#: ``y0004`` = Bcos (ADC full scale), ``y0000`` = TONiC reference angle (turns),
#: ``y0001`` = the RM44's own angle (turns), ``x0000`` = sample index at 1 kHz.
PRESETS: dict[str, Preset] = {
    "rm44": Preset(
        name="rm44",
        columns={
            "sin": "y0003",
            "cos": "y0004",
            "reference": "y0000",
            "sensor_angle": "y0001",
            "time": "x0000",
        },
        reference_unit="turns",
        sensor_unit="turns",
        time_scale=1e-3,
        description=(
            "RLS RM44 magnetic encoder recordings (thesis mitja1357/Magistrsko_delo): "
            "sin=y0003, cos=y0004, reference=y0000 and sensor_angle=y0001 in turns, "
            "time=x0000 sample index at 1 kHz"
        ),
    ),
}


def map_columns(
    path: Path, names: list[str], chosen: dict[str, str | int] | None, where: str
) -> dict[str, int]:
    """Turn ``{role: name or index}`` into ``{role: index}``; default names when not given."""
    lowered = {name.strip().lower(): i for i, name in enumerate(names)}
    if chosen is None:
        aliases = {
            "sin": ("sin", "bsin", "sine"),
            "cos": ("cos", "bcos", "cosine"),
            "reference": ("reference", "ref", "reference_angle"),
            "sensor_angle": ("sensor_angle", "angle", "sensor"),
            "time": ("time", "t"),
        }
        found: dict[str, int] = {}
        for role, options in aliases.items():
            for option in options:
                if option in lowered:
                    found[role] = lowered[option]
                    break
        if "sin" not in found or "cos" not in found:
            raise RecordingError(
                f"{path}: no columns named 'sin' and 'cos' ({where} are {names}); choose them "
                "with columns={'sin': ..., 'cos': ...} (CLI: --columns sin=NAME,cos=NAME) or a "
                f"preset ({', '.join(sorted(PRESETS))})"
            )
        return found
    missing = [role for role in ("sin", "cos") if role not in chosen]
    if missing:
        raise InputError(f"columns must name the 'sin' and 'cos' columns, missing {missing}")
    result: dict[str, int] = {}
    for role, key in chosen.items():
        if isinstance(key, str):
            if key in names:
                result[role] = names.index(key)
            elif key.strip().lower() in lowered:
                result[role] = lowered[key.strip().lower()]
            else:
                raise RecordingError(
                    f"{path}: missing column {key!r} for {role} ({where} are {names})"
                )
        else:
            if key >= len(names):
                raise RecordingError(
                    f"{path}: column index {key} for {role} is out of range "
                    f"(the file has {len(names)} columns: {names})"
                )
            result[role] = int(key)
    return result

