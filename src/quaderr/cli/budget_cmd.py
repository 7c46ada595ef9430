"""`quaderr budget` and `quaderr budget-sweep`: tolerance budgets and installation tolerances."""

from __future__ import annotations

import io
import json
import math
import re
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console
from rich.progress import BarColumn, Progress, TaskID, TaskProgressColumn, TextColumn
from rich.table import Table

from quaderr._atomic import atomic_write_bytes, atomic_write_text
from quaderr.budget import load_spec, run_budget
from quaderr.cli._app import CliError, app
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    load_recording,
)

_FIGURES = {
    "histogram.png": "Monte Carlo metric with the target and the worst case",
    "tornado.png": "sensitivities (tornado chart)",
    "worst_case_error.png": "error curve of the worst-case distortion",
}


@contextmanager
def _stage_bars(enabled: bool) -> Iterator[Callable[[str, int, int], None]]:
    """A Rich progress bar per stage on stderr; yields the ``(stage, done, total)`` callback."""
    progress = Progress(
        TextColumn("{task.description:<12}"),
        BarColumn(),
        TaskProgressColumn(),
        console=Console(stderr=True),
        transient=True,
        disable=not enabled,
    )
    tasks: dict[str, TaskID] = {}

    def update(stage: str, done: int, total: int) -> None:
        if stage not in tasks:
            tasks[stage] = progress.add_task(stage, total=total)
        progress.update(tasks[stage], completed=done, total=total)

    with progress:
        yield update


def _png(draw: Callable[[Any], Any]) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.0))
    try:
        draw(ax)
        fig.tight_layout()
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=110)
    finally:
        plt.close(fig)
    return buffer.getvalue()


def _check_out(out: Path, inputs: tuple[Path, ...], names: tuple[str, ...]) -> None:
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {str(out)!r} exists and is not a folder")
    for name in names:
        target = (out / name).resolve()
        for source in inputs:
            if target == source.resolve():
                raise CliError(f"--out would overwrite the input {str(source)!r}")


@app.command("budget")
def budget_command(
    spec: Annotated[Path, typer.Argument(help="The TOML spec (nominal, tolerances, target).")],
    as_json: Annotated[
        bool, typer.Option("--json", help="Print only the JSON object on stdout.")
    ] = False,
    out: Annotated[
        Path | None, typer.Option(help="Folder for report.html, report.md and the PNGs.")
    ] = None,
    samples: Annotated[int, typer.Option(help="Monte Carlo units.")] = 10_000,
    seed: Annotated[int, typer.Option(help="Monte Carlo seed.")] = 0,
    yield_ci_width: Annotated[
        float | None,
        typer.Option(help="Sample on until the yield's 95 % interval is narrower than this."),
    ] = None,
    progress: Annotated[
        bool, typer.Option(help="Progress bars on stderr.")
    ] = True,
) -> None:
    """Tolerance budget of a spec: worst case, first order, yield, sensitivities, allowed.

    The worst case is exact (normal counts as +-3 sigma, truncnormal as +-limit); the Monte
    Carlo samples normal untruncated.  --json prints only the JSON object on stdout.
    """
    if samples < 1:
        raise CliError(f"--samples must be >= 1, got {samples}")
    if not spec.is_file():
        raise CliError(f"spec {str(spec)!r} is not a file")
    names = ("report.html", "report.md", *_FIGURES)
    if out is not None:
        _check_out(out, (spec,), names)
    parsed = load_spec(spec)
    with _stage_bars(progress) as bars:
        budget = run_budget(parsed, samples=samples, seed=seed, yield_ci_width=yield_ci_width,
                            progress=bars)
    data = budget.to_json()
    if as_json:
        typer.echo(json.dumps(data, indent=2, allow_nan=False))
    else:
        _print_tables(budget)
    if out is not None:
        _write_reports(budget, out)


def _print_tables(budget: Any) -> None:
    from quaderr.budget.report import summary_rows

    console = Console()
    table = Table(title=f"tolerance budget: {budget.spec.source}")
    table.add_column("figure")
    table.add_column("value")
    for name, value in summary_rows(budget):
        table.add_row(name, value)
    console.print(table)
    sens = Table(title="sensitivities (tighten the first one first)")
    for column in ("rank", "key", "variance share", "worst alone [deg]", "allowed alone +-t"):
        sens.add_column(column)
    for rank, s in enumerate(budget.sensitivity, 1):
        allowed = budget.allowed.alone[s.parameter]
        sens.add_row(str(rank), s.parameter, f"{100 * s.variance_share:.1f} %",
                     f"{s.worst_case_alone_deg:.4g}",
                     "unbounded" if allowed is None else f"{allowed:.4g}")
    console.print(sens)


def _write_reports(budget: Any, out: Path) -> None:
    from quaderr.budget import plots, report

    images = {
        "histogram.png": _png(lambda ax: plots.plot_histogram(budget, ax=ax)),
        "tornado.png": _png(lambda ax: plots.plot_tornado(budget, ax=ax)),
        "worst_case_error.png": _png(lambda ax: plots.plot_worst_curve(budget, ax=ax)),
    }
    out.mkdir(parents=True, exist_ok=True)
    for name, png in images.items():
        atomic_write_bytes(out / name, png)
    atomic_write_text(
        out / "report.md", report.to_markdown(budget, {_FIGURES[n]: n for n in images})
    )
    atomic_write_text(
        out / "report.html", report.to_html(budget, {_FIGURES[n]: b for n, b in images.items()})
    )



def _value_from_name(pattern: re.Pattern[str], path: Path) -> float:
    match = pattern.search(path.name)
    if match is None:
        raise CliError(f"--value-from-name {pattern.pattern!r} does not match {path.name!r}")
    text = match.group(1) if match.groups() else match.group(0)
    try:
        value = float(text)
    except ValueError:
        raise CliError(
            f"--value-from-name: {text!r} from {path.name!r} is not a number"
        ) from None
    if not math.isfinite(value):
        raise CliError(f"--value-from-name: {text!r} from {path.name!r} is not finite")
    return value


@app.command("budget-sweep")
def budget_sweep_command(
    files: Annotated[list[Path], typer.Argument(help="Recordings of the sweep, one per value.")],
    value_from_name: Annotated[
        str, typer.Option(help="Regular expression whose first group is the value in a name.")
    ],
    quantity: Annotated[
        str, typer.Option(help="Name of the swept quantity with its unit, e.g. displacement_um.")
    ],
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    target_deg: Annotated[
        list[float] | None,
        typer.Option(help="Target of the uncalibrated metric, deg (repeatable; default 0.5, 1)."),
    ] = None,
    metric: Annotated[str, typer.Option(help="peak, peak_to_peak or rms.")] = "peak",
    harmonics: Annotated[
        str, typer.Option(help="Signal harmonics of the fits: auto or an integer >= 1.")
    ] = "auto",
    as_json: Annotated[bool, typer.Option("--json", help="Print only JSON on stdout.")] = False,
    out: Annotated[
        Path | None,
        typer.Option(help="Folder for courses.json, sweep_report.html/.md and sweep.png."),
    ] = None,
    progress: Annotated[bool, typer.Option(help="Progress bars on stderr.")] = True,
) -> None:
    r"""Installation tolerance from a measured sweep: courses, leave-one-out, tolerance.

    Example: quaderr budget-sweep tests/data/rm44/xs_*.csv --value-from-name 'xs_(\\d+)u'
    --quantity displacement_um --preset rm44 --out sweep_report
    """
    from quaderr.budget.report import sweep_results
    from quaderr.budget.sweep import sweep_budget

    try:
        pattern = re.compile(value_from_name)
    except re.error as exc:
        raise CliError(f"--value-from-name is not a regular expression: {exc}") from None
    if metric not in ("peak", "peak_to_peak", "rms"):
        raise CliError(f"--metric must be peak, peak_to_peak or rms, got {metric!r}")
    if harmonics == "auto":
        order: Any = "auto"
    elif harmonics.isdigit() and int(harmonics) >= 1:
        order = int(harmonics)
    else:
        raise CliError(f"--harmonics must be auto or an integer >= 1, got {harmonics!r}")
    targets = list(target_deg) if target_deg else [0.5, 1.0]
    for t in targets:
        if not (math.isfinite(t) and t > 0):
            raise CliError(f"--target-deg must be > 0, got {t!r}")
    if out is not None:
        _check_out(out, tuple(files), ("courses.json", "sweep_report.html", "sweep_report.md",
                                       "sweep.png"))
    values = [_value_from_name(pattern, f) for f in files]
    recordings = [load_recording(f, preset=preset, columns=columns,
                                 reference_unit=reference_unit) for f in files]
    with _stage_bars(progress) as bars:
        sb = sweep_budget(recordings, values, quantity=quantity, targets_deg=targets,
                          metric=metric, harmonics=order,  # type: ignore[arg-type]
                          progress=bars)
    if as_json:
        typer.echo(json.dumps(sweep_results(sb), indent=2, allow_nan=False))
    else:
        _print_sweep(sb)
    if out is not None:
        _write_sweep(sb, out)


def _print_sweep(sb: Any) -> None:
    from quaderr.budget.report import sweep_answer

    console = Console()
    table = Table(title=f"courses against {sb.quantity}")
    for column in ("component", "family (BIC)", "chi2/dof", "course"):
        table.add_column(column)
    for c in sb.choices:
        table.add_row(c.component, c.family,
                      "n/a" if math.isnan(c.chi2_dof) else f"{c.chi2_dof:.2f}", c.expression)
    console.print(table)
    console.print(
        f"leave-one-out prediction error of the {sb.metric}: rms "
        f"{math.degrees(sb.loo.rms_error):.4f} deg, max {math.degrees(sb.loo.max_error):.4f} deg"
    )
    for tol in sb.tolerances:
        console.print("* " + sweep_answer(sb, tol))


def _write_sweep(sb: Any, out: Path) -> None:
    from quaderr.budget import plots, report

    png = _png(lambda ax: plots.plot_sweep(sb, ax=ax))
    caption = f"uncalibrated {sb.metric} against {sb.quantity}"
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "courses.json", json.dumps(sb.courses.to_json(), indent=2))
    atomic_write_bytes(out / "sweep.png", png)
    atomic_write_text(out / "sweep_report.md", report.sweep_to_markdown(sb, {caption: "sweep.png"}))
    atomic_write_text(out / "sweep_report.html", report.sweep_to_html(sb, {caption: png}))
