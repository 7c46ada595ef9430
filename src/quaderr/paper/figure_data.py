"""The data of the paper's figures, recomputed: printed, corrected, exact, brute force, FFT.

:func:`figure_data` returns one :class:`FigureData` per figure (panels of curves in degrees);
:mod:`~quaderr.paper.plots` draws them.  No plotting here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from quaderr.model.error import angle_error, wrap
from quaderr.paper.equations import EQUATIONS
from quaderr.paper.reference import (
    DEG,
    FloatArray,
)
from quaderr.paper.sweep import sweep

__all__ = [
    "Curve",
    "FigureData",
    "Panel",
    "figure_data",
]

# ================================================================= figure data
@dataclass(frozen=True)
class Curve:
    """One plotted line: ``role`` is printed / corrected / exact / brute / fft."""

    label: str
    x: FloatArray
    y: FloatArray
    role: Literal["printed", "corrected", "exact", "brute", "fft"]


@dataclass(frozen=True)
class Panel:
    """One axes: curves plus axis labels (y in degrees)."""

    ylabel: str
    curves: tuple[Curve, ...]
    xlabel: str = ""
    xscale: Literal["linear", "log"] = "linear"
    yscale: Literal["linear", "log"] = "linear"


@dataclass(frozen=True)
class FigureData:
    """Everything a paper figure shows, computed; ``panels`` share the x axis quantity."""

    number: int
    title: str
    panels: tuple[Panel, ...]

    def columns(self) -> dict[str, FloatArray]:
        """Flat columns for CSV: ``panel<i>.<label>.x`` / ``.y``."""
        out: dict[str, FloatArray] = {}
        for i, panel in enumerate(self.panels, start=1):
            for curve in panel.curves:
                out[f"p{i}:{curve.label} x"] = curve.x
                out[f"p{i}:{curve.label} y"] = curve.y
        return out


def _theta_deg(count: int = 1441) -> tuple[FloatArray, FloatArray]:
    deg = np.linspace(0.0, 360.0, count)
    return deg, np.radians(deg)


def _limit_figure(number: int, title: str, eq_closed: str | None, eq_series: str,
                  ) -> FigureData:
    deg, theta = _theta_deg()
    entry = EQUATIONS[eq_series]
    d = entry.distortion()
    curves = [Curve("brute-force atan2", deg, angle_error(theta, d) * DEG, "brute")]
    if eq_closed is not None:
        curves.append(Curve(f"({eq_closed}) printed", deg,
                            EQUATIONS[eq_closed].printed(theta) * DEG, "printed"))
    curves.append(Curve(f"({eq_series}) printed, 15 terms", deg,
                        entry.printed(theta, None, 15) * DEG, "printed"))
    if entry.has_correction:
        curves.append(Curve(f"({eq_series}) corrected, 15 terms", deg,
                            entry.corrected(theta, None, 15) * DEG, "corrected"))
    return FigureData(number, title, (Panel("error ε (deg)", tuple(curves), "θ (deg)"),))


def _phase_deg(phase: FloatArray) -> FloatArray:
    """Phase in degrees on [-90, 270), so that 180° (a negative coefficient) does not flicker."""
    return np.asarray(np.mod(np.degrees(phase) + 90.0, 360.0) - 90.0)


def figure_data() -> tuple[FigureData, ...]:
    """The data of Figures 1-7, each overlaying printed, corrected/exact and brute force."""
    figs = [
        _limit_figure(1, "Fig. 1: error ε in the limit k → ∞", "8", "12"),
    ]
    # Fig. 2: second harmonic vs k
    k = np.geomspace(0.05, 20.0, 121)
    e13 = EQUATIONS["13"]
    exact = sweep("sin_amplitude / cos_amplitude", k, n_harmonics=2)
    fft = sweep("sin_amplitude / cos_amplitude", k, n_harmonics=2, method="fft", n_samples=256)
    printed = np.abs(e13.printed_coefficients({"k": k}, 1).terms[:, 0])
    figs.append(FigureData(2, "Fig. 2: amplitude C1 of the second harmonic vs k", (Panel(
        "C1 (deg)",
        (Curve("(13) printed", k, printed * DEG, "printed"),
         Curve("exact spectrum", k, exact.amplitude[:, 1] * DEG, "exact"),
         Curve("FFT of brute-force atan2", k, fft.amplitude[:, 1] * DEG, "fft")),
        "k = B1/A1", "log"),)))
    figs.append(_limit_figure(3, "Fig. 3: error ε in the limit φs → 90°", None, "18"))
    # Fig. 4: C0, C1, phi1 vs phi_s
    phi_deg = np.linspace(0.0, 90.0, 91)
    phi = np.radians(phi_deg)
    e19 = EQUATIONS["19"]
    par = {"phi_s": phi, "phi_c": np.zeros_like(phi)}
    co = e19.printed_coefficients(par, 1)
    ex = sweep("sin_phase", phi, n_harmonics=2)
    ff = sweep("sin_phase", phi, n_harmonics=2, method="fft", n_samples=256)
    keep = phi_deg > 0  # the phase of a zero harmonic is undefined
    figs.append(FigureData(4, "Fig. 4: offset C0, amplitude C1 and phase φ1 of the second "
                              "harmonic vs φs", (
        Panel("C0 (deg)", (Curve("(19) printed", phi_deg, co.dc * DEG, "printed"),
                           Curve("exact spectrum", phi_deg, ex.dc * DEG, "exact"),
                           Curve("FFT of brute-force atan2", phi_deg, ff.dc * DEG, "fft"))),
        Panel("C1 (deg)", (Curve("(19) printed", phi_deg, np.abs(co.terms[:, 0]) * DEG,
                                 "printed"),
                           Curve("exact spectrum", phi_deg, ex.amplitude[:, 1] * DEG, "exact"),
                           Curve("FFT of brute-force atan2", phi_deg, ff.amplitude[:, 1] * DEG,
                                 "fft"))),
        Panel("φ1 (deg)", (
            Curve("(19) printed", phi_deg[keep], np.angle(co.terms[keep, 0]) * DEG, "printed"),
            Curve("exact spectrum", phi_deg[keep], ex.phase[keep, 1] * DEG, "exact"),
            Curve("FFT of brute-force atan2", phi_deg[keep], ff.phase[keep, 1] * DEG, "fft")),
            "φs (deg)"),
    )))
    # Fig. 5: first harmonic vs A0
    a0 = np.linspace(-3.0, 3.0, 241)
    ex5 = sweep("cos_offset", a0, n_harmonics=1)
    ff5 = sweep("cos_offset", a0, n_harmonics=1, method="fft", n_samples=256)
    pr_h = np.full(a0.shape, np.nan, dtype=np.complex128)
    co_h = np.full(a0.shape, np.nan, dtype=np.complex128)
    for key in ("21a", "21b", "21c"):
        entry = EQUATIONS[key]
        inside = entry.in_domain({"A0": a0, "A1": np.ones_like(a0)})
        par5 = {"A0": a0[inside], "A1": np.ones(int(np.sum(inside)))}
        pr_h[inside] = entry.printed_coefficients(par5, 1).terms[:, 0]
        co_h[inside] = entry.corrected_coefficients(par5, 1).terms[:, 0]
    figs.append(FigureData(5, "Fig. 5: first harmonic of the error vs offset A0 (A1 = B1 = 1)", (
        Panel("C1 (deg)", (Curve("(21) printed", a0, np.abs(pr_h) * DEG, "printed"),
                           Curve("(21) corrected", a0, np.abs(co_h) * DEG, "corrected"),
                           Curve("exact spectrum", a0, ex5.amplitude[:, 0] * DEG, "exact"),
                           Curve("FFT of brute-force atan2", a0, ff5.amplitude[:, 0] * DEG,
                                 "fft"))),
        Panel("φ1 (deg, in [-90°, 270°))", (
            Curve("(21) printed", a0, _phase_deg(np.angle(pr_h)), "printed"),
            Curve("(21) corrected", a0, _phase_deg(np.angle(co_h)), "corrected"),
            Curve("exact spectrum", a0, _phase_deg(ex5.phase[:, 0]), "exact"),
            Curve("FFT of brute-force atan2", a0, _phase_deg(ff5.phase[:, 0]), "fft")),
              "A0 / A1"),
    )))
    # Fig. 6: offset and second harmonic vs Delta_c
    dcv = np.linspace(-0.95, 10.0, 221)
    e26 = EQUATIONS["26"]
    par6 = {"Delta_c": dcv, "A1": np.ones_like(dcv)}
    pr6 = e26.printed_coefficients(par6, 1)
    ex6 = sweep("common_cos", dcv, n_harmonics=2)
    ff6 = sweep("common_cos", dcv, n_harmonics=2, method="fft", n_samples=256)
    h_ex = ex6.harmonics[:, 1]
    h_ff = ff6.harmonics[:, 1]
    figs.append(FigureData(6, "Fig. 6: offset C0 and second harmonic (C1s, C1c) vs Δc (A1 = 1)", (
        Panel("C0 (deg)", (Curve("(26) printed", dcv, pr6.dc * DEG, "printed"),
                           Curve("exact spectrum", dcv, ex6.dc * DEG, "exact"),
                           Curve("FFT of brute-force atan2", dcv, ff6.dc * DEG, "fft"))),
        Panel("C1s, C1c (deg)", (
            Curve("(26) printed C1s", dcv, pr6.terms[:, 0].real * DEG, "printed"),
            Curve("(26) printed C1c", dcv, pr6.terms[:, 0].imag * DEG, "printed"),
            Curve("exact C1s", dcv, h_ex.real * DEG, "exact"),
            Curve("exact C1c", dcv, h_ex.imag * DEG, "exact"),
            Curve("FFT C1s", dcv, h_ff.real * DEG, "fft"),
            Curve("FFT C1c", dcv, h_ff.imag * DEG, "fft")), "Δc / A1"),
    )))
    # Fig. 7: predicted (13) vs actual at k = 1.1
    deg, theta = _theta_deg()
    pred = e13.printed(theta, {"k": 1.1}, 15)
    actual = angle_error(theta, e13.distortion({"k": 1.1}))
    figs.append(FigureData(7, "Fig. 7: predicted (13), 15 terms, and actual error at k = 1.1", (
        Panel("error ε (deg)", (Curve("(13) printed, 15 terms", deg, pred * DEG, "printed"),
                                Curve("brute-force atan2", deg, actual * DEG, "brute"))),
        Panel("difference (deg)", (
            Curve("(13) - atan2", deg, wrap(pred - actual) * DEG, "printed"),), "θ (deg)"),
    )))
    return tuple(figs)


