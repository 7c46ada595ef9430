"""Out-of-sample assessment of a calibration: interleaved K-fold cross-validation.

A calibration fitted to a recording and assessed on the same samples is assessed *in sample*:
the fit has already absorbed part of the noise of those samples (a linear least-squares fit
of ``p`` coefficients per channel removes about ``p / N`` of the noise power), so the
corrected error it reports is optimistic.  :func:`cross_validate` measures it *out of sample*:
the samples are split into ``K`` interleaved folds, a calibration is fitted on ``K - 1`` of
them and applied to the held-out fold, and the held-out residuals of all ``K`` folds are
pooled into one corrected-error waveform, every sample of which was corrected by a
calibration that never saw it.

This module uses :class:`~quaderr.sensor.calibration.Calibration` (its ``fit``, ``correct``
and ``assess``) and nothing else of the package but the model's :func:`~quaderr.model.wrap`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model import wrap
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.recording import Recording

__all__ = ["CrossValidation", "cross_validate"]

FloatArray = NDArray[np.float64]

#: Default number of folds.
DEFAULT_FOLDS = 5


@dataclass(frozen=True, eq=False)
class CrossValidation:
    """The corrected angle error of a calibration, out of sample and in sample (radians).

    Attributes
    ----------
    folds : int
        Number of folds ``K``.
    block : int
        Consecutive samples kept together in one fold (1: sample by sample).
    scheme : str
        How the samples were split, in words.
    model : str
        Calibration model fitted (``"harmonic"`` or ``"ellipse"``).
    n_samples : int
        Samples of the recording; every one is held out exactly once.
    fold_sizes : tuple of int
        Held-out samples per fold.
    fold_harmonics : tuple of int
        Harmonic order ``K`` of the calibration fitted on each fold's training samples (chosen
        afresh on each, when the order is automatic).
    in_sample_harmonics : int
        That of the calibration fitted on (or given for) the whole recording.
    peak_out_of_sample, rms_out_of_sample : float
        Largest absolute value and rms of the pooled held-out corrected error about its
        circular mean.
    peak_in_sample, rms_in_sample : float
        The same for the calibration of the whole recording applied to the whole recording.
    fold_rms : tuple of float
        rms of each fold's held-out corrected error about the pooled circular mean.
    out_of_sample_error : ndarray, shape ``(n_samples,)``
        The pooled held-out corrected error per sample, ``wrap(correct_k(sin, cos) -
        reference)`` with ``k`` the sample's fold, in recording order (read-only).

    Notes
    -----
    With the circular mean ``m = arg mean exp(i e)`` of an error ``e`` and ``c = wrap(e - m)``,
    ``peak = max |c|`` and ``rms = sqrt(mean c^2)``; the mean is removed because a constant is
    indistinguishable from the zero of the reference (as in
    :class:`~quaderr.sensor.calibration.CorrectionAssessment`, whose ``rms_after`` equals
    ``rms_in_sample``).  Each fold's calibration fits its own reference offset, so the pooled
    error keeps the fold-to-fold scatter of the offset: that scatter is part of the
    out-of-sample error.  For a linear fit of ``p`` coefficients per channel on ``N`` samples
    with independent noise of angle rms ``sigma``, ``rms_in_sample^2 ~ sigma^2 (1 - p/N)`` and
    ``rms_out_of_sample^2 ~ sigma^2 (1 + p/N_train)``, ``N_train = N (K - 1) / K``.
    """

    folds: int
    block: int
    scheme: str
    model: str
    n_samples: int
    fold_sizes: tuple[int, ...]
    fold_harmonics: tuple[int, ...]
    in_sample_harmonics: int
    peak_out_of_sample: float
    rms_out_of_sample: float
    peak_in_sample: float
    rms_in_sample: float
    fold_rms: tuple[float, ...]
    out_of_sample_error: FloatArray

    @property
    def optimism(self) -> float:
        """``rms_out_of_sample / rms_in_sample`` (inf when the in-sample error is 0)."""
        if self.rms_in_sample == 0.0:
            return math.inf
        return self.rms_out_of_sample / self.rms_in_sample


def _check_count(name: str, value: Any, low: int) -> int:
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if int(value) < low:
        raise InputError(f"{name} must be at least {low}, got {value}")
    return int(value)


def fold_labels(n_samples: int, folds: int, block: int = 1) -> NDArray[np.intp]:
    """Fold of each sample in the interleaved split: ``(i // block) mod folds``.

    Parameters
    ----------
    n_samples : int
        Number of samples.
    folds : int
        Number of folds ``K >= 2``.
    block : int
        Consecutive samples that go to the same fold.

    Returns
    -------
    ndarray of intp, shape ``(n_samples,)``
    """
    n = _check_count("n_samples", n_samples, 0)
    k = _check_count("folds", folds, 2)
    b = _check_count("block", block, 1)
    return (np.arange(n, dtype=np.intp) // b) % k


def _spread(error: FloatArray, centre: float | None = None) -> tuple[float, float, float]:
    """``(circular mean, peak, rms)`` of an angle error about its circular mean (or centre)."""
    mean = float(np.angle(np.mean(np.exp(1j * error)))) if centre is None else centre
    centred = wrap(error - mean)
    return mean, float(np.max(np.abs(centred))), float(math.sqrt(np.mean(centred * centred)))


def _subset(recording: Recording, mask: NDArray[np.bool_], label: str) -> Recording:
    assert recording.reference is not None
    return Recording(
        sin=recording.sin[mask],
        cos=recording.cos[mask],
        reference=recording.reference[mask],
        source=f"{recording.source} ({label})",
    )


def cross_validate(
    recording: Recording,
    *,
    folds: int = DEFAULT_FOLDS,
    block: int = 1,
    model: Literal["auto", "ellipse", "harmonic"] = "auto",
    harmonics: int | Literal["auto"] = "auto",
    calibration: Calibration | None = None,
) -> CrossValidation:
    """Corrected error of a calibration out of sample (interleaved K-fold) and in sample.

    Parameters
    ----------
    recording : Recording
        Samples with a ``reference`` angle (radians, as recorded).
    folds : int
        Number of folds ``K >= 2``.  Fold ``k`` holds the samples ``i`` with
        ``(i // block) mod K = k``, so that every fold spans the whole recording (the whole
        range of angles of a recording that turns steadily).
    block : int
        Consecutive samples kept in the same fold.  1 (default) interleaves sample by sample;
        a larger block keeps noise that is correlated over a few samples from leaking from
        the training folds into the held-out one.
    model, harmonics
        As for :meth:`Calibration.fit`; each fold's calibration is fitted with them (an
        automatic order is chosen afresh on each fold's training samples, as it would be on
        new data).
    calibration : Calibration, optional
        The calibration of the whole recording for the in-sample figures; by default it is
        fitted with ``model`` and ``harmonics``.

    Returns
    -------
    CrossValidation

    Raises
    ------
    InputError
        The recording has no reference, or too few samples for ``folds`` folds.

    Notes
    -----
    For each fold ``k``: ``C_k = Calibration.fit(samples not in fold k)`` and
    ``e_i = wrap(C_k.correct(sin_i, cos_i) - reference_i)`` for the samples ``i`` in fold
    ``k``.  The pooled ``e`` is summarised about its circular mean (see
    :class:`CrossValidation`).
    """
    if not isinstance(recording, Recording):
        raise TypeError(
            f"recording must be a quaderr.sensor.Recording, got {type(recording).__name__}"
        )
    if recording.reference is None:
        raise InputError(
            f"recording {recording.source!r} has no reference angle: the corrected error "
            "cannot be assessed (out of sample or in sample) without one"
        )
    if calibration is not None and not isinstance(calibration, Calibration):
        raise TypeError(
            f"calibration must be a Calibration or None, got {type(calibration).__name__}"
        )
    n = recording.n_samples
    k = _check_count("folds", folds, 2)
    b = _check_count("block", block, 1)
    if k * b > n:
        raise InputError(
            f"folds * block must not exceed the {n} samples of the recording, got "
            f"folds={k}, block={b}"
        )
    labels = fold_labels(n, k, b)
    reference = recording.reference
    pooled = np.empty(n)
    harmonics_used: list[int] = []
    sizes: list[int] = []
    model_name = ""
    for fold in range(k):
        held = labels == fold
        train = _subset(recording, ~held, f"training folds except {fold + 1} of {k}")
        fitted = Calibration.fit(train, model=model, harmonics=harmonics)
        model_name = fitted.model
        harmonics_used.append(fitted.harmonics)
        sizes.append(int(np.count_nonzero(held)))
        corrected = fitted.correct(recording.sin[held], recording.cos[held])
        pooled[held] = wrap(corrected - reference[held])
    whole = calibration if calibration is not None else Calibration.fit(
        recording, model=model, harmonics=harmonics
    )
    in_sample = wrap(whole.correct(recording.sin, recording.cos) - reference)
    centre, peak_out, rms_out = _spread(pooled)
    _, peak_in, rms_in = _spread(in_sample)
    fold_rms = tuple(_spread(pooled[labels == fold], centre)[2] for fold in range(k))
    pooled.setflags(write=False)
    scheme = (
        f"interleaved {k}-fold: sample i is held out in fold (i // {b}) mod {k}; each fold's "
        f"calibration is fitted on the other {k - 1} folds and corrects the held-out one"
    )
    return CrossValidation(
        folds=k,
        block=b,
        scheme=scheme,
        model=model_name,
        n_samples=n,
        fold_sizes=tuple(sizes),
        fold_harmonics=tuple(harmonics_used),
        in_sample_harmonics=whole.harmonics,
        peak_out_of_sample=peak_out,
        rms_out_of_sample=rms_out,
        peak_in_sample=peak_in,
        rms_in_sample=rms_in,
        fold_rms=fold_rms,
        out_of_sample_error=pooled,
    )
