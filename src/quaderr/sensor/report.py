"""Text reports of a :class:`~quaderr.sensor.analysis.SensorAnalysis`: JSON, Markdown and HTML.

Every function returns a string and never prints or writes; figures are passed in (file names
for Markdown, PNG bytes for the self-contained HTML).  Angles are reported in degrees, signal
parameters in recording units.
"""

from __future__ import annotations

import base64
import html
import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from quaderr._version import __version__
from quaderr.sensor.analysis import SensorAnalysis

__all__ = [
    "FIGURES",
    "FRONT_END_FIGURES",
    "FrontEndSection",
    "corrected_error_text",
    "front_end_sections",
    "noise_floor_text",
    "predicted_error_text",
    "results_dict",
    "to_html",
    "to_json",
    "to_markdown",
]

_DEG = 180.0 / math.pi

#: Figure keys and captions, in report order.
FIGURES: dict[str, str] = {
    "lissajous": "Lissajous figure with the fitted ellipse and harmonic model",
    "error": "Angle error: measured, predicted from the estimated distortion, after correction",
    "spectrum": "Error spectrum before and after correction",
    "attribution": "Attribution of the mean-square angle error",
}


#: Front-end figure keys and captions (``analyze --periods-per-turn``, ``--window``).
FRONT_END_FIGURES: dict[str, str] = {
    "periods": "Error spectrum against the mechanical angle, the multiples of N marked",
    "drift": "Parameters of the windows against time, with their standard errors",
}

#: The section that shows each front-end figure.
_FRONT_END_FIGURE_OF = {"Many periods per turn": "periods", "Drifting parameters": "drift"}

#: One front-end section: its title, its table rows and its sentences.
FrontEndSection = tuple[str, list[tuple[str, str]], list[str]]


def _is_angle(name: str) -> bool:
    return name.endswith("phase") or name in ("reference_offset", "phase_difference")


def _fmt(name: str, value: float, err: float | None) -> tuple[str, str]:
    if _is_angle(name):
        shown = f"{value * _DEG:.4f} deg"
        sd = f"{err * _DEG:.2g} deg" if err is not None else ""
    else:
        shown = f"{value:.6g}"
        sd = f"{err:.2g}" if err is not None else ""
    return shown, sd


def _parameter_rows(fit: Any) -> list[tuple[str, str, str]]:
    values = fit.values()
    rows = []
    for name in (*fit.parameter_names, "amplitude_ratio", "phase_difference"):
        if name in values:
            shown, sd = _fmt(name, values[name], fit.stderr.get(name))
            rows.append((name, shown, sd))
    return rows


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _fit_dict(fit: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "distortion": fit.distortion.describe(),
        "values": fit.values(),
        "stderr": dict(fit.stderr),
        "parameter_names": list(fit.parameter_names),
        "covariance": np.asarray(fit.covariance).tolist(),
        "noise_rms": fit.noise_rms,
        "angle_noise_rms_rad": fit.angle_noise_rms,
        "warnings": list(fit.warnings),
        "undetermined": list(fit.undetermined),
    }
    for key in ("harmonics", "direction", "reference_offset", "criterion", "arc_coverage",
                "confounded"):
        if hasattr(fit, key):
            out[key] = getattr(fit, key)
    return out


def _deg(value: Any, digits: int = 4) -> str:
    return "n/a" if value is None else f"{float(value) * _DEG:.{digits}f} deg"


def _deg_err(value: Any) -> str:
    return f"{float(value) * _DEG:.2g} deg"


def _pm(value: Any, err: Any, digits: str = ".4g") -> str:
    shown = f"{float(value):{digits}}"
    return shown if err is None or not math.isfinite(float(err)) else (
        f"{shown} +- {float(err):.2g}")


def _bias_section(bias: Mapping[str, Any]) -> FrontEndSection:
    removed = bool(bias.get("removed"))
    rows = [
        ("centre found (cos, sin)",
         f"({_pm(bias['cos_centre'], bias.get('cos_centre_stderr'))}, "
         f"{_pm(bias['sin_centre'], bias.get('sin_centre_stderr'))}) recording units"),
        ("offsets over the amplitude", f"{float(bias['offset_ratio']):.3f}"),
        ("zero point inside the Lissajous curve", "yes" if bias["origin_inside"] else "no"),
        ("handled", "removed: every figure above is that of the centred signals; the "
                    "calibration includes the centre, so correct works on the raw signals"
         if removed else "kept in the figures (--no-centre)"),
    ]
    return ("Front-end bias", rows, [str(bias["reason"])])


def _common_mode_section(common: Mapping[str, Any]) -> FrontEndSection:
    rows: list[tuple[str, str]] = []
    pairs = common.get("pairs") or {}
    for name, cm in pairs.items():
        rows.append((f"{name} pair: mean", _pm(cm["mean"], cm.get("mean_stderr"), ".6g")))
        ripple = ", ".join(f"k={k}: {_pm(a, e, '.3g')}" for k, (a, e) in
                           enumerate(zip(cm["ripple"], cm["ripple_stderr"], strict=True),
                                     start=1))
        rows.append((f"{name} pair: ripple at harmonic k of the angle", ripple))
        rows.append((f"{name} pair: residual rms", f"{float(cm['noise_rms']):.3g}"))
    if not pairs and common.get("means") is not None:
        rows.append(("means (sin, cos)", ", ".join(f"{float(m):.6g}" for m in common["means"])))
    return ("Differential pairs: the common mode", rows, [str(common["diagnosis"])])


def _periods_section(p: Mapping[str, Any]) -> FrontEndSection:
    amplitude = dict(zip(p["orders"], p["amplitude"], strict=True))
    stderr = dict(zip(p["orders"], p["amplitude_stderr"], strict=True))
    rows = [
        ("periods per turn N", str(p["periods_per_turn"])),
        ("electrical error (multiples of N)", f"{_deg(p['electrical_rms'])} rms, mechanical"),
        ("eccentricity (order 1)", f"{_deg(p['eccentricity'])} +- "
                                   f"{_deg_err(p['eccentricity_stderr'])}"),
        ("period-to-period spread", f"{_deg(p['spread_rms'])} rms"),
        ("after calibration per period", f"{_deg(p['after_period'])} rms"),
        ("after calibration per turn", f"{_deg(p['after_turn'])} rms"),
    ]
    for order, cause in p.get("marked", []):
        if order in amplitude:
            rows.append((f"order {order} ({cause})",
                         f"{_deg(amplitude[order])} +- {_deg_err(stderr[order])}"))
    return ("Many periods per turn", rows,
            ["The electrical model is fitted per period (against N times the reference); the "
             "spectrum against the mechanical angle marks the multiples of N as in vendor "
             "tables."])


def _quantisation_section(q: Mapping[str, Any],
                          analysis: SensorAnalysis | None) -> FrontEndSection:
    rows = []
    for name in ("sin", "cos"):
        g = q.get(name)
        if g is None:
            continue
        if g.get("coarse"):
            rows.append((f"{name} ADC", f"{g['levels_spanned']} levels spanned "
                                        f"({g['levels_used']} used), step {float(g['step']):.4g}"))
        else:
            rows.append((f"{name} ADC", "no coarse grid"))
    sentences = []
    noise = analysis.noise if analysis is not None else None
    if noise is not None and noise.quantisation_rms is not None:
        rows.append(("rounding noise, projected onto the angle",
                     f"{_deg(noise.quantisation_rms)} rms (Delta^2/12 per channel)"))
        rows.append(("noise floor", f"{_deg(noise.angle_rms)} rms"))
        rows.append(("analogue rest", f"{_deg(noise.analog_rms)} rms"))
        sentences.append(
            "The floor is the fit residuals projected onto the angle; they hold the rounding "
            "noise, so it is not added again."
            if not noise.raised_to_quantisation else
            "The residuals hold less than the rounding noise alone (the model followed part of "
            "the rounding pattern), so the floor is the rounding noise.")
    elif q.get("angle_noise_rms") is not None:
        rows.append(("rounding noise, projected onto the angle",
                     f"{_deg(q['angle_noise_rms'])} rms (Delta^2/12 per channel)"))
    return ("Coarse ADC", rows, sentences)


def _time_section(t: Mapping[str, Any]) -> FrontEndSection:
    separation = [float(v) for v in t["separation"]]
    rows = [
        ("speed model", f"{t['basis']} of order {t['order']} in time"),
        ("turns recorded", f"{float(t['turns']):.2f}"),
        ("separation per harmonic (1 - R^2)", ", ".join(f"{v:.3f}" for v in separation)),
        ("fit residual", f"{_deg(t['residual_rms'])} rms = "
                         f"{float(t['residual_rms']) / float(t['noise_floor']):.2f} x the "
                         "noise floor" if float(t["noise_floor"]) > 0 else
                         _deg(t["residual_rms"])),
    ]
    if t.get("rms_time_based") is not None:
        rows.append(("checked on the recorded reference",
                     f"time-based {_deg(t['rms_time_based'])} rms, reference-based "
                     f"{_deg(t['rms_reference_based'])} rms"))
    return ("Time as the reference", rows, [str(t.get("sentence", ""))] if t.get("sentence")
            else [])


def _windows_section(w: Mapping[str, Any]) -> FrontEndSection:
    rows = [("windows", str(w["n_windows"]))]
    for name, item in (w.get("parameters") or {}).items():
        scale = _DEG if "phase" in name else 1.0
        unit = " deg" if scale != 1.0 else ""
        rows.append((name, (
            f"{item['min'] * scale:.5g} .. {item['max'] * scale:.5g}{unit} "
            f"(median stderr {item['stderr_median'] * scale:.2g}{unit}); chi-square "
            f"{item['chi2']:.3g}, p = {item['p_value']:.2g}"
            + (": drifts" if name in w["drifting"] else ""))))
    return ("Drifting parameters", rows, [str(w["sentence"])] if w.get("sentence") else [])


def _displacement_section(d: Mapping[str, Any]) -> FrontEndSection:
    passes = "double pass, lambda / (4 pi) per rad" if d["passes"] == 2 else (
        "single pass, lambda / (2 pi) per rad")
    return ("Displacement", [("total", f"{float(d['total']):.6g} (unit of the wavelength)"),
                             ("wavelength", f"{float(d['wavelength']):.6g}"),
                             ("interferometer", passes)], [])


def front_end_sections(facts: Mapping[str, Any],
                       analysis: SensorAnalysis | None = None) -> list[FrontEndSection]:
    """The front-end facts of ``quaderr analyze`` as report sections (those present).

    Parameters
    ----------
    facts : mapping
        What ``frontend.json`` holds: ``bias``, ``common_mode``, ``periods``,
        ``quantisation``, ``time_reference``, ``windows``, ``displacement`` (each optional).
    analysis : SensorAnalysis, optional
        For the noise floor and its rounding component.

    Returns
    -------
    list of (title, rows, sentences)
        Numbers formatted (angles in degrees); a bias only when one was found.
    """
    sections: list[FrontEndSection] = []
    bias = facts.get("bias")
    if bias and bias.get("is_bias"):
        sections.append(_bias_section(bias))
    if facts.get("common_mode"):
        sections.append(_common_mode_section(facts["common_mode"]))
    if facts.get("periods"):
        sections.append(_periods_section(facts["periods"]))
    if facts.get("quantisation"):
        sections.append(_quantisation_section(facts["quantisation"], analysis))
    if facts.get("time_reference"):
        sections.append(_time_section(facts["time_reference"]))
    if facts.get("windows"):
        sections.append(_windows_section(facts["windows"]))
    if facts.get("displacement"):
        sections.append(_displacement_section(facts["displacement"]))
    return sections


def noise_floor_text(analysis: SensorAnalysis) -> str:
    """What the noise floor is, how it was projected onto the angle, and how to read it."""
    noise = analysis.noise
    floor = noise.angle_rms * _DEG
    spread = 100.0 / math.sqrt(2.0 * noise.degrees_of_freedom)
    if noise.along_curve_rms is None:
        return (
            f"Noise floor {floor:.4f} deg rms: {noise.method}.{_rounding_text(analysis)} "
            "Without a reference no corrected error is measured."
        )
    text = (
        f"Noise floor {floor:.4f} deg rms (an estimate, uncertain by about {spread:.1f} %): "
        f"{noise.method}. The per-channel noise over the amplitude, "
        f"{noise.isotropic_angle_rms * _DEG:.4f} deg, equals the floor only for noise of one "
        "size in every direction; here the residual across the curve is "
        f"{noise.across_curve_rms:.3g} rms and along it {noise.along_curve_rms:.3g} "
        f"(recording units), and the Sin and Cos residuals are correlated "
        f"({noise.channel_correlation:.2f}), so the per-channel figure "
        + ("overstates" if noise.isotropic_angle_rms > noise.angle_rms else "understates")
        + " the floor."
    )
    text += _rounding_text(analysis)
    cv = analysis.out_of_sample
    if cv is not None:
        n = cv.n_samples
        p = 2 * cv.in_sample_harmonics + 1
        train = n * (cv.folds - 1) / cv.folds
        text += (
            f" In sample the corrected error is {cv.rms_in_sample * _DEG:.4f} deg rms: the fit "
            f"of p = {p} coefficients per channel has absorbed part of the noise of its own "
            f"samples (expected floor x sqrt((N - p)/N) = "
            f"{floor * math.sqrt(max(n - p, 0) / n):.4f} deg). Out of sample it is "
            f"{cv.rms_out_of_sample * _DEG:.4f} deg rms (expected about floor x "
            f"sqrt(1 + p/N_train) = {floor * math.sqrt(1 + p / train):.4f} deg)."
        )
    return text


def _rounding_text(analysis: SensorAnalysis) -> str:
    noise = analysis.noise
    if noise.quantisation_rms is None or noise.adc_steps is None:
        return ""
    steps = ", ".join(f"{name} {step:.4g}" for name, step in zip(("sin", "cos"), noise.adc_steps,
                                                                 strict=True) if step > 0)
    residual = noise.angle_rms if noise.residual_rms is None else noise.residual_rms
    analogue = noise.analog_rms or 0.0
    return (
        f" Coarse ADC (step {steps}): its rounding alone, Delta^2/12 per channel projected "
        f"onto the angle, is {noise.quantisation_rms * _DEG:.4f} deg rms; the residual floor "
        f"is {residual * _DEG:.4f} deg and the analogue rest {analogue * _DEG:.4f} deg"
        + (", so the floor is the rounding noise." if noise.raised_to_quantisation
           else " (the rounding is in the residuals and is not added again).")
        + (" The analogue noise is below half an ADC step, too little to dither the rounding:"
           " the rounding is then a fixed function of the signal, and the fitted parameters"
           " can be off by more than their standard errors." if noise.rounding_undithered
           else "")
    )


def corrected_error_text(analysis: SensorAnalysis) -> str | None:
    """The corrected error out of sample (the figure to quote) and in sample, one line."""
    cv = analysis.out_of_sample
    if cv is None:
        return None
    return (
        f"{cv.rms_out_of_sample * _DEG:.4f} deg rms, {cv.peak_out_of_sample * _DEG:.4f} deg "
        f"peak out of sample (interleaved {cv.folds}-fold); in sample "
        f"{cv.rms_in_sample * _DEG:.4f} deg rms, {cv.peak_in_sample * _DEG:.4f} deg peak"
    )


def predicted_error_text(analysis: SensorAnalysis) -> str:
    """The error the fitted distortion predicts (exact), peak and rms about its mean."""
    p = analysis.predicted_exact
    which = "harmonic" if analysis.harmonic is not None else "ellipse"
    return (
        f"{p.peak * _DEG:.4f} deg peak, {p.rms * _DEG:.4f} deg rms, "
        f"{p.peak_to_peak * _DEG:.4f} deg p-p (exact, from the fitted {which} distortion; "
        "mean removed)"
    )


def results_dict(analysis: SensorAnalysis) -> dict[str, Any]:
    """All results as plain JSON-ready Python objects (angles in radians, suffix ``_rad``)."""
    rec = analysis.recording
    out: dict[str, Any] = {
        "quaderr_version": __version__,
        "source": rec.source,
        "n_samples": rec.n_samples,
        "skipped_samples": rec.skipped,
        "has_reference": rec.reference is not None,
        "metadata": dict(rec.metadata),
        "ellipse_fit": _fit_dict(analysis.ellipse),
        "harmonic_fit": _fit_dict(analysis.harmonic) if analysis.harmonic else None,
        "error_fit": _fit_dict(analysis.error_fit) if analysis.error_fit else None,
        "noise_floor_rad": analysis.noise_floor,
        "noise_floor": {
            "angle_rms_rad": analysis.noise.angle_rms,
            "method": analysis.noise.method,
            "isotropic_angle_rms_rad": analysis.noise.isotropic_angle_rms,
            "along_curve_rms": analysis.noise.along_curve_rms,
            "across_curve_rms": analysis.noise.across_curve_rms,
            "channel_correlation": analysis.noise.channel_correlation,
            "degrees_of_freedom": analysis.noise.degrees_of_freedom,
            "residual_rms_rad": analysis.noise.residual_rms,
            "quantisation_rms_rad": analysis.noise.quantisation_rms,
            "analog_rms_rad": analysis.noise.analog_rms,
            "adc_steps": analysis.noise.adc_steps,
            "raised_to_quantisation": analysis.noise.raised_to_quantisation,
            "explanation": noise_floor_text(analysis),
        },
        "error_before_rad": vars(analysis.before) if analysis.before else None,
        "error_predicted_rad": vars(analysis.predicted),
        "error_predicted_exact_rad": vars(analysis.predicted_exact),
        "error_after_in_sample_rad": vars(analysis.after) if analysis.after else None,
        "error_after_out_of_sample_rad": _cv_dict(analysis),
        "improvement": analysis.improvement,
        "improvement_in_sample": analysis.improvement_in_sample,
        "prediction_rms_rad": analysis.prediction_rms,
        "prediction_over_noise": analysis.prediction_ratio,
        "spectrum_rad": {
            "harmonic": list(range(1, analysis.n_harmonics + 1)),
            "measured": analysis.spectrum_before.tolist(),
            "predicted": analysis.spectrum_predicted.tolist(),
            "after": analysis.spectrum_after.tolist(),
        },
        "attribution": {
            "total_rms_rad": analysis.attribution.total_rms,
            "total_peak_to_peak_rad": analysis.attribution.total_peak_to_peak,
            "mean_removed": analysis.attribution.remove_mean,
            "contributions": [
                {"name": c.name, "label": c.label, "share": c.share, "rms_rad": c.rms,
                 "peak_to_peak_rad": c.peak_to_peak,
                 "dominant_harmonics": [{"n": n, "amplitude_rad": a} for n, a in c.dominant]}
                for c in analysis.attribution.ranked()
            ],
            "sentences": list(analysis.attribution.sentences()),
        },
        "calibration": analysis.calibration.to_dict(),
        "warnings": list(analysis.warnings),
    }
    return dict(_plain(out))


def _cv_dict(analysis: SensorAnalysis) -> dict[str, Any] | None:
    cv = analysis.out_of_sample
    if cv is None:
        return None
    return {
        "scheme": cv.scheme,
        "folds": cv.folds,
        "block": cv.block,
        "fold_sizes": list(cv.fold_sizes),
        "fold_harmonics": list(cv.fold_harmonics),
        "rms": cv.rms_out_of_sample,
        "peak": cv.peak_out_of_sample,
        "rms_in_sample": cv.rms_in_sample,
        "peak_in_sample": cv.peak_in_sample,
        "fold_rms": list(cv.fold_rms),
    }


def to_json(analysis: SensorAnalysis) -> str:
    """``results.json``: :func:`results_dict` as indented JSON."""
    return json.dumps(results_dict(analysis), indent=2, allow_nan=False) + "\n"


def _summary_lines(analysis: SensorAnalysis) -> list[tuple[str, str]]:
    rec = analysis.recording
    rows = [("recording", rec.source), ("samples", f"{rec.n_samples}"
                                        + (f" ({rec.skipped} skipped)" if rec.skipped else ""))]
    if analysis.harmonic is not None:
        h = analysis.harmonic
        rows += [
            ("reference", f"counting direction {h.direction:+d}, zero offset "
                          f"{h.reference_offset * _DEG:.4f} deg"),
            ("signal harmonics K", f"{h.harmonics} ({h.criterion})"),
        ]
    rows.append(("noise floor", f"{analysis.noise_floor * _DEG:.4f} deg rms of angle "
                                "(see 'The noise floor')"))
    if analysis.before is not None:
        before = analysis.before
        rows.append(("error before correction", f"{before.rms * _DEG:.4f} deg rms, "
                                                f"{before.peak_to_peak * _DEG:.4f} deg p-p"))
    corrected = corrected_error_text(analysis)
    if corrected is not None:
        rows.append(("error after correction", corrected))
    if analysis.improvement is not None:
        rows.append(("improvement", f"{analysis.improvement:.2f}x in rms out of sample "
                                    f"({analysis.improvement_in_sample:.2f}x in sample)"))
    rows.append(("predicted error", predicted_error_text(analysis)))
    if analysis.prediction_rms is not None:
        rows.append(("measured - predicted", f"{analysis.prediction_rms * _DEG:.4f} deg rms = "
                                             f"{analysis.prediction_ratio:.2f} x noise floor"))
    else:
        rows.append(("measured error", "no reference: not measured"))
    rows.append(("calibration", f"{analysis.calibration.model} model"
                 + (f", K = {analysis.calibration.harmonics}"
                    if analysis.calibration.model == "harmonic" else "")))
    return rows


def _md_table(header: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _attribution_rows(analysis: SensorAnalysis) -> list[tuple[str, ...]]:
    return [
        (c.label, f"{c.share_percent:.1f} %", f"{c.rms * _DEG:.4f}",
         f"{c.peak_to_peak * _DEG:.4f}",
         ", ".join(f"n={n}: {a * _DEG:.4f}" for n, a in c.dominant))
        for c in analysis.attribution.ranked()
    ]


_ATTR_HEADER = ("cause", "share of mean-square error", "rms alone (deg)", "p-p alone (deg)",
                "dominant harmonics (deg)")


def to_markdown(analysis: SensorAnalysis, figures: Mapping[str, str] | None = None, *,
                front_end: Mapping[str, Any] | None = None) -> str:
    """``report.md``; ``figures`` maps figure keys to image file names.

    The keys are those of :data:`FIGURES` and :data:`FRONT_END_FIGURES`; ``front_end`` is what
    ``frontend.json`` holds (see :func:`front_end_sections`).
    """
    parts = ["# quaderr sensor analysis", ""]
    parts.append(_md_table(("", ""), [(k, v) for k, v in _summary_lines(analysis)]))
    for title, rows, sentences in front_end_sections(front_end or {}, analysis):
        parts += ["", f"## Front end: {title}", ""]
        if sentences:
            parts += [" ".join(sentences), ""]
        parts.append(_md_table(("", ""), rows))
        key = _FRONT_END_FIGURE_OF.get(title, "")
        if figures and key in figures:
            parts += ["", f"![{FRONT_END_FIGURES[key]}]({figures[key]})"]
    parts += ["", "## The noise floor", "", noise_floor_text(analysis)]
    if analysis.out_of_sample is not None:
        parts += ["", f"Out of sample: {analysis.out_of_sample.scheme}."]
    parts += ["", "## What causes the error", ""]
    parts += [f"- {s}." for s in analysis.attribution.sentences()]
    parts += ["", _md_table(_ATTR_HEADER, _attribution_rows(analysis)), ""]
    parts.append(
        "Each cause acts alone on an ideal sensor (exact model); the interaction is the rest. "
        "Shares are projections on the total error and sum to 100 %"
        + (" (mean error removed)." if analysis.attribution.remove_mean else ".")
    )
    for title, fit in (("Estimate against the reference (harmonic model)", analysis.harmonic),
                       ("Estimate from the signals alone (ellipse)", analysis.ellipse),
                       ("Estimate from the sensor's angle error alone", analysis.error_fit)):
        if fit is None:
            continue
        parts += ["", f"## {title}", ""]
        parts.append(_md_table(("parameter", "value", "standard error"), _parameter_rows(fit)))
        parts += ["", f"Noise: {fit.angle_noise_rms * _DEG:.4f} deg rms of angle. Not "
                      f"determined by these data: {', '.join(fit.undetermined)}."]
        confounded: tuple[str, ...] = getattr(fit, "confounded", ())
        if confounded:
            parts += ["", "Confounded to first order:", ""]
            parts += [f"- {line}" for line in confounded]
    if figures:
        parts += ["", "## Figures", ""]
        for key, caption in FIGURES.items():
            if key in figures:
                parts += [f"![{caption}]({figures[key]})", ""]
    if analysis.warnings:
        parts += ["", "## Warnings", ""] + [f"- {w}" for w in analysis.warnings]
    parts += ["", f"Generated by quaderr {__version__}."]
    return "\n".join(parts) + "\n"


def _html_table(header: tuple[str, ...], rows: Sequence[tuple[str, ...]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f"<td>{html.escape(str(c))}</td>" for c in row) + "</tr>" for row in rows
    )
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _html_figure(data: bytes, caption: str) -> str:
    encoded = base64.b64encode(data).decode("ascii")
    return (f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{encoded}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>")


def to_html(analysis: SensorAnalysis, images: Mapping[str, bytes] | None = None, *,
            front_end: Mapping[str, Any] | None = None) -> str:
    """``report.html``, self-contained, with ``images`` (PNG bytes by figure key) embedded.

    The keys are those of :data:`FIGURES` and :data:`FRONT_END_FIGURES`; ``front_end`` is what
    ``frontend.json`` holds (see :func:`front_end_sections`).
    """
    front: list[str] = []
    for title, rows, sentences in front_end_sections(front_end or {}, analysis):
        front.append(f"<h2>Front end: {html.escape(title)}</h2>")
        if sentences:
            front.append(f"<p>{html.escape(' '.join(sentences))}</p>")
        front.append(_html_table(("", ""), rows))
        key = _FRONT_END_FIGURE_OF.get(title, "")
        if images and key in images:
            front.append(_html_figure(images[key], FRONT_END_FIGURES[key]))
    style = (
        "body{font-family:system-ui,sans-serif;max-width:60rem;margin:2rem auto;padding:0 1rem;"
        "color:#222}table{border-collapse:collapse;margin:1rem 0}td,th{border:1px solid #ccc;"
        "padding:.25rem .5rem;text-align:left;font-size:.9rem}th{background:#f3f3f3}"
        "img{max-width:100%}figcaption{font-size:.85rem;color:#555}"
    )
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>quaderr analysis: {html.escape(analysis.recording.source)}</title>",
        f"<style>{style}</style></head><body>",
        "<h1>quaderr sensor analysis</h1>",
        _html_table(("", ""), [(k, v) for k, v in _summary_lines(analysis)]),
        *front,
        "<h2>The noise floor</h2>",
        f"<p>{html.escape(noise_floor_text(analysis))}</p>",
        *(
            [f"<p>Out of sample: {html.escape(analysis.out_of_sample.scheme)}.</p>"]
            if analysis.out_of_sample is not None
            else []
        ),
        "<h2>What causes the error</h2><ul>",
        *[f"<li>{html.escape(s)}.</li>" for s in analysis.attribution.sentences()],
        "</ul>",
        _html_table(_ATTR_HEADER, _attribution_rows(analysis)),
    ]
    for title, fit in (("Estimate against the reference (harmonic model)", analysis.harmonic),
                       ("Estimate from the signals alone (ellipse)", analysis.ellipse),
                       ("Estimate from the sensor's angle error alone", analysis.error_fit)):
        if fit is None:
            continue
        parts.append(f"<h2>{html.escape(title)}</h2>")
        parts.append(_html_table(("parameter", "value", "standard error"),
                                 _parameter_rows(fit)))
        parts.append(f"<p>Noise: {fit.angle_noise_rms * _DEG:.4f} deg rms of angle. Not "
                     f"determined by these data: {html.escape(', '.join(fit.undetermined))}.</p>")
    for key, caption in FIGURES.items():
        if images and key in images:
            parts.append(_html_figure(images[key], caption))
    if analysis.warnings:
        parts.append("<h2>Warnings</h2><ul>")
        parts += [f"<li>{html.escape(w)}</li>" for w in analysis.warnings]
        parts.append("</ul>")
    parts.append(f"<p><small>Generated by quaderr {html.escape(__version__)}.</small></p>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
