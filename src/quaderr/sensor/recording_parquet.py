"""The Parquet reader of :func:`~quaderr.sensor.recording.iter_recording`, by record batch.

Row group by row group, without pre-buffering, so the resident memory stays at about one row
group (plus one batch) whatever the file's length.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.sensor.recording_columns import FloatArray, RecordingError, map_columns

__all__ = ["iter_parquet"]


def iter_parquet(
    path: Path, chosen: dict[str, str | int] | None, chunk_size: int, skip_invalid: bool
) -> Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]]:
    """Parquet by record batches of ``chunk_size`` rows: ``(values, skipped, info)`` each."""
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # pragma: no cover - pyarrow is a dependency
        raise RecordingError(f"{path}: reading Parquet needs pyarrow ({exc})") from exc
    try:
        # pre_buffer=False: read column chunks as needed; with pre-buffering, iter_batches
        # buffers ahead and the resident memory grows with the file (2.6 GiB at 10^8 rows)
        parquet = pq.ParquetFile(path, pre_buffer=False)
    except pa.ArrowException as exc:
        # Arrow's own errors (ArrowInvalid: no Parquet footer, a corrupt page ...) mean the
        # content is not Parquet.  OSError (missing file, a directory, no permission) passes
        # through as the file error it is; anything else would be a bug and is not caught.
        raise RecordingError(f"{path}: not a readable Parquet file ({exc})") from exc
    names = list(parquet.schema_arrow.names)
    used = map_columns(path, names, chosen, "its columns")
    info = {"format": "parquet", "header": names,
            "columns": {role: names[i] for role, i in used.items()}}
    for role, index in used.items():
        kind = parquet.schema_arrow.field(index).type
        if not (str(kind).startswith(("int", "uint", "float", "double", "halffloat"))):
            raise RecordingError(
                f"{path}: column {names[index]!r} ({role}) holds {kind}, not numbers"
            )
    row = 1
    wanted = sorted({names[i] for i in used.values()})
    batches = (
        batch
        for group in range(parquet.num_row_groups)  # one row group at a time: bounded memory
        for batch in parquet.iter_batches(batch_size=chunk_size, row_groups=[group],
                                          columns=wanted)
    )
    for batch in batches:
        values: dict[str, FloatArray] = {}
        bad = np.zeros(batch.num_rows, dtype=bool)
        for role, index in used.items():
            column = batch.column(batch.schema.get_field_index(names[index]))
            array = column.to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
            if column.null_count == 0 and math.isfinite(float(np.add.reduce(array))):
                values[role] = array  # all finite: no mask needed
                continue
            invalid = ~np.isfinite(array)
            if invalid.any() and not skip_invalid:
                first = int(np.flatnonzero(invalid)[0])
                shown = "a missing value" if column.is_null()[first].as_py() else repr(
                    float(array[first]))
                raise RecordingError(
                    f"{path}: row {row + first} column {names[index]!r} ({role}): {shown} is "
                    "not a finite number"
                )
            bad |= invalid
            values[role] = array
        skipped = int(bad.sum())
        if skipped:
            values = {role: array[~bad] for role, array in values.items()}
        row += batch.num_rows
        yield values, skipped, info

