"""The NPZ reader of :func:`~quaderr.sensor.recording.iter_recording`.

An uncompressed member is read slice by slice from disk (:class:`_StoredArray`), so memory
stays at one chunk; a compressed member is loaded whole.
"""

from __future__ import annotations

import math
import struct
import zipfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.sensor.recording_columns import FloatArray, RecordingError, map_columns

__all__ = ["iter_npz"]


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


def iter_npz(
    path: Path, chosen: dict[str, str | int] | None, chunk_size: int, skip_invalid: bool
) -> Iterator[tuple[dict[str, FloatArray], int, dict[str, Any]]]:
    """NPZ in slices of ``chunk_size`` samples: ``(values, skipped, info)`` each."""
    try:
        archive = zipfile.ZipFile(path)
    except (zipfile.BadZipFile, OSError) as exc:
        raise RecordingError(f"{path}: not a readable NPZ file ({exc})") from exc
    with archive:
        names = [n[:-4] for n in archive.namelist() if n.endswith(".npy")]
        used = map_columns(path, names, chosen, "its arrays")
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

