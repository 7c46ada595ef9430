"""The attribution of the error to its causes, batched for the page's per-change budget.

:func:`quaderr.attribute` evaluates the exact model once per cause (one factorisation each),
which for ten input harmonics takes longer than a slider step may.  :func:`fast_attribution`
computes the same :class:`quaderr.sensor.Attribution` with all causes in one batched
:class:`~quaderr.model.Distortion`: the waveforms from one :func:`quaderr.angle_error` call
(the model's direct ``Arg(z e^{-i theta})`` kernel, equal to the exact error to rounding) and
the dominant harmonics from one FFT of those waveforms on the grid.  The causes, their labels
and the shares are those of :func:`quaderr.attribute`; ``tests/test_explore_compute.py`` checks
that the two agree.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from quaderr.model import Distortion, angle_error, exact_error, spectrum_of, wrap
from quaderr.sensor import Attribution, Contribution

__all__ = ["fast_attribution"]

FloatArray = NDArray[np.float64]

_SCALARS = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase",
            "sin_phase", "common_cos", "common_sin")
_ORDINAL = {1: "1st", 2: "2nd", 3: "3rd"}


def _ordinal(k: int) -> str:
    return _ORDINAL.get(k, f"{k}th")


def _causes(d: Distortion) -> list[tuple[str, str, dict[str, Any]]]:
    """Each cause alone on an ideal sensor of the mean amplitude (as quaderr.attribute)."""
    a1, b1 = float(d.cos_amplitude), float(d.sin_amplitude)
    mean = 0.5 * (a1 + b1)
    ideal: dict[str, Any] = {name: 0.0 for name in _SCALARS}
    ideal.update(cos_amplitude=mean, sin_amplitude=mean, cos_harmonics={}, sin_harmonics={})
    out: list[tuple[str, str, dict[str, Any]]] = []
    if float(d.cos_offset) != 0 or float(d.sin_offset) != 0:
        out.append(("offsets", "offsets of Cos and Sin",
                    {**ideal, "cos_offset": float(d.cos_offset),
                     "sin_offset": float(d.sin_offset)}))
    if a1 != b1:
        out.append(("amplitude", "amplitude mismatch of Sin and Cos",
                    {**ideal, "cos_amplitude": a1, "sin_amplitude": b1}))
    if float(d.cos_phase) != 0 or float(d.sin_phase) != 0:
        out.append(("phase", "phase shifts of Sin and Cos",
                    {**ideal, "cos_phase": float(d.cos_phase),
                     "sin_phase": float(d.sin_phase)}))
    if float(d.common_cos) != 0 or float(d.common_sin) != 0:
        out.append(("common", "common-mode signals",
                    {**ideal, "common_cos": float(d.common_cos),
                     "common_sin": float(d.common_sin)}))
    for channel, terms in (("cos", d.cos_harmonics), ("sin", d.sin_harmonics)):
        for k, (amplitude, phase) in sorted(terms.items()):
            if float(amplitude) != 0:
                out.append((f"{channel}_harmonic_{k}", f"{_ordinal(k)} harmonic of "
                            f"{channel.capitalize()}",
                            {**ideal, f"{channel}_harmonics": {k: (float(amplitude),
                                                                   float(phase))}}))
    return out


def _batch(members: list[dict[str, Any]]) -> Distortion:
    """One Distortion holding ``members`` (absent harmonic orders are zero)."""
    fields: dict[str, Any] = {name: np.array([m[name] for m in members]) for name in _SCALARS}
    for key in ("cos_harmonics", "sin_harmonics"):
        orders = sorted({k for m in members for k in m[key]})
        fields[key] = {
            k: (np.array([m[key].get(k, (0.0, 0.0))[0] for m in members]),
                np.array([m[key].get(k, (0.0, 0.0))[1] for m in members]))
            for k in orders
        }
    return Distortion(**fields)


#: Harmonic amplitudes below this (radians) are rounding noise of the grid waveforms.
NOISE_FLOOR = 1e-13


def _dominant(amplitudes: FloatArray) -> tuple[tuple[int, float], ...]:
    """Up to three largest harmonics above 1 % of the largest (and above rounding noise)."""
    order = np.argsort(-amplitudes)[:3]
    top = float(amplitudes[order[0]]) if order.size else 0.0
    return tuple((int(i) + 1, float(amplitudes[i])) for i in order
                 if amplitudes[i] > max(0.01 * top, NOISE_FLOOR))


def fast_attribution(d: Distortion, total: FloatArray, *, n_harmonics: int = 15,
                     remove_mean: bool = True) -> Attribution:
    """The attribution of ``d`` on the uniform grid of ``total`` (its exact error there).

    Parameters
    ----------
    d : Distortion
        A single distortion.
    total : ndarray, shape ``(n,)``
        The exact error of ``d`` at ``theta_k = 2 pi k / n`` (radians).
    n_harmonics : int
        Harmonics searched for the dominant ones, ``< n / 2``.
    remove_mean : bool
        Remove the mean error before the rms and shares, as :func:`quaderr.attribute` does.

    Notes
    -----
    As :func:`quaderr.attribute`: ``eps_total = sum_j eps_j + eps_interaction`` with each cause
    ``j`` alone on an ideal sensor of amplitude ``(A1 + B1)/2``, shares
    ``s_j = mean(eps_j eps_total) / mean(eps_total^2)`` (summing to 1).  Here all ``eps_j`` come
    from one batched :func:`quaderr.angle_error`, and the dominant harmonics from
    ``numpy.fft`` of the waveforms (:func:`quaderr.spectrum_of`), not from the exact spectrum.
    A cause whose error exceeds 90 deg somewhere is evaluated with :func:`quaderr.exact_error`
    alone, so that a jump that falls on a grid point is rounded as in the total.
    """
    n = total.shape[-1]
    theta = 2.0 * np.pi * np.arange(n) / n
    causes = _causes(d)
    raw = (angle_error(theta, _batch([fields for _, _, fields in causes]))
           if causes else np.zeros((0, n)))
    # A cause whose error nears +-180 deg may jump: on a sample that sits on the jump the two
    # kernels can round to opposite sides, so such causes take the exact model itself.
    for j in np.flatnonzero(np.max(np.abs(raw), axis=-1) > 0.5 * np.pi):
        raw[j] = exact_error(theta, Distortion(**causes[j][2]))
    interaction = wrap(total - raw.sum(axis=0))

    def centre(e: FloatArray) -> FloatArray:
        return np.asarray(e - e.mean(axis=-1, keepdims=True) if remove_mean else e)

    total_c = centre(total)
    power = float(np.mean(total_c * total_c))
    waves = centre(np.vstack([raw, interaction[None, :]]))
    amplitudes = spectrum_of(waves, n_harmonics).amplitude
    names = [(name, label) for name, label, _ in causes]
    names.append(("interaction", "interaction of the causes"))
    contributions = tuple(
        Contribution(
            name=name, label=label, peak_to_peak=float(np.ptp(wave)),
            rms=float(math.sqrt(np.mean(wave * wave))),
            share=float(np.mean(wave * total_c) / power) if power > 0 else 0.0,
            dominant=_dominant(np.asarray(amp, dtype=np.float64)),
        )
        for (name, label), wave, amp in zip(names, waves, amplitudes, strict=True)
    )
    return Attribution(
        distortion=d, contributions=contributions, total_peak_to_peak=float(np.ptp(total_c)),
        total_rms=float(math.sqrt(power)), theta=theta, total=total_c,
        errors={name: wave for (name, _), wave in zip(names, waves, strict=True)},
        remove_mean=remove_mean,
    )
