"""The per-unit table: its columns, their units, and the Arrow table built from the rows.

Every unit is one row.  Angles are in degrees (names end in ``_deg``), offsets and amplitudes
in the recording's signal unit, and ``noise_rms`` is the rms of the fit's signal residuals.

Columns
-------
identity
    ``order`` (position in the production order: the order of the inputs), ``path`` (the
    file's absolute path), ``given_path`` (the path as the inputs named it), ``name``,
    ``sha256``, ``status`` (``"ok"`` or ``"failed"``), ``error`` (why it failed),
    ``warnings`` (fit warnings of an ok unit), ``calibration`` (file name in
    ``calibrations/``), ``seconds`` (time spent on the unit).
fit
    ``n_samples``, ``skipped``, ``model``, ``harmonics`` (K), ``direction``, ``folds`` (of the
    cross-validation), ``noise_rms``,
    ``angle_noise_rms_deg``, every Distortion parameter (``cos_offset``, ``sin_offset``,
    ``cos_amplitude``, ``sin_amplitude``, ``cos_phase_deg``, ``sin_phase_deg``,
    ``cos_harmonic_<k>_amplitude``, ``cos_harmonic_<k>_phase_deg`` and the same for ``sin``),
    the derived ``amplitude_ratio`` (B1/A1) and ``phase_difference_deg`` (phi_s - phi_c), and
    for each its standard error in ``<name>_stderr``.
error
    ``error_before_{peak,rms,peak_to_peak}_deg`` (raw atan2 against the reference, in the
    fitted frame), ``error_after_*_deg`` (after calibration, out of sample:
    :func:`quaderr.sensor.cross_validate`, interleaved K-fold, as ``quaderr analyze``) and
    ``error_after_in_sample_*_deg`` (the same calibration applied to the samples
    it was fitted on).  All about the error's circular mean.
front-end bias
    ``bias_detected`` (the centre is a front-end bias: outside the Lissajous curve, or offsets
    above half the amplitude), ``bias_removed`` (the unit was then fitted and judged on its
    centred signals; False with ``--no-centre``), ``bias_cos_centre``, ``bias_sin_centre``
    (the centre found, recording units, bias or not), ``bias_offset_ratio``
    (``max(|A0|/A1, |B0|/B1)``), ``bias_origin_inside`` and ``bias_reason`` (one line: the
    centre and why).  With the bias removed, ``cos_offset``/``sin_offset`` and every error
    figure are those of the centred signals; the unit's calibration includes the centre.
verdict
    ``limit_<figure>`` (True when the figure is within its limit) for every limit, ``verdict``
    (``"pass"``/``"fail"``; null for a failed unit) and ``failed_limits`` (comma separated).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import pyarrow as pa

from quaderr.model import Distortion

__all__ = [
    "BIAS_COLUMNS",
    "FIGURE_COLUMNS",
    "IDENTITY_COLUMNS",
    "KEY_FIGURES",
    "numeric_columns",
    "table_row",
    "to_table",
]

_DEG = 180.0 / math.pi

IDENTITY_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("order", pa.int64()),
    ("path", pa.string()),
    ("given_path", pa.string()),
    ("name", pa.string()),
    ("sha256", pa.string()),
    ("status", pa.string()),
    ("error", pa.string()),
    ("warnings", pa.string()),
    ("calibration", pa.string()),
    ("seconds", pa.float64()),
    ("n_samples", pa.int64()),
    ("skipped", pa.int64()),
    ("model", pa.string()),
    ("harmonics", pa.int64()),
    ("direction", pa.int64()),
    ("folds", pa.int64()),
)

#: The front-end bias of each unit (null for a failed unit).
BIAS_COLUMNS: tuple[tuple[str, pa.DataType], ...] = (
    ("bias_detected", pa.bool_()),
    ("bias_removed", pa.bool_()),
    ("bias_cos_centre", pa.float64()),
    ("bias_sin_centre", pa.float64()),
    ("bias_offset_ratio", pa.float64()),
    ("bias_origin_inside", pa.bool_()),
    ("bias_reason", pa.string()),
)

_BASE_PARAMETERS = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude",
                    "cos_phase", "sin_phase", "common_cos", "common_sin")

_ERRORS = tuple(f"error_{which}_{what}_deg" for which in ("before", "after", "after_in_sample")
                for what in ("peak", "rms", "peak_to_peak"))

#: Figures every ok unit has (with a reference angle for the error ones), in table order.
FIGURE_COLUMNS: tuple[str, ...] = (
    "noise_rms", "angle_noise_rms_deg",
    *(p + "_deg" if p.endswith("phase") else p for p in _BASE_PARAMETERS),
    "amplitude_ratio", "phase_difference_deg", "reference_offset_deg",
    *_ERRORS,
)

#: Figures shown first in the report (histograms and drift).
KEY_FIGURES: tuple[str, ...] = (
    "error_before_peak_deg", "error_after_peak_deg", "error_after_rms_deg",
    "amplitude_ratio", "phase_difference_deg", "cos_offset", "sin_offset", "noise_rms",
)

_HARMONIC = re.compile(r"^(cos|sin)_harmonic_(\d+)_(amplitude|phase)$")


def _column_name(parameter: str) -> str:
    """Table column of a fit parameter name (phases get ``_deg``)."""
    return parameter + "_deg" if parameter.endswith("phase") or parameter in (
        "reference_offset", "phase_difference") else parameter


def _scale(parameter: str) -> float:
    return _DEG if _column_name(parameter).endswith("_deg") else 1.0


def table_row(raw: Mapping[str, Any]) -> dict[str, Any]:
    """Convert a row of :func:`quaderr.fleet.unit.process_unit` (radians) to table units."""
    row = {key: value for key, value in raw.items() if not key.startswith("_")}
    for key in list(row):
        if key.startswith("error_") and key != "error" and row[key] is not None:
            row[key + "_deg"] = float(row.pop(key)) * _DEG
    if row.get("reference_offset") is not None:
        row["reference_offset_deg"] = float(row.pop("reference_offset")) * _DEG
    if row.get("angle_noise_rms") is not None:
        row["angle_noise_rms_deg"] = float(row.pop("angle_noise_rms")) * _DEG
    else:
        row.pop("angle_noise_rms", None)
    d: Distortion | None = raw.get("_distortion")
    if d is not None:
        for name in _BASE_PARAMETERS:
            row[_column_name(name)] = float(getattr(d, name)) * _scale(name)
        for channel, terms in (("cos", d.cos_harmonics), ("sin", d.sin_harmonics)):
            for k, (amplitude, phase) in sorted(terms.items()):
                row[f"{channel}_harmonic_{k}_amplitude"] = float(amplitude)
                row[f"{channel}_harmonic_{k}_phase_deg"] = float(phase) * _DEG
        row["amplitude_ratio"] = float(d.sin_amplitude) / float(d.cos_amplitude)
        row["phase_difference_deg"] = float(
            math.remainder(float(d.sin_phase) - float(d.cos_phase), 2 * math.pi)) * _DEG
    stderr: Mapping[str, Any] = raw.get("_stderr") or {}
    for name, value in stderr.items():
        if name == "reference_offset":
            continue
        row[_column_name(name) + "_stderr"] = (None if value is None
                                               else float(value) * _scale(name))
    return row


def _sort_key(name: str) -> tuple[int, int, str]:
    if name in FIGURE_COLUMNS:
        return (0, FIGURE_COLUMNS.index(name), "")
    base = name.removesuffix("_stderr").removesuffix("_deg")
    match = _HARMONIC.match(base)
    if match:
        return (1, int(match.group(2)), name)
    if name.endswith("_stderr"):
        return (2, 0, name)
    return (3, 0, name)


def to_table(rows: Iterable[Mapping[str, Any]],
             limit_names: Sequence[str] = ()) -> pa.Table:
    """The per-unit Arrow table of rows in table units, sorted by ``order``.

    Columns are the identity columns, then every figure present in any row (harmonic columns
    for the largest K of the fleet; null where a unit has fewer), then the verdict columns.
    """
    items = sorted(rows, key=lambda r: int(r["order"]))
    fixed = {name for name, _ in (*IDENTITY_COLUMNS, *BIAS_COLUMNS)}
    verdict = {f"limit_{n}" for n in limit_names} | {"verdict", "failed_limits"}
    present: set[str] = set()
    for row in items:
        present.update(k for k in row if k not in fixed and k not in verdict)
    figures = sorted(present | set(FIGURE_COLUMNS), key=_sort_key)
    fields = [pa.field(name, kind) for name, kind in (*IDENTITY_COLUMNS, *BIAS_COLUMNS)]
    fields += [pa.field(name, pa.float64()) for name in figures]
    fields += [pa.field(f"limit_{n}", pa.bool_()) for n in limit_names]
    fields += [pa.field("verdict", pa.string()), pa.field("failed_limits", pa.string())]
    schema = pa.schema(fields)
    columns = {f.name: [row.get(f.name) for row in items] for f in schema}
    return pa.Table.from_pydict(columns, schema=schema)


def numeric_columns(table: pa.Table) -> list[str]:
    """Float columns of the table that are figures (not standard errors or timings)."""
    return [f.name for f in table.schema
            if pa.types.is_floating(f.type) and not f.name.endswith("_stderr")
            and f.name != "seconds"]
