"""Read a calibration file of any kind: static, periodic (many periods per turn) or windowed.

:func:`load_calibration` decodes the JSON, upgrades an older version through the migrations of
:mod:`~quaderr.sensor.calibration_schema` and builds the object of the file's ``"kind"``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from quaderr.sensor import calibration_schema as schema
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.calibration_periodic import PeriodicCalibration
from quaderr.sensor.calibration_windowed import WindowedCalibration

__all__ = ["AnyCalibration", "calibration_from_dict", "load_calibration"]

#: What a calibration file holds.
AnyCalibration = Calibration | PeriodicCalibration | WindowedCalibration


def calibration_from_dict(data: Mapping[str, Any]) -> AnyCalibration:
    """The calibration of a record of any supported version and kind.

    Version 1 files (one static calibration) load as a
    :class:`~quaderr.sensor.calibration.Calibration`; version 2 files by their ``"kind"``:
    ``"static"`` -> Calibration, ``"periodic"`` -> :class:`PeriodicCalibration`,
    ``"windowed"`` -> :class:`WindowedCalibration`.
    """
    kind = schema.upgrade(data)["kind"]
    if kind == "periodic":
        return PeriodicCalibration.from_dict(data)
    if kind == "windowed":
        return WindowedCalibration.from_dict(data)
    return Calibration.from_dict(data)


def load_calibration(text: str | bytes) -> AnyCalibration:
    """The calibration in the JSON ``text`` (the contents of a calibration file)."""
    return calibration_from_dict(schema.decode_json(text))
