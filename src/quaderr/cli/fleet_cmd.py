"""`quaderr fleet` (a lot of recordings on Dask) and `quaderr simulate` (a synthetic lot)."""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from quaderr._atomic import atomic_write_text
from quaderr.cli._app import CliError, app
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    SkipInvalidOption,
    check_recording_options,
    parse_columns,
)

__all__ = ["fleet", "simulate"]

_MODELS = ("auto", "ellipse", "harmonic")


def _harmonics(text: str) -> int | str:
    value = text.strip().lower()
    if value == "auto":
        return "auto"
    if not value.isdigit() or int(value) < 1:
        raise CliError(f"--harmonics must be 'auto' or an integer >= 1, got {text!r}")
    return int(value)


def _progress_bar(console: Console) -> Progress:
    return Progress(
        TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
        TextColumn("[green]{task.fields[ok]} ok[/] [red]{task.fields[failed]} failed[/] "
                   "{task.fields[remaining]} remaining"),
        TimeElapsedColumn(), console=console, transient=False,
    )


@contextmanager
def _second_interrupt_exits() -> Iterator[None]:
    """Ctrl-C stops the run (KeyboardInterrupt); a second Ctrl-C exits at once (exit 1).

    The finished batches are on disk (written atomically) either way.  The engine stops its
    own cluster at once on the first press; the second one is for anything slower than
    that: it kills this process's worker processes (which ignore SIGINT) and exits.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pressed: list[int] = []

    def handler(signum: int, frame: object) -> None:
        if pressed:
            for child in multiprocessing.active_children():  # Dask's workers
                child.kill()
            os._exit(1)
        pressed.append(signum)
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


@contextmanager
def _quiet_dask() -> Iterator[None]:
    """Keep Dask's log lines (workers leaving, shutdown notes) off the progress bar.

    The command reports what matters itself (FleetError, an interrupt).
    """
    try:  # distributed configures its loggers when imported: import it first
        import distributed  # noqa: F401
    except ImportError:  # pragma: no cover - the fleet extra is not installed
        pass
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [item.level for item in loggers]
    for item in loggers:
        item.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for item, level in zip(loggers, levels, strict=True):
            item.setLevel(level)


@app.command("fleet")
def fleet(
    inputs: Annotated[list[str], typer.Argument(
        help="Recordings: files, folders or glob patterns (quote them); their order is the "
             "production order.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")],
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    skip_invalid: SkipInvalidOption = False,
    limits: Annotated[Path | None, typer.Option(
        "--limits", help="TOML file whose limits table holds figure = { min = .., max = .. }.")]
    = None,
    model: Annotated[str, typer.Option(
        "--model", help="Calibration model: auto, ellipse or harmonic.")] = "auto",
    harmonics: Annotated[str, typer.Option(
        "--harmonics", help="Signal harmonics K of the harmonic model, or 'auto'.")] = "auto",
    scheduler: Annotated[str | None, typer.Option(
        "--scheduler", help="Address of a running Dask scheduler, e.g. tcp://host:8786.")]
    = None,
    workers: Annotated[int | None, typer.Option(
        "--workers", help="Worker processes of a local Dask cluster (default: one per core); "
                          "1 runs a plain serial loop without Dask.")] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue the table in --out: skip units whose sha256 it holds; "
                         "its failed units are tried again.")]
    = False,
    batch_size: Annotated[int | None, typer.Option(
        "--batch-size", help="Units per Dask task (default: about 8 tasks per worker).")]
    = None,
    worst: Annotated[int, typer.Option(
        "--worst", help="Worst units listed and drawn in the report.")] = 10,
    no_centre: Annotated[bool, typer.Option(
        "--no-centre", help="Keep a front-end bias (signals around mid-supply) in each unit's "
        "figures instead of judging its centred signals.")] = False,
) -> None:
    """Fit, calibrate and judge every unit of a lot: units.parquet, summary.json, report.html."""
    from quaderr.fleet import FleetError, FleetProgress, load_limits, run, summarize, summary_json
    from quaderr.fleet.report import write_report
    from quaderr.fleet.unit import UnitOptions

    if model not in _MODELS:
        raise CliError(f"--model must be one of {', '.join(_MODELS)}, got {model!r}")
    k = _harmonics(harmonics)
    if workers is not None and workers < 1:
        raise CliError(f"--workers must be >= 1, got {workers}")
    if workers is not None and scheduler is not None:
        raise CliError("give --scheduler or --workers, not both")
    if worst < 0:
        raise CliError(f"--worst must be >= 0, got {worst}")
    if batch_size is not None and batch_size < 1:
        raise CliError(f"--batch-size must be >= 1, got {batch_size}")
    check_recording_options(preset, reference_unit)
    parsed_limits = load_limits(limits) if limits is not None else None
    parsed_columns = parse_columns(columns)
    options: dict[str, Any] = dict(preset=preset, columns=parsed_columns,
                                   reference_unit=reference_unit, skip_invalid=skip_invalid,
                                   model=model, harmonics=k, centre=not no_centre)
    UnitOptions(**options)  # validate before any cluster starts
    console = Console(stderr=True, highlight=False)
    seen: list[FleetProgress] = []
    with _second_interrupt_exits(), _quiet_dask():
        try:
            with _progress_bar(console) as bar:
                task = bar.add_task("units", total=None, ok=0, failed=0, remaining="?")

                def show(state: FleetProgress) -> None:
                    seen[:] = [state]
                    bar.update(task, total=state.total, completed=state.ok + state.failed,
                               ok=state.ok, failed=state.failed, remaining=state.remaining)

                table = run(inputs, out=out, scheduler=scheduler, workers=workers,
                            limits=parsed_limits, resume=resume, batch_size=batch_size,
                            progress=show, **options)
        except FleetError as exc:
            console.print(f"quaderr: error: {exc}", markup=False, soft_wrap=True)
            raise typer.Exit(1) from None
        except KeyboardInterrupt:
            done = seen[0].ok + seen[0].failed if seen else 0
            console.print(f"quaderr: interrupted: {done} units are saved in {out}; rerun "
                          "with --resume to continue", markup=False, soft_wrap=True)
            raise typer.Exit(1) from None
        summary = summarize(table, parsed_limits)
        atomic_write_text(out / "summary.json", summary_json(summary))
        try:
            with console.status("drawing the report ..."), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                write_report(out, table, summary, limits=parsed_limits,
                             options=UnitOptions(**options), worst=worst)
        except KeyboardInterrupt:
            console.print(f"quaderr: interrupted while drawing the report; {out}/units.parquet "
                          "and summary.json are complete", markup=False, soft_wrap=True)
            raise typer.Exit(1) from None
    _print_summary(Console(highlight=False), summary, out)


def _print_summary(console: Console, summary: dict[str, Any], out: Path) -> None:
    counts = summary["counts"]
    table = Table(title="quaderr fleet", show_header=False)
    table.add_column("", style="bold")
    table.add_column("")
    table.add_row("units", f"{counts['units']} ({counts['ok']} ok, {counts['failed']} failed)")
    if summary.get("yield") is not None:
        lo, hi = summary["yield_ci95"]
        table.add_row("yield", f"{100 * summary['yield']:.2f} % ({counts['pass']} of "
                               f"{counts['ok']}; 95 % interval {100 * lo:.2f} - {100 * hi:.2f} %)")
        table.add_row("most failing limit", str(summary.get("most_failing") or "none fails"))
    for name in ("error_before_peak_deg", "error_after_peak_deg"):
        q = summary["quantiles"].get(name)
        if q is not None:
            table.add_row(name, f"median {q['0.5']:.4g}, 99 % {q['0.99']:.4g}, max {q['max']:.4g}")
    for reason, count in list(summary.get("failures", {}).items())[:5]:
        table.add_row("[red]failed[/red]", f"{count} x {reason}")
    console.print(table)
    bias = summary.get("front_end_bias")
    if bias is not None and bias.get("units"):  # one line, never wrapped
        console.print(f"front end: {bias['line']}", soft_wrap=True, markup=False)
    console.print(f"wrote {out}/units.parquet, summary.json, report.html, calibrations/, figures/")


@app.command("simulate")
def simulate(
    budget: Annotated[Path, typer.Option(
        "--budget", help="Tolerance spec (TOML, the format of `quaderr budget`).")],
    units: Annotated[int, typer.Option("--units", help="Number of units.")],
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder for the recordings.")],
    samples: Annotated[int, typer.Option("--samples", help="Samples per unit.")] = 1000,
    noise: Annotated[float, typer.Option(
        "--noise", help="Rms of the Gaussian noise on each channel (signal units).")] = 1e-4,
    seed: Annotated[int | None, typer.Option("--seed", help="Random seed.")] = None,
) -> None:
    """Write a synthetic lot: one recording per unit, distortions drawn from a tolerance spec."""
    if units < 1:
        raise CliError(f"--units must be >= 1, got {units}")
    if samples < 16:
        raise CliError(f"--samples must be >= 16, got {samples}")
    if not noise >= 0:
        raise CliError(f"--noise must be >= 0, got {noise}")
    try:
        from quaderr.budget import load_spec
    except ImportError as exc:  # pragma: no cover - the budget wing ships with the package
        raise CliError(f"simulate needs the budget wing (quaderr.budget): {exc}") from None
    from quaderr.fleet import simulate_spec

    spec = load_spec(budget)
    console = Console(stderr=True, highlight=False)
    with Progress(TextColumn("[bold]writing units"), BarColumn(), MofNCompleteColumn(),
                  TimeElapsedColumn(), console=console) as bar:
        task = bar.add_task("units", total=units)
        paths = simulate_spec(spec, units, out, samples=samples, noise=noise, rng=seed,
                              progress=lambda done: bar.update(task, completed=done))
    Console(highlight=False).print(f"wrote {len(paths)} recordings ({samples} samples each) "
                                   f"and truth.json to {out}")
