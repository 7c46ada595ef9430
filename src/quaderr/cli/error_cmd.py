"""`quaderr error`: the exact error, spectrum and metrics of one distortion."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from quaderr.cli._app import CliError, app
from quaderr.cli._common import unit_factor
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error
from quaderr.model.metrics import error_metrics
from quaderr.model.spectrum import error_spectrum
from quaderr.model.theory import winding_class

#: The documented example run by `quaderr error` with no distortion options: a magnetic
#: encoder with small offsets, 3 % amplitude mismatch, 0.5 deg quadrature error, a common
#: signal and a 3rd harmonic in Cos.
EXAMPLE = {
    "cos_offset": 0.02,
    "sin_offset": -0.01,
    "sin_amplitude": 1.03,
    "sin_phase": math.radians(0.5),
    "common_cos": 0.01,
    "cos_harmonics": {3: (0.005, math.radians(20.0))},
}
EXAMPLE_TEXT = (
    "--cos-offset 0.02 --sin-offset -0.01 --sin-amplitude 1.03 --sin-phase-deg 0.5 "
    "--common-cos 0.01 --cos-harmonic 3:0.005:20"
)


def _parse_harmonic(option: str, text: str) -> tuple[int, float, float]:
    parts = text.split(":")
    if len(parts) != 3:
        raise CliError(f"{option} must be K:AMP:PHASE_DEG, got {text!r}")
    try:
        order = int(parts[0])
        amplitude = float(parts[1])
        phase = float(parts[2])
    except ValueError:
        raise CliError(f"{option} must be K:AMP:PHASE_DEG with numbers, got {text!r}") from None
    if order < 2:
        raise CliError(f"{option} order K must be an integer >= 2, got {text!r}")
    if not (math.isfinite(amplitude) and math.isfinite(phase)):
        raise CliError(f"{option} amplitude and phase must be finite, got {text!r}")
    return order, amplitude, math.radians(phase)


def _harmonics(option: str, values: list[str] | None) -> dict[int, tuple[float, float]]:
    result: dict[int, tuple[float, float]] = {}
    for text in values or []:
        order, amplitude, phase = _parse_harmonic(option, text)
        if order in result:
            raise CliError(f"{option} gives order {order} twice")
        result[order] = (amplitude, phase)
    return result


def _finite(option: str, value: float | None) -> float | None:
    if value is not None and not math.isfinite(value):
        raise CliError(f"{option} must be finite, got {value!r}")
    return value


@app.command("error")
def error_command(
    cos_offset: Annotated[float | None, typer.Option(help="A0, DC offset of Cos.")] = None,
    sin_offset: Annotated[float | None, typer.Option(help="B0, DC offset of Sin.")] = None,
    cos_amplitude: Annotated[float | None, typer.Option(help="A1, amplitude of Cos.")] = None,
    sin_amplitude: Annotated[float | None, typer.Option(help="B1, amplitude of Sin.")] = None,
    cos_phase_deg: Annotated[float | None, typer.Option(help="phi_c in degrees.")] = None,
    sin_phase_deg: Annotated[float | None, typer.Option(help="phi_s in degrees.")] = None,
    common_cos: Annotated[
        float | None, typer.Option(help="Delta_c: Delta_c cos(theta) added to both.")
    ] = None,
    common_sin: Annotated[
        float | None, typer.Option(help="Delta_s: Delta_s sin(theta) added to both.")
    ] = None,
    cos_harmonic: Annotated[
        list[str] | None,
        typer.Option(help="K:AMP:PHASE_DEG adds AMP*cos(K theta + PHASE) to Cos (repeatable)."),
    ] = None,
    sin_harmonic: Annotated[
        list[str] | None,
        typer.Option(help="K:AMP:PHASE_DEG adds AMP*sin(K theta + PHASE) to Sin (repeatable)."),
    ] = None,
    harmonics: Annotated[int, typer.Option(help="Number of error harmonics to list.")] = 15,
    unit: Annotated[
        str, typer.Option(help="Unit of the error: deg, arcmin, arcsec or rad.")
    ] = "deg",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON on stdout.")] = False,
    plot: Annotated[
        Path | None, typer.Option(help="Write a PNG of the waveform and spectrum bars.")
    ] = None,
) -> None:
    """Exact angle error of atan2 for one distortion: spectrum, DC, peak, peak-to-peak, rms.

    With no distortion option it runs the documented example
    (--cos-offset 0.02 --sin-offset -0.01 --sin-amplitude 1.03 --sin-phase-deg 0.5
    --common-cos 0.01 --cos-harmonic 3:0.005:20).
    """
    factor = unit_factor(unit)
    if harmonics < 0:
        raise CliError(f"--harmonics must be >= 0, got {harmonics}")
    if plot is not None and plot.suffix.lower() != ".png":
        raise CliError(f"--plot must name a .png file, got {str(plot)!r}")
    scalars = {
        "--cos-offset": cos_offset, "--sin-offset": sin_offset,
        "--cos-amplitude": cos_amplitude, "--sin-amplitude": sin_amplitude,
        "--cos-phase-deg": cos_phase_deg, "--sin-phase-deg": sin_phase_deg,
        "--common-cos": common_cos, "--common-sin": common_sin,
    }
    for option, value in scalars.items():
        _finite(option, value)
    given = any(v is not None for v in scalars.values()) or cos_harmonic or sin_harmonic
    fields: dict[str, Any]
    if given:
        fields = {
            "cos_offset": cos_offset or 0.0,
            "sin_offset": sin_offset or 0.0,
            "cos_amplitude": 1.0 if cos_amplitude is None else cos_amplitude,
            "sin_amplitude": 1.0 if sin_amplitude is None else sin_amplitude,
            "cos_phase": math.radians(cos_phase_deg or 0.0),
            "sin_phase": math.radians(sin_phase_deg or 0.0),
            "common_cos": common_cos or 0.0,
            "common_sin": common_sin or 0.0,
            "cos_harmonics": _harmonics("--cos-harmonic", cos_harmonic),
            "sin_harmonics": _harmonics("--sin-harmonic", sin_harmonic),
        }
    else:
        fields = dict(EXAMPLE)
    distortion = Distortion(**fields)

    # compute
    spectrum = error_spectrum(distortion, harmonics)
    metrics = error_metrics(distortion)
    m = int(winding_class(distortion))

    # present
    rows: list[dict[str, Any]] = [
        {"n": int(n), "amplitude": float(a) * factor, "phase_deg": math.degrees(float(p))}
        for n, a, p in zip(spectrum.orders, spectrum.amplitude, spectrum.phase, strict=True)
    ]
    result: dict[str, Any] = {
        "example": not given,
        "distortion_rad": distortion.describe(),
        "winding_class": m,
        "unit": unit,
        "dc": float(spectrum.dc) * factor,
        "peak": float(metrics.peak) * factor,
        "peak_to_peak": float(metrics.peak_to_peak) * factor,
        "rms": float(metrics.rms) * factor,
        "harmonics": rows,
        "convention": "eps = dc + sum_n amplitude_n sin(n theta + phase_n), eps wrapped to "
        "(-180, 180] deg",
    }
    if plot is not None:
        _write_plot(plot, distortion, spectrum, factor, unit)
        result["plot"] = str(plot)
    if as_json:
        typer.echo(json.dumps(result, indent=2))
        return
    console = Console()
    if not given:
        console.print(f"[bold]Documented example[/bold] ({EXAMPLE_TEXT})")
    classes = {0: "origin inside", 1: "origin outside", 2: "reversed orientation"}
    console.print(f"winding class m = {m} ({classes.get(m, 'higher')})")
    table = Table(title=f"Harmonics of the angle error ({unit})")
    table.add_column("n", justify="right")
    table.add_column(f"amplitude ({unit})", justify="right")
    table.add_column("phase (deg)", justify="right")
    for row in rows:
        table.add_row(str(row["n"]), f"{row['amplitude']:.6g}", f"{row['phase_deg']:.3f}")
    console.print(table)
    summary = Table(show_header=False, title="Summary")
    for key in ("dc", "peak", "peak_to_peak", "rms"):
        summary.add_row(key.replace("_", "-"), f"{result[key]:.9g} {unit}")
    console.print(summary)
    if plot is not None:
        console.print(f"plot written to {plot}")


def _write_plot(
    path: Path, distortion: Distortion, spectrum: Any, factor: float, unit: str
) -> None:
    from quaderr._atomic import atomic_write_bytes
    from quaderr.model.plots import plot_error_overview

    theta = np.linspace(0.0, 2 * np.pi, 2049)
    error = exact_error(theta, distortion)
    fig = plot_error_overview(theta, error, spectrum, unit_factor=factor, unit_label=unit,
                              title="Angle error of atan2 (exact)")
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=120)
    import matplotlib.pyplot as plt

    plt.close(fig)
    atomic_write_bytes(path, buffer.getvalue())
