"""One unit of a fleet: read its recording, fit, calibrate, assess in and out of sample.

:func:`process_unit` is what a Dask task runs for each file.  It takes a *path* (the workers
load the data themselves, as Dask advises), never raises for a bad file, and returns one row
of the per-unit table as a plain ``dict`` (JSON-safe scalars), plus the unit's calibration as
JSON text.  A bad file becomes a row with ``status = "failed"`` and the reason in ``error``.

The error after calibration is reported out of sample as ``quaderr analyze`` reports it:
:func:`quaderr.sensor.cross_validate`, interleaved K-fold (sample ``i`` is in fold ``i mod K``,
each fold corrected by a calibration fitted on the others, with the same model and the same
choice of the number of harmonics as the unit's own calibration).
"""

from __future__ import annotations

import hashlib
import math
import os
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._atomic import atomic_write_text
from quaderr._warnings import IllConditionedWarning, QuaderrWarning
from quaderr.fleet.table import table_row
from quaderr.model import wrap
from quaderr.sensor import (
    BiasDetection,
    Calibration,
    CrossValidation,
    Recording,
    bias_of_fit,
    cross_validate,
    fit_harmonic,
    read_recording,
    remove_bias,
    shift_calibration,
)

__all__ = [
    "FAILING_WARNINGS",
    "UnitCurves",
    "UnitOptions",
    "calibration_name",
    "error_figures",
    "process_unit",
    "sha256_of",
    "unit_curves",
]

FloatArray = NDArray[np.float64]
ModelName = Literal["auto", "ellipse", "harmonic"]

_DEG = 180.0 / math.pi
_TWO_PI = 2.0 * math.pi

#: Fit warnings that make a unit fail (their parameters are not determined by the samples):
#: a partial arc and an ill-conditioned fit, by class.  Other warnings are kept in the
#: ``warnings`` column.
FAILING_WARNINGS: tuple[type[Warning], ...] = (IllConditionedWarning,)

#: Longest error message kept in the table (a binary file's "column names" can be long).
_MAX_MESSAGE = 300


@dataclass(frozen=True)
class UnitOptions:
    """How every unit of a fleet is read and fitted (the same for all units).

    Parameters
    ----------
    preset, columns, reference_unit, skip_invalid
        Passed to :func:`quaderr.read_recording`.
    model : {"auto", "ellipse", "harmonic"}
        Calibration model; ``"auto"`` is harmonic with a reference angle, else ellipse.
    harmonics : int or "auto"
        Signal harmonics K of the harmonic model (``"auto"``: by BIC, per unit).
    folds : int
        Folds of the interleaved cross-validation of the error after calibration (>= 2).
    calibrations : str or None
        Folder for the units' calibration JSON files (None: not written).
    centre : bool
        A centre outside the Lissajous curve, or offsets above half the amplitude, is a
        front-end bias (:func:`quaderr.sensor.bias_of_fit`): the unit is fitted and judged on
        its centred signals and its calibration includes the centre (False: as recorded).
    """

    preset: str | None = None
    columns: Mapping[str, str | int] | None = None
    reference_unit: Literal["turns", "deg", "rad"] | None = None
    skip_invalid: bool = False
    model: ModelName = "auto"
    harmonics: int | Literal["auto"] = "auto"
    folds: int = 5
    calibrations: str | None = None
    centre: bool = True
    extra: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.model not in ("auto", "ellipse", "harmonic"):
            raise ValueError(f"model must be 'auto', 'ellipse' or 'harmonic', got {self.model!r}")
        if not (self.harmonics == "auto" or (isinstance(self.harmonics, int)
                                             and not isinstance(self.harmonics, bool)
                                             and self.harmonics >= 1)):
            raise ValueError(f"harmonics must be 'auto' or an integer >= 1, got {self.harmonics!r}")
        if not isinstance(self.folds, int) or isinstance(self.folds, bool) or self.folds < 2:
            raise ValueError(f"folds must be an integer >= 2, got {self.folds!r}")


def sha256_of(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes (the unit's identity for ``--resume``)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def calibration_name(path: str, sha256: str) -> str:
    """File name of a unit's calibration: the recording's stem and the start of its hash."""
    return f"{Path(path).stem}.{sha256[:12]}.json"


def _message(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if not isinstance(exc, ValueError):  # OSError, LinAlgError, ...: say which
        text = f"{type(exc).__name__}: {text}"
    text = text.encode("ascii", "backslashreplace").decode("ascii")
    if len(text) > _MAX_MESSAGE:
        text = text[: _MAX_MESSAGE - 3] + "..."
    return text


def _check_complete(path: str) -> None:
    """A CSV must be text and end with a line break (else its last line may be cut in a number)."""
    if Path(path).suffix.lower() not in (".csv", ".txt"):
        return
    with open(path, "rb") as handle:
        head = handle.read(1 << 16)
        if b"\x00" in head:
            raise ValueError("the file is binary (NUL bytes), not a CSV recording")
        try:
            head.decode("utf-8")
        except UnicodeDecodeError as exc:
            if exc.start < len(head) - 4:  # not just a character cut at the block's end
                raise ValueError("the file is not UTF-8 text (binary?), not a CSV recording "
                                 f"(byte {exc.start})") from None
        handle.seek(0, os.SEEK_END)
        if handle.tell() == 0:
            return  # the reader reports an empty file
        handle.seek(-1, os.SEEK_END)
        if handle.read(1) not in (b"\n", b"\r"):
            raise ValueError(
                "the file does not end with a line break: its last line is cut off "
                "(truncated file?)"
            )


def error_figures(error: FloatArray) -> tuple[float, float, float]:
    """``(peak, rms, peak_to_peak)`` of a wrapped error about its circular mean (radians).

    Notes
    -----
    With ``m = arg(mean(exp(i e)))`` and ``c = wrap(e - m)``: ``peak = max |c|``,
    ``rms = sqrt(mean(c^2))``, ``peak_to_peak = max c - min c``.  The mean is removed because a
    constant is indistinguishable from the reference's zero (as in
    :class:`quaderr.CorrectionAssessment`).
    """
    mean = float(np.angle(np.mean(np.exp(1j * error))))
    centred = np.asarray(wrap(error - mean))
    return (float(np.max(np.abs(centred))), float(math.sqrt(np.mean(centred * centred))),
            float(np.ptp(centred)))


def _calibrate(recording: Recording, model: ModelName,
               harmonics: int | Literal["auto"]) -> tuple[Calibration, Any]:
    """Calibration of a recording and the harmonic fit behind it (None for the ellipse model)."""
    chosen = model if model != "auto" else (
        "harmonic" if recording.reference is not None else "ellipse")
    if chosen == "harmonic":
        if recording.reference is None:
            raise ValueError("model 'harmonic' needs a reference angle; the recording has none")
        fit = fit_harmonic(recording.sin, recording.cos, recording.reference,
                           harmonics=harmonics)
        reason = ("harmonic model: the recording has a reference angle" if model == "auto"
                  else "harmonic model: requested")
        calibration = Calibration.from_fit(fit, n_samples=recording.n_samples, reason=reason,
                                           source=str(recording.source))
        return calibration, fit
    calibration = Calibration.fit(recording, model="ellipse")
    return calibration, None


def _front_end(recording: Recording, calibration: Calibration, fit: Any,
               options: UnitOptions) -> tuple[Recording, Calibration, Any, BiasDetection, bool]:
    """The bias rule of ``quaderr analyze``: a rail-referenced unit is refitted centred.

    The decision comes from the unit's own fit (no second fit for a centred unit); a biased
    unit is centred and fitted again, so that its figures are those of the centred signals.
    Returns the recording, calibration and fit to judge, the bias, and whether it was removed.
    """
    stderr = calibration.info.get("stderr") or {}
    bias = bias_of_fit(calibration.distortion, {k: v for k, v in stderr.items()
                                                if v is not None})
    if not (bias.is_bias and options.centre):
        return recording, calibration, fit, bias, False
    centred = remove_bias(recording, bias)
    calibration, fit = _calibrate(centred, options.model, options.harmonics)
    return centred, calibration, fit, bias, True


def _bias_columns(bias: BiasDetection, removed: bool) -> dict[str, Any]:
    return {"bias_detected": bias.is_bias, "bias_removed": removed,
            "bias_cos_centre": bias.cos_centre, "bias_sin_centre": bias.sin_centre,
            "bias_offset_ratio": bias.offset_ratio, "bias_origin_inside": bias.origin_inside,
            "bias_reason": bias.reason}


def _failed(row: dict[str, Any], exc: BaseException) -> tuple[dict[str, Any], None]:
    return {key: row[key] for key in ("order", "path", "name", "sha256")} | {
        "status": "failed", "error": _message(exc)}, None


def process_unit(
    path: str, options: UnitOptions, *, order: int = 0, sha256: str | None = None
) -> tuple[dict[str, Any], str | None]:
    """Fit and assess one unit; never raises for a bad file.

    Parameters
    ----------
    path : str
        The unit's recording.
    options : UnitOptions
        How to read and fit it.
    order : int
        Position of the unit in the production order (the order of the inputs).
    sha256 : str, optional
        The file's hash if already known.

    Returns
    -------
    row : dict
        The unit's row in the table's units (see :mod:`quaderr.fleet.table`).
    calibration_json : str or None
        The unit's calibration (None for a failed unit).  Also written to
        ``options.calibrations`` when that is set.
    """
    start = time.perf_counter()
    row: dict[str, Any] = {"order": int(order), "path": str(path), "name": Path(path).name,
                           "sha256": sha256, "status": "ok", "error": None}
    try:
        if sha256 is None:
            row["sha256"] = sha256_of(path)
        _check_complete(path)
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always", QuaderrWarning)
            recording = read_recording(path, preset=options.preset, columns=options.columns,
                                       reference_unit=options.reference_unit,
                                       skip_invalid=options.skip_invalid)
            n_read = len(seen)
            calibration, fit = _calibrate(recording, options.model, options.harmonics)
            n_raw = len(seen)
            recording, calibration, fit, bias, removed = _front_end(recording, calibration,
                                                                    fit, options)
        kept = seen[:n_read] + (seen[n_raw:] if removed else seen[n_read:])  # the judged fit's
        messages = list(dict.fromkeys(str(w.message) for w in kept
                                      if issubclass(w.category, QuaderrWarning)))
        for item in kept:
            if issubclass(item.category, FAILING_WARNINGS):
                raise ValueError(str(item.message))
        with warnings.catch_warnings(record=True) as folds:  # the cross-validation's fits
            warnings.simplefilter("always", QuaderrWarning)
            row.update(_figures(recording, calibration, fit, options))
        row.update(_bias_columns(bias, removed))
        messages += [f"cross-validation: {m}" for m in dict.fromkeys(
            str(w.message) for w in folds if issubclass(w.category, QuaderrWarning))]
        row["warnings"] = "; ".join(messages) or None
    except (ValueError, OSError, ArithmeticError, np.linalg.LinAlgError) as exc:
        # bad data: an unreadable or damaged file, a degenerate fit (InputError and
        # RecordingError are ValueErrors); anything else is a bug and stops the run
        return _failed(row, exc)
    # the calibration of the raw signals: with a removed bias it includes the centre
    text = (shift_calibration(calibration, bias) if removed else calibration).to_json()
    if options.calibrations is not None:
        name = calibration_name(path, row["sha256"])
        atomic_write_text(Path(options.calibrations) / name, text)
        row["calibration"] = name
    row["seconds"] = time.perf_counter() - start
    return table_row(row), text


@dataclass(frozen=True, eq=False)
class UnitCurves:
    """A unit's samples and errors for its figure (radians; errors None without a reference)."""

    sin: FloatArray
    cos: FloatArray
    angle: FloatArray
    before: FloatArray | None
    after: FloatArray | None


def unit_curves(path: str, options: UnitOptions) -> UnitCurves:
    """Read and calibrate one unit again and return its curves (for the report's figures).

    A unit whose front-end bias :func:`process_unit` removed gives its centred signals.

    ``angle`` is the reference angle (radians, as recorded) or, without one, the corrected
    angle; ``before`` and ``after`` are the errors of :func:`process_unit` (after: out of
    sample).  Raises for a bad file, unlike :func:`process_unit`.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", QuaderrWarning)
        recording = read_recording(path, preset=options.preset, columns=options.columns,
                                   reference_unit=options.reference_unit,
                                   skip_invalid=options.skip_invalid)
        calibration, fit = _calibrate(recording, options.model, options.harmonics)
        recording, calibration, *_ = _front_end(recording, calibration, fit, options)
        if recording.reference is None:
            return UnitCurves(recording.sin, recording.cos,
                              calibration.correct(recording.sin, recording.cos), None, None)
        before, checked = _errors(recording, calibration, options)
    return UnitCurves(recording.sin, recording.cos, recording.reference, before,
                      np.asarray(checked.out_of_sample_error))


def _errors(recording: Recording, calibration: Calibration,
            options: UnitOptions) -> tuple[FloatArray, CrossValidation]:
    """Error before calibration (fitted frame) and the cross-validation of the calibration."""
    assert recording.reference is not None
    raw = np.arctan2(recording.sin, recording.cos)
    before = np.asarray(wrap(calibration.direction * (raw - calibration.reference_offset)
                             - recording.reference))
    checked = cross_validate(recording, folds=options.folds, model=calibration.model,
                             harmonics=options.harmonics, calibration=calibration)
    return before, checked


def _figures(recording: Recording, calibration: Calibration, fit: Any,
             options: UnitOptions) -> dict[str, Any]:
    info = calibration.info
    d = calibration.distortion
    out: dict[str, Any] = {
        "n_samples": recording.n_samples,
        "skipped": recording.skipped,
        "model": calibration.model,
        "harmonics": calibration.harmonics,
        "direction": calibration.direction,
        "reference_offset": calibration.reference_offset,
        "noise_rms": float(info.get("noise_rms", math.nan)),
        "angle_noise_rms": float(fit.angle_noise_rms) if fit is not None else None,
        "_distortion": d,
        "_stderr": dict(info.get("stderr", {}) or {}),
    }
    if recording.reference is not None:
        before, checked = _errors(recording, calibration, options)
        after_in = np.asarray(wrap(calibration.correct(recording.sin, recording.cos)
                                   - recording.reference))
        out["folds"] = checked.folds
        for key, values in (("before", before), ("after", checked.out_of_sample_error),
                            ("after_in_sample", after_in)):
            peak, rms, p2p = error_figures(values)
            out[f"error_{key}_peak"] = peak
            out[f"error_{key}_rms"] = rms
            out[f"error_{key}_peak_to_peak"] = p2p
    return out
