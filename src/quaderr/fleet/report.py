"""The lot's report: a self-contained ``report.html`` and its figures (PNG).

Presentation only: it reads the per-unit table and the summary, and for the worst units reads
and calibrates their recordings again (:func:`quaderr.fleet.unit.unit_curves`) to draw their
error curves.  No compute module imports this one.
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from quaderr._atomic import atomic_write_bytes, atomic_write_text
from quaderr.fleet.limits import Limits
from quaderr.fleet.table import KEY_FIGURES
from quaderr.fleet.unit import UnitOptions, unit_curves

__all__ = ["figure_names", "worst_units", "write_report"]

_DEG = 180.0 / math.pi
_WORST = 10


def figure_names(table: pa.Table, limits: Limits) -> list[str]:
    """Figures drawn: the limited ones first, then the key figures present in the table."""
    names = [*limits.names, *KEY_FIGURES]
    present = set(table.column_names)
    ok = [r for r in table.to_pylist() if r.get("status") == "ok"]
    out = []
    for name in dict.fromkeys(names):
        if name in present and any(r.get(name) is not None for r in ok):
            out.append(name)
    return out


def worst_units(table: pa.Table, limits: Limits, count: int = _WORST) -> list[dict[str, Any]]:
    """The ok units that fail the most limits, then by the largest error (after, else before)."""
    ok = [r for r in table.to_pylist() if r.get("status") == "ok"]

    def key(row: Mapping[str, Any]) -> tuple[int, float]:
        failing = sum(1 for name in limits.names if row.get(f"limit_{name}") is False)
        error = row.get("error_after_peak_deg")
        if error is None:
            error = row.get("error_before_peak_deg")
        return (failing, float(error) if error is not None else -math.inf)

    return sorted(ok, key=key, reverse=True)[:count]


def _png(figure: Any) -> bytes:
    import matplotlib.pyplot as plt

    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=100)
    plt.close(figure)
    return buffer.getvalue()


def _limit_lines(ax: Any, limits: Limits, name: str, vertical: bool) -> None:
    label = "limit"
    for limit in limits.items:
        if limit.figure != name:
            continue
        for value in (limit.minimum, limit.maximum):
            if value is not None:
                line = ax.axvline if vertical else ax.axhline
                line(value, color="C3", linestyle="--", linewidth=1.5, label=label)
                label = "_nolegend_"


def _grid(names: Sequence[str]) -> tuple[Any, Any]:
    import matplotlib.pyplot as plt

    columns = 2 if len(names) > 1 else 1
    rows = math.ceil(len(names) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(5.2 * columns, 3.0 * rows),
                                squeeze=False)
    figure.subplots_adjust(left=0.09, right=0.98, bottom=0.5 / rows, top=1 - 0.25 / rows,
                           wspace=0.28, hspace=0.45)
    from matplotlib.ticker import MaxNLocator

    for ax in axes.flat:
        ax.xaxis.set_major_locator(MaxNLocator(6))
        ax.ticklabel_format(axis="both", style="sci", scilimits=(-3, 4), useOffset=False)
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    return figure, axes.flat


def _histograms(rows: list[dict[str, Any]], names: Sequence[str], limits: Limits) -> bytes:
    figure, axes = _grid(names)
    for ax, name in zip(axes, names, strict=False):
        values = np.array([r[name] for r in rows if r.get(name) is not None], dtype=float)
        ax.hist(values, bins=min(40, max(5, int(math.sqrt(values.size)) * 2)), color="C0",
                alpha=0.8)
        _limit_lines(ax, limits, name, vertical=True)
        ax.set_xlabel(name)
        ax.set_ylabel("units")
        if any(limit.figure == name for limit in limits.items):
            ax.legend(loc="upper right", fontsize=8)
    return _png(figure)


def _drift(rows: list[dict[str, Any]], names: Sequence[str], limits: Limits) -> bytes:
    figure, axes = _grid(names)
    for ax, name in zip(axes, names, strict=False):
        pairs = [(int(r["order"]), float(r[name])) for r in rows if r.get(name) is not None]
        order = np.array([p[0] for p in pairs])
        values = np.array([p[1] for p in pairs])
        failing = np.array([r.get("verdict") == "fail" for r in rows if r.get(name) is not None])
        ax.plot(order, values, ".-", color="C0", linewidth=0.6, markersize=4, label="units")
        if failing.any():
            ax.plot(order[failing], values[failing], "x", color="C3", label="fails a limit")
        _limit_lines(ax, limits, name, vertical=False)
        ax.set_xlabel("production order")
        ax.set_ylabel(name)
        ax.legend(loc="best", fontsize=8)
    return _png(figure)


def _unit_figure(row: Mapping[str, Any], options: UnitOptions) -> bytes:
    import matplotlib.pyplot as plt

    curves = unit_curves(str(row["path"]), options)
    figure, (left, right) = plt.subplots(1, 2, figsize=(10.5, 3.6),
                                         gridspec_kw={"width_ratios": (1, 2)})
    figure.subplots_adjust(left=0.07, right=0.98, bottom=0.15, top=0.9, wspace=0.25)
    left.plot(curves.cos, curves.sin, ".", markersize=1.5)
    left.set_aspect("equal", adjustable="datalim")
    left.set_xlabel("Cos")
    left.set_ylabel("Sin")
    left.set_title("Lissajous figure")
    if curves.before is not None and curves.after is not None:
        angle = np.mod(curves.angle, 2 * math.pi) * _DEG
        index = np.argsort(angle)
        for values, label in ((curves.before, "before calibration"),
                              (curves.after, "after (out of sample)")):
            centred = values - np.angle(np.mean(np.exp(1j * values)))
            right.plot(angle[index], centred[index] * _DEG, linewidth=0.8, label=label)
        right.set_xlabel("reference angle (deg)")
        right.set_ylabel("angle error (deg)")
        right.legend(fontsize=8)
    else:
        right.text(0.5, 0.5, "no reference angle: no measured error", ha="center",
                   transform=right.transAxes)
    right.set_title(str(row["name"]))
    return _png(figure)


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None:
        return "–"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return html.escape(str(value))


def _img(data: bytes, alt: str) -> str:
    return (f'<img alt="{html.escape(alt)}" src="data:image/png;base64,'
            f'{base64.b64encode(data).decode("ascii")}">')


_STYLE = """body{font-family:system-ui,sans-serif;max-width:1150px;margin:2em auto;color:#222}
table{border-collapse:collapse;margin:1em 0;max-width:100%}th{overflow-wrap:anywhere}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f3f3f3}
td.l,th.l{text-align:left}img{max-width:100%}
.fail{color:#b00020;font-weight:600}.big{font-size:1.4em}"""


def write_report(
    out: str | Path,
    table: pa.Table,
    summary: Mapping[str, Any],
    *,
    limits: Limits | None = None,
    options: UnitOptions | None = None,
    worst: int = _WORST,
    progress: Callable[[int], None] | None = None,
) -> Path:
    """Write ``report.html`` and ``figures/*.png`` into ``out``; return the report's path.

    Parameters
    ----------
    out : path-like
        The fleet's output folder.
    table, summary
        The per-unit table and :func:`quaderr.fleet.summarize` of it.
    limits : Limits, optional
        The limits the table was judged against (drawn on the figures).
    options : UnitOptions, optional
        How the units were read (to draw the worst units' error curves; without it they are
        not drawn).
    worst : int
        Number of worst units listed and drawn.
    progress : callable, optional
        Called with the number of figures drawn so far.
    """
    import matplotlib

    matplotlib.use("Agg")
    limits = limits or Limits()
    folder = Path(out)
    figures = folder / "figures"
    rows = table.to_pylist()
    ok = [r for r in rows if r.get("status") == "ok"]
    names = figure_names(table, limits)
    counts = summary["counts"]
    parts = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>quaderr fleet report"
             f"</title><style>{_STYLE}</style></head><body><h1>quaderr fleet report</h1>"]
    parts.append(f"<p>{counts['units']} units: {counts['ok']} measured, {counts['failed']} "
                 "failed (unreadable or not fittable; listed below).</p>")
    bias = summary.get("front_end_bias")
    if bias is not None and bias.get("units"):
        parts.append(f"<p>Front-end bias: {html.escape(str(bias['line']))}.</p>")
    if summary.get("yield") is not None:
        lo, hi = summary["yield_ci95"]
        parts.append(f"<p class='big'>Yield {100 * summary['yield']:.2f} % "
                     f"({counts['pass']} of {counts['ok']} measured units pass every limit; "
                     f"95 % interval {100 * lo:.2f} – {100 * hi:.2f} %, Clopper-Pearson)</p>")
        all_lo, all_hi = summary["yield_all_units_ci95"]
        parts.append(f"<p>Counting failed units as rejects: "
                     f"{100 * summary['yield_all_units']:.2f} % "
                     f"({100 * all_lo:.2f} – {100 * all_hi:.2f} %).</p>")
        most = summary.get("most_failing")
        parts.append("<p>Most failing limit: "
                     + (f"<b class='fail'>{html.escape(most)}</b>" if most else "none fails")
                     + "</p><table><tr><th class='l'>limit</th><th>units failing</th>"
                       "<th>fraction</th></tr>")
        for item, limit in zip(summary["limits"], limits.items, strict=False):
            fraction = item["failing_fraction"]
            parts.append(f"<tr><td class='l'>{html.escape(limit.describe())}</td>"
                         f"<td>{item['failing']}</td><td>{_fmt(fraction)}</td></tr>")
        parts.append("</table>")
    else:
        parts.append("<p>No limits given: no verdicts and no yield.</p>")
    drawn = 0
    if ok and names:
        histogram = _histograms(ok, names, limits)
        drift = _drift(ok, names, limits)
        atomic_write_bytes(figures / "histograms.png", histogram)
        atomic_write_bytes(figures / "drift.png", drift)
        drawn += 2
        if progress is not None:
            progress(drawn)
        parts.append("<h2 id='distributions'>Distributions</h2>"
                     "<p>Measured units; limits dashed red.</p>"
                     + _img(histogram, "histograms"))
        parts.append("<h2 id='drift'>Against production order</h2><p>Drift of each figure over the "
                     "order of the inputs; units failing a limit marked x.</p>"
                     + _img(drift, "drift"))
    chosen = worst_units(table, limits, worst)
    if chosen:
        columns = [n for n in ("error_before_peak_deg", "error_after_peak_deg",
                               "amplitude_ratio", "phase_difference_deg") if n in names]
        parts.append("<h2 id='worst'>Worst units</h2><table><tr><th>order</th>"
                     "<th class='l'>unit</th>"
                     "<th class='l'>verdict</th><th class='l'>failing limits</th>"
                     + "".join(f"<th>{html.escape(c)}</th>" for c in columns) + "</tr>")
        for row in chosen:
            anchor = f"unit-{row['order']}"
            verdict = row.get("verdict") or "–"
            parts.append(f"<tr><td>{row['order']}</td><td class='l'><a href='#{anchor}'>"
                         f"{html.escape(str(row['name']))}</a></td>"
                         f"<td class='l {'fail' if verdict == 'fail' else ''}'>{verdict}</td>"
                         f"<td class='l'>{_fmt(row.get('failed_limits'))}</td>"
                         + "".join(f"<td>{_fmt(row.get(c))}</td>" for c in columns) + "</tr>")
        parts.append("</table>")
        if options is not None:
            for row in chosen:
                anchor = f"unit-{row['order']}"
                try:
                    image = _unit_figure(row, options)
                except (ValueError, OSError) as exc:  # the file changed since the run
                    parts.append(f"<h3 id='{anchor}'>{html.escape(str(row['name']))}</h3>"
                                 f"<p>figure not drawn: {html.escape(str(exc))}</p>")
                    continue
                file = f"unit-{row['order']:05d}-{Path(str(row['name'])).stem}.png"
                atomic_write_bytes(figures / file, image)
                drawn += 1
                if progress is not None:
                    progress(drawn)
                parts.append(f"<h3 id='{anchor}'>{html.escape(str(row['name']))} "
                             f"(order {row['order']}; <a href='figures/{file}'>PNG</a>)</h3>"
                             f"<p>{html.escape(str(row['path']))}</p>"
                             + _img(image, str(row["name"])))
    failed = [r for r in rows if r.get("status") != "ok"]
    if failed:
        parts.append("<h2 id='failed'>Failed units</h2><table><tr><th>order</th>"
                     "<th class='l'>unit</th>"
                     "<th class='l'>reason</th></tr>")
        for row in failed:
            parts.append(f"<tr><td>{row['order']}</td><td class='l'>"
                         f"{html.escape(str(row['name']))}</td><td class='l'>"
                         f"{html.escape(str(row.get('error')))}</td></tr>")
        parts.append("</table>")
    quantiles = summary.get("quantiles", {})
    shown = [n for n in names if n in quantiles]
    if shown:
        keys = ("0.01", "0.05", "0.5", "0.95", "0.99")
        parts.append("<h2 id='quantiles'>Quantiles</h2><table><tr><th class='l'>figure</th>"
                     "<th>n</th>"
                     + "".join(f"<th>{k}</th>" for k in keys) + "</tr>")
        for name in shown:
            q = quantiles[name]
            parts.append(f"<tr><td class='l'>{html.escape(name)}</td><td>{q['n']}</td>"
                         + "".join(f"<td>{_fmt(q[k])}</td>" for k in keys) + "</tr>")
        parts.append("</table><p>All figures of every unit: units.parquet; the summary: "
                     "summary.json.</p>")
    parts.append("</body></html>\n")
    return atomic_write_text(folder / "report.html", "".join(parts))
