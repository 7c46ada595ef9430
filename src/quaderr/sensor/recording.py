"""Recordings of a quadrature sensor: reading CSV, Parquet and NPZ, whole or in chunks.

:func:`read_recording` reads a recording of a quadrature sensor (CSV, Parquet or NPZ) into a
:class:`Recording`: the two channels, optionally a reference angle, the sensor's own angle and a
sample time.  :func:`iter_recording` reads the same files in chunks of bounded size, for files
too large for memory.  Bad files raise :class:`RecordingError` (a ``ValueError``) naming the
file, the line (CSV), the row (Parquet) or the sample (NPZ) and the column.  Nothing is dropped
silently: by default any bad value raises; with ``skip_invalid=True`` bad rows are skipped and
counted in :attr:`Recording.skipped`.

Angles are converted to radians.  The reference is returned *as recorded* (unit converted, the
counting direction not flipped); the estimators detect the direction.

This module is above the house limit of ~600 lines.  Its seam is clear: the three format
readers (``_iter_csv``, ``_iter_parquet``, ``_iter_npz`` with their helpers) against the
:class:`Recording`, its presets and the two entry points; they share only the column mapping
and ``_finish_chunk``.  It is left whole while the CSV reader and the column options are being
reworked on other branches (issue 8's split would collide with them); once those land the
readers move to ``sensor/formats/`` (one module each) behind the same two entry points.
"""

from __future__ import annotations

import io as _io
import math
import os
import re
import struct
import zipfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError

__all__ = [
    "MIN_SAMPLES",
    "PRESETS",
    "ROLES",
    "Preset",
    "Recording",
    "RecordingError",
    "iter_recording",
    "read_recording",
]

FloatArray = NDArray[np.float64]
AngleUnit = Literal["turns", "deg", "rad"]
FileFormat = Literal["csv", "parquet", "npz"]

#: Roles a column can play; ``sin`` and ``cos`` are required.
ROLES: tuple[str, ...] = ("sin", "cos", "reference", "sensor_angle", "time")

#: A recording shorter than this is refused (no estimator can say anything useful).
MIN_SAMPLES = 16

#: Radians per unit of angle.
_ANGLE_UNITS: dict[str, float] = {"turns": 2.0 * math.pi, "deg": math.pi / 180.0, "rad": 1.0}

_DEFAULT_CHUNK = 1_000_000


# --------------------------------------------------------------------------- recordings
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


@dataclass(frozen=True, eq=False)
class Recording:
    """Samples of a quadrature sensor.

    Parameters
    ----------
    sin, cos : ndarray, shape ``(n_samples,)``
        The two channels, float64, in the recording's own unit (e.g. ADC full scale).
    reference : ndarray or None
        Reference angle in radians, as recorded: unit converted, counting direction *not*
        flipped, not unwrapped.
    sensor_angle : ndarray or None
        The sensor's own angle output in radians, as recorded.
    time : ndarray or None
        Sample time in seconds.
    metadata : dict
        Format, column names, units, preset and similar facts about the source.
    source : str
        Where the samples came from (a path, or ``"<memory>"``).
    skipped : int
        Number of rows skipped as invalid (only with ``skip_invalid=True``).
    """

    sin: FloatArray
    cos: FloatArray
    reference: FloatArray | None = None
    sensor_angle: FloatArray | None = None
    time: FloatArray | None = None
    metadata: Mapping[str, Any] = field(default_factory=dict)
    source: str = "<memory>"
    skipped: int = 0

    def __post_init__(self) -> None:
        length: int | None = None
        for role in ROLES:
            value = getattr(self, role)
            if value is None:
                if role in ("sin", "cos"):
                    raise TypeError(f"Recording.{role} is required, got None")
                continue
            array = np.asarray(value)
            if array.dtype.kind not in "iuf":
                raise TypeError(f"Recording.{role} must be real numbers, got dtype {array.dtype}")
            if array.ndim != 1:
                raise InputError(
                    f"Recording.{role} must be one-dimensional, got shape {array.shape}"
                )
            array = array.astype(np.float64, copy=False)
            # a finite sum proves every value finite; only otherwise look elementwise
            if not math.isfinite(float(np.add.reduce(array, axis=None))) and not np.all(
                np.isfinite(array)
            ):
                index = int(np.flatnonzero(~np.isfinite(array))[0])
                raise InputError(
                    f"Recording.{role} must be finite, got {array[index]!r} at sample {index}"
                )
            if length is None:
                length = array.size
            elif array.size != length:
                raise InputError(
                    f"Recording.{role} has {array.size} samples but sin has {length}"
                )
            if array.flags.writeable and array is not value:
                array.setflags(write=False)
            object.__setattr__(self, role, array)
        if isinstance(self.skipped, bool) or int(self.skipped) < 0:
            raise InputError(f"Recording.skipped must be a count >= 0, got {self.skipped!r}")
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n_samples(self) -> int:
        """Number of samples."""
        return int(self.sin.size)

    @property
    def has_reference(self) -> bool:
        """Whether a reference angle was recorded."""
        return self.reference is not None


def _resolve_options(
    preset: str | None,
    columns: Mapping[str, str | int] | None,
    reference_unit: str | None,
    sensor_unit: str | None,
    time_scale: float | None,
) -> tuple[dict[str, str | int] | None, str, str, float]:
    """Merge a preset with explicit options (explicit options win) and validate them."""
    chosen: dict[str, str | int] | None = None
    ref_unit: str = "turns"
    sen_unit: str | None = None
    t_scale = 1.0
    if preset is not None:
        if preset not in PRESETS:
            raise InputError(f"preset must be one of {sorted(PRESETS)}, got {preset!r}")
        known = PRESETS[preset]
        chosen = dict(known.columns)
        ref_unit, sen_unit, t_scale = known.reference_unit, known.sensor_unit, known.time_scale
    if columns is not None:
        if not isinstance(columns, Mapping):
            raise TypeError(f"columns must be a mapping {{role: name or index}}, got {columns!r}")
        unknown = sorted(set(columns) - set(ROLES))
        if unknown:
            raise InputError(f"columns has unknown role(s) {unknown}; valid roles are {ROLES}")
        for role, key in columns.items():
            if isinstance(key, bool) or not isinstance(key, str | int | np.integer):
                raise TypeError(f"columns[{role!r}] must be a column name or index, got {key!r}")
            if isinstance(key, int | np.integer) and int(key) < 0:
                raise InputError(f"columns[{role!r}] index must be >= 0, got {key!r}")
        chosen = {**(chosen or {}), **{r: (int(k) if not isinstance(k, str) else k)
                                       for r, k in columns.items()}}
    if reference_unit is not None:
        ref_unit = reference_unit
    if ref_unit not in _ANGLE_UNITS:
        raise InputError(f"reference_unit must be one of {sorted(_ANGLE_UNITS)}, got {ref_unit!r}")
    sen_unit = ref_unit if sensor_unit is None and sen_unit is None else (sensor_unit or sen_unit)
    if sen_unit not in _ANGLE_UNITS:
        raise InputError(f"sensor_unit must be one of {sorted(_ANGLE_UNITS)}, got {sen_unit!r}")
    if time_scale is not None:
        t_scale = float(time_scale)
    if not (math.isfinite(t_scale) and t_scale > 0):
        raise InputError(f"time_scale must be a positive finite number, got {time_scale!r}")
    return chosen, ref_unit, str(sen_unit), t_scale


def _detect_format(path: Path, file_format: str | None) -> str:
    if file_format is not None:
        if file_format not in ("csv", "parquet", "npz"):
            raise InputError(f"file_format must be 'csv', 'parquet' or 'npz', got {file_format!r}")
        return file_format
    suffix = path.suffix.lower()
    if suffix in (".csv", ".txt", ".tsv"):
        return "csv"
    if suffix in (".parquet", ".pq"):
        return "parquet"
    if suffix == ".npz":
        return "npz"
    raise RecordingError(
        f"{path}: cannot tell the format from the suffix {suffix!r}; use .csv, .parquet or "
        ".npz, or pass file_format"
    )


def _map_columns(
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


def _finish_chunk(
    values: dict[str, FloatArray],
    ref_factor: float,
    sen_factor: float,
    t_scale: float,
) -> dict[str, FloatArray]:
    out = dict(values)
    if "reference" in out and ref_factor != 1.0:
        out["reference"] = out["reference"] * ref_factor
    if "sensor_angle" in out and sen_factor != 1.0:
        out["sensor_angle"] = out["sensor_angle"] * sen_factor
    if "time" in out and t_scale != 1.0:
        out["time"] = out["time"] * t_scale
    return out


# ------------------------------------------------------------------ CSV
_NUMBER = re.compile(r"^[+-]?(\d+\.?\d*([eE][+-]?\d+)?|\.\d+([eE][+-]?\d+)?|nan|inf|infinity)$",
                     re.IGNORECASE)


def _csv_header(path: Path, first: str, delimiter: str) -> tuple[list[str], bool]:
    """Column names of a CSV file and whether its first line is a header."""
    fields = [f.strip() for f in first.rstrip("\r\n").split(delimiter)]
    while fields and fields[-1] == "":  # a trailing delimiter makes an empty last column
        fields.pop()
    if not fields:
        raise RecordingError(f"{path}: line 1 is empty; expected a header or data")
    is_header = not all(_NUMBER.match(f) for f in fields)
    if is_header:
        return fields, True
    return [str(i) for i in range(len(fields))], False


def _parse_csv_lines_slow(
    path: Path,
    lines: list[str],
    first_line: int,
    used: dict[str, int],
    names: list[str],
    delimiter: str,
    skip_invalid: bool,
    *,
    at_end: bool = True,
) -> tuple[dict[str, FloatArray], int]:
    """Parse line by line, naming the first bad line and column (or counting skips).

    A blank line is not a sample when it is the file's last (``at_end`` says the block ends
    the file); anywhere else it is a bad row.
    """
    out = {role: np.empty(len(lines)) for role in used}
    kept = 0
    skipped = 0
    for offset, line in enumerate(lines):
        number = first_line + offset
        fields = line.rstrip("\r\n").split(delimiter)
        problem: str | None = None
        row: dict[str, float] = {}
        for role, index in used.items():
            if index >= len(fields):
                problem = (
                    f"{path}: line {number} column {names[index]!r} ({role}): missing value "
                    f"(the line has {len(fields)} fields; columns have different lengths)"
                )
                break
            text = fields[index].strip()
            try:
                number_value = float(text)
            except ValueError:
                shown = text if text else "an empty field"
                problem = (
                    f"{path}: line {number} column {names[index]!r} ({role}): {shown!r} is not "
                    "a number"
                )
                break
            if not math.isfinite(number_value):
                problem = (
                    f"{path}: line {number} column {names[index]!r} ({role}): {text!r} is not "
                    "finite"
                )
                break
            row[role] = number_value
        if problem is not None:
            if line.strip() == "" and at_end and offset == len(lines) - 1:
                continue  # a blank last line is not a sample
            if not skip_invalid:
                raise RecordingError(problem)
            skipped += 1
            continue
        for role, number_value in row.items():
            out[role][kept] = number_value
        kept += 1
    return {role: values[:kept] for role, values in out.items()}, skipped


def _parse_lines(
    path: Path,
    lines: list[str],
    first_line: int,
    used: dict[str, int],
    names: list[str],
    delimiter: str,
    skip_invalid: bool,
    *,
    at_end: bool,
) -> tuple[dict[str, FloatArray], int]:
    """Parse a block of lines with ``numpy.loadtxt``, or with the exact parser on failure.

    The exact line-by-line parser names the bad line or counts the skipped ones.
    """
    order = sorted(set(used.values()))
    try:
        block = np.loadtxt(
            _io.StringIO("".join(lines)), delimiter=delimiter, usecols=order, ndmin=2,
            dtype=np.float64,
        )
    except ValueError:
        block = None
    if block is not None and block.shape[0] == len(lines) and np.isfinite(block).all():
        return {role: np.ascontiguousarray(block[:, order.index(i)])
                for role, i in used.items()}, 0
    return _parse_csv_lines_slow(path, lines, first_line, used, names, delimiter, skip_invalid,
                                 at_end=at_end)


#: Bytes per block of the pyarrow reader (its default is 1 MiB; larger blocks parse faster).
_FAST_BLOCK = 1 << 22


@dataclass
class _FastState:
    """How far the pyarrow reader got: rows delivered, and whether it stopped on a problem."""

    rows: int = 0
    failed: bool = False


def _fast_available(delimiter: str) -> bool:
    if len(delimiter) != 1 or delimiter in "\r\n\"":
        return False
    try:
        import pyarrow.csv  # noqa: F401
    except ImportError:  # pragma: no cover - pyarrow is a dependency
        return False
    return True


def _fast_blocks(
    path: Path,
    offset: int,
    used: dict[str, int],
    width: int,
    delimiter: str,
    state: _FastState,
) -> Iterator[dict[str, FloatArray]]:
    """Rows from byte ``offset`` on, parsed by ``pyarrow.csv`` block by block.

    Stops (``state.failed``) at the first block pyarrow cannot parse (text in a number
    column, a row of another width, a blank line) or at the first non-finite value (rows
    before it are delivered); ``state.rows`` counts the rows delivered.  pyarrow accepts a
    strict subset of what ``float()`` accepts, and parses it to the same correctly rounded
    double, so a value it delivers is the value of the exact parser.
    """
    import pyarrow as pa
    import pyarrow.csv as pacsv

    names = [f"c{i}" for i in range(width)]
    wanted = {role: f"c{i}" for role, i in used.items()}
    include = sorted(set(wanted.values()), key=names.index)
    with path.open("rb") as handle:
        handle.seek(offset)
        try:
            reader = pacsv.open_csv(
                handle,
                read_options=pacsv.ReadOptions(column_names=names, block_size=_FAST_BLOCK),
                parse_options=pacsv.ParseOptions(
                    delimiter=delimiter, quote_char=False, double_quote=False,
                    escape_char=False, newlines_in_values=False, ignore_empty_lines=False,
                ),
                convert_options=pacsv.ConvertOptions(
                    column_types={name: pa.float64() for name in include},
                    include_columns=include, null_values=[], strings_can_be_null=False,
                    quoted_strings_can_be_null=False,
                ),
            )
        except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
            state.failed = True
            return
        while True:
            try:
                batch = reader.read_next_batch()
            except StopIteration:
                return
            except (pa.ArrowInvalid, pa.ArrowNotImplementedError):
                state.failed = True
                return
            if batch.num_rows == 0:
                continue
            values = {
                role: batch.column(batch.schema.get_field_index(name)).to_numpy(
                    zero_copy_only=False)
                for role, name in wanted.items()
            }
            bad_row = -1
            for array in values.values():
                finite = np.isfinite(array)
                if not finite.all():
                    first = int(np.argmin(finite))
                    bad_row = first if bad_row < 0 else min(bad_row, first)
            if bad_row >= 0:
                if bad_row > 0:
                    state.rows += bad_row
                    yield {role: array[:bad_row] for role, array in values.items()}
                state.failed = True
                return
            state.rows += batch.num_rows
            yield values


def _skip_lines(handle: Any, count: int) -> None:
    """Move a binary handle forward by ``count`` lines (each ending in a newline byte)."""
    while count > 0:
        start = handle.tell()
        data = handle.read(1 << 20)
        if not data:
            return
        found = data.count(b"\n")
        if found < count:
            count -= found
            continue
        position = -1
        for _ in range(count):
            position = data.index(b"\n", position + 1)
        handle.seek(start + position + 1)
        return


def _iter_csv(
    path: Path,
    chosen: dict[str, str | int] | None,
    chunk_size: int,
    skip_invalid: bool,
    delimiter: str,
) -> Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]]:
    """CSV in chunks of exactly ``chunk_size`` kept rows (the last may be shorter).

    The rows are parsed by ``pyarrow.csv`` (streamed in blocks) while they are clean.  At the
    first block it refuses, the exact parser takes over from the first row not delivered, for
    about two blocks of bytes (so it reaches the offending line, names it with its line number
    and column, or skips it with ``skip_invalid``), then pyarrow resumes.
    """
    with path.open("rb") as raw:
        first_bytes = raw.readline()
        second_bytes = raw.readline()
    if not first_bytes:
        raise RecordingError(f"{path}: the file is empty")
    first = first_bytes.decode("utf-8", errors="replace")
    names, has_header = _csv_header(path, first, delimiter)
    used = _map_columns(path, names, chosen, "its columns")
    info = {"format": "csv", "header": names if has_header else None,
            "columns": {role: names[i] for role, i in used.items()}}
    offset = len(first_bytes) if has_header else 0
    line_number = 2 if has_header else 1
    sample = second_bytes if has_header else first_bytes
    width = len(sample.decode("utf-8", errors="replace").rstrip("\r\n").split(delimiter))
    fast = (
        _fast_available(delimiter)
        and (first_bytes.endswith(b"\n") or len(first_bytes) == path.stat().st_size)
        and width > max(used.values())
    )
    size = path.stat().st_size
    pieces = _csv_pieces(path, offset, line_number, size, used, names, width, delimiter,
                         skip_invalid, chunk_size, fast)
    yield from ((values, skipped, info) for values, skipped in _rechunk(pieces, chunk_size))


def _csv_pieces(
    path: Path,
    offset: int,
    line_number: int,
    size: int,
    used: dict[str, int],
    names: list[str],
    width: int,
    delimiter: str,
    skip_invalid: bool,
    chunk_size: int,
    fast: bool,
) -> Iterator[tuple[dict[str, FloatArray], int]]:
    """Blocks of parsed rows (any size) with their skipped counts, in file order."""
    while offset < size:
        if fast:
            state = _FastState()
            yield from ((values, 0) for values in
                        _fast_blocks(path, offset, used, width, delimiter, state))
            if not state.failed:
                return
            with path.open("rb") as handle:
                handle.seek(offset)
                _skip_lines(handle, state.rows)
                offset = handle.tell()
            line_number += state.rows
        # The exact parser: about two pyarrow blocks when repairing, else to the end.
        budget = 2 * _FAST_BLOCK + 1 if fast else size
        with path.open("rb") as handle:
            handle.seek(offset)
            consumed = 0
            while consumed < budget:
                lines: list[str] = []
                while len(lines) < chunk_size and consumed < budget:
                    line = handle.readline()
                    if not line:
                        break
                    consumed += len(line)
                    lines.append(line.decode("utf-8", errors="replace"))
                if not lines:
                    break
                values, skipped = _parse_lines(
                    path, lines, line_number, used, names, delimiter, skip_invalid,
                    at_end=handle.tell() >= size,
                )
                line_number += len(lines)
                yield values, skipped
            offset = handle.tell()


def _rechunk(
    pieces: Iterator[tuple[dict[str, FloatArray], int]], chunk_size: int
) -> Iterator[tuple[dict[str, FloatArray], int]]:
    """Regroup blocks of any size into chunks of ``chunk_size`` rows (the last may be shorter).

    Skipped counts go with the chunk being filled when they occur.
    """
    parts: dict[str, list[FloatArray]] = {}
    held = 0
    skipped = 0
    for values, skip in pieces:
        skipped += skip
        n = next(iter(values.values())).size if values else 0
        start = 0
        while start < n:
            take = min(n - start, chunk_size - held)
            for role, array in values.items():
                parts.setdefault(role, []).append(array[start:start + take])
            held += take
            start += take
            if held == chunk_size:
                yield {role: (arrays[0] if len(arrays) == 1 else np.concatenate(arrays))
                       for role, arrays in parts.items()}, skipped
                parts, held, skipped = {}, 0, 0
    if held or skipped:
        yield {role: np.concatenate(arrays) for role, arrays in parts.items()}, skipped


# ------------------------------------------------------------------ Parquet
def _iter_parquet(
    path: Path, chosen: dict[str, str | int] | None, chunk_size: int, skip_invalid: bool
) -> Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]]:
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError as exc:  # pragma: no cover - pyarrow is a dependency
        raise RecordingError(f"{path}: reading Parquet needs pyarrow ({exc})") from exc
    try:
        parquet = pq.ParquetFile(path)
    except pa.ArrowException as exc:
        # Arrow's own errors (ArrowInvalid: no Parquet footer, a corrupt page ...) mean the
        # content is not Parquet.  OSError (missing file, a directory, no permission) passes
        # through as the file error it is; anything else would be a bug and is not caught.
        raise RecordingError(f"{path}: not a readable Parquet file ({exc})") from exc
    names = list(parquet.schema_arrow.names)
    used = _map_columns(path, names, chosen, "its columns")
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
    for batch in parquet.iter_batches(batch_size=chunk_size, columns=wanted):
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


# ------------------------------------------------------------------ NPZ
class _StoredArray:
    """A 1-D array stored uncompressed inside an NPZ file, read slice by slice from disk.

    Plain reads (not a memory map) keep the resident memory at one slice.
    """

    def __init__(self, path: Path, offset: int, dtype: np.dtype[Any], shape: tuple[int, ...]):
        self.path, self.offset, self.dtype, self.shape = path, offset, dtype, shape
        self.ndim = len(shape)
        self.size = int(np.prod(shape)) if shape else 1

    def __getitem__(self, index: slice) -> np.ndarray[Any, Any]:
        start, stop, _ = index.indices(self.size)
        count = max(stop - start, 0)
        with self.path.open("rb") as handle:
            handle.seek(self.offset + start * self.dtype.itemsize)
            data = np.fromfile(handle, dtype=self.dtype, count=count)
        if data.size != count:
            raise RecordingError(f"{self.path}: the file ends inside an array (truncated)")
        return data


def _npz_member(
    path: Path, archive: zipfile.ZipFile, key: str
) -> np.ndarray[Any, Any] | _StoredArray:
    """An NPZ member: read lazily from disk when stored uncompressed, else loaded whole."""
    member = archive.getinfo(f"{key}.npy")
    if member.compress_type == zipfile.ZIP_STORED:
        with path.open("rb") as raw:
            raw.seek(member.header_offset)
            local = raw.read(30)
            name_len, extra_len = struct.unpack("<HH", local[26:30])
            start = member.header_offset + 30 + name_len + extra_len
            raw.seek(start)
            version = np.lib.format.read_magic(raw)
            if version == (1, 0):
                shape, _fortran, dtype = np.lib.format.read_array_header_1_0(raw)
            else:
                shape, _fortran, dtype = np.lib.format.read_array_header_2_0(raw)
            data_start = raw.tell()
        if dtype.hasobject:
            raise RecordingError(f"{path}: array {key!r} holds Python objects, not numbers")
        return _StoredArray(path, data_start, dtype, tuple(shape))
    with archive.open(member) as handle:
        return np.lib.format.read_array(handle, allow_pickle=False)


def _iter_npz(
    path: Path, chosen: dict[str, str | int] | None, chunk_size: int, skip_invalid: bool
) -> Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]]:
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise RecordingError(f"{path}: not a readable NPZ file ({exc})") from exc
    with archive:
        names = [n[:-4] for n in archive.namelist() if n.endswith(".npy")]
        used = _map_columns(path, names, chosen, "its arrays")
        info = {"format": "npz", "header": names,
                "columns": {role: names[i] for role, i in used.items()}}
        arrays: dict[str, np.ndarray[Any, Any] | _StoredArray] = {}
        for role, index in used.items():
            try:
                array = _npz_member(path, archive, names[index])
            except ValueError as exc:
                raise RecordingError(f"{path}: array {names[index]!r}: {exc}") from exc
            if array.ndim != 1:
                raise RecordingError(
                    f"{path}: array {names[index]!r} ({role}) must be one-dimensional, got "
                    f"shape {array.shape}"
                )
            if array.dtype.kind not in "iuf":
                raise RecordingError(
                    f"{path}: array {names[index]!r} ({role}) holds {array.dtype}, not numbers"
                )
            arrays[role] = array
        lengths = {names[used[role]]: a.size for role, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise RecordingError(f"{path}: the arrays have different lengths: {lengths}")
        total = next(iter(arrays.values())).size
        for start in range(0, max(total, 1), chunk_size):
            values: dict[str, FloatArray] = {}
            bad = np.zeros(min(chunk_size, total - start), dtype=bool)
            for role, array in arrays.items():
                part = np.asarray(array[start:start + chunk_size], dtype=np.float64)
                if math.isfinite(float(np.add.reduce(part))):  # all finite: no mask needed
                    values[role] = part
                    continue
                invalid = ~np.isfinite(part)
                if invalid.any() and not skip_invalid:
                    first = int(np.flatnonzero(invalid)[0])
                    raise RecordingError(
                        f"{path}: sample {start + first} of array {names[used[role]]!r} "
                        f"({role}): {part[first]!r} is not finite"
                    )
                bad |= invalid
                values[role] = part
            skipped = int(bad.sum())
            if skipped:
                values = {role: part[~bad] for role, part in values.items()}
            yield values, skipped, info


def _chunks(
    path: str | os.PathLike[str],
    preset: str | None,
    columns: Mapping[str, str | int] | None,
    reference_unit: str | None,
    sensor_unit: str | None,
    time_scale: float | None,
    file_format: str | None,
    skip_invalid: bool,
    chunk_size: int,
    delimiter: str,
) -> tuple[Path, Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]], dict[str, Any],
           tuple[float, float, float]]:
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int | np.integer) or (
        chunk_size < 1
    ):
        raise InputError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
    chosen, ref_unit, sen_unit, t_scale = _resolve_options(
        preset, columns, reference_unit, sensor_unit, time_scale
    )
    source = Path(path)
    if not source.exists():
        raise FileNotFoundError(f"recording {str(source)!r} does not exist")
    if source.is_dir():
        raise IsADirectoryError(f"recording {str(source)!r} is a folder, not a file")
    kind = _detect_format(source, file_format)
    if kind == "csv":
        iterator = _iter_csv(source, chosen, int(chunk_size), skip_invalid, delimiter)
    elif kind == "parquet":
        iterator = _iter_parquet(source, chosen, int(chunk_size), skip_invalid)
    else:
        iterator = _iter_npz(source, chosen, int(chunk_size), skip_invalid)
    meta = {"preset": preset, "reference_unit": ref_unit, "sensor_unit": sen_unit,
            "time_scale": t_scale}
    factors = (_ANGLE_UNITS[ref_unit], _ANGLE_UNITS[sen_unit], t_scale)
    return source, iterator, meta, factors


def _chunk_recording(
    values: dict[str, FloatArray],
    skipped: int,
    info: dict[str, Any],
    first: int,
    *,
    meta: dict[str, Any],
    source: Path,
) -> Recording:
    return Recording(
        **values,
        metadata={**info, **meta, "first_sample": first},
        source=str(source),
        skipped=skipped,
    )


def iter_recording(
    path: str | os.PathLike[str],
    *,
    preset: str | None = None,
    columns: Mapping[str, str | int] | None = None,
    reference_unit: AngleUnit | None = None,
    sensor_unit: AngleUnit | None = None,
    time_scale: float | None = None,
    file_format: FileFormat | None = None,
    skip_invalid: bool = False,
    chunk_size: int = _DEFAULT_CHUNK,
    delimiter: str = ",",
) -> Iterator[Recording]:
    """Read a recording in chunks of at most ``chunk_size`` samples, in bounded memory.

    Takes the same options as :func:`read_recording`.  Each chunk is a :class:`Recording`
    whose ``metadata["first_sample"]`` is the index of its first kept sample and whose
    ``skipped`` counts the rows skipped within the chunk.  A chunk may be shorter than
    ``chunk_size`` (the last one, or one with skipped rows); chunks are never empty.
    Rows skipped in blocks that keep no row are counted in the chunk before them (or in the
    first chunk), so the counts add up to all the rows skipped.
    Memory stays ``O(chunk_size)``: CSV is parsed block by block, Parquet by record batch and
    uncompressed NPZ members are read slice by slice from disk.

    Raises
    ------
    RecordingError
        As :func:`read_recording`, also when the whole file holds fewer than 16 samples
        (raised after the last chunk).
    """
    source, iterator, meta, (ref_f, sen_f, t_f) = _chunks(
        path, preset, columns, reference_unit, sensor_unit, time_scale, file_format,
        skip_invalid, chunk_size, delimiter,
    )
    kept = 0
    carry = 0  # rows skipped in blocks that kept nothing, before the first kept chunk
    # One chunk is held back so that rows skipped in later blocks that keep nothing are
    # counted in it (nothing is dropped silently, not even from the count).
    held: list[Any] | None = None
    for values, skipped, info in iterator:
        if not values or next(iter(values.values())).size == 0:
            if held is not None:
                held[1] += skipped
            else:
                carry += skipped
            continue
        if held is not None:
            yield _chunk_recording(*held, meta=meta, source=source)
        held = [_finish_chunk(values, ref_f, sen_f, t_f), skipped + carry, info, kept]
        carry = 0
        kept += next(iter(values.values())).size
    if held is not None:
        yield _chunk_recording(*held, meta=meta, source=source)
    if kept < MIN_SAMPLES:
        raise RecordingError(
            f"{source}: {kept} valid samples; a recording needs at least {MIN_SAMPLES}"
        )


def read_recording(
    path: str | os.PathLike[str],
    *,
    preset: str | None = None,
    columns: Mapping[str, str | int] | None = None,
    reference_unit: AngleUnit | None = "turns",
    sensor_unit: AngleUnit | None = None,
    time_scale: float | None = None,
    file_format: FileFormat | None = None,
    skip_invalid: bool = False,
    chunk_size: int = _DEFAULT_CHUNK,
    delimiter: str = ",",
) -> Recording:
    """Read a recording of a quadrature sensor from CSV, Parquet or NPZ.

    Parameters
    ----------
    path : path-like
        The file; the format follows the suffix (``.csv``/``.txt``, ``.parquet``/``.pq``,
        ``.npz``) unless ``file_format`` says otherwise.
    preset : str, optional
        A known layout from :data:`PRESETS` (``"rm44"``); explicit options override it.
    columns : mapping, optional
        ``{role: column name or 0-based index}`` for the roles ``sin``, ``cos`` (required),
        ``reference``, ``sensor_angle`` and ``time``.  Without it (and without a preset) the
        columns named ``sin``/``cos``/``reference``/``sensor_angle``/``time`` are used.  In an
        NPZ file a "column" is an array, indexed in the archive's order.
    reference_unit : {"turns", "deg", "rad"}
        Unit of the reference angle (default turns; ``None`` keeps the preset's).
    sensor_unit : {"turns", "deg", "rad"}, optional
        Unit of the sensor's angle; defaults to the preset's, else to ``reference_unit``.
    time_scale : float, optional
        Seconds per unit of the time column (default 1, the preset's if given).
    file_format : {"csv", "parquet", "npz"}, optional
        Overrides the suffix.
    skip_invalid : bool
        Skip rows with a non-number, NaN or inf in a used column instead of raising; the
        number skipped is :attr:`Recording.skipped`.
    chunk_size : int
        Rows parsed per block.
    delimiter : str
        CSV field separator.

    Returns
    -------
    Recording

    Raises
    ------
    RecordingError
        A missing column, text where a number belongs, NaN or inf, columns of different
        lengths, or fewer than 16 samples; the message names the file, the line (CSV; line 1
        is the header), row (Parquet, 1-based) or sample (NPZ, 0-based) and the column.
    FileNotFoundError
        The file does not exist.

    Notes
    -----
    A CSV row may end with a delimiter (an empty last field), as the RM44 files do.  A blank
    last line is not a sample.  Angles are converted to radians: turns times 2 pi, degrees
    times pi/180.
    """
    parts: dict[str, list[FloatArray]] = {}
    skipped = 0
    meta: dict[str, Any] = {}
    source = str(path)
    for chunk in iter_recording(
        path, preset=preset, columns=columns, reference_unit=reference_unit,
        sensor_unit=sensor_unit, time_scale=time_scale, file_format=file_format,
        skip_invalid=skip_invalid, chunk_size=chunk_size, delimiter=delimiter,
    ):
        skipped += chunk.skipped
        meta = dict(chunk.metadata)
        source = chunk.source
        for role in ROLES:
            value = getattr(chunk, role)
            if value is not None:
                parts.setdefault(role, []).append(value)
    meta.pop("first_sample", None)
    arrays = {role: np.concatenate(chunks) for role, chunks in parts.items()}
    meta["n_samples"] = int(arrays["sin"].size)
    meta["skipped"] = skipped
    return Recording(**arrays, metadata=meta, source=source, skipped=skipped)
