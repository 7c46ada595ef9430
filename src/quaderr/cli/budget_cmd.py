"""`quaderr budget` and `quaderr budget-sweep`: tolerance budgets and installation tolerances."""

from __future__ import annotations

import io
import json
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

