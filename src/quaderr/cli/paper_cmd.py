"""`quaderr verify-paper` and `quaderr reproduce`: the computed audit of the paper."""

from __future__ import annotations

import io
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer
from matplotlib.figure import Figure
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from quaderr._atomic import atomic_write_bytes, atomic_write_text
from quaderr.cli._app import CliError, app
from quaderr.paper.audit import AUDIT_STEPS, PaperAudit, audit_paper
from quaderr.paper.figure_data import figure_data

__all__ = ["reproduce_cmd", "verify_paper_cmd"]


@contextmanager
def _progress(description: str, total: int) -> Iterator[Callable[[str], None]]:
    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} {task.fields[item]}"),
        TimeElapsedColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    ) as bar:
        task = bar.add_task(description, total=total, item="")

        def advance(item: str) -> None:
            bar.update(task, advance=1, item=item)

        yield advance


def _check_n_terms(n_terms: int | None) -> int | None:
    if n_terms is not None and n_terms < 1:
        raise CliError(f"--n-terms must be an integer >= 1, got {n_terms}")
    return n_terms


def _tables(audit: PaperAudit) -> list[Table]:
    from quaderr.paper.report import check_rows, course_rows, sse_rows, truncation_rows

    main = Table(title="The paper's equations: printed vs corrected, max |deviation| (deg)",
                 show_lines=True)
    for name in ("Eq.", "Domain tested", "Printed", "Corrected", "Verdict", "Diagnosis"):
        main.add_column(name, overflow="fold")
    for row in check_rows(audit.checks):
        verdict = row["verdict"]
        style = "green" if verdict.startswith("PASS") else "red"
        main.add_row(row["equation"], row["tested"], row["printed_deg"], row["corrected_deg"],
                     f"[{style}]{verdict}[/]", row["diagnosis"])
    trunc = Table(title=(
        f"15-term truncation (Fig. 7: max error at k = 1.1 is {audit.fig7_max_deg:.3g} deg); "
        "crossings of 1e-3 deg"))
    for name in ("Eq.", "Parameter", "Range", "Max error (deg)", "Crossings"):
        trunc.add_column(name)
    for r in truncation_rows(audit):
        trunc.add_row(*r.values())
    sse = Table(title="Sum-squared error (deg²): paper's bound vs this grid")
    for name in ("Group", "Paper", "Fit, FFT", "Fit, exact", "Formula vs FFT",
                 "Formula vs exact", "Holds"):
        sse.add_column(name)
    for r in sse_rows(audit):
        sse.add_row(*r.values())
    courses = Table(title="The paper's method: best family per course")
    for name in ("Course", "Paper", "Best (FFT)", "Best (exact)", "SSE fit FFT", "Recovered"):
        courses.add_column(name)
    for r in course_rows(audit):
        courses.add_row(r["course"], r["paper_family"], r["best_fft"], r["best_exact"],
                        r["sse_fit_fft"], r["recovered"])
    return [main, trunc, sse, courses]


@app.command("verify-paper")
def verify_paper_cmd(
    json_output: Annotated[
        bool, typer.Option("--json", help="Print JSON instead of tables.")
    ] = False,
    n_terms: Annotated[
        int | None,
        typer.Option("--n-terms", help="Truncate every series to N terms (default: converged)."),
    ] = None,
) -> None:
    """Test every equation of the paper, as printed and corrected, against atan2."""
    count = _check_n_terms(n_terms)
    with _progress("verifying", AUDIT_STEPS) as advance:
        audit = audit_paper(n_terms=count, progress=advance)
    if json_output:
        from quaderr.paper.report import audit_json

        sys.stdout.write(audit_json(audit) + "\n")
        return
    console = Console(width=max(Console().width, 160))
    for table in _tables(audit):
        console.print(table)


def _prepare_out(out: Path, force: bool) -> Path:
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {str(out)!r} exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not force:
        raise CliError(f"--out {str(out)!r} is not empty; pass --force to overwrite it")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _png(fig: Figure) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


@app.command("reproduce")
def reproduce_cmd(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")] = Path(
        "quaderr-reproduction"
    ),
    force: Annotated[bool, typer.Option("--force", help="Write into a non-empty folder.")] = False,
) -> None:
    """Regenerate Figures 1-7, their data, the verification table and the report."""
    from quaderr.paper.plots import plot_course, plot_paper_figure, plot_truncation
    from quaderr.paper.report import (
        audit_json,
        course_csv,
        figure_csv,
        html_report,
        markdown_report,
    )

    folder = _prepare_out(out, force)
    figures = figure_data()
    with _progress("reproducing", AUDIT_STEPS + len(figures) + 3) as advance:
        audit = audit_paper(progress=advance)
        pngs: list[tuple[str, str, bytes]] = []
        for data in figures:
            png = _png(plot_paper_figure(data))
            name = f"figure{data.number}"
            atomic_write_bytes(folder / f"{name}.png", png)
            atomic_write_text(folder / f"{name}.csv", figure_csv(data))
            pngs.append((data.title, f"{name}.png", png))
            advance(name)
        png = _png(plot_truncation(audit.truncation))
        atomic_write_bytes(folder / "truncation.png", png)
        pngs.append(("Truncation error of the 15-term series", "truncation.png", png))
        for index, course in enumerate(audit.courses, start=1):
            atomic_write_text(folder / f"course{index}.csv", course_csv(course))
            png = _png(plot_course(course))
            atomic_write_bytes(folder / f"course{index}.png", png)
            pngs.append((f"Course: {course.label}", f"course{index}.png", png))
        advance("courses")
        atomic_write_text(folder / "verification.json", audit_json(audit) + "\n")
        atomic_write_text(
            folder / "report.md", markdown_report(audit, [(c, p) for c, p, _ in pngs])
        )
        advance("report.md")
        atomic_write_text(folder / "report.html", html_report(audit, [(c, b) for c, _, b in pngs]))
        advance("report.html")
    failing = sum(not c.printed.passed for c in audit.checks)
    Console().print(
        f"wrote {len(pngs)} figures, their CSV data, report.md and report.html to {folder}/ "
        f"({failing} of {len(audit.checks)} printed claims fail)"
    )
