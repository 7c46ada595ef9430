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

The format readers live in their own modules behind the two entry points:
:mod:`~quaderr.sensor.recording_csv` (pyarrow fast path, exact parser on the bad lines),
:mod:`~quaderr.sensor.recording_parquet` and :mod:`~quaderr.sensor.recording_npz`; they share
the roles, the presets, :class:`RecordingError` and the column mapping of
:mod:`~quaderr.sensor.recording_columns`.  This module holds the :class:`Recording`, the
options (preset, units, format) and the chunking of the entry points.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from quaderr._errors import InputError
from quaderr.sensor.recording_columns import (
    PRESETS,
    ROLES,
    AngleUnit,
    FloatArray,
    Preset,
    RecordingError,
)
from quaderr.sensor.recording_csv import iter_csv
from quaderr.sensor.recording_npz import iter_npz
from quaderr.sensor.recording_parquet import iter_parquet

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

FileFormat = Literal["csv", "parquet", "npz"]

#: A recording shorter than this is refused (no estimator can say anything useful).
MIN_SAMPLES = 16

#: Radians per unit of angle.
_ANGLE_UNITS: dict[str, float] = {"turns": 2.0 * math.pi, "deg": math.pi / 180.0, "rad": 1.0}

_DEFAULT_CHUNK = 1_000_000


# --------------------------------------------------------------------------- recordings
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

    @classmethod
    def _from_reader(
        cls,
        values: Mapping[str, FloatArray],
        *,
        metadata: Mapping[str, Any],
        source: str,
        skipped: int,
    ) -> Recording:
        """A Recording of float64 columns that a reader has checked value by value.

        The values are finite (or masked with ``skip_invalid``); the lengths are checked here,
        the samples are not read again (each check is a pass over every array of a chunk).
        """
        obj = object.__new__(cls)
        length = None
        for role in ROLES:
            value = values.get(role)
            if value is not None:
                value = np.asarray(value, dtype=np.float64)
                if length is None:
                    length = value.size
                elif value.ndim != 1 or value.size != length:
                    raise InputError(
                        f"Recording.{role} has {value.size} samples but sin has {length}"
                    )
                if value.flags.writeable:
                    value.setflags(write=False)
            elif role in ("sin", "cos"):
                raise TypeError(f"Recording.{role} is required, got None")
            object.__setattr__(obj, role, value)
        object.__setattr__(obj, "metadata", dict(metadata))
        object.__setattr__(obj, "source", source)
        object.__setattr__(obj, "skipped", int(skipped))
        return obj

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
        iterator = iter_csv(source, chosen, int(chunk_size), skip_invalid, delimiter)
    elif kind == "parquet":
        iterator = iter_parquet(source, chosen, int(chunk_size), skip_invalid)
    else:
        iterator = iter_npz(source, chosen, int(chunk_size), skip_invalid)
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
    return Recording._from_reader(
        values,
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
    # One chunk (a small file) is used as it is; more are joined.
    arrays = {role: chunks[0] if len(chunks) == 1 else np.concatenate(chunks)
              for role, chunks in parts.items()}
    meta["n_samples"] = int(arrays["sin"].size)
    meta["skipped"] = skipped
    # Every chunk is a Recording whose values its reader checked (finite float64, equal
    # lengths per chunk, so the joined columns have equal lengths too): not read again.
    return Recording._from_reader(arrays, metadata=meta, source=source, skipped=skipped)
