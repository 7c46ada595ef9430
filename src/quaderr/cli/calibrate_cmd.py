"""`quaderr calibrate` and `quaderr correct`: fit a correction to a recording and apply it.

Both commands see the recording as a chunk source (:class:`_Source`): a file up to
``_STREAM_BYTES`` is read into memory once and is its own single chunk; a larger file is read
again in chunks of ``_CHUNK_SAMPLES`` samples on every pass, so that memory stays bounded
whatever its length (with the environment variable ``QUADERR_PREFETCH=1`` a reader thread
decodes the next chunk while the current one is used).
The fits and checks are the same functions either way (:meth:`Calibration.fit_chunks`,
:meth:`Calibration.assess_chunks`) and give the same results to rounding; the corrected CSV is
written incrementally either way.
"""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import IO, Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskProgressColumn, TextColumn
from rich.table import Table

from quaderr._atomic import atomic_open, atomic_write_text
from quaderr._errors import InputError
from quaderr.cli._app import CliError, app
from quaderr.cli._common import UNIT_SYMBOLS, check_output_path, unit_factor
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    SkipInvalidOption,
    iter_recording_chunks,
    load_recording,
)
from quaderr.sensor import Calibration, CorrectionAssessment, export_c, load_calibration
from quaderr.sensor.chunks import prefetched
from quaderr.sensor.recording import Recording

__all__ = ["calibrate", "correct"]

_MODELS = ("auto", "ellipse", "harmonic")
#: Rows per formatted block of the output CSV, and the size from which a progress bar shows
#: (formatting takes about 1 s per 10^6 values).
_CSV_BLOCK = 100_000
_PROGRESS_ROWS = 500_000
#: Files larger than this are streamed (read in chunks on every pass) instead of loaded.
_STREAM_BYTES = 64 * 2**20
#: Samples per chunk when streaming: three float64 columns of 10^6 samples are 24 MB.
_CHUNK_SAMPLES = 1_000_000

ForceOption = Annotated[bool, typer.Option("--force", help="Overwrite existing output files.")]
PeriodsOption = Annotated[int, typer.Option(
    "--periods-per-turn", help="Signal periods per turn of the reference: the calibration is "
    "per period (fitted against N times the reference; with --per-turn also per turn) and "
    "`correct` writes the mechanical angle, counting the periods from the first sample.")]
PerTurnOption = Annotated[bool, typer.Option(
    "--per-turn", help="With --periods-per-turn N: add the per-turn mechanical correction "
    "(eccentricity and period-to-period spread, a Fourier series of the mechanical angle).")]
WindowOption = Annotated[int | None, typer.Option(
    "--window", help="Fit the model in windows of W signal periods; when the parameters drift "
    "beyond their standard errors, write the time-varying (windowed) calibration, "
    "interpolated linearly between the window centres (the recording is read into memory).")]
KeepWindowsOption = Annotated[bool, typer.Option(
    "--keep-windows", help="With --window: write the windowed calibration even when no "
    "parameter drifts.")]
StartPeriodOption = Annotated[int | None, typer.Option(
    "--start-period", help="Periodic calibrations: the period of the turn (0..N-1) the first "
    "sample lies in; default: read from the reference column.")]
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


class _Source:
    """The recording as a chunk source for ``Calibration.fit_chunks``/``assess_chunks``.

    Calling it starts a pass: the in-memory recording as one chunk (small files), or a fresh
    chunked read of the file (files above ``_STREAM_BYTES``).  After a complete pass it knows
    the number of samples, of skipped rows and whether there is a reference angle; while
    streaming, each pass shows a transient Rich progress bar when ``progress`` is set.
    """

    def __init__(
        self,
        file: Path,
        preset: str | None,
        columns: str | None,
        reference_unit: str | None,
        skip_invalid: bool,
        periods: int = 1,
    ) -> None:
        _existing(file, "recording")
        if periods < 1:
            raise CliError(f"--periods-per-turn must be an integer >= 1, got {periods}")
        self.periods = periods  # the reference is scaled to the electrical angle
        self.stream = file.stat().st_size > _STREAM_BYTES
        self._options = dict(
            preset=preset, columns=columns, reference_unit=reference_unit,
            skip_invalid=skip_invalid,
        )
        self._file = file
        self.recording = None if self.stream else self._electrical(
            _load(file, preset, columns, reference_unit, skip_invalid))
        self.n_samples = 0 if self.recording is None else self.recording.n_samples
        self.skipped = 0 if self.recording is None else self.recording.skipped
        self.has_reference = self.recording is not None and self.recording.has_reference
        self.progress: Progress | None = None
        self._passes = 0

    def _electrical(self, chunk: Recording) -> Recording:
        """``N`` times the reference with ``--periods-per-turn N`` (the per-period model)."""
        if self.periods == 1 or chunk.reference is None:
            return chunk
        return dataclasses.replace(chunk, reference=self.periods * chunk.reference)

    def __call__(self) -> Iterator[Recording]:
        if self.recording is not None:
            yield self.recording
            return
        self._passes += 1
        task = None
        if self.progress is not None:
            task = self.progress.add_task(
                f"pass {self._passes}", total=self.n_samples or None
            )
        n = skipped = 0
        try:
            chunks = iter_recording_chunks(
                self._file, chunk_size=_CHUNK_SAMPLES, **self._options  # type: ignore[arg-type]
            )
            # QUADERR_PREFETCH=1: the next chunk is read in a thread while this one is fitted
            # or checked; off by default until a benchmark on two idle cores shows its gain
            # (on the shared machine it measured none in wall and up to +60 ns/sample in CPU)
            if os.environ.get("QUADERR_PREFETCH", "0") == "1":
                chunks = prefetched(chunks)
            for chunk in chunks:
                if n == 0:
                    self.has_reference = chunk.has_reference
                n += chunk.n_samples
                skipped += chunk.skipped
                if task is not None and self.progress is not None:
                    self.progress.advance(task, chunk.n_samples)
                yield self._electrical(chunk)
            self.n_samples, self.skipped = n, skipped
        finally:
            if task is not None and self.progress is not None:
                self.progress.remove_task(task)


def _progress(label: str, disable: bool) -> Progress:
    return Progress(
        TextColumn(label + " {task.description}"),
        BarColumn(),
        TaskProgressColumn(),
        TextColumn("{task.completed:,.0f} samples"),
        console=Console(stderr=True),
        transient=True,
        disable=disable,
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


def _write_csv_rows(handle: IO[str], columns: list[np.ndarray]) -> None:
    """Append rows of equal-length columns as ``%.12g`` CSV text, block by block.

    The text is that of ``numpy.savetxt(fmt="%.12g", delimiter=",")``, built with one
    ``%``-format per block (three times faster than ``savetxt``).
    """
    row = ",".join(["%.12g"] * len(columns)) + "\n"
    n = columns[0].size
    for start in range(0, n, _CSV_BLOCK):
        block = np.column_stack([column[start : start + _CSV_BLOCK] for column in columns])
        handle.write((row * block.shape[0]) % tuple(block.ravel().tolist()))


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
    "equivalent) and, when the recording has one, reference_angle (as recorded, in --unit). "
    "With --skip-invalid the skipped input rows have no output row; their number is printed."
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
    periods_per_turn: PeriodsOption = 1,
    per_turn: PerTurnOption = False,
    window: WindowOption = None,
    keep_windows: KeepWindowsOption = False,
) -> None:
    """Fit a correction to a recording and write it as a calibration file."""
    from quaderr.cli import calibrate_kinds

    if model not in _MODELS:
        raise CliError(f"--model must be one of {', '.join(_MODELS)}, got {model!r}")
    order = _parse_harmonics(harmonics)
    unit_factor(unit)
    _check_kind_options(periods_per_turn, per_turn, window, keep_windows, c_header)
    outputs = [output] if c_header is None else [output, c_header]
    if c_header is not None and output.resolve() == c_header.resolve():
        raise CliError("--output and --c-header must be different files")
    for target in outputs:
        check_output_path(target, inputs=(file,), force=force)
    if periods_per_turn > 1:
        calibrate_kinds.calibrate_periodic(
            _Source(file, preset, columns, reference_unit, skip_invalid), file=file,
            output=output, model=model, harmonics=order, periods_per_turn=periods_per_turn,
            per_turn=per_turn, unit=unit)
        return
    source = _Source(file, preset, columns, reference_unit, skip_invalid, periods_per_turn)
    drift_line = ""
    if window is not None:
        fits = calibrate_kinds.calibrate_windowed(source, file=file, model=model,
                                                  harmonics=order, window=window)
        if fits.offered or keep_windows:
            calibrate_kinds.write_windowed(fits, source, file=file, output=output, unit=unit)
            return
        drift_line = (f"drift: {fits.sentence()}; wrote the static calibration of the whole "
                      "recording (--keep-windows writes the windowed one)")
    with (
        _progress("reading", disable=not source.stream) as progress,
        warnings.catch_warnings(record=True) as caught,
    ):
        source.progress = progress
        warnings.simplefilter("always")
        calibration = Calibration.fit_chunks(
            source,
            model=model,  # type: ignore[arg-type]
            harmonics=order,  # type: ignore[arg-type]
            source=str(file),
        )
        check = calibration.assess_chunks(source) if source.has_reference else None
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
    skipped = f" ({source.skipped} invalid rows skipped)" if source.skipped else ""
    table.add_row("samples", f"{source.n_samples}{skipped}")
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
    if source.has_reference:
        table.add_row(
            "output frame",
            f"direction {calibration.direction:+d}, zero offset "
            f"{_fmt(calibration.reference_offset, unit)} (reference angle's frame)",
        )
    else:
        table.add_row("output frame", "the fitted model's angle (no reference angle)")
    if check is not None:
        _assessment_rows(table, check, unit)
    bias_line = _front_end_bias(source, calibration, table, unit)
    console.print(table)
    if bias_line:
        console.print(bias_line)
    if drift_line:
        console.print(drift_line)
    console.print("wrote " + ", ".join(str(p) for p in outputs))
    _report_warnings(console, caught)


def _check_kind_options(periods_per_turn: int, per_turn: bool, window: int | None,
                        keep_windows: bool, c_header: Path | None) -> None:
    """Options of the periodic and windowed kinds: valid, and not combined."""
    if periods_per_turn < 1:
        raise CliError(f"--periods-per-turn must be an integer >= 1, got {periods_per_turn}")
    if per_turn and periods_per_turn == 1:
        raise CliError("--per-turn needs --periods-per-turn N with N > 1")
    if window is not None and window < 1:
        raise CliError(f"--window must be an integer >= 1 (periods), got {window}")
    if keep_windows and window is None:
        raise CliError("--keep-windows needs --window W")
    if window is not None and periods_per_turn > 1:
        raise CliError("--window and --periods-per-turn cannot be combined")
    if c_header is not None and (window is not None or periods_per_turn > 1):
        kind = "windowed" if window is not None else "periodic"
        raise CliError(f"--c-header exports the static calibration only; the {kind} kind "
                       "(state from sample to sample) has no C export")


def _front_end_bias(source: _Source, calibration: Calibration, table: Table, unit: str,
                    periods_per_turn: int = 1) -> str:
    """Say whether the centre is a front-end bias.

    If so, with a reference, add the raw-atan2 error of the centred signals to the table: the
    figure the bias would otherwise hide. With N periods per turn the calibration's frame is
    the electrical angle, N times the reference. A streamed recording is not held in memory:
    the decision is then that of the calibration's own fit to the raw signals.
    """
    from quaderr.model import wrap
    from quaderr.sensor import bias_of_fit, detect_bias

    recording = source.recording
    if recording is None:
        streamed = bias_of_fit(calibration.distortion)
        if not streamed.is_bias:
            return ""
        return (f"front end: {streamed.reason}; the calibration includes it, so "
                "`quaderr correct` works on the raw signals")

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reference = (None if recording.reference is None
                     else periods_per_turn * recording.reference)
        bias = detect_bias(recording.sin, recording.cos, reference=reference)
    if not bias.is_bias:
        return ""
    if recording.reference is not None:
        phi = np.arctan2(recording.sin - bias.sin_centre, recording.cos - bias.cos_centre)
        theta = (calibration.direction * periods_per_turn * recording.reference
                 + calibration.reference_offset)
        error = np.asarray(wrap(phi - theta))
        error = np.asarray(wrap(error - np.angle(np.mean(np.exp(1j * error)))))
        table.add_row("centred signals, raw atan2",
                      f"{_fmt(float(np.sqrt(np.mean(error**2))), unit)} rms, "
                      f"{_fmt(float(np.ptp(error)), unit)} p-p vs reference (bias removed)")
    return (f"front end: {bias.reason}; the calibration includes it, so `quaderr correct` "
            "works on the raw signals")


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
    periods_per_turn: PeriodsOption = 1,
    start_period: StartPeriodOption = None,
) -> None:
    """Apply a calibration: write the corrected angle of every sample as CSV."""
    from quaderr.cli import calibrate_kinds

    factor = unit_factor(unit)
    _existing(calibration_file, "calibration")
    check_output_path(output, inputs=(file, calibration_file), force=force)
    try:
        loaded = load_calibration(calibration_file.read_bytes())
    except InputError as exc:
        raise CliError(f"calibration {str(calibration_file)!r}: {exc}") from None
    if not isinstance(loaded, Calibration):
        calibrate_kinds.periods_check(loaded, periods_per_turn)
        calibrate_kinds.correct_kind(
            loaded, _Source(file, preset, columns, reference_unit, skip_invalid),
            output=output, unit=unit, start_period=start_period)
        return
    if start_period is not None:
        raise CliError("--start-period applies to a periodic calibration (calibrate "
                       "--periods-per-turn N); this one is static")
    calibration = loaded
    source = _Source(file, preset, columns, reference_unit, skip_invalid, periods_per_turn)
    if source.stream:  # look at the first chunk: is there a reference angle?
        for _ in source():
            break
    has_reference = source.has_reference
    header = "corrected_angle,reference_angle" if has_reference else "corrected_angle"
    check: CorrectionAssessment | None = None
    with ExitStack() as stack:
        caught = stack.enter_context(warnings.catch_warnings(record=True))
        warnings.simplefilter("always")
        progress = stack.enter_context(_progress(
            "writing CSV", disable=not source.stream and source.n_samples < _PROGRESS_ROWS
        ))
        task = progress.add_task("", total=None if source.stream else source.n_samples)
        handle = stack.enter_context(atomic_open(output, "w"))
        handle.write(header + "\n")

        def write(chunk: Recording, angle: np.ndarray) -> None:
            columns_out = [angle * factor]
            if has_reference:
                if chunk.reference is None:
                    raise CliError(f"recording {str(file)!r}: a chunk lacks the reference")
                columns_out = [angle * factor, chunk.reference * factor]
                if periods_per_turn > 1:  # the reference counts the periods: mechanical angle
                    period = np.round((chunk.reference - angle) / (2 * np.pi))
                    columns_out = [(angle + 2 * np.pi * period) / periods_per_turn * factor,
                                   chunk.reference / periods_per_turn * factor]
            _write_csv_rows(handle, columns_out)
            progress.advance(task, angle.size)

        if has_reference:
            check = calibration.assess_chunks(source, on_chunk=write)
        else:
            for chunk in source():
                write(chunk, calibration.correct(chunk.sin, chunk.cos))

    console = _console()
    console.print(
        f"corrected {source.n_samples} samples with the {calibration.model} calibration"
        + (f" (K = {calibration.harmonics})" if calibration.model == "harmonic" else "")
        + f"; wrote {output} (angles in {UNIT_SYMBOLS[unit]})"
        + (("; per period of {0}: mechanical angle, periods counted by the reference"
            if has_reference else "; per period of {0}: the electrical angle (no reference "
            "to count the periods)").format(periods_per_turn) if periods_per_turn > 1 else "")
        + (f"; {source.skipped} invalid rows skipped" if source.skipped else "")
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
