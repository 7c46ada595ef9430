"""How :meth:`Calibration.fit` decides: the model for the data, the facts it keeps, the frame.

:func:`choose_model` picks the ellipse or harmonic model (and says why), :func:`fit_info` is the
JSON-safe ``info`` of a calibration built from a fit, :func:`aligned_frame` aligns an ellipse
calibration's output frame to a reference angle in one pass over the chunks.  Used by
:mod:`~quaderr.sensor.calibration`; imports only numpy (and the sensor's own modules).
"""

from __future__ import annotations

import numbers
import warnings
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from quaderr._errors import InputError
from quaderr._warnings import QuaderrWarning
from quaderr.sensor import calibration_schema
from quaderr.sensor.chunks import ChunkSource, frame_alignment
from quaderr.sensor.ellipse import EllipseFit
from quaderr.sensor.harmonic import HarmonicFit

if TYPE_CHECKING:  # pragma: no cover - typing only
    from quaderr.sensor.calibration import Calibration

__all__ = ["CalibrationModel", "aligned_frame", "choose_model", "fit_info"]

CalibrationModel = Literal["ellipse", "harmonic"]


def choose_model(
    model: Any, harmonics: Any, has_reference: bool, source: str
) -> tuple[CalibrationModel, str]:
    """The model :meth:`Calibration.fit` uses, and the reason stored in ``info``.

    Raises ValueError or TypeError for a model or ``harmonics`` the data cannot support.
    """
    if model not in ("auto", "ellipse", "harmonic"):
        raise InputError(f"model must be 'auto', 'ellipse' or 'harmonic', got {model!r}")
    if not (
        harmonics == "auto"
        or (isinstance(harmonics, numbers.Integral) and not isinstance(harmonics, bool))
    ):
        raise TypeError(f"harmonics must be an integer or 'auto', got {harmonics!r}")
    if model == "auto":
        chosen: CalibrationModel = "harmonic" if has_reference else "ellipse"
        reason = (
            "chosen automatically: the recording has a reference angle"
            + ("; K chosen automatically" if harmonics == "auto" else f"; K = {harmonics}")
            if has_reference
            else "chosen automatically: the recording has no reference angle (signals only)"
        )
    else:
        chosen = model
        reason = "requested" + (
            "; K chosen automatically"
            if model == "harmonic" and harmonics == "auto"
            else ""
        )
    if chosen == "harmonic" and not has_reference:
        raise InputError(
            "model='harmonic' needs a reference angle, but the recording "
            f"{source!r} has none; use model='ellipse'"
        )
    if chosen == "ellipse" and harmonics not in ("auto", 1):
        raise InputError(
            f"model='ellipse' has no harmonics to choose, got harmonics={harmonics!r}"
        )
    return chosen, reason


def fit_info(fitted: HarmonicFit | EllipseFit, n_samples: int, reason: str, source: str) -> dict[
    str, Any
]:
    """``info`` of a calibration built from ``fitted``: the facts of the fit, JSON-safe."""
    if isinstance(fitted, HarmonicFit):
        fit_info: dict[str, Any] = dict(
            estimator="fit_harmonic",
            harmonics=int(fitted.harmonics),
            criterion=calibration_schema.json_safe(getattr(fitted, "criterion", None)),
        )
    else:
        fit_info = dict(estimator="fit_ellipse", harmonics=1)
    return {
        "model_reason": reason,
        "source": source,
        "n_samples": int(n_samples),
        **fit_info,
        "noise_rms": float(fitted.noise_rms),
        "fit_warnings": [str(w) for w in (getattr(fitted, "warnings", ()) or ())],
        "stderr": calibration_schema.named_values(fitted.parameter_names, fitted.stderr),
    }


def aligned_frame(
    calibration: Calibration, make_chunks: ChunkSource
) -> tuple[int, float, dict[str, Any]]:
    """``(direction, reference_offset, info)`` of ``calibration`` aligned to the reference.

    The direction is the sign ``s`` that maximises ``|mean exp(i (phi - s ref))|`` over the
    corrected angle ``phi``, the offset follows from that mean's argument; warns
    (QuaderrWarning) when the coherence is below 0.5 (the reference does not follow the
    signals).
    """
    direction, mean, strength = frame_alignment(calibration.correct, make_chunks)
    if strength < 0.5:
        warnings.warn(
            f"the reference angle does not follow the signals (coherence {strength:.2f}); "
            "the output frame of the ellipse calibration is unreliable",
            QuaderrWarning,
            stacklevel=4,
        )
    # phi = theta_e ~ direction * ref + offset (the frame convention of fit_harmonic).
    offset = calibration.direction * float(np.angle(mean)) + calibration.reference_offset
    info = dict(calibration.info)
    info["frame"] = "aligned to the reference angle (circular mean)"
    return direction * calibration.direction, offset, info
