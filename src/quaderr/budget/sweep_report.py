"""Reports of an installation budget (``quaderr budget-sweep``): JSON, Markdown and HTML."""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from quaderr.budget.sweep import InstallationTolerance, SweepBudget

__all__ = ["answer", "results_dict", "to_html", "to_markdown"]

_METRIC_TEXT = {"peak": "peak error", "peak_to_peak": "peak-to-peak error", "rms": "rms error"}


def _unit(quantity: str) -> str:
    return quantity.rsplit("_", 1)[-1] if "_" in quantity else ""


def answer(sb: SweepBudget, tol: InstallationTolerance) -> str:
    """The sentence for one target, e.g. "... keep the sensor within +-X um of ..."."""
    unit = _unit(sb.quantity)
    what = f"the uncalibrated {_METRIC_TEXT[sb.metric]} under {tol.target_deg:g} deg"
    best = f"{tol.best_value:.4g} {unit}".strip()
    lowest = math.degrees(tol.best_metric)
    if tol.half_width == 0.0:
        return (f"{what} cannot be held: even at the best {sb.quantity} ({best}) the predicted "
                f"{_METRIC_TEXT[sb.metric]} is {lowest:.4g} deg.")
    if tol.half_width is None:
        return f"{what} holds for any {sb.quantity} the courses cover (best {best})."
    text = (f"to hold {what}, keep {sb.quantity} within +-{tol.half_width:.4g} {unit} of its "
            f"best value {best} (predicted {lowest:.4g} deg there)")
    if tol.extrapolated:
        lo, hi = sb.courses.x_range
        text += (f"; this reaches outside the measured range {lo:g}..{hi:g} {unit}, where the "
                 "courses are extrapolated")
    if tol.within_sweep is not None:
        a, b = tol.within_sweep
        text += f"; inside the measured range the target holds for {a:.4g}..{b:.4g} {unit}"
    return text + "."


def results_dict(sb: SweepBudget) -> dict[str, Any]:
    """Plain-Python results (degrees for error figures; the quantity in its own unit)."""
    deg = math.degrees
    return {
        "quantity": sb.quantity,
        "metric": sb.metric,
        "harmonics": sb.points[0].harmonics,
        "points": [
            {"source": p.source, "value": p.value, "metric_deg": deg(p.metric),
             "measured_deg": deg(p.measured), "components": p.components, "stderr": p.stderr}
            for p in sb.points
        ],
        "courses": [
            {"component": c.component, "family": c.family, "expression": c.expression,
             "chi2_dof": None if math.isnan(c.chi2_dof) else c.chi2_dof,
             "ranking": [{"family": f, "sse": s, "bic": b} for f, s, b in c.ranking]}
            for c in sb.choices
        ],
        "leave_one_out": {
            "values": sb.loo.values.tolist(),
            "fitted_deg": [deg(v) for v in sb.loo.fitted],
            "predicted_deg": [deg(v) for v in sb.loo.predicted],
            "rms_error_deg": deg(sb.loo.rms_error),
            "max_error_deg": deg(sb.loo.max_error),
        },
        "tolerances": [
            {"target_deg": t.target_deg, "best_value": t.best_value,
             "best_metric_deg": deg(t.best_metric), "half_width": t.half_width,
             "extrapolated": t.extrapolated,
             "within_sweep": None if t.within_sweep is None else list(t.within_sweep),
             "answer": answer(sb, t)}
            for t in sb.tolerances
        ],
    }


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows])


def _rows(sb: SweepBudget) -> dict[str, tuple[tuple[str, ...], list[tuple[str, ...]]]]:
    unit = _unit(sb.quantity)
    points: list[tuple[str, ...]] = [
        (f"{p.value:g}", f"{math.degrees(p.metric):.4f}", f"{math.degrees(p.measured):.4f}",
         f"{math.degrees(pred):.4f}", f"{math.degrees(pred - p.metric):+.4f}")
        for p, pred in zip(sb.points, sb.loo.predicted, strict=True)
    ]
    courses: list[tuple[str, ...]] = [
        (c.component, c.family, c.expression,
         "n/a" if math.isnan(c.chi2_dof) else f"{c.chi2_dof:.2f}",
         ", ".join(f for f, _s, _b in c.ranking[:3]))
        for c in sb.choices
    ]
    return {
        "points": ((f"{sb.quantity}", "fitted [deg]", "recorded [deg]", "LOO predicted [deg]",
                    "LOO error [deg]"), points),
        "courses": (("component", f"family (BIC) vs {unit}", "course", "chi2/dof",
                     "fit_course SSE ranking (top 3)"), courses),
    }


def _notes(sb: SweepBudget) -> str:
    return (
        f"Each recording is fitted with fit_harmonic at K = {sb.points[0].harmonics} signal "
        "harmonics; components are normalised by the Cos amplitude, harmonics split into "
        "in-phase and quadrature parts. 'fitted' is the exact metric of the fitted distortion, "
        "'recorded' the same metric of the recorded error samples (noise included). Courses: "
        "fit_course's families, the one with the smallest BIC chosen, fits with a pole within "
        "the range widened by half its width rejected. Leave-one-out refits every course "
        "(same families) without the recording and predicts its metric. Tolerances: exact "
        "worst case over best +- t by bracketing and regula falsi to 0.1 %."
    )


def to_markdown(sb: SweepBudget, figures: Mapping[str, str] | None = None) -> str:
    """The installation report in Markdown; ``figures`` maps captions to image files."""
    tables = _rows(sb)
    parts = [f"# Installation tolerance from a sweep of {sb.quantity}", ""]
    parts += [f"* {answer(sb, t)}" for t in sb.tolerances]
    parts += ["", f"Leave-one-out prediction error of the {sb.metric}: rms "
              f"{math.degrees(sb.loo.rms_error):.4f} deg, max {math.degrees(sb.loo.max_error):.4f}"
              " deg.", "", "## Recordings", "", _md_table(*tables["points"]), "",
              "## Courses", "", _md_table(*tables["courses"]), "", _notes(sb), ""]
    for caption, name in (figures or {}).items():
        parts += [f"![{caption}]({name})", ""]
    return "\n".join(parts)


def _html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>"
                   for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def to_html(sb: SweepBudget, images: Mapping[str, bytes] | None = None) -> str:
    """A self-contained HTML report; ``images`` maps captions to PNG bytes."""
    tables = _rows(sb)
    answers = "".join(f"<li>{html.escape(answer(sb, t))}</li>" for t in sb.tolerances)
    figures = "".join(
        f"<figure><img alt='{html.escape(c)}' src='data:image/png;base64,"
        f"{base64.b64encode(png).decode()}'><figcaption>{html.escape(c)}</figcaption></figure>"
        for c, png in (images or {}).items()
    )
    style = ("body{font-family:sans-serif;max-width:70em;margin:2em auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
             "img{max-width:100%}")
    loo = (f"Leave-one-out prediction error of the {sb.metric}: rms "
           f"{math.degrees(sb.loo.rms_error):.4f} deg, "
           f"max {math.degrees(sb.loo.max_error):.4f} deg.")
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>Installation tolerance</title>"
        f"<style>{style}</style></head><body>"
        f"<h1>Installation tolerance from a sweep of {html.escape(sb.quantity)}</h1>"
        f"<ul>{answers}</ul><p>{html.escape(loo)}</p><h2>Recordings</h2>"
        + _html_table(*tables["points"]) + "<h2>Courses</h2>" + _html_table(*tables["courses"])
        + f"<p>{html.escape(_notes(sb))}</p>{figures}</body></html>"
    )
