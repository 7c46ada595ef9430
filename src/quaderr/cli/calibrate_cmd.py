"""`quaderr calibrate` and `quaderr correct`: fit a correction to a recording and apply it."""

from __future__ import annotations

import io
import math
import warnings
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn
from rich.table import Table

from quaderr.cli._app import CliError, app
from quaderr.cli._common import UNIT_SYMBOLS, check_output_path, unit_factor
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    SkipInvalidOption,
    load_recording,
)
from quaderr.correct import Calibration, CorrectionAssessment, export_c
from quaderr.io import Recording, atomic_write_text

__all__ = ["calibrate", "correct"]

_MODELS = ("auto", "ellipse", "harmonic")
#: Rows per formatted block of the output CSV, and the size from which a progress bar shows
#: (formatting takes about 1 s per 10^6 values).
_CSV_BLOCK = 100_000
_PROGRESS_ROWS = 500_000

ForceOption = Annotated[bool, typer.Option("--force", help="Overwrite existing output files.")]
UnitOption = Annotated[
    str,
    typer.Option("--unit", help="Angle unit of the output: deg, arcmin, arcsec or rad."),
]


def _console() -> Console:
    return Console(highlight=False, soft_wrap=True)


def _existing(path: Path, what: str) -> Path:
    if not path.exists():
        raise CliError(f"{what} {str(path)!r} does not exist")
    if path.is_dir():
        raise CliError(f"{what} {str(path)!r} is a directory, not a file")
    return path


def _parse_harmonics(text: str) -> int | str:
    value = text.strip().lower()
    if value == "auto":
        return "auto"
    if not value.isdigit() or int(value) < 1:
        raise CliError(f"--harmonics must be 'auto' or an integer >= 1, got {text!r}")
    return int(value)


def _load(
    file: Path,
    preset: str | None,
    columns: str | None,
    reference_unit: str | None,
    skip_invalid: bool,
) -> Recording:
    _existing(file, "recording")
    return load_recording(
        file,
        preset=preset,
        columns=columns,
        reference_unit=reference_unit,
        skip_invalid=skip_invalid,
    )


def _fmt(value_rad: float, unit: str) -> str:
    return f"{value_rad * unit_factor(unit):.4g} {UNIT_SYMBOLS[unit]}"


def _assessment_rows(table: Table, check: CorrectionAssessment, unit: str) -> None:
    table.add_row(
        "rms error vs reference",
        f"{_fmt(check.rms_before, unit)} raw atan2 -> {_fmt(check.rms_after, unit)} corrected "
        f"({check.improvement:.2f}-fold lower; mean removed)",
    )
    table.add_row(
        "peak-to-peak vs reference",
        f"{_fmt(check.peak_to_peak_before, unit)} -> {_fmt(check.peak_to_peak_after, unit)}",
    )


def _csv_text(columns: list[np.ndarray], header: str) -> str:
    """CSV text of equal-length columns, formatted in blocks (Rich progress on large files)."""
    n = columns[0].size
    parts = [header + "\n"]
    with Progress(
        TextColumn("writing CSV"),
        BarColumn(),
        TaskProgressColumn(),
        console=Console(stderr=True),
        transient=True,
        disable=n < _PROGRESS_ROWS,
    ) as progress:
        task = progress.add_task("write", total=n)
        for start in range(0, n, _CSV_BLOCK):
            block = np.column_stack([column[start : start + _CSV_BLOCK] for column in columns])
            buffer = io.StringIO()
            np.savetxt(buffer, block, fmt="%.12g", delimiter=",")
            parts.append(buffer.getvalue())
            progress.advance(task, block.shape[0])
    return "".join(parts)


def _report_warnings(console: Console, caught: list[warnings.WarningMessage]) -> None:
    for item in caught:
        console.print(f"warning: {' '.join(str(item.message).split())}")


_CALIBRATE_HELP = (
    "Fit a correction to a recording and write it as a calibration file (JSON). By default the "
    "model is the one the recording supports best: with a reference angle the harmonic model "
    "with an automatic number of harmonics, without one the ellipse model. The choice is "
    "printed; --model overrides it."
)
_CORRECT_HELP = (
    "Apply a calibration: write the corrected angle of every sample as CSV, one row per input "
    "sample. Columns: corrected_angle (in --unit, wrapped to (-180, 180] deg or its "
    "equivalent) and, when the recording has one, reference_angle (as recorded, in --unit)."
)


@app.command("calibrate", help=_CALIBRATE_HELP)
def calibrate(
    file: Annotated[Path, typer.Argument(help="Recording to fit: CSV, Parquet or NPZ.")],
    output: Annotated[
        Path, typer.Option("--output", "-o", help="Calibration file (JSON) to write.")
    ],
    model: Annotated[
        str,
        typer.Option(
            "--model",
            help="auto (default: harmonic with an automatic K when the recording has a "
            "reference angle, else ellipse), ellipse or harmonic.",
        ),
    ] = "auto",
    harmonics: Annotated[
        str,
        typer.Option(
            "--harmonics", help="Highest harmonic order K of the harmonic model, or auto."
        ),
    ] = "auto",
    c_header: Annotated[
        Path | None,
        typer.Option("--c-header", help="Also write a C99 header with the correction."),
    ] = None,
    unit: Annotated[
        str,
        typer.Option("--unit", help="Angle unit of the printed figures: deg, arcmin, arcsec, rad."),
    ] = "deg",
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    skip_invalid: SkipInvalidOption = False,
    force: ForceOption = False,
) -> None:
    """Fit a correction to a recording and write it as a calibration file."""
    if model not in _MODELS:
        raise CliError(f"--model must be one of {', '.join(_MODELS)}, got {model!r}")
    order = _parse_harmonics(harmonics)
    unit_factor(unit)
    outputs = [output] if c_header is None else [output, c_header]
    if c_header is not None and output.resolve() == c_header.resolve():
        raise CliError("--output and --c-header must be different files")
    for target in outputs:
        check_output_path(target, inputs=(file,), force=force)
    recording = _load(file, preset, columns, reference_unit, skip_invalid)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        calibration = Calibration.fit(
            recording,
            model=model,  # type: ignore[arg-type]
            harmonics=order,  # type: ignore[arg-type]
        )
        check = (
            calibration.assess(recording.sin, recording.cos, recording.reference)
            if recording.reference is not None
            else None
        )
    header = export_c(calibration) if c_header is not None else None
    atomic_write_text(output, calibration.to_json())
    if c_header is not None and header is not None:
        atomic_write_text(c_header, header)

    info: dict[str, Any] = dict(calibration.info)
    console = _console()
    choice = f"model: {calibration.model}"
    if calibration.model == "harmonic":
        choice += f", K = {calibration.harmonics}"
    choice += f" ({info.get('model_reason', '')})"
    console.print(choice)
    table = Table(title=f"Calibration of {file.name}", show_header=False)
    table.add_column("quantity", style="bold")
    table.add_column("value")
    skipped = f" ({recording.skipped} invalid rows skipped)" if recording.skipped else ""
    table.add_row("samples", f"{recording.n_samples}{skipped}")
    criterion = info.get("criterion") or ""
    if calibration.model == "harmonic" and criterion:
        table.add_row("choice of K", str(criterion))
    if calibration.model == "harmonic":
        table.add_row(
            "lookup table",
            f"{calibration.table_size} cells, own error <= {_fmt(calibration.table_error, unit)}",
        )
    noise = info.get("noise_rms")
    if isinstance(noise, float) and math.isfinite(noise):
        table.add_row("signal noise (rms of fit residuals)", f"{noise:.3g} (signal units)")
    if recording.reference is not None:
        table.add_row(
            "output frame",
            f"direction {calibration.direction:+d}, zero offset "
            f"{_fmt(calibration.reference_offset, unit)} (reference angle's frame)",
        )
    else:
        table.add_row("output frame", "the fitted model's angle (no reference angle)")
    if check is not None:
        _assessment_rows(table, check, unit)
    console.print(table)
    console.print("wrote " + ", ".join(str(p) for p in outputs))
    _report_warnings(console, caught)


@app.command("correct", help=_CORRECT_HELP)
def correct(
    file: Annotated[Path, typer.Argument(help="Recording to correct: CSV, Parquet or NPZ.")],
    calibration_file: Annotated[
        Path,
        typer.Option("--calibration", help="Calibration file written by `quaderr calibrate`."),
    ],
    output: Annotated[Path, typer.Option("--output", "-o", help="CSV file to write.")],
    unit: UnitOption = "deg",
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    skip_invalid: SkipInvalidOption = False,
    force: ForceOption = False,
) -> None:
    """Apply a calibration: write the corrected angle of every sample as CSV."""
    factor = unit_factor(unit)
    _existing(calibration_file, "calibration")
    check_output_path(output, inputs=(file, calibration_file), force=force)
    try:
        calibration = Calibration.from_json(calibration_file.read_bytes())
    except ValueError as exc:
        raise CliError(f"calibration {str(calibration_file)!r}: {exc}") from None
    recording = _load(file, preset, columns, reference_unit, skip_invalid)
    angle = calibration.correct(recording.sin, recording.cos)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check = (
            calibration.assess(recording.sin, recording.cos, recording.reference)
            if recording.reference is not None
            else None
        )
    angle *= factor
    columns_out = [angle] if recording.reference is None else [angle, recording.reference * factor]
    header = "corrected_angle" if recording.reference is None else "corrected_angle,reference_angle"
    atomic_write_text(output, _csv_text(columns_out, header))

    console = _console()
    console.print(
        f"corrected {recording.n_samples} samples with the {calibration.model} calibration"
        + (f" (K = {calibration.harmonics})" if calibration.model == "harmonic" else "")
        + f"; wrote {output} (angles in {UNIT_SYMBOLS[unit]})"
        + (f"; {recording.skipped} invalid rows skipped" if recording.skipped else "")
    )
    if check is not None:
        table = Table(title="Against the reference angle", show_header=False)
        table.add_column("quantity", style="bold")
        table.add_column("value")
        _assessment_rows(table, check, unit)
        console.print(table)
        if check.rms_after > check.rms_before:
            console.print(
                "warning: the corrected angle is further from the reference than the raw "
                "atan2 angle; the calibration does not fit this recording (other sensor, "
                "setting, direction or --reference-unit?)"
            )
    _report_warnings(console, caught)
