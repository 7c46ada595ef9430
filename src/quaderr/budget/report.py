"""Text reports of a budget and of an installation sweep (Markdown, self-contained HTML, JSON).

They only format computed results (:class:`~quaderr.budget.analysis.Budget`,
:class:`~quaderr.budget.sweep.SweepBudget`).
"""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

from quaderr.budget.analysis import WORST_CASE_CONVENTION, Budget
from quaderr.budget.sweep import InstallationTolerance, SweepBudget

__all__ = [
    "summary_rows",
    "sweep_answer",
    "sweep_results",
    "sweep_to_html",
    "sweep_to_markdown",
    "to_html",
    "to_markdown",
]


def _num(value: float | None, fmt: str = ".4g") -> str:
    return "unbounded" if value is None else format(value, fmt)


def summary_rows(budget: Budget) -> list[tuple[str, str]]:
    """``(figure, value)`` rows shared by the Rich table and the reports."""
    data = budget.to_json()
    wc, fo, mc = data["worst_case"], data["first_order"], data["monte_carlo"]
    rows = [
        ("metric", f"{data['metric']}, target {data['target_deg']:g} deg"),
        ("exact worst case", f"{wc['value_deg']:.6g} deg"),
        ("  method", wc["method"]),
        ("  last round improved by", f"{wc['last_round_improvement_deg']:.3g} deg"),
        ("first-order worst case",
         f"{fo['worst_case_deg']:.6g} deg ({_pct(fo['worst_case_relative_error'])} vs exact)"),
        ("first-order RSS", f"{fo['rss_deg']:.6g} deg ({_pct(fo['rss_relative_error'])} vs exact)"),
        ("Monte Carlo units", f"{mc['samples']} (seed {mc['seed']})"),
    ]
    for level, value in mc["quantiles_deg"].items():
        lo, hi = mc["quantiles_ci95_deg"][level]
        rows.append((f"  quantile {level}", f"{value:.6g} deg  [95 %: {_num(lo)}, {_num(hi)}]"))
    lo, hi = mc["yield_ci95"]
    rows.append(("  yield", f"{100 * mc['yield']:.3f} %  [95 %: {100 * lo:.3f}, {100 * hi:.3f}]"))
    scale = data["allowed"]["scale_all"]
    rows.append(("allowed scale of all tolerances", _num(scale)))
    return rows


def _pct(value: float | None) -> str:
    return "n/a" if value is None else f"{100 * value:+.1f} %"


def _sensitivity_rows(budget: Budget) -> list[tuple[str, ...]]:
    allowed = budget.allowed.alone
    rows: list[tuple[str, ...]] = []
    for rank, s in enumerate(budget.sensitivity, 1):
        tol = budget.spec.tolerances[s.parameter].describe()
        rows.append((
            str(rank), s.parameter, str(tol), f"{100 * s.variance_share:.1f} %",
            f"{s.worst_case_alone_deg:.4g}", _num(allowed[s.parameter]),
            f"{budget.worst.at[s.parameter]:.6g}",
        ))
    return rows


_SENS_HEADER = ("rank", "key", "tolerance", "variance share", "worst alone [deg]",
                "allowed alone (+-t)", "worst-case offset")


def _md_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


_NOTES = (
    WORST_CASE_CONVENTION + ". Quantile intervals are distribution-free order-statistic "
    "(binomial) 95 % intervals; the yield's is the Wilson score interval. Variance shares are "
    "first-order Sobol indices from the Monte Carlo sample (given-data binning estimator). "
    "Allowed tolerances are found by bracketing and regula falsi on the exact worst case, to "
    "0.1 %; 'unbounded' means the target holds over the whole range. First order: the "
    "small-distortion law of theory.md section 5 linearised at nominal."
)


def to_markdown(budget: Budget, figures: Mapping[str, str] | None = None) -> str:
    """The report in Markdown; ``figures`` maps a caption to an image file name."""
    parts = [f"# Tolerance budget: {budget.spec.source}", "",
             _md_table(("figure", "value"), summary_rows(budget)), "",
             "## Sensitivities (tighten the first one first)", "",
             _md_table(_SENS_HEADER, _sensitivity_rows(budget)), "", _NOTES, ""]
    for caption, name in (figures or {}).items():
        parts += [f"![{caption}]({name})", ""]
    return "\n".join(parts)


def _html_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def to_html(budget: Budget, images: Mapping[str, bytes] | None = None) -> str:
    """A self-contained HTML report; ``images`` maps a caption to PNG bytes (inlined)."""
    figures = "".join(
        f"<figure><img alt='{html.escape(c)}' src='data:image/png;base64,"
        f"{base64.b64encode(png).decode()}'><figcaption>{html.escape(c)}</figcaption></figure>"
        for c, png in (images or {}).items()
    )
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto}"
             "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}"
             "img{max-width:100%}")
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>Tolerance budget</title><style>{style}</style></head><body>"
        f"<h1>Tolerance budget: {html.escape(budget.spec.source)}</h1>"
        + _html_table(("figure", "value"), summary_rows(budget))
        + "<h2>Sensitivities (tighten the first one first)</h2>"
        + _html_table(_SENS_HEADER, _sensitivity_rows(budget))
        + f"<p>{html.escape(_NOTES)}</p>{figures}</body></html>"
    )


# ---------------------------------------------------------------- installation sweep
_METRIC_TEXT = {"peak": "peak error", "peak_to_peak": "peak-to-peak error", "rms": "rms error"}


def _unit(quantity: str) -> str:
    return quantity.rsplit("_", 1)[-1] if "_" in quantity else ""


def sweep_answer(sb: SweepBudget, tol: InstallationTolerance) -> str:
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


def sweep_results(sb: SweepBudget) -> dict[str, Any]:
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
             "answer": sweep_answer(sb, t)}
            for t in sb.tolerances
        ],
    }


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


def sweep_to_markdown(sb: SweepBudget, figures: Mapping[str, str] | None = None) -> str:
    """The installation report in Markdown; ``figures`` maps captions to image files."""
    tables = _rows(sb)
    parts = [f"# Installation tolerance from a sweep of {sb.quantity}", ""]
    parts += [f"* {sweep_answer(sb, t)}" for t in sb.tolerances]
    parts += ["", f"Leave-one-out prediction error of the {sb.metric}: rms "
              f"{math.degrees(sb.loo.rms_error):.4f} deg, max {math.degrees(sb.loo.max_error):.4f}"
              " deg.", "", "## Recordings", "", _md_table(*tables["points"]), "",
              "## Courses", "", _md_table(*tables["courses"]), "", _notes(sb), ""]
    for caption, name in (figures or {}).items():
        parts += [f"![{caption}]({name})", ""]
    return "\n".join(parts)


def sweep_to_html(sb: SweepBudget, images: Mapping[str, bytes] | None = None) -> str:
    """A self-contained HTML report; ``images`` maps captions to PNG bytes."""
    tables = _rows(sb)
    answers = "".join(f"<li>{html.escape(sweep_answer(sb, t))}</li>" for t in sb.tolerances)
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
