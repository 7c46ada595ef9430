"""`quaderr analyze`: diagnose a recorded sensor (estimate, attribute, calibrate, report)."""

from __future__ import annotations

import io
import math
import warnings
from importlib import resources
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from quaderr._atomic import atomic_write_bytes, atomic_write_text
from quaderr._warnings import QuaderrWarning
from quaderr.cli._app import CliError, app
from quaderr.cli._common import check_output_path
from quaderr.cli._recording_opts import (
    ColumnsOption,
    PresetOption,
    ReferenceUnitOption,
    SkipInvalidOption,
    load_recording,
)

__all__ = ["DEFAULT_RECORDING", "analyze", "packaged_recording"]

#: The recording analysed when no FILE is given (ships inside the package).
DEFAULT_RECORDING = "xs_250u.csv"

_DEG = 180.0 / math.pi


def packaged_recording(name: str = DEFAULT_RECORDING) -> Path:
    """Path of a packaged RM44 recording (see ``quaderr/data/rm44/PROVENANCE.md``)."""
    path = Path(str(resources.files("quaderr").joinpath("data", "rm44", name)))
    if not path.is_file():
        raise CliError(f"packaged recording {name!r} is missing from the installation ({path})")
    return path


def _harmonics(text: str) -> str | int:
    if text == "auto":
        return "auto"
    if text.isdigit() and int(text) >= 1:
        return int(text)
    raise CliError(f"--harmonics must be 'auto' or an integer >= 1, got {text!r}")


@app.command("analyze")
def analyze(
    file: Annotated[
        Path | None,
        typer.Argument(help="Recording (CSV, Parquet or NPZ). Default: a real RM44 recording "
                            "shipped with the package (xs_250u.csv, read with --preset rm44)."),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path(
        "quaderr-analysis"
    ),
    preset: PresetOption = None,
    columns: ColumnsOption = None,
    reference_unit: ReferenceUnitOption = None,
    skip_invalid: SkipInvalidOption = False,
    harmonics: Annotated[
        str, typer.Option("--harmonics", help="Signal harmonics K of the model, or 'auto'.")
    ] = "auto",
    folds: Annotated[
        int, typer.Option("--folds", min=2, help="Folds of the out-of-sample assessment of the "
                                                 "correction (interleaved K-fold).")
    ] = 5,
    force: Annotated[bool, typer.Option("--force", help="Overwrite existing output.")] = False,
    no_centre: Annotated[bool, typer.Option(
        "--no-centre", help="Keep a front-end bias (signals around mid-supply) in the figures "
        "instead of analysing the centred signals.")] = False,
    periods_per_turn: Annotated[int, typer.Option(
        "--periods-per-turn", help="Signal periods per turn of the reference (encoder scales, "
        "multi-pole rings): the analysis is per period, plus the mechanical spectrum.")] = 1,
    window: Annotated[int | None, typer.Option(
        "--window", help="Fit the distortion in windows of W periods (drifting parameters); "
        "writes windows.csv and drift.png.")] = None,
    wavelength: Annotated[float | None, typer.Option(
        "--wavelength", help="Interferometer wavelength: write the unwrapped phase as "
        "displacement (displacement.csv), lambda/(4 pi) per rad (double pass).")] = None,
    single_pass: Annotated[bool, typer.Option(
        "--single-pass", help="With --wavelength: a single-pass interferometer, "
        "lambda/(2 pi) per rad.")] = False,
    time_reference: Annotated[str | None, typer.Option(
        "--time-reference", help="No reference encoder: use time as the reference, the angle "
        "a polynomial of degree D in time (D) or a cubic spline of P pieces (spline:P); needs "
        "a time column and several turns at roughly constant speed. A recorded reference "
        "only measures how well it did.")] = None,
) -> None:
    """Diagnose a sensor from its recording: report.html, report.md, results.json, PNGs."""
    from quaderr.cli import frontend_cmd

    k = _harmonics(harmonics)
    if file is None:
        file = packaged_recording()
        if preset is None and columns is None:
            preset = "rm44"
    if not file.is_file():
        raise CliError(f"recording {str(file)!r} does not exist or is not a file")
    names = {
        "report.html": out / "report.html",
        "report.md": out / "report.md",
        "results.json": out / "results.json",
        **{f"{key}.png": out / f"{key}.png" for key in ("lissajous", "error", "spectrum",
                                                        "attribution")},
    }
    names.update(frontend_cmd.output_names(out, periods=periods_per_turn, window=window,
                                           wavelength=wavelength))
    if out.exists() and not out.is_dir():
        raise CliError(f"--out {str(out)!r} exists and is not a folder")
    for path in names.values():
        check_output_path(path, inputs=(file,), force=force)

    from quaderr.sensor.analysis import analyze_recording  # heavy imports only when used
    from quaderr.sensor.report import FIGURES, to_html, to_json, to_markdown

    console = Console()
    recording = load_recording(file, preset=preset, columns=columns,
                               reference_unit=reference_unit, skip_invalid=skip_invalid)
    with console.status("front end: bias, ADC, periods, windows ..."):
        front = frontend_cmd.prepare(recording, no_centre=no_centre,
                                     periods_per_turn=periods_per_turn, window=window,
                                     wavelength=wavelength, single_pass=single_pass,
                                     harmonics=k, time_reference=time_reference)
    with console.status("estimating, attributing and calibrating ..."), \
            warnings.catch_warnings():
        warnings.simplefilter("ignore", QuaderrWarning)  # collected in analysis.warnings
        # the ADC grid was found on the raw channels (a removed bias does not move the step)
        analysis = analyze_recording(front.recording, harmonics=k,  # type: ignore[arg-type]
                                     folds=folds, adc_steps=front.adc_steps)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quaderr.sensor import plots as analysis_plots

    plotters = {
        "lissajous": analysis_plots.plot_lissajous,
        "error": analysis_plots.plot_error,
        "spectrum": analysis_plots.plot_spectrum,
        "attribution": analysis_plots.plot_attribution,
    }
    images: dict[str, bytes] = {}
    for key, plot in plotters.items():
        figure = plot(analysis).get_figure(root=True)
        assert figure is not None
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=110)
        plt.close(figure)
        images[key] = buffer.getvalue()
    out.mkdir(parents=True, exist_ok=True)
    for key, data in images.items():
        atomic_write_bytes(names[f"{key}.png"], data)
    frontend_cmd.record_noise(front, analysis.noise)
    front_images = frontend_cmd.finish(front, names)
    atomic_write_text(names["results.json"], to_json(analysis))
    figures = {key: f"{key}.png" for key in (*FIGURES, *front_images)}
    atomic_write_text(names["report.md"],
                      to_markdown(analysis, figures, front_end=front.facts))
    atomic_write_text(names["report.html"],
                      to_html(analysis, {**images, **front_images}, front_end=front.facts))
    _print_summary(console, analysis, out)
    frontend_cmd.print_lines(console, front)


def _print_summary(console: Console, analysis: object, out: Path) -> None:
    from quaderr.sensor.analysis import SensorAnalysis
    from quaderr.sensor.report import corrected_error_text, predicted_error_text

    assert isinstance(analysis, SensorAnalysis)
    rec = analysis.recording
    table = Table(title=f"quaderr analyze: {Path(rec.source).name}", show_header=False)
    table.add_column("", style="bold")
    table.add_column("")
    table.add_row("samples", f"{rec.n_samples}" + (f" ({rec.skipped} skipped)"
                                                   if rec.skipped else ""))
    if analysis.harmonic is not None:
        h = analysis.harmonic
        how = "by BIC" if h.bic else "given"
        table.add_row("model", f"harmonic, K = {h.harmonics} ({how}); direction {h.direction:+d}")
    else:
        table.add_row("model", "ellipse (no reference angle)")
    fit = analysis.harmonic if analysis.harmonic is not None else analysis.ellipse
    values, stderr = fit.values(), fit.stderr
    table.add_row("signals", (
        f"quadrature error (phase difference) {values['phase_difference'] * _DEG:.4f} +- "
        f"{stderr['phase_difference'] * _DEG:.2g} deg, amplitude ratio Sin/Cos "
        f"{values['amplitude_ratio']:.6f} +- {stderr['amplitude_ratio']:.2g}"))
    noise = analysis.noise
    if noise.along_curve_rms is not None:
        ratio = noise.angle_rms / noise.isotropic_angle_rms if noise.isotropic_angle_rms else 1.0
        where = ("mostly across the curve" if ratio < 0.8 else
                 "mostly along the curve" if ratio > 1.25 else "about equal along and across")
        floor = (f"{noise.angle_rms * _DEG:.4f} deg rms: fit residuals along the curve, "
                 f"projected onto the angle ({noise.degrees_of_freedom} dof); per channel / "
                 f"amplitude would be {noise.isotropic_angle_rms * _DEG:.4f} (the noise is "
                 f"{where}, Sin-Cos correlation {noise.channel_correlation:.2f})")
    else:
        floor = (f"{noise.angle_rms * _DEG:.4f} deg rms: noise normal to the ellipse over the "
                 "amplitude (assumed the same along it; not observable without a reference)")
    table.add_row("noise floor", floor)
    if analysis.before is not None:
        table.add_row("error before", f"{analysis.before.rms * _DEG:.4f} deg rms, "
                                      f"{analysis.before.peak_to_peak * _DEG:.3f} deg p-p")
    corrected = corrected_error_text(analysis)
    if corrected is not None and analysis.improvement is not None:
        table.add_row("after correction", f"{corrected} ({analysis.improvement:.1f}x better "
                                          "out of sample)")
    table.add_row("predicted error", predicted_error_text(analysis))
    if analysis.prediction_ratio is not None:
        table.add_row("measured vs predicted",
                      f"{analysis.prediction_ratio:.2f} x noise floor (rms)")
    for sentence in analysis.attribution.sentences(limit=3):
        table.add_row("cause", sentence)
    for message in analysis.warnings:
        table.add_row("[yellow]warning[/yellow]", message)
    console.print(table)
    console.print(f"wrote {out}/report.html, report.md, results.json and 4 PNGs")
