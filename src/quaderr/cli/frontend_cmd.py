"""Real front ends on the command line: ``quaderr demodulate`` and the front-end steps of analyze.

``quaderr demodulate`` turns a resolver's carrier-modulated windings and its excitation into
baseband sin/cos (a CSV that every other command reads).  :func:`prepare` and :func:`finish`
are the front-end steps of ``quaderr analyze``: the bias of rail-referenced signals
(``--no-centre`` keeps it), the ADC grid, the common mode of differential pairs
(``--columns sin_p=..``), many periods per turn (``--periods-per-turn``), windows of drifting
parameters (``--window``) and an interferometer's displacement (``--wavelength``).
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from quaderr._atomic import atomic_open, atomic_write_bytes, atomic_write_text
from quaderr._warnings import QuaderrWarning
from quaderr.cli._app import CliError, app
from quaderr.cli._common import check_output_path
from quaderr.sensor import (
    BiasDetection,
    PeriodsAnalysis,
    Recording,
    RecordingError,
    WindowFits,
    analyze_periods,
    demodulate,
    detect_bias,
    detect_quantisation,
    displacement,
    fit_windows,
    read_recording,
    remove_bias,
)
from quaderr.sensor.frontend import angle_quantisation_noise

__all__ = ["FrontEnd", "demodulate_command", "finish", "output_names", "prepare",
           "print_lines", "record_noise"]

_DEG = 180.0 / math.pi


@dataclass
class FrontEnd:
    """What the front-end steps found, and the recording analyze goes on with."""

    recording: Recording
    lines: list[tuple[str, str]] = field(default_factory=list)
    facts: dict[str, Any] = field(default_factory=dict)
    bias: BiasDetection | None = None
    periods: PeriodsAnalysis | None = None
    windows: WindowFits | None = None
    wavelength: float | None = None
    passes: int = 2
    write_file: bool = False  # frontend.json: with a bias, differential pairs or an option
    adc_steps: tuple[float, float] | None = None  # (sin, cos) of a coarse ADC, for analyze


def output_names(out: Path, *, periods: int, window: int | None,
                 wavelength: float | None) -> dict[str, Path]:
    """The extra files analyze writes for the front ends."""
    names = {"frontend.json": out / "frontend.json"}
    if periods > 1:
        names["periods.png"] = out / "periods.png"
    if window is not None:
        names["windows.csv"] = out / "windows.csv"
        names["drift.png"] = out / "drift.png"
    if wavelength is not None:
        names["displacement.csv"] = out / "displacement.csv"
    return names


def prepare(
    recording: Recording,
    *,
    no_centre: bool,
    periods_per_turn: int,
    window: int | None,
    wavelength: float | None,
    single_pass: bool,
    harmonics: str | int,
    time_reference: str | None = None,
) -> FrontEnd:
    """Front-end steps before the analysis.

    The bias, ADC grid, common mode, time as the reference (``time_reference``: ``"D"``, the
    angle a polynomial of degree D in time, or ``"spline:P"``, a cubic spline of P pieces),
    periods and windows.
    """
    if periods_per_turn < 1:
        raise CliError(f"--periods-per-turn must be an integer >= 1, got {periods_per_turn}")
    if window is not None and window < 1:
        raise CliError(f"--window must be an integer >= 1 (periods), got {window}")
    if wavelength is not None and not (math.isfinite(wavelength) and wavelength > 0):
        raise CliError(f"--wavelength must be a positive number, got {wavelength}")
    if single_pass and wavelength is None:
        raise CliError("--single-pass needs --wavelength L (it sets the displacement per radian)")
    time_model = None if time_reference is None else _time_model(time_reference)
    if time_reference is not None:
        if recording.time is None:
            raise CliError("--time-reference needs a time column (--columns ...,time=NAME)")
        if periods_per_turn > 1:
            raise CliError("--time-reference and --periods-per-turn cannot be combined yet")
    if periods_per_turn > 1 and recording.reference is None:
        raise CliError("--periods-per-turn needs a reference angle (the mechanical angle)")
    front = FrontEnd(recording=recording, wavelength=wavelength, passes=1 if single_pass else 2,
                     write_file=periods_per_turn > 1 or window is not None
                     or wavelength is not None)
    common = recording.metadata.get("common_mode")
    if common:
        front.write_file = True
        front.lines.append(("common mode", str(common)))
        front.facts["common_mode"] = {"diagnosis": common,
                                      "means": recording.metadata.get("common_mode_means"),
                                      "pairs": recording.metadata.get("common_mode_pairs")}
    grids = {name: detect_quantisation(getattr(recording, name)) for name in ("sin", "cos")}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QuaderrWarning)
        electrical = (None if recording.reference is None
                      else periods_per_turn * recording.reference)
        bias = detect_bias(recording.sin, recording.cos, reference=electrical,
                           harmonics=harmonics)  # type: ignore[arg-type]
    front.facts["bias"] = dataclasses.asdict(bias) | {"removed": bias.is_bias and not no_centre}
    front.write_file |= bias.is_bias
    if bias.is_bias and not no_centre:
        front.bias = bias
        front.recording = remove_bias(recording, bias)
        front.lines.append(("front-end bias", bias.reason + "; the figures are those of the "
                            "centred signals (--no-centre keeps it)"))
    elif bias.is_bias:
        front.lines.append(("front-end bias", bias.reason + "; kept (--no-centre)"))
    if grids["sin"].coarse or grids["cos"].coarse:
        q = angle_quantisation_noise(
            grids["sin"].step if grids["sin"].coarse else 0.0,
            grids["cos"].step if grids["cos"].coarse else 0.0,
            bias.sin_amplitude, bias.cos_amplitude)
        spans = ", ".join(f"{name} {g.levels_spanned} levels (step {g.step:.4g})"
                          for name, g in grids.items() if g.coarse)
        front.lines.append(("coarse ADC", f"{spans}; its rounding is Delta^2/12 per channel "
                            "(see the noise floor with ADC)"))
        front.adc_steps = (grids["sin"].step if grids["sin"].coarse else 0.0,
                           grids["cos"].step if grids["cos"].coarse else 0.0)
        front.facts["quantisation"] = {name: dataclasses.asdict(g) for name, g in grids.items()}
        # for an ideal sensor of the fitted amplitudes; record_noise replaces it with the
        # rounding projected on the fitted curve, as the analysis states it
        front.facts["quantisation"]["angle_noise_rms"] = q
    if time_model is not None:
        _use_time(front, *time_model)
    if periods_per_turn > 1:
        rec = front.recording
        assert rec.reference is not None
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QuaderrWarning)
            front.periods = analyze_periods(rec.sin, rec.cos, rec.reference,
                                            periods_per_turn=periods_per_turn,
                                            harmonics=harmonics)  # type: ignore[arg-type]
        p = front.periods
        front.lines.append(("periods per turn", (
            f"N = {p.periods_per_turn}: electrical error {p.electrical_rms * _DEG:.4f}, "
            f"eccentricity {p.eccentricity * _DEG:.4f} +- {p.eccentricity_stderr * _DEG:.2g}, "
            f"period spread {p.spread_rms * _DEG:.4f} (mechanical deg); after calibration "
            f"per period {p.after_period * _DEG:.4f}, per turn {p.after_turn * _DEG:.4f} "
            "deg rms")))
        front.facts["periods"] = {
            "periods_per_turn": p.periods_per_turn, "electrical_rms": p.electrical_rms,
            "eccentricity": p.eccentricity, "eccentricity_stderr": p.eccentricity_stderr,
            "spread_rms": p.spread_rms, "after_period": p.after_period,
            "after_turn": p.after_turn, "orders": p.orders.tolist(),
            "amplitude": p.amplitude.tolist(), "amplitude_stderr": p.amplitude_stderr.tolist(),
            "marked": [list(item) for item in p.marked()],
        }
        # the analysis that follows is the per-period (electrical) one, against the reference
        # with the fitted mechanical error (eccentricity, spread) moved into it: otherwise
        # that error would count as noise of the electrical fit
        front.recording = dataclasses.replace(rec, reference=p.electrical_reference(rec.reference))
        front.lines.append(("analysis frame", "electrical: N times the reference corrected by "
                            "the fitted mechanical error (eccentricity and period spread, "
                            "above), so the figures below are those of one signal period"))
    if window is not None:
        rec = front.recording
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QuaderrWarning)
            front.windows = fit_windows(rec.sin, rec.cos, periods_per_window=window,
                                        time=rec.time, reference=rec.reference,
                                        harmonics=harmonics)  # type: ignore[arg-type]
        w = front.windows
        front.lines.append(("drift", w.sentence() + (
            f" (`quaderr calibrate --window {window}` writes it)" if w.offered else "")))
        front.facts["windows"] = {
            "drifting": list(w.drifting), "p_value": w.p_value, "n_windows": int(w.time.size),
            "periods_per_window": w.periods_per_window, "sentence": w.sentence(),
            "model": w.model, "harmonics": w.harmonics,
            "parameters": {name: {"min": float(np.min(v)), "max": float(np.max(v)),
                                  "stderr_median": float(np.median(w.stderr[name])),
                                  "chi2": float(w.chi2[name]),
                                  "p_value": float(w.p_value[name])}
                           for name, v in w.values.items()},
        }
    return front


def _time_model(text: str) -> tuple[str, int]:
    """``"3"`` -> ("polynomial", 3); ``"spline:8"`` -> ("spline", 8)."""
    basis, _, order = text.rpartition(":")
    basis = basis or "polynomial"
    if basis not in ("polynomial", "spline") or not order.isdigit() or int(order) < 1:
        raise CliError(f"--time-reference must be a degree D >= 1 or spline:P (P >= 1 "
                       f"pieces), got {text!r}")
    return basis, int(order)


def _use_time(front: FrontEnd, basis: str, order: int) -> None:
    """Replace the reference by the angle fitted against time.

    A recorded reference, if any, is used only to say how well that did.
    """
    from quaderr.sensor import Calibration, fit_time_reference

    rec = front.recording
    assert rec.time is not None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QuaderrWarning)
        fit = fit_time_reference(rec.sin, rec.cos, rec.time, order=order,
                                 basis=basis)  # type: ignore[arg-type]
    front.write_file = True
    front.lines.append(("time as reference", fit.sentence()))
    front.facts["time_reference"] = {
        "basis": basis, "order": order, "turns": fit.turns, "separation": fit.separation.tolist(),
        "residual_rms": fit.residual_rms, "noise_floor": fit.noise_floor,
        "sentence": fit.sentence(),
    }
    if rec.reference is not None:
        ref = np.unwrap(rec.reference)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", QuaderrWarning)
            timed = fit.calibration(rec.sin, rec.cos).correct(rec.sin, rec.cos)
            referenced = Calibration.fit(rec).correct(rec.sin, rec.cos)

        def rms(angle: np.ndarray) -> float:
            best = math.inf
            for sign in (1, -1):
                e = np.unwrap(angle - sign * ref)
                best = min(best, float(np.sqrt(np.mean((e - e.mean()) ** 2))))
            return best

        front.lines.append(("checked on the reference", (
            f"time-based calibration {rms(timed) * _DEG:.4f} deg rms against the recorded "
            f"reference; reference-based {rms(referenced) * _DEG:.4f} deg rms")))
        front.facts["time_reference"]["rms_time_based"] = rms(timed)
        front.facts["time_reference"]["rms_reference_based"] = rms(referenced)
    front.recording = dataclasses.replace(rec, reference=fit.theta, sensor_angle=None)


def record_noise(front: FrontEnd, noise: Any) -> None:
    """Add the analysis's noise floor and its rounding component to the ADC facts.

    ``noise`` is the analysis's :class:`~quaderr.sensor.analysis.NoiseFloor`: the fit
    residuals projected onto the angle, which hold the rounding of a coarse ADC; the rounding
    alone is stated beside it, never added to it.
    """
    quantisation = front.facts.get("quantisation")
    if quantisation is None or noise.quantisation_rms is None:
        return
    quantisation.update(angle_noise_rms=noise.quantisation_rms, floor_rms=noise.angle_rms,
                        residual_rms=noise.residual_rms,
                        rounding_rms=noise.quantisation_rms, analog_rms=noise.analog_rms,
                        raised_to_quantisation=noise.raised_to_quantisation)
    how = ("the residuals hold less than the rounding alone: the floor is the rounding"
           if noise.raised_to_quantisation else
           "the fit residuals, which hold the rounding; not added again")
    front.lines.append(("noise floor with ADC", (
        f"{noise.angle_rms * _DEG:.4f} deg rms ({how}); rounding alone "
        f"{noise.quantisation_rms * _DEG:.4f}, analogue rest {noise.analog_rms * _DEG:.4f}")))
    quantisation["rounding_undithered"] = noise.rounding_undithered
    if noise.rounding_undithered:
        front.lines.append(("ADC rounding", (
            "the analogue noise is below half an ADC step, too little to dither the rounding: "
            "the rounding is then a fixed function of the signal, and the fitted parameters "
            "can be off by more than their standard errors (which assume random noise)")))


def finish(front: FrontEnd, names: dict[str, Path]) -> dict[str, bytes]:
    """Write the front-end files (frontend.json, and the periods, windows, displacement files).

    Returns the front-end figures as PNG bytes by key (``periods``, ``drift``) for the reports.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from quaderr.sensor import plots

    def png(figure: Any) -> bytes:
        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=110)
        plt.close(figure)
        return buffer.getvalue()

    images: dict[str, bytes] = {}
    if front.periods is not None:
        ax = plots.plot_periods_spectrum(front.periods)
        images["periods"] = png(ax.get_figure(root=True))
        atomic_write_bytes(names["periods.png"], images["periods"])
    if front.windows is not None:
        w = front.windows
        axes = plots.plot_windows(w)
        images["drift"] = png(np.atleast_1d(axes)[0].get_figure(root=True))
        atomic_write_bytes(names["drift.png"], images["drift"])
        with atomic_open(names["windows.csv"], "w") as handle:
            header = ["time"] + [f"{n}{s}" for n in w.values for s in ("", "_stderr")]
            handle.write(",".join(header) + "\n")
            for i, t in enumerate(w.time):
                row = [repr(float(t))] + [repr(float(x)) for n in w.values
                                          for x in (w.values[n][i], w.stderr[n][i])]
                handle.write(",".join(row) + "\n")
    if front.wavelength is not None:
        rec = front.recording
        time = rec.time if rec.time is not None else np.arange(rec.n_samples, dtype=float)
        if front.windows is not None and front.windows.drifting:
            angle = front.windows.calibration.correct(rec.sin, rec.cos, time)
            how = "the time-varying calibration"
        else:
            from quaderr.sensor import Calibration, fit_ellipse

            with warnings.catch_warnings():
                warnings.simplefilter("ignore", QuaderrWarning)
                angle = Calibration.from_fit(fit_ellipse(rec.sin, rec.cos),
                                             n_samples=rec.n_samples).correct(rec.sin, rec.cos)
            how = "the ellipse calibration"
        moved = displacement(angle, wavelength=front.wavelength,
                             passes=front.passes)  # type: ignore[arg-type]
        with atomic_open(names["displacement.csv"], "w") as handle:
            handle.write("time,displacement\n")
            for t, d in zip(time, moved, strict=True):
                handle.write(f"{float(t)!r},{float(d)!r}\n")
        front.lines.append(("displacement", (
            f"{moved[-1]:.6g} (unit of --wavelength) over the recording, "
            f"{'double' if front.passes == 2 else 'single'} pass, from {how}")))
        front.facts["displacement"] = {"total": float(moved[-1]), "passes": front.passes,
                                       "wavelength": front.wavelength}
    if front.write_file:
        atomic_write_text(names["frontend.json"],
                          json.dumps(_json_safe(front.facts), indent=2) + "\n")
    return images


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def print_lines(console: Console, front: FrontEnd) -> None:
    """The front-end findings as a small table (nothing when there are none)."""
    if not front.lines:
        return
    table = Table(title="front end", show_header=False)
    table.add_column("", style="bold")
    table.add_column("")
    for key, text in front.lines:
        table.add_row(key, text)
    console.print(table)
    if front.write_file:
        console.print("wrote the front-end facts to frontend.json")


@app.command("demodulate")
def demodulate_command(
    file: Annotated[Path, typer.Argument(help="Recording of the windings and the excitation "
                                               "(CSV, Parquet or NPZ).")],
    output: Annotated[Path, typer.Option("--output", "-o",
                                         help="CSV to write: time,sin,cos (baseband).")],
    sin: Annotated[str, typer.Option("--sin", help="Column of the sin winding.")] = "sin",
    cos: Annotated[str, typer.Option("--cos", help="Column of the cos winding.")] = "cos",
    excitation: Annotated[str, typer.Option("--excitation",
                                            help="Column of the excitation.")] = "excitation",
    sample_rate: Annotated[float, typer.Option("--sample-rate",
                                               help="Samples per second.")] = 0.0,
    cutoff: Annotated[float | None, typer.Option(
        "--cutoff", help="Low-pass cut-off in Hz (default a quarter of the carrier).")] = None,
    force: Annotated[bool, typer.Option("--force", help="Overwrite the output.")] = False,
) -> None:
    """Synchronous demodulation of a resolver: carrier-modulated sin/cos to baseband."""
    if not file.is_file():
        raise CliError(f"recording {str(file)!r} does not exist or is not a file")
    if not (math.isfinite(sample_rate) and sample_rate > 0):
        raise CliError(f"--sample-rate must be a positive number of samples per second, got "
                       f"{sample_rate}")
    check_output_path(output, inputs=(file,), force=force)

    def key(text: str) -> str | int:
        return int(text) if text.isdigit() else text

    windings = read_recording(file, columns={"sin": key(sin), "cos": key(cos)})
    try:  # the excitation is read in the sin role: name its own option in an error
        carrier = read_recording(file, columns={"sin": key(excitation), "cos": key(excitation)})
    except RecordingError as exc:
        raise CliError("--excitation: " + str(exc).replace(" for sin ", " for the excitation ")
                       .replace(" for sin,", " for the excitation,")) from None
    console = Console()
    with console.status("demodulating ..."):
        result = demodulate(windings.sin, windings.cos, carrier.sin, sample_rate=sample_rate,
                            cutoff=cutoff)
    with atomic_open(output, "w") as handle:
        handle.write("time,sin,cos\n")
        for t, s, c in zip(result.time, result.sin, result.cos, strict=True):
            handle.write(f"{float(t)!r},{float(s)!r},{float(c)!r}\n")
    table = Table(title=f"quaderr demodulate: {file.name}", show_header=False)
    table.add_column("", style="bold")
    table.add_column("")
    table.add_row("carrier", f"{result.carrier_frequency:.6g} Hz "
                             f"({sample_rate / result.carrier_frequency:.1f} samples per period)")
    table.add_row("carrier phase shift", f"{math.degrees(result.phase_shift):.3f} deg "
                                         "(windings against the excitation)")
    table.add_row("quadrature residual", f"{result.quadrature_rms:.2e} of the in-phase rms"
                  + (" (the windings' phase shifts differ)" if result.quadrature_rms > 0.01
                     else ""))
    table.add_row("filter", result.filter)
    step = int(result.index[1] - result.index[0]) if result.index.size > 1 else 1
    table.add_row("output", f"{result.sin.size} samples at {sample_rate / step:.6g} Hz, "
                            "the ends (6 / cutoff) dropped")
    console.print(table)
    console.print(f"wrote {output}; analyse it with: quaderr analyze {output}")
