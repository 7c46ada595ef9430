"""Text reports of a budget (Markdown and self-contained HTML); they only format results."""

from __future__ import annotations

import base64
import html
from collections.abc import Mapping, Sequence

from quaderr.budget.analysis import WORST_CASE_CONVENTION, Budget

__all__ = ["summary_rows", "to_html", "to_markdown"]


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
