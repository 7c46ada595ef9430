"""Presets of the explorer: the paper's single-distortion cases, calibrations and recordings.

A :class:`Preset` is a named :class:`~quaderr.explore.state.ExplorerState`.  The paper's cases
are built through the paper registry itself (each entry maps its symbols onto a
:class:`~quaderr.model.Distortion`).  A calibration's or a recording's distortion is scaled to
a mean fundamental amplitude of 1 so that it fits the sliders; the angle error does not change
with the scale (``atan2(s y, s x) = atan2(y, x)`` for ``s > 0``).  A recording with a
reference angle also gives a :class:`RecordingOverlay`: its measured error, the fitted model's
error and the error after correction, all against the true angle.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.explore.state import ExplorerState
from quaderr.model import Distortion, exact_error, wrap
from quaderr.paper import EQUATIONS
from quaderr.sensor import Calibration, fit_ellipse, fit_harmonic, read_recording

__all__ = [
    "PAPER_CASES",
    "Preset",
    "RecordingOverlay",
    "calibration_preset",
    "normalized",
    "paper_presets",
    "recording_preset",
]

FloatArray = NDArray[np.float64]

#: The paper's single-distortion cases: registry id and one parameter set inside its domain.
PAPER_CASES: tuple[tuple[str, dict[str, float]], ...] = (
    ("14", {"B1": 1.2, "A1": 1.0}),
    ("19", {"phi_s": math.radians(10.0), "phi_c": 0.0}),
    ("21b", {"A0": 0.3, "A1": 1.0}),
    ("21c", {"A0": 1.5, "A1": 1.0}),
    ("22b", {"B0": 0.3, "B1": 1.0}),
    ("23b", {"A0": 0.2, "A1": 1.0}),
    ("23c", {"A0": 1.0, "A1": 1.0}),
    ("26", {"Delta_c": 0.3, "A1": 1.0}),
    ("27", {"Delta_s": 0.3, "A1": 1.0}),
)


@dataclass(frozen=True)
class Preset:
    """A named state for the preset menu.

    Attributes
    ----------
    key : str
        Unique key (``ideal``, ``eq-21b``, ``calibration-1``, ``recording-1`` ...).
    label : str
        What the menu shows.
    state : ExplorerState
    note : str
        Shown when the preset is chosen (e.g. the scale applied).
    """

    key: str
    label: str
    state: ExplorerState
    note: str = ""


def _symbols(params: Mapping[str, float]) -> str:
    parts = []
    for name, value in params.items():
        if name.startswith("phi"):
            parts.append(f"{name} = {math.degrees(value):g} deg")
        else:
            parts.append(f"{name} = {value:g}")
    return ", ".join(parts)


def paper_presets() -> tuple[Preset, ...]:
    """The ideal sensor and the paper's single-distortion cases (via the paper registry)."""
    out = [Preset("ideal", "ideal sensor (no distortion)", ExplorerState())]
    for eq_id, params in PAPER_CASES:
        entry = EQUATIONS[eq_id]
        d = entry.distortion(params)
        out.append(Preset(f"eq-{eq_id}", f"eq. {entry.number}: {_symbols(params)}",
                          ExplorerState.from_distortion(d), entry.description))
    return tuple(out)


def normalized(d: Distortion) -> tuple[Distortion, float]:
    """``d`` scaled to the mean fundamental amplitude 1, and the scale ``s`` divided out.

    Notes
    -----
    Offsets, amplitudes, common signals and harmonic amplitudes are divided by
    ``s = (|A1| + |B1|) / 2``; phases are kept.  The error is unchanged.
    """
    scale = 0.5 * (abs(float(d.cos_amplitude)) + abs(float(d.sin_amplitude)))
    if not scale > 0 or not math.isfinite(scale):
        raise InputError(f"the distortion has no fundamental amplitude (A1 = B1 = 0), got {d!r}")

    def harmonics(terms: Mapping[int, tuple[object, object]]) -> dict[int, tuple[float, float]]:
        return {k: (float(a) / scale, float(p)) for k, (a, p) in terms.items()}  # type: ignore[arg-type]

    scaled = Distortion(
        cos_offset=float(d.cos_offset) / scale,
        sin_offset=float(d.sin_offset) / scale,
        cos_amplitude=float(d.cos_amplitude) / scale,
        sin_amplitude=float(d.sin_amplitude) / scale,
        cos_phase=float(d.cos_phase),
        sin_phase=float(d.sin_phase),
        common_cos=float(d.common_cos) / scale,
        common_sin=float(d.common_sin) / scale,
        cos_harmonics=harmonics(d.cos_harmonics),
        sin_harmonics=harmonics(d.sin_harmonics),
    )
    return scaled, scale


def _scaled_preset(key: str, label: str, d: Distortion, what: str) -> Preset:
    scaled, scale = normalized(d)
    note = (f"{what}; amplitudes divided by {scale:.6g} so that the mean amplitude is 1 "
            "(the error does not depend on the scale)")
    return Preset(key, label, ExplorerState.from_distortion(scaled), note)


def calibration_preset(path: str | os.PathLike[str], *, key: str = "calibration") -> Preset:
    """The distortion of a calibration file (written by ``quaderr calibrate`` / ``to_json``)."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"--calibration {str(file)!r} cannot be read: {exc.strerror}") from None
    try:
        calibration = Calibration.from_json(text)
    except ValueError as exc:
        raise InputError(f"--calibration {str(file)!r}: {exc}") from None
    return _scaled_preset(key, f"calibration {file.name} ({calibration.model} model)",
                          calibration.distortion, f"distortion of the calibration {file.name}")


@dataclass(frozen=True, eq=False)
class RecordingOverlay:
    """A recording's errors against the true angle (radians), for the error plot.

    Attributes
    ----------
    name : str
        File name.
    theta : ndarray, shape ``(n,)``
        True angle per sample, in ``[0, 2 pi)``.
    measured : ndarray
        ``wrap(atan2(Sin, Cos) - theta)``.
    fitted : ndarray
        The fitted model's exact error at ``theta``.
    corrected : ndarray
        The error after the calibration built from the fit.
    distortion : Distortion
        The fitted distortion (in the recording's units).
    summary : str
        One line: samples, model, rms before and after.
    """

    name: str
    theta: FloatArray
    measured: FloatArray
    fitted: FloatArray
    corrected: FloatArray
    distortion: Distortion
    summary: str


def recording_preset(
    path: str | os.PathLike[str],
    *,
    key: str = "recording",
    preset: str | None = None,
    columns: Mapping[str, str | int] | None = None,
    reference_unit: str | None = None,
) -> tuple[Preset, RecordingOverlay | None]:
    """The fitted distortion of a recording, and its overlay when it has a reference angle.

    With a reference the harmonic model is fitted (:func:`quaderr.fit_harmonic`, K by BIC) and a
    harmonic calibration built from that fit corrects the samples; without one only the
    ellipse is fitted (:func:`quaderr.fit_ellipse`) and there is no overlay.
    """
    file = Path(path)
    kwargs: dict[str, object] = {"preset": preset, "columns": columns}
    if reference_unit is not None:
        kwargs["reference_unit"] = reference_unit
    elif preset is not None:
        kwargs["reference_unit"] = None  # the preset's own unit
    recording = read_recording(file, **kwargs)  # type: ignore[arg-type]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # stated in the summary's figures instead
        if recording.reference is None:
            ellipse = fit_ellipse(recording.sin, recording.cos)
            return _scaled_preset(key, f"recording {file.name} (ellipse fit)",
                                  ellipse.distortion, f"ellipse fit of {file.name} (no "
                                  "reference angle: no measured error)"), None
        fit = fit_harmonic(recording.sin, recording.cos, recording.reference)
        calibration = Calibration.from_fit(fit, n_samples=recording.n_samples,
                                           source=str(file))
        psi = calibration.correct(recording.sin, recording.cos)
    theta = np.mod(fit.true_angle(recording.reference), 2 * np.pi)
    measured = wrap(np.arctan2(recording.sin, recording.cos) - theta)
    fitted = exact_error(theta, fit.distortion)
    corrected = wrap(fit.direction * (psi - recording.reference))
    before = float(np.sqrt(np.mean((measured - measured.mean()) ** 2)))
    after = float(np.sqrt(np.mean((corrected - corrected.mean()) ** 2)))
    summary = (f"{file.name}: {recording.n_samples} samples, harmonic fit K = {fit.harmonics}, "
               f"rms error {math.degrees(before):.4g} deg measured, "
               f"{math.degrees(after):.4g} deg after correction")
    overlay = RecordingOverlay(name=file.name, theta=theta, measured=measured, fitted=fitted,
                               corrected=corrected, distortion=fit.distortion, summary=summary)
    preset_ = _scaled_preset(key, f"recording {file.name} (harmonic fit, K = {fit.harmonics})",
                             fit.distortion, f"harmonic fit of {file.name}")
    return preset_, overlay
