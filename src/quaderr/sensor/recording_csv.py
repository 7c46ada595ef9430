"""The CSV reader of :func:`~quaderr.sensor.recording.iter_recording`, in bounded memory.

Clean rows are parsed by ``pyarrow.csv`` block by block (:func:`_fast_blocks`); at the first
block pyarrow refuses, the exact line-by-line parser (``numpy.loadtxt``, else
:func:`_parse_csv_lines_slow`) takes over long enough to name the bad line or skip it, then
pyarrow resumes.  :func:`_rechunk` regroups the blocks into chunks of the requested size.
"""

from __future__ import annotations

import io as _io
import math
import re
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.sensor.recording_columns import FloatArray, RecordingError, map_columns

__all__ = ["iter_csv"]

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
    # A file shorter than a block is read as one block of about its own size: pyarrow
    # allocates the block buffer, and 4 MiB for a recording of 100 kB costs more than parsing
    # it (about 0.2 ms of the 0.6 ms a 1000-row file takes).
    remaining = max(path.stat().st_size - offset, 0)
    block = min(_FAST_BLOCK, max(1 << 16, 1 << remaining.bit_length()))
    with path.open("rb") as handle:
        handle.seek(offset)
        try:
            reader = pacsv.open_csv(
                handle,
                read_options=pacsv.ReadOptions(column_names=names, block_size=block),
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
                # a finite sum proves every value finite (nan and inf propagate); only an
                # infinite or nan sum (or one that overflows) needs the elementwise look
                if math.isfinite(float(np.add.reduce(array))):
                    continue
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


def iter_csv(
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
    used = map_columns(path, names, chosen, "its columns")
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

