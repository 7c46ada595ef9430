"""Options shared by every command that reads a recording: ``--preset``, ``--columns`` and units.

Usage in a command module::

    from quaderr.cli._recording_opts import (
        ColumnsOption, PresetOption, ReferenceUnitOption, SkipInvalidOption, load_recording,
    )

    @app.command("calibrate")
    def calibrate(file: Path, preset: PresetOption = None, columns: ColumnsOption = None,
                  reference_unit: ReferenceUnitOption = None,
                  skip_invalid: SkipInvalidOption = False) -> None:
        recording = load_recording(file, preset=preset, columns=columns,
                                   reference_unit=reference_unit, skip_invalid=skip_invalid)

``--columns`` takes ``role=NAME_OR_INDEX`` pairs separated by commas, for example
``--columns sin=y0003,cos=y0004,reference=y0000``; a bare integer is a 0-based column index.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Annotated

import typer

from quaderr.cli._app import CliError
from quaderr.sensor import read_differential
from quaderr.sensor.frontend import DIFFERENTIAL_ROLES
from quaderr.sensor.recording import PRESETS, ROLES, Recording, iter_recording, read_recording

__all__ = [
    "ColumnsOption",
    "PresetOption",
    "ReferenceUnitOption",
    "SkipInvalidOption",
    "check_recording_options",
    "iter_recording_chunks",
    "load_recording",
    "parse_columns",
]

PresetOption = Annotated[
    str | None,
    typer.Option(
        "--preset",
        help="Known file layout: "
        + "; ".join(f"{name}: {p.description}" for name, p in PRESETS.items()),
    ),
]
ColumnsOption = Annotated[
    str | None,
    typer.Option(
        "--columns",
        help=(
            "Column of each role as role=NAME or role=INDEX (0-based), comma separated; roles: "
            + ", ".join(ROLES)
            + "; or, for differential pairs, sin_p, sin_n, cos_p, cos_n instead of sin and cos "
            "(the signals are the differences). Example: sin=y0003,cos=y0004,reference=y0000."
        ),
    ),
]
ReferenceUnitOption = Annotated[
    str | None,
    typer.Option(
        "--reference-unit",
        help="Unit of the reference and sensor angle columns: turns, deg or rad "
        "(default: the preset's, else turns).",
    ),
]
SkipInvalidOption = Annotated[
    bool,
    typer.Option(
        "--skip-invalid",
        help="Skip rows holding a non-number, NaN or inf (the count is reported) instead "
        "of stopping.",
    ),
]


def parse_columns(text: str | None) -> dict[str, str | int] | None:
    """Parse ``role=NAME,role=INDEX`` into ``{role: name or index}``; CliError when malformed."""
    if text is None or not text.strip():
        return None
    result: dict[str, str | int] = {}
    for item in text.split(","):
        if not item.strip():
            continue
        role, sep, key = item.partition("=")
        role, key = role.strip(), key.strip()
        if not sep or not role or not key:
            raise CliError(f"--columns expects role=NAME or role=INDEX pairs, got {item!r}")
        if role not in ROLES and role not in DIFFERENTIAL_ROLES:
            raise CliError(f"--columns: unknown role {role!r}; roles are "
                           f"{', '.join(ROLES + DIFFERENTIAL_ROLES)}")
        if role in result:
            raise CliError(f"--columns names the role {role!r} twice")
        result[role] = int(key) if key.isdigit() else key
    pairs = [role for role in DIFFERENTIAL_ROLES if role in result]
    if pairs:
        missing = [role for role in DIFFERENTIAL_ROLES if role not in result]
        if missing:
            raise CliError(f"--columns: differential pairs need all of "
                           f"{', '.join(DIFFERENTIAL_ROLES)}; missing {', '.join(missing)}")
        if "sin" in result or "cos" in result:
            raise CliError("--columns: give sin/cos or sin_p/sin_n/cos_p/cos_n, not both")
    return result


def check_recording_options(preset: str | None, reference_unit: str | None) -> None:
    """CliError for an unknown ``--preset`` or ``--reference-unit``."""
    _check(preset, reference_unit)


def _is_differential(columns: dict[str, str | int] | None) -> bool:
    return columns is not None and "sin_p" in columns


def _check(preset: str | None, reference_unit: str | None) -> None:
    if preset is not None and preset not in PRESETS:
        raise CliError(f"--preset must be one of {', '.join(sorted(PRESETS))}, got {preset!r}")
    if reference_unit is not None and reference_unit not in ("turns", "deg", "rad"):
        raise CliError(f"--reference-unit must be turns, deg or rad, got {reference_unit!r}")


def load_recording(
    path: Path,
    *,
    preset: str | None = None,
    columns: str | None = None,
    reference_unit: str | None = None,
    skip_invalid: bool = False,
) -> Recording:
    """Read a recording with the shared CLI options (errors become one-line CLI errors)."""
    _check(preset, reference_unit)
    chosen = parse_columns(columns)
    if _is_differential(chosen):
        assert chosen is not None
        recording, pairs = read_differential(
            path, columns=chosen, preset=preset, reference_unit=reference_unit,
            skip_invalid=skip_invalid,
        )
        return dataclasses.replace(
            recording, metadata={**recording.metadata, "common_mode": pairs.diagnosis(),
                                 "common_mode_means": (pairs.sin_common.mean,
                                                       pairs.cos_common.mean),
                                 "common_mode_pairs": {
                                     name: {"mean": cm.mean, "mean_stderr": cm.mean_stderr,
                                            "ripple": cm.ripple.tolist(),
                                            "ripple_stderr": cm.ripple_stderr.tolist(),
                                            "noise_rms": cm.noise_rms}
                                     for name, cm in (("sin", pairs.sin_common),
                                                      ("cos", pairs.cos_common))}},
        )
    return read_recording(
        path,
        preset=preset,
        columns=chosen,
        reference_unit=reference_unit,  # type: ignore[arg-type]
        skip_invalid=skip_invalid,
    )


def iter_recording_chunks(
    path: Path,
    *,
    preset: str | None = None,
    columns: str | None = None,
    reference_unit: str | None = None,
    skip_invalid: bool = False,
    chunk_size: int = 1_000_000,
) -> Iterator[Recording]:
    """Chunked reading with the shared CLI options (see :func:`~quaderr.sensor.iter_recording`)."""
    _check(preset, reference_unit)
    chosen = parse_columns(columns)
    if _is_differential(chosen):
        assert chosen is not None
        return _differential_chunks(path, chosen, preset, reference_unit, skip_invalid,
                                    chunk_size)
    return iter_recording(
        path,
        preset=preset,
        columns=chosen,
        reference_unit=reference_unit,  # type: ignore[arg-type]
        skip_invalid=skip_invalid,
        chunk_size=chunk_size,
    )


def _differential_chunks(
    path: Path,
    chosen: dict[str, str | int],
    preset: str | None,
    reference_unit: str | None,
    skip_invalid: bool,
    chunk_size: int,
) -> Iterator[Recording]:
    """Chunks of the differences: the p and n members read side by side."""
    others = {r: k for r, k in chosen.items() if r not in DIFFERENTIAL_ROLES}
    options = dict(preset=preset, reference_unit=reference_unit, skip_invalid=skip_invalid,
                   chunk_size=chunk_size)
    positive = iter_recording(path, columns={"sin": chosen["sin_p"], "cos": chosen["cos_p"],
                                             **others}, **options)  # type: ignore[arg-type]
    negative = iter_recording(path, columns={"sin": chosen["sin_n"], "cos": chosen["cos_n"]},
                              **options)  # type: ignore[arg-type]
    for p, n in zip(positive, negative, strict=True):
        if p.n_samples != n.n_samples:
            raise CliError(f"{path}: the p and n columns keep different rows after skipping "
                           "invalid ones; clean the file or drop --skip-invalid")
        yield dataclasses.replace(p, sin=p.sin - n.sin, cos=p.cos - n.cos)
