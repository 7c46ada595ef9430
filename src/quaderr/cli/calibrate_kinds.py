"""The calibration kinds beyond the static one, for `quaderr calibrate` and `quaderr correct`.

``calibrate --periods-per-turn N [--per-turn]`` writes the periodic kind (per period, or per
turn with the mechanical correction); ``calibrate --window W`` writes the windowed kind when
the parameters drift beyond their standard errors.  ``correct`` applies either, streaming.
Parsing and printing only: the work is in :mod:`quaderr.sensor`.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from rich.table import Table

from quaderr._atomic import atomic_open, atomic_write_text
from quaderr._errors import InputError
from quaderr.cli._app import CliError
from quaderr.cli._common import UNIT_SYMBOLS, unit_factor
from quaderr.sensor import (
    CorrectionAssessment,
    PeriodicCalibration,
    WindowedCalibration,
    WindowFits,
    fit_windows,
)
from quaderr.sensor.recording import Recording

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.cli.calibrate_cmd import _Source

__all__ = [
    "assess_windowed",
    "calibrate_periodic",
    "calibrate_windowed",
    "correct_kind",
    "periods_check",
    "write_windowed",
]


def _helpers() -> Any:
    from quaderr.cli import calibrate_cmd

    return calibrate_cmd


# ====================================================================== calibrate
def calibrate_periodic(
    source: _Source, *, file: Path, output: Path, model: str, harmonics: int | str,
    periods_per_turn: int, per_turn: bool, unit: str,
) -> None:
    """Fit and write the periodic kind, print its figures."""
    h = _helpers()
    if model == "ellipse":
        raise CliError("--periods-per-turn fits the harmonic model against N times the "
                       "reference; --model ellipse cannot be combined with it")
    if source.stream:
        for _ in source():
            break
    if not source.has_reference:
        raise CliError(f"--periods-per-turn needs a reference angle column (the mechanical "
                       f"angle); recording {str(file)!r} has none")
    mode = "turn" if per_turn else "period"
    with (
        h._progress("reading", disable=not source.stream) as progress,
        warnings.catch_warnings(record=True) as caught,
    ):
        source.progress = progress
        warnings.simplefilter("always")
        calibration = PeriodicCalibration.fit_chunks(
            source, periods_per_turn=periods_per_turn, mode=mode,  # type: ignore[arg-type]
            harmonics=harmonics, source=str(file),  # type: ignore[arg-type]
        )
        check = calibration.assess_chunks(source)
    atomic_write_text(output, calibration.to_json())
    mech = dict(calibration.info.get("mechanical", {}))
    console = h._console()
    console.print(f"kind: periodic, {periods_per_turn} periods per turn, calibrated per "
                  f"{mode}; electrical model harmonic, K = {calibration.electrical.harmonics}")
    table = Table(title=f"Calibration of {file.name}", show_header=False)
    table.add_column("quantity", style="bold")
    table.add_column("value")
    table.add_row("samples", str(source.n_samples))
    table.add_row("eccentricity (order 1)",
                  f"{h._fmt(mech['eccentricity'], unit)} +- "
                  f"{h._fmt(mech['eccentricity_stderr'], unit)} (mechanical)")
    table.add_row("after the per-period part",
                  f"{h._fmt(mech['rms_after_period'], unit)} rms vs reference (mechanical)")
    if mode == "turn":
        table.add_row("after the per-turn part",
                      f"{h._fmt(mech['rms_after_turn'], unit)} rms vs reference; mechanical "
                      f"series of orders 1..{mech['orders']}")
    h._assessment_rows(table, check, unit)
    bias_line = h._front_end_bias(source, calibration.electrical, table, unit,
                                  periods_per_turn=periods_per_turn)
    console.print(table)
    if bias_line:
        console.print(bias_line)
    console.print(f"wrote {output}; `quaderr correct` counts the periods from the first "
                  "sample on (its period from the reference column, or --start-period K)")
    h._report_warnings(console, caught)


def calibrate_windowed(
    source: _Source, *, file: Path, model: str, harmonics: int | str, window: int,
) -> WindowFits:
    """The window fits of the whole recording (read into memory)."""
    h = _helpers()
    recording = source.recording
    if recording is None:
        recording = h._load(file, **source._options)
    assert recording is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            return fit_windows(
                recording.sin, recording.cos, periods_per_window=window,
                time=recording.time, reference=recording.reference,
                model=model, harmonics=harmonics,  # type: ignore[arg-type]
            )
        except InputError as exc:
            raise CliError(f"--window {window}: {exc}") from None


def write_windowed(
    fits: WindowFits, source: _Source, *, file: Path, output: Path, unit: str,
) -> None:
    """Write the windowed kind and print its figures."""
    h = _helpers()
    calibration = fits.calibration
    atomic_write_text(output, calibration.to_json())
    console = h._console()
    axis = "time (s)" if calibration.axis == "time" else "sample index"
    console.print(f"kind: windowed, {calibration.n_windows} windows of "
                  f"{fits.periods_per_window} periods, model {calibration.model}"
                  + (f", K = {calibration.harmonics}" if calibration.model == "harmonic" else "")
                  + f"; centres in {axis}, the model interpolated linearly between them and "
                  "continued to the recording's ends")
    console.print(f"drift: {fits.sentence()}")
    table = Table(title=f"Windows of {file.name}", show_header=False)
    table.add_column("parameter", style="bold")
    table.add_column("first -> last window (p-value of no drift)")
    for name, values in fits.values.items():
        # phases are radians in the API: shown in --unit like every other angle
        scale, symbol = ((unit_factor(unit), f" {UNIT_SYMBOLS[unit]}") if "phase" in name
                         else (1.0, ""))
        table.add_row(name, f"{values[0] * scale:.6g}{symbol} -> {values[-1] * scale:.6g}"
                      f"{symbol} (+- {fits.stderr[name][-1] * scale:.2g}{symbol}; "
                      f"p = {fits.p_value[name]:.2g})")
    recording = source.recording
    if recording is not None and recording.reference is not None:
        check = assess_windowed(calibration, lambda: [recording])
        h._assessment_rows(table, check, unit)
    console.print(table)
    console.print(f"wrote {output}")


# ====================================================================== correct
def assess_windowed(
    calibration: WindowedCalibration, make_chunks: Any, on_chunk: Any = None,
) -> CorrectionAssessment:
    """Before/after figures of the windowed kind (before: raw atan2, mean window frame)."""
    from quaderr.sensor.assessment import assess_chunks

    stream = calibration.stream()
    times: dict[str, Any] = {}

    def chunks() -> Iterator[Recording]:
        stream.reset()
        for chunk in make_chunks():
            times["time"] = chunk.time
            yield chunk

    offset = float(np.mean(calibration.reference_offsets))
    return assess_chunks(lambda s, c: stream(s, c, times["time"]), calibration.direction,
                         offset, chunks, on_chunk=on_chunk)


def _writer(handle: Any, progress: Any, task: Any, factor: float, has_reference: bool) -> Any:
    h = _helpers()

    def write(chunk: Recording, angle: np.ndarray) -> None:
        columns = [angle * factor]
        if has_reference:
            if chunk.reference is None:
                raise CliError("a chunk of the recording lacks the reference")
            columns.append(chunk.reference * factor)
        h._write_csv_rows(handle, columns)
        progress.advance(task, angle.size)

    return write


def correct_kind(
    calibration: PeriodicCalibration | WindowedCalibration, source: _Source, *,
    output: Path, unit: str, start_period: int | None,
) -> None:
    """`quaderr correct` with a periodic or windowed calibration."""
    h = _helpers()
    factor = unit_factor(unit)
    first = source.recording
    if source.stream:  # look at the first chunk: reference? time column?
        first = next(iter(source()), None)
    has_reference = source.has_reference
    note = ""
    if isinstance(calibration, PeriodicCalibration):
        n = calibration.periods_per_turn
        if start_period is not None and not 0 <= start_period < n:
            raise CliError(f"--start-period must be an integer in 0..{n - 1} (the period of the "
                           f"turn the first sample lies in), got {start_period}")
        electrical_only = start_period is None and not has_reference
        if electrical_only and calibration.mode == "turn":
            raise CliError(
                "the per-turn calibration needs the period index of the first sample: give "
                f"--start-period K (0..{n - 1}) or a recording with a reference angle column")
        note = ("; per period of N = {0}: the electrical angle (no reference and no "
                "--start-period to count the periods)" if electrical_only else
                "; mechanical angle, N = {0} periods counted from the first sample").format(n)
    else:
        electrical_only = False
        if calibration.axis == "time" and first is not None and first.time is None:
            raise CliError("the calibration's window centres are times (s): the recording "
                           "needs a time column (--columns ...,time=NAME)")
    header = "corrected_angle,reference_angle" if has_reference else "corrected_angle"
    check: CorrectionAssessment | None = None
    slips = 0
    with ExitStack() as stack:
        caught = stack.enter_context(warnings.catch_warnings(record=True))
        warnings.simplefilter("always")
        progress = stack.enter_context(h._progress(
            "writing CSV", disable=not source.stream and source.n_samples < h._PROGRESS_ROWS))
        task = progress.add_task("", total=None if source.stream else source.n_samples)
        handle = stack.enter_context(atomic_open(output, "w"))
        handle.write(header + "\n")
        write = _writer(handle, progress, task, factor, has_reference)
        try:
            if isinstance(calibration, PeriodicCalibration):
                check, slips = _run_periodic(calibration, source, write, start_period,
                                             has_reference, electrical_only)
            else:
                check = _run_windowed(calibration, source, write, has_reference)
        except InputError as exc:
            raise CliError(str(exc)) from None
    console = h._console()
    kind = (f"periodic ({calibration.mode})" if isinstance(calibration, PeriodicCalibration)
            else f"windowed ({calibration.n_windows} windows)")
    console.print(f"corrected {source.n_samples} samples with the {kind} calibration; wrote "
                  f"{output} (angles in {UNIT_SYMBOLS[unit]}){note}"
                  + (f"; {source.skipped} invalid rows skipped" if source.skipped else ""))
    if check is not None:
        table = Table(title="Against the reference angle", show_header=False)
        table.add_column("quantity", style="bold")
        table.add_column("value")
        h._assessment_rows(table, check, unit)
        console.print(table)
    if slips:
        console.print(f"warning: at {slips} samples the counted period disagrees with the "
                      "reference by more than half a period (samples too far apart to unwrap, "
                      "or a wrong --start-period)")
    h._report_warnings(console, caught)


def _run_periodic(
    calibration: PeriodicCalibration, source: _Source, write: Any, start_period: int | None,
    has_reference: bool, electrical_only: bool,
) -> tuple[CorrectionAssessment | None, int]:
    """Correct every chunk in order; with a reference, also the before/after figures."""
    stream = calibration.stream(start_period=start_period)
    if has_reference:
        check = calibration.assess_chunks(source, start_period=start_period, on_chunk=write,
                                          stream=stream)
        return check, stream.slips
    for chunk in source():
        write(chunk, calibration.correct_electrical(chunk.sin, chunk.cos) if electrical_only
              else stream(chunk.sin, chunk.cos))
    return None, 0


def _run_windowed(
    calibration: WindowedCalibration, source: _Source, write: Any, has_reference: bool,
) -> CorrectionAssessment | None:
    """Correct every chunk in order (the sample count or time carried along)."""
    if has_reference:
        return assess_windowed(calibration, source, on_chunk=write)
    windows = calibration.stream()
    for chunk in source():
        write(chunk, windows(chunk.sin, chunk.cos, chunk.time))
    return None


def periods_check(calibration: Any, periods_per_turn: int) -> None:
    """`correct --periods-per-turn` must agree with a periodic file's N."""
    if isinstance(calibration, PeriodicCalibration) and periods_per_turn not in (
            1, calibration.periods_per_turn):
        raise CliError(f"--periods-per-turn {periods_per_turn} disagrees with the calibration "
                       f"({calibration.periods_per_turn} periods per turn)")
    if isinstance(calibration, WindowedCalibration) and periods_per_turn != 1:
        raise CliError("--periods-per-turn does not apply to a windowed calibration")

