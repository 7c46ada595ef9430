"""HTML fragments of the explorer's text views, built from a :class:`Snapshot` (no Panel).

The metric values carry ``data-testid`` attributes (``metric-peak``, ``metric-peak-to-peak``,
``metric-rms``, ``metric-dc``): plain numbers in degrees with nine significant digits, whatever
unit the rest of the table shows.  The winding class carries ``data-testid="winding-class"``.
"""

from __future__ import annotations

import html
import math

from quaderr.explore.compute import Snapshot
from quaderr.explore.state import UNITS

__all__ = [
    "METRICS",
    "attribution_html",
    "error_html",
    "metrics_html",
    "paper_html",
    "spectrum_html",
]

#: (attribute of ErrorMetrics, label, data-testid).
METRICS: tuple[tuple[str, str, str], ...] = (
    ("peak", "peak |eps|", "metric-peak"),
    ("peak_to_peak", "peak-to-peak", "metric-peak-to-peak"),
    ("rms", "rms", "metric-rms"),
    ("dc", "DC (mean)", "metric-dc"),
)

#: Significant digits of the degree values carrying the data-testid attributes.
DEGREE_DIGITS = 9

_DEG = 180.0 / math.pi


def _e(text: object) -> str:
    return html.escape(str(text), quote=True)


def _percent(share: float, digits: int) -> str:
    """``100 share`` with the given decimals, without a minus sign on a rounded zero."""
    text = f"{100.0 * share:.{digits}f}"
    return text.lstrip("-") if float(text) == 0.0 else text


def metrics_html(snap: Snapshot, unit: str) -> str:
    """Table of peak, peak-to-peak, rms and DC in ``unit`` and in degrees, and the class."""
    factor = UNITS[unit]
    rows = []
    for name, label, testid in METRICS:
        value = snap.metric(name)
        rows.append(
            f"<tr><td>{_e(label)}</td><td class='num'>{value * factor:.6g}</td>"
            f"<td class='num' data-testid='{testid}'>{value * _DEG:.{DEGREE_DIGITS}g}</td></tr>"
        )
    return (
        "<table class='qx-table'><thead><tr><th>exact error</th>"
        f"<th>{_e(unit)}</th><th>deg (9 digits)</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
        f"<p class='qx-winding' data-testid='winding-class'>{_e(snap.winding_text)}</p>"
    )


def spectrum_html(snap: Snapshot, unit: str) -> str:
    """Table of the DC and ``C_n``, ``phi_n`` (sine convention) in ``unit`` and degrees."""
    factor = UNITS[unit]
    spec = snap.spectrum
    rows = [f"<tr><td>DC</td><td class='num'>{float(spec.dc) * factor:.6g}</td><td></td></tr>"]
    for n, amplitude, phase in zip(spec.orders, spec.amplitude, spec.phase, strict=True):
        rows.append(f"<tr><td>{int(n)}</td><td class='num'>{float(amplitude) * factor:.6g}</td>"
                    f"<td class='num'>{math.degrees(float(phase)):.2f}</td></tr>")
    return (
        "<table class='qx-table' data-testid='spectrum-table'><thead><tr><th>n</th>"
        f"<th>C_n ({_e(unit)})</th><th>phi_n (deg)</th></tr></thead>"
        f"<tbody>{''.join(rows)}</tbody></table>"
        "<p class='qx-small'>eps = DC + sum C_n sin(n theta + phi_n)</p>"
    )


def attribution_html(snap: Snapshot, unit: str) -> str:
    """The contributions of the causes: share of the mean-square error, rms, peak-to-peak."""
    factor = UNITS[unit]
    att = snap.attribution
    if att.total_rms == 0.0:
        return "<p data-testid='attribution'>no error to attribute (apart from a constant)</p>"
    rows = []
    for item in att.ranked():
        dominant = ", ".join(f"n={n}" for n, _ in item.dominant)
        rows.append(
            f"<tr><td>{_e(item.label)}</td><td class='num'>{_percent(item.share, 1)} %</td>"
            f"<td class='num'>{item.rms * factor:.4g}</td>"
            f"<td class='num'>{item.peak_to_peak * factor:.4g}</td><td>{_e(dominant)}</td></tr>"
        )
    sentences = "".join(
        f"<li>{_percent(item.share, 0)} % of the mean-square error comes from the "
        f"{_e(item.label)}</li>" for item in att.ranked()[:3]
    )
    return (
        f"<ul data-testid='attribution'>{sentences}</ul>"
        "<table class='qx-table'><thead><tr><th>cause</th><th>share</th>"
        f"<th>rms ({_e(unit)})</th><th>p-p ({_e(unit)})</th><th>main harmonics</th></tr>"
        f"</thead><tbody>{''.join(rows)}</tbody></table>"
        "<p class='qx-small'>each cause alone on an ideal sensor; shares of the mean-square "
        "error, mean removed</p>"
    )


def paper_html(snap: Snapshot) -> str:
    """The applicable paper equation (printed and corrected) or why none applies."""
    match = snap.paper
    if match.eq_id is None:
        return (f"<p data-testid='paper-equation' data-eq=''>No paper equation: "
                f"{_e(match.reason)}.</p>")
    if match.has_correction:
        formulas = (f"<p>printed: <code>{_e(match.printed_text)}</code></p>"
                    f"<p>corrected: <code>{_e(match.corrected_text)}</code></p>")
    else:
        formulas = f"<p>printed (correct): <code>{_e(match.printed_text)}</code></p>"
    label = _e(f"eq. {match.number}")
    reason = _e(match.reason).replace(label, f"<b>{label}</b>", 1)
    return (f"<p data-testid='paper-equation' data-eq='{_e(match.eq_id)}'>{reason}.</p>"
            f"{formulas}")


def error_html(messages: tuple[str, ...] | list[str]) -> str:
    """The refused-input message box (empty when there is nothing to refuse)."""
    if not messages:
        return ""
    items = "".join(f"<li>{_e(m)}</li>" for m in messages)
    return (f"<div class='qx-error' role='alert' data-testid='input-error'>"
            f"<b>Refused:</b><ul>{items}</ul></div>")
