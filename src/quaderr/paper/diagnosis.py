"""Diagnosis of a formula that fails: which terms deviate, where, and by how much.

Computed from the ratio of the formula's series terms to the true harmonics (the exact
spectrum, or the lift's coefficients at pointwise-tested points); nothing is typed in by hand.
Used by :func:`~quaderr.paper.verification.verify_equation`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from quaderr.model.distortion import Distortion
from quaderr.model.error import wrap
from quaderr.paper.formula import PaperEquation
from quaderr.paper.reference import (
    ANGLE_PARAMS,
    DEG,
    N_DIAG,
    TOL,
    ComplexArray,
    FloatArray,
    fmt_value,
    lift_coefficients,
    pointwise_deviation,
    series_coefficients,
    subset,
)

__all__ = [
    "diagnose",
]

# ================================================================= diagnosis
def _phase_text(value: float) -> str:
    deg = float(np.degrees(wrap(value)))
    return f"{deg:+.4g} deg"


def _conditions(params: Mapping[str, FloatArray]) -> list[tuple[str, NDArray[np.bool_]]]:
    out: list[tuple[str, NDArray[np.bool_]]] = []
    for name, values in params.items():
        shown = np.degrees(values) if name in ANGLE_PARAMS else values
        unit = "°" if name in ANGLE_PARAMS else ""
        distinct = np.unique(np.round(shown, 10))
        if distinct.size <= 12:
            for v in distinct:
                out.append((f"{name} = {fmt_value(v)}{unit}", np.isclose(shown, v, atol=1e-10)))
        if np.any(values > 0) and np.any(values < 0):
            out.append((f"{name} > 0", values > 0))
            out.append((f"{name} < 0", values < 0))
    return out


def _holds_only(
    params: Mapping[str, FloatArray], ok: NDArray[np.bool_], defined: NDArray[np.bool_]
) -> str | None:
    """A simple condition on one parameter that matches exactly where a component is right."""
    if not np.any(ok & defined) or np.all(ok | ~defined):
        return None
    for text, mask in _conditions(params):
        if np.array_equal(mask & defined, ok & defined):
            return text
    return None


def _describe_component(
    name: str,
    errors: FloatArray,
    defined: NDArray[np.bool_],
    tol: float,
    params: Mapping[str, FloatArray],
    detail: str,
) -> str:
    ok = errors < tol
    only = _holds_only(params, ok, defined)
    if only is not None:
        return f"{name} holds only for {only} ({detail} elsewhere)"
    return f"{name}: {detail}"


def _term_findings(
    h_f: ComplexArray,
    h_r: ComplexArray,
    dc_f: FloatArray,
    dc_r: FloatArray,
    params: Mapping[str, FloatArray],
) -> list[str]:
    """Findings from term ratios ``R_n = H_printed / H_true`` (rows = parameter sets)."""
    findings: list[str] = []
    # --- DC
    d_dc = wrap(dc_f - dc_r)
    if np.any(~np.isfinite(d_dc)) or np.max(np.abs(np.nan_to_num(d_dc, nan=np.inf))) >= TOL:
        finite = np.isfinite(d_dc)
        if np.all(finite) and np.ptp(d_dc) < 1e-9:
            findings.append(f"DC off by {_phase_text(float(np.mean(d_dc)))}")
        elif np.all(finite) and np.max(np.abs(dc_r)) > 1e-9 and np.max(
            np.abs(dc_f + dc_r)
        ) < TOL:
            findings.append("sign of the DC term flipped")
        else:
            dc_err = np.abs(np.nan_to_num(d_dc, nan=np.inf))
            findings.append(
                _describe_component(
                    "DC", dc_err, np.ones(d_dc.shape, bool), TOL, params,
                    f"off by up to {float(np.max(dc_err)) * DEG:.4g} deg",
                )
            )
    # --- terms
    big = np.abs(h_r) > 1e-9
    finite = np.isfinite(h_f)
    usable = big & finite
    if np.any(big & ~finite):
        rows = np.any(big & ~finite, axis=-1)
        findings.append(f"not finite (diverges) at {int(np.sum(rows))} of {rows.size} sets")
    if not np.any(usable):
        if np.max(np.abs(np.nan_to_num(h_f))) > TOL:
            findings.append("has terms where the true harmonics vanish")
        return findings
    with np.errstate(all="ignore"):
        ratio = np.where(usable, h_f / np.where(big, h_r, 1.0), np.nan)
    mag = np.abs(ratio)
    n = np.arange(1, ratio.shape[-1] + 1)
    # magnitude
    mag_err = np.where(usable, np.abs(mag - 1.0), 0.0)
    if np.max(mag_err) > 1e-7:
        row_ok = np.all(mag_err < 1e-7, axis=-1)
        defined = np.any(usable, axis=-1)
        with np.errstate(all="ignore"):
            c = mag[:, :1]
            geometric = np.all(~usable | (np.abs(mag - c**n) < 1e-6 * np.maximum(1, c**n)),
                               axis=-1)
            constant = np.all(~usable | (np.abs(mag - c) < 1e-6 * np.maximum(1, c)), axis=-1)
        bad = defined & ~row_ok
        c_bad = c[bad, 0]
        span = (
            f"{np.nanmin(c_bad):.4g}" if np.nanmax(c_bad) - np.nanmin(c_bad) < 1e-6
            else f"{np.nanmin(c_bad):.4g} to {np.nanmax(c_bad):.4g}"
        )
        if np.all(constant[bad]):
            detail = f"amplitude differs by the factor {span}"
        elif np.all(geometric[bad]):
            detail = f"series ratio differs by the factor {span} (term n scaled by c^n)"
        else:
            detail = f"amplitudes differ by factors up to {float(np.nanmax(mag)):.4g}"
        findings.append(_describe_component("amplitude", np.where(row_ok, 0.0, 1.0), defined,
                                            0.5, params, detail))
    # phase
    phase_err = np.where(usable, np.abs(np.angle(np.where(usable, ratio, 1.0))), 0.0)
    if np.max(phase_err) > 1e-7:
        arg_f = np.angle(np.where(usable, h_f, 1.0))
        arg_r = np.angle(np.where(usable, h_r, 1.0))
        ratio_u = np.where(usable, ratio, 1.0)
        # linear in n: R_n = e^{i (a + b n)} with a, b the same everywhere
        if ratio.shape[-1] >= 2 and np.all(usable[:, :2] | ~np.any(usable, axis=-1)[:, None]):
            rows = np.any(usable, axis=-1)
            b = np.angle(ratio_u[rows, 1] / ratio_u[rows, 0])
            a = np.angle(ratio_u[rows, 0]) - b
            model = np.exp(1j * (a[:, None] + b[:, None] * n))
            fits = np.all(~usable[rows] | (np.abs(ratio_u[rows] / np.abs(ratio_u[rows]) - model)
                                          < 1e-7), axis=-1)
            if np.all(fits) and np.ptp(np.exp(1j * b)) < 1e-7 and np.ptp(np.exp(1j * a)) < 1e-7:
                a0, b0 = float(wrap(a[0])), float(wrap(b[0]))
                parts = []
                if abs(abs(a0) - math.pi) < 1e-7:
                    parts.append("sign of the series flipped")
                elif abs(a0) > 1e-7:
                    parts.append(f"phase off by {_phase_text(a0)}")
                if abs(b0) > 1e-7:
                    parts.append(f"phase off by {_phase_text(b0)} * n")
                findings.append(" and ".join(parts))
                return findings
        const_f = np.where(usable, np.abs(wrap(arg_f - arg_f[usable][0])), 0.0)
        if np.max(const_f) < 1e-9 and np.sum(usable) > 1:
            findings.append(
                f"phase is the constant {_phase_text(float(arg_f[usable][0]))} for every term "
                "and every parameter value"
            )
            return findings
        # mirrored: arg H_f + arg H_true = n c with one c everywhere
        total = np.exp(1j * (arg_f + arg_r))
        if np.any(usable[:, 0]):
            c_angle = float(np.angle(total[usable[:, 0], 0][0]))
            model = np.exp(1j * c_angle * n)
            if np.all(~usable | (np.abs(total - model) < 1e-7)):
                findings.append(
                    "phase mirrored: the parameter-dependent part of the phase has the wrong "
                    f"sign (printed + true = {_phase_text(c_angle)} * n)"
                )
                return findings
        row_ok = np.all(phase_err < 1e-7, axis=-1)
        defined = np.any(usable, axis=-1)
        detail = f"phase off by up to {float(np.max(phase_err)) * DEG:.4g} deg"
        findings.append(
            _describe_component("phase", np.where(row_ok, 0.0, 1.0), defined, 0.5, params, detail)
        )
    return findings


def diagnose(
    entry: PaperEquation,
    kind: str,
    params: dict[str, FloatArray],
    pointwise: NDArray[np.bool_],
    worst_dev: FloatArray,
    coef_ref: tuple[tuple[FloatArray, ComplexArray], tuple[FloatArray, ComplexArray]] | None,
    coef_terms: int,
    step: int,
    n_terms: int | None,
    auto_terms: int,
    theta: FloatArray,
    point_ref: tuple[FloatArray, FloatArray] | None,
    p_params: dict[str, FloatArray],
    point_d: Distortion | None,
) -> str:
    """One line, computed from the deviation: truncation, or term-ratio findings."""
    # Truncation: the same formula with enough terms passes.
    if (
        n_terms is not None
        and entry.convergence == "geometric"
        and point_ref is not None
        and point_d is not None
        and n_terms < auto_terms
        and np.max(worst_dev[~pointwise], initial=0.0) < TOL
    ):
        e, b = pointwise_deviation(entry, kind, p_params, auto_terms, theta, point_ref)
        if max(float(np.max(e)), float(np.max(b))) < TOL:
            needed = auto_terms
            lo, hi = n_terms, auto_terms
            while hi - lo > 1:
                mid = (lo + hi) // 2
                e, b = pointwise_deviation(entry, kind, p_params, mid, theta, point_ref)
                if max(float(np.max(e)), float(np.max(b))) < TOL:
                    hi = mid
                else:
                    lo = mid
            needed = hi
            return (
                f"truncation only: {n_terms} terms leave {float(np.max(worst_dev)) * DEG:.3g} "
                f"deg; {needed} terms pass"
            )
    if entry.convergence == "closed":
        assert point_ref is not None
        values = entry.printed(theta, None, 1) if kind == "printed" else entry.corrected(
            theta, None, 1
        )
        diff = wrap(values - point_ref[1])
        if np.ptp(diff) < TOL:
            return f"offset by {_phase_text(float(np.mean(diff)))}"
        worst = int(np.argmax(np.abs(diff[0] if diff.ndim > 1 else diff)))
        return (
            f"off by up to {float(np.max(np.abs(diff))) * DEG:.4g} deg "
            f"(at theta = {math.degrees(float(theta[worst])):.4g} deg)"
        )
    rows_f: list[ComplexArray] = []
    rows_r: list[ComplexArray] = []
    dcs_f: list[FloatArray] = []
    dcs_r: list[FloatArray] = []
    subsets: list[dict[str, FloatArray]] = []
    n_diag = min(N_DIAG, coef_terms)
    if np.any(pointwise) and point_d is not None:
        coeffs = series_coefficients(entry, kind, p_params, n_diag)
        dc_r, h_r = lift_coefficients(point_d, step * n_diag)
        rows_f.append(coeffs.terms)
        rows_r.append(h_r[..., step - 1 :: step][..., :n_diag])
        dcs_f.append(coeffs.dc)
        dcs_r.append(dc_r)
        subsets.append(p_params)
    if np.any(~pointwise) and coef_ref is not None:
        c_params = subset(params, ~pointwise)
        coeffs = series_coefficients(entry, kind, c_params, n_diag)
        dc_r, h_r = coef_ref[0]
        rows_f.append(coeffs.terms)
        rows_r.append(h_r[..., step - 1 :: step][..., :n_diag])
        dcs_f.append(coeffs.dc)
        dcs_r.append(dc_r)
        subsets.append(c_params)
    merged = {k: np.concatenate([s[k] for s in subsets]) for k in params}
    h_f = np.concatenate([np.reshape(r, (-1, n_diag)) for r in rows_f])
    h_r = np.concatenate([np.reshape(r, (-1, n_diag)) for r in rows_r])
    dc_f = np.concatenate([np.reshape(x, (-1,)) for x in dcs_f])
    dc_r = np.concatenate([np.reshape(x, (-1,)) for x in dcs_r])
    findings = _term_findings(h_f, h_r, dc_f, dc_r, merged)
    divergent = ~np.isfinite(worst_dev)
    if np.any(divergent):
        example = {k: round(float(v[np.argmax(divergent)]), 6) for k, v in params.items()}
        findings.insert(
            0, f"diverges at {int(np.sum(divergent))} of {divergent.size} sets (e.g. {example})"
        )
    if not findings:
        return (
            f"deviation {float(np.max(worst_dev)) * DEG:.3g} deg beyond the first {n_diag} "
            "terms (no pattern in the leading terms)"
        )
    return "; ".join(findings)


