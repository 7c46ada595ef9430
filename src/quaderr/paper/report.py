"""Text of the paper audit: table rows, JSON, Markdown and a self-contained HTML report.

Every function takes computed results (:class:`quaderr.paper.audit.PaperAudit`) and returns a
string or plain data; nothing here computes a verdict or prints.  Degrees appear only here.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quaderr.paper.audit import PaperAudit
from quaderr.paper.claims import CourseCheck, TruncationStudy
from quaderr.paper.equations import EQUATIONS
from quaderr.paper.figure_data import FigureData
from quaderr.paper.reference import PASS_DEG
from quaderr.paper.verification import Deviation, EquationCheck

__all__ = [
    "Erratum",
    "audit_json",
    "check_rows",
    "course_csv",
    "course_rows",
    "errata",
    "figure_csv",
    "html_report",
    "markdown_report",
    "sse_rows",
    "truncation_rows",
]


def format_deg(value: float) -> str:
    """A deviation in degrees for a table cell."""
    if math.isnan(value):
        return "nan"
    if math.isinf(value):
        return "inf (diverges)"
    return f"{value:.3g}"


def _dev_cell(dev: Deviation | None) -> str:
    return "= printed" if dev is None else format_deg(dev.max_deg)


def check_rows(checks: Sequence[EquationCheck]) -> list[dict[str, str]]:
    """One row of strings per equation: the verification table."""
    rows = []
    for check in checks:
        verdict: str = check.verdict
        if check.corrected is not None:
            verdict += f" (corrected: {check.corrected_verdict})"
        diagnosis = check.printed.diagnosis
        if check.corrected is not None and check.corrected.diagnosis:
            diagnosis += f" | corrected: {check.corrected.diagnosis}"
        rows.append(
            {
                "equation": check.number,
                "domain": check.domain_text,
                "tested": f"{check.domain_tested}; {check.method}, {check.n_terms}",
                "printed_deg": format_deg(check.printed.max_deg),
                "corrected_deg": _dev_cell(check.corrected),
                "verdict": verdict,
                "diagnosis": diagnosis,
            }
        )
    return rows


@dataclass(frozen=True)
class Erratum:
    """An equation whose printed form fails and whose corrected form passes."""

    number: str
    printed: str
    corrected: str
    diagnosis: str


def errata(checks: Sequence[EquationCheck]) -> list[Erratum]:
    """The errata, selected by the computed verdicts (not by hand)."""
    out = []
    for check in checks:
        entry = EQUATIONS[check.eq_id]
        if check.printed.passed or check.corrected is None or not check.corrected.passed:
            continue
        assert entry.corrected_formula is not None
        out.append(
            Erratum(
                number=check.number,
                printed=entry.printed_formula.text,
                corrected=entry.corrected_formula.text,
                diagnosis=check.printed.diagnosis,
            )
        )
    return out


def _param_text(study: TruncationStudy, value: float) -> str:
    if study.parameter in ("phi_s", "phi_c"):
        return f"{math.degrees(value):.4g}°"
    return f"{value:.4g}"


def truncation_rows(audit: PaperAudit) -> list[dict[str, str]]:
    """Where the 15-term truncation stops being enough, per geometric series."""
    rows = []
    for study in audit.truncation:
        lo, hi = study.values[0], study.values[-1]
        limits = ", ".join(_param_text(study, v) for v in study.limits) or "never in range"
        rows.append(
            {
                "equation": f"({study.eq_id})",
                "parameter": study.parameter,
                "range": f"[{_param_text(study, lo)}, {_param_text(study, hi)}]",
                "max_error_deg": format_deg(float(np.max(study.error_deg))),
                "limits": limits,
            }
        )
    return rows


def course_rows(audit: PaperAudit) -> list[dict[str, str]]:
    """The fitted course functions (the paper's method) with their SSE."""
    rows = []
    for course in audit.courses:
        best = course.fit_fft.best
        rows.append(
            {
                "course": course.label,
                "paper_family": course.paper_family or "(not named)",
                "best_fft": best.family,
                "best_exact": course.fit_exact.best.family,
                "expression": best.expression(digits=5),
                "sse_fit_fft": f"{best.sse:.3g}",
                "sse_fit_exact": f"{course.fit_exact.best.sse:.3g}",
                "sse_formula_fft": f"{course.sse_formula_vs_fft:.3g}",
                "sse_formula_exact": f"{course.sse_formula_vs_exact:.3g}",
                "recovered": (
                    "n/a" if course.paper_family is None
                    else "yes" if course.fit_exact.best.family.startswith(course.paper_family)
                    else "no"
                ),
            }
        )
    return rows


def sse_rows(audit: PaperAudit) -> list[dict[str, str]]:
    """The paper's SSE bounds against the SSE achieved on our grid (deg^2)."""
    return [
        {
            "group": f"parameters of eqs. {claim.group}",
            "paper": f"< {claim.paper_bound:.3g}",
            "fit_fft": f"{claim.fit_fft_max:.3g}",
            "fit_exact": f"{claim.fit_exact_max:.3g}",
            "formula_fft": f"{claim.formula_vs_fft_max:.3g}",
            "formula_exact": f"{claim.formula_vs_exact_max:.3g}",
            "holds": "yes" if claim.fit_fft_max < claim.paper_bound else "no",
        }
        for claim in audit.sse
    ]


def _grid_text() -> str:
    from quaderr.paper.claims import N_COURSE, N_FFT

    return (
        f"each course has {N_COURSE} parameter values (k log-spaced in [0.1, 10]; phi_s in "
        "[1°, 89°]; A0 in [-0.95, 0.95] and [1.05, 5]; Delta_c in [-0.9, 5]; A1 = B1 = 1); "
        f"the FFT method uses N = {N_FFT} samples of atan2 per period; SSE in deg² with y in "
        "degrees (x in degrees for phi_s)"
    )


def _plain(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    return value


def audit_json(audit: PaperAudit) -> str:
    """The audit as JSON (degrees, with the threshold stated)."""

    def dev(d: Deviation | None) -> dict[str, Any] | None:
        if d is None:
            return None
        return {
            "max_deg": _plain(d.max_deg),
            "vs_exact_deg": _plain(d.vs_exact_deg),
            "vs_brute_force_deg": _plain(d.vs_brute_deg),
            "passed": d.passed,
            "diagnosis": d.diagnosis,
            "worst_params": d.worst,
        }

    payload = {
        "pass_threshold_deg": PASS_DEG,
        "n_terms": audit.n_terms if audit.n_terms is not None else "auto",
        "equations": [
            {
                "id": c.eq_id,
                "equation": c.number,
                "description": c.description,
                "domain": c.domain_text,
                "domain_tested": c.domain_tested,
                "method": c.method,
                "terms": c.n_terms,
                "verdict": c.verdict,
                "printed": dev(c.printed),
                "corrected": dev(c.corrected),
            }
            for c in audit.checks
        ],
        "truncation_15_terms": {
            "tolerance_deg": audit.truncation[0].tolerance_deg if audit.truncation else None,
            "fig7_k_1.1_max_error_deg": audit.fig7_max_deg,
            "fig7_k_1.1_max_amplitude_difference_deg": audit.fig7_amplitude_deg,
            "series": [
                {
                    "equation": s.eq_id,
                    "parameter": s.parameter,
                    "range": [float(s.values[0]), float(s.values[-1])],
                    "max_error_deg": float(np.max(s.error_deg)),
                    "crossings": list(s.limits),
                }
                for s in audit.truncation
            ],
        },
        "courses": course_rows(audit),
        "sse_claims": sse_rows(audit),
        "sse_grid": _grid_text(),
    }
    return json.dumps(payload, indent=2, ensure_ascii=False)


def figure_csv(data: FigureData) -> str:
    """The data behind one figure, long format: panel, curve, role, x, y."""
    lines = ["panel,curve,role,x,y"]
    for index, panel in enumerate(data.panels, start=1):
        for curve in panel.curves:
            label = curve.label.replace('"', "'")
            for x, y in zip(np.asarray(curve.x), np.asarray(curve.y), strict=True):
                lines.append(f'{index},"{label}",{curve.role},{x:.17g},{y:.17g}')
    return "\n".join(lines) + "\n"


def course_csv(course: CourseCheck) -> str:
    """The data of one course: x, exact, FFT, formula and best fit (degrees)."""
    best = course.fit_fft.best.predict(course.x)
    lines = ["x,exact_deg,fft_deg,formula_deg,best_fit_deg"]
    for row in zip(course.x, course.y_exact_deg, course.y_fft_deg, course.y_formula_deg, best,
                   strict=True):
        lines.append(",".join(f"{v:.17g}" for v in row))
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- Markdown
def _md_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    def cell(text: str) -> str:
        return str(text).replace("|", "\\|").replace("\n", " ")

    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(cell(c) for c in row) + " |" for row in rows]
    return "\n".join(out)


_CHECK_HEADERS = ("Eq.", "Domain tested", "Printed max dev (deg)", "Corrected max dev (deg)",
                  "Verdict", "Diagnosis")


def _check_table_rows(audit: PaperAudit) -> list[list[str]]:
    return [
        [r["equation"], r["tested"], r["printed_deg"], r["corrected_deg"], r["verdict"],
         r["diagnosis"]]
        for r in check_rows(audit.checks)
    ]


def _summary(audit: PaperAudit) -> str:
    total = len(audit.checks)
    ok = sum(c.printed.passed for c in audit.checks)
    fixed = sum((not c.printed.passed) and bool(c.corrected and c.corrected.passed)
                for c in audit.checks)
    return (
        f"{ok} of {total} claims hold as printed; {fixed} fail as printed and pass once "
        f"corrected; {total - ok - fixed} fail without a passing correction. "
        f"PASS means a deviation below {PASS_DEG:g} deg."
    )


def markdown_report(audit: PaperAudit, figures: Sequence[tuple[str, str]]) -> str:
    """The report as Markdown; ``figures`` are ``(caption, relative PNG path)`` pairs."""
    parts = [
        "# quaderr: reproduction and audit of the paper",
        "",
        "M. Alič, *The course of error due to distortion of input signal to the atan2 "
        "function*. Every number below is computed by `quaderr reproduce`.",
        "",
        "## Verification table",
        "",
        _summary(audit),
        "",
        _md_table(_CHECK_HEADERS, _check_table_rows(audit)),
        "",
        "## Errata",
        "",
    ]
    for item in errata(audit.checks):
        parts += [
            f"- **{item.number}**: {item.diagnosis}.",
            f"  - printed: `{item.printed}`",
            f"  - corrected: `{item.corrected}`",
        ]
    typos = [(e.number, e.typos) for e in EQUATIONS.values() if e.typos]
    if typos:
        parts += ["", "Typographic slips without numeric effect:", ""]
        parts += [f"- {number}: {text}" for number, text in typos]
    parts += [
        "",
        "## Numerical claims",
        "",
        "### 15-term truncation (Section 3, Fig. 7)",
        "",
        f"At k = 1.1 the 15-term eq. (13) differs from atan2 by at most "
        f"{audit.fig7_max_deg:.3g} deg; the FFT amplitudes of predicted and actual error differ "
        f"by at most {audit.fig7_amplitude_deg:.3g} deg. The truncation error grows with the "
        "distortion as below (corrected series, A1 = 1); 'crossings' are where 15 terms stop "
        f"being enough for {audit.truncation[0].tolerance_deg:g} deg."
        if audit.truncation else "",
        "",
        _md_table(("Eq.", "Parameter", "Range", "Max error (deg)", "Crossings"),
                  [list(r.values()) for r in truncation_rows(audit)]),
        "",
        "### Sum-squared error of the fits (Section 2)",
        "",
        f"The paper gives no grid. Grid used here: {_grid_text()}.",
        "",
        _md_table(("Group", "Paper", "Best fit, FFT data", "Best fit, exact data",
                   "Exact formula vs FFT data", "Exact formula vs exact data", "Bound holds"),
                  [list(r.values()) for r in sse_rows(audit)]),
        "",
        "## The paper's method: sweep, FFT, fit",
        "",
        "Each course is swept, transformed and fitted with every family of `fit_course`; the "
        "best family by SSE is compared with the family the paper names.",
        "",
        _md_table(("Course", "Paper", "Best (FFT data)", "Best (exact data)",
                   "Fitted function (FFT data)", "SSE fit FFT", "SSE fit exact",
                   "SSE formula vs FFT", "SSE formula vs exact", "Paper's family recovered"),
                  [list(r.values()) for r in course_rows(audit)]),
        "",
        "## Figures",
        "",
    ]
    for caption, path in figures:
        parts += [f"### {caption}", "", f"![{caption}]({path})", ""]
    return "\n".join(parts) + "\n"


# ---------------------------------------------------------------- HTML
def _html_table(headers: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in headers)
    body = []
    for row in rows:
        cells = []
        for c in row:
            cls = ""
            if c.startswith("PASS"):
                cls = ' class="pass"'
            elif c.startswith("FAIL"):
                cls = ' class="fail"'
            cells.append(f"<td{cls}>{html.escape(str(c))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


_CSS = """
body{font-family:system-ui,sans-serif;max-width:1200px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:0.82em;margin:1em 0}
th,td{border:1px solid #ccc;padding:3px 6px;vertical-align:top}
th{background:#f0f0f0} td.pass{color:#176317;font-weight:600} td.fail{color:#a11;font-weight:600}
code{background:#f5f5f5;padding:1px 3px} img{max-width:100%;border:1px solid #ddd}
"""


def html_report(audit: PaperAudit, figures: Sequence[tuple[str, bytes]]) -> str:
    """Self-contained HTML: the same content as Markdown, PNGs embedded as base64."""
    esc = html.escape
    parts = [
        "<!DOCTYPE html><html><head><meta charset='utf-8'>",
        "<title>quaderr: reproduction and audit of the paper</title>",
        f"<style>{_CSS}</style></head><body>",
        "<h1>quaderr: reproduction and audit of the paper</h1>",
        "<p>M. Alič, <i>The course of error due to distortion of input signal to the atan2 "
        "function</i>. Every number below is computed by <code>quaderr reproduce</code>.</p>",
        "<h2>Verification table</h2>",
        f"<p>{esc(_summary(audit))}</p>",
        _html_table(_CHECK_HEADERS, _check_table_rows(audit)),
        "<h2>Errata</h2><ul>",
    ]
    for item in errata(audit.checks):
        parts.append(
            f"<li><b>{esc(item.number)}</b>: {esc(item.diagnosis)}.<br>printed: "
            f"<code>{esc(item.printed)}</code><br>corrected: <code>{esc(item.corrected)}</code>"
            "</li>"
        )
    parts.append("</ul>")
    typos = [(e.number, e.typos) for e in EQUATIONS.values() if e.typos]
    if typos:
        parts.append("<p>Typographic slips without numeric effect:</p><ul>")
        parts += [f"<li>{esc(n)}: {esc(t)}</li>" for n, t in typos]
        parts.append("</ul>")
    tol = audit.truncation[0].tolerance_deg if audit.truncation else 1e-3
    parts += [
        "<h2>Numerical claims</h2><h3>15-term truncation (Section 3, Fig. 7)</h3>",
        f"<p>At k = 1.1 the 15-term eq. (13) differs from atan2 by at most "
        f"{audit.fig7_max_deg:.3g} deg; the FFT amplitudes differ by at most "
        f"{audit.fig7_amplitude_deg:.3g} deg. Crossings: where 15 terms stop being enough "
        f"for {tol:g} deg.</p>",
        _html_table(("Eq.", "Parameter", "Range", "Max error (deg)", "Crossings"),
                    [list(r.values()) for r in truncation_rows(audit)]),
        "<h3>Sum-squared error of the fits (Section 2)</h3>",
        f"<p>The paper gives no grid. Grid used here: {esc(_grid_text())}.</p>",
        _html_table(("Group", "Paper", "Best fit, FFT data", "Best fit, exact data",
                     "Exact formula vs FFT data", "Exact formula vs exact data", "Bound holds"),
                    [list(r.values()) for r in sse_rows(audit)]),
        "<h2>The paper's method: sweep, FFT, fit</h2>",
        _html_table(("Course", "Paper", "Best (FFT data)", "Best (exact data)",
                     "Fitted function (FFT data)", "SSE fit FFT", "SSE fit exact",
                     "SSE formula vs FFT", "SSE formula vs exact", "Paper's family recovered"),
                    [list(r.values()) for r in course_rows(audit)]),
        "<h2>Figures</h2>",
    ]
    for caption, png in figures:
        data = base64.b64encode(png).decode("ascii")
        parts.append(
            f"<h3>{esc(caption)}</h3><img alt='{esc(caption)}' src='data:image/png;base64,{data}'>"
        )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
