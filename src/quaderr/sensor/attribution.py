"""Attribution: how much of the angle error each distortion causes.

:func:`attribute` splits the exact error of a Distortion into the errors of its causes, each
acting alone on an otherwise ideal sensor, plus the remainder from their interaction::

    eps_total(theta) = sum_j eps_j(theta) + eps_interaction(theta)

Causes: ``offsets`` (A0, B0), ``amplitude`` (B1 != A1), ``phase`` (phi_s, phi_c),
``common`` (Delta_c, Delta_s) and each input harmonic of each channel (``cos_harmonic_3``,
``sin_harmonic_2`` ...).  Every error is the exact model (:func:`quaderr.exact_error` on a
uniform grid, :func:`quaderr.error_spectrum` for the harmonics); nothing is linearised.
The module imports only numpy and the package's model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import Distortion
from quaderr.model.error import exact_error, wrap
from quaderr.model.spectrum import error_spectrum, spectrum_of

__all__ = ["Attribution", "Contribution", "attribute"]

FloatArray = NDArray[np.float64]

_ORDINAL = {1: "1st", 2: "2nd", 3: "3rd"}


def _ordinal(k: int) -> str:
    return _ORDINAL.get(k, f"{k}th")


@dataclass(frozen=True)
class Contribution:
    """The error of one cause acting alone (radians).

    Attributes
    ----------
    name : str
        Key: ``offsets``, ``amplitude``, ``phase``, ``common``, ``cos_harmonic_k``,
        ``sin_harmonic_k`` or ``interaction``.
    label : str
        Human-readable description, e.g. "3rd harmonic of Cos".
    peak_to_peak, rms : float
        Of this cause's error alone (the mean removed for ``rms`` when the attribution does).
    share : float
        Share of the total mean-square error, ``<eps_j, eps_total> / <eps_total, eps_total>``;
        the shares of all contributions (interaction included) sum to 1.  A negative share
        means the cause partly cancels the others.
    dominant : tuple of (int, float)
        Up to three ``(harmonic order n, amplitude C_n in rad)`` of this error, largest first
        (only those above 1 % of the largest).
    """

    name: str
    label: str
    peak_to_peak: float
    rms: float
    share: float
    dominant: tuple[tuple[int, float], ...]

    @property
    def share_percent(self) -> float:
        """``share`` in percent."""
        return 100.0 * self.share


@dataclass(frozen=True, eq=False)
class Attribution:
    """Result of :func:`attribute`.

    Attributes
    ----------
    distortion : Distortion
        The attributed distortion.
    contributions : tuple of Contribution
        One per cause present (nonzero), then ``interaction`` last.
    total_peak_to_peak, total_rms : float
        Of the total error (radians).
    theta : ndarray, shape ``(n,)``
        The uniform grid ``2 pi k / n``.
    total : ndarray, shape ``(n,)``
        The total error on the grid (mean removed when ``remove_mean``).
    errors : dict
        ``{name: error on the grid}`` of each contribution (same convention).
    remove_mean : bool
        Whether the mean error (indistinguishable from the zero of the reference) was removed.
    """

    distortion: Distortion
    contributions: tuple[Contribution, ...]
    total_peak_to_peak: float
    total_rms: float
    theta: FloatArray
    total: FloatArray
    errors: dict[str, FloatArray]
    remove_mean: bool

    def __getitem__(self, name: str) -> Contribution:
        """The contribution called ``name``."""
        for item in self.contributions:
            if item.name == name:
                return item
        raise KeyError(f"no contribution {name!r}; present: {[c.name for c in self.contributions]}")

    def ranked(self) -> tuple[Contribution, ...]:
        """Contributions by decreasing share (interaction included)."""
        return tuple(sorted(self.contributions, key=lambda c: -c.share))

    def sentences(self, *, limit: int = 3) -> tuple[str, ...]:
        """Plain statements of the largest shares, e.g. "62 % of the rms error comes from ..."."""
        out = []
        for item in self.ranked()[:limit]:
            if item.name == "interaction":
                out.append(
                    f"{item.share_percent:.0f} % of the mean-square error comes from the "
                    "interaction of the causes"
                )
            else:
                out.append(
                    f"{item.share_percent:.0f} % of the mean-square error comes from the "
                    f"{item.label}"
                )
        return tuple(out)


def _causes(d: Distortion) -> list[tuple[str, str, Distortion]]:
    """The single-cause distortions: each cause alone on an ideal sensor of mean amplitude."""
    a1, b1 = float(d.cos_amplitude), float(d.sin_amplitude)
    mean_amp = 0.5 * (a1 + b1)
    ideal = Distortion(cos_amplitude=mean_amp, sin_amplitude=mean_amp)
    out: list[tuple[str, str, Distortion]] = []
    if d.cos_offset != 0 or d.sin_offset != 0:
        out.append(("offsets", "offsets of Cos and Sin",
                    ideal.replace(cos_offset=d.cos_offset, sin_offset=d.sin_offset)))
    if a1 != b1:
        out.append(("amplitude", "amplitude mismatch of Sin and Cos",
                    Distortion(cos_amplitude=a1, sin_amplitude=b1)))
    if d.cos_phase != 0 or d.sin_phase != 0:
        out.append(("phase", "phase shifts of Sin and Cos",
                    ideal.replace(cos_phase=d.cos_phase, sin_phase=d.sin_phase)))
    if d.common_cos != 0 or d.common_sin != 0:
        out.append(("common", "common-mode signals",
                    ideal.replace(common_cos=d.common_cos, common_sin=d.common_sin)))
    for k, term in sorted(d.cos_harmonics.items()):
        if float(term[0]) != 0:
            out.append((f"cos_harmonic_{k}", f"{_ordinal(k)} harmonic of Cos",
                        ideal.replace(cos_harmonics={k: term})))
    for k, term in sorted(d.sin_harmonics.items()):
        if float(term[0]) != 0:
            out.append((f"sin_harmonic_{k}", f"{_ordinal(k)} harmonic of Sin",
                        ideal.replace(sin_harmonics={k: term})))
    return out


def _dominant(amplitudes: FloatArray) -> tuple[tuple[int, float], ...]:
    """Up to three largest harmonics, keeping only those above 1 % of the largest."""
    order = np.argsort(-amplitudes)[:3]
    top = float(amplitudes[order[0]]) if order.size else 0.0
    return tuple(
        (int(i) + 1, float(amplitudes[i])) for i in order if amplitudes[i] > 0.01 * top > 0
    )


def attribute(
    d: Distortion,
    *,
    n_samples: int = 4096,
    n_harmonics: int = 15,
    remove_mean: bool = True,
) -> Attribution:
    """Split the exact angle error of ``d`` into the contributions of its causes.

    Parameters
    ----------
    d : Distortion
        A single distortion (no batch).
    n_samples : int
        Grid size for the waveforms (``theta_k = 2 pi k / n_samples``), at least 64.
    n_harmonics : int
        Harmonics searched for the dominant ones.
    remove_mean : bool
        Remove the mean error before the rms and shares (default): a constant error cannot be
        told from the zero of the reference.

    Returns
    -------
    Attribution

    Notes
    -----
    Each cause ``j`` acts alone on an ideal sensor with both amplitudes equal to
    ``(A1 + B1)/2`` (the ``amplitude`` cause keeps ``A1`` and ``B1``).  Its error ``eps_j`` is
    :func:`quaderr.exact_error`; the interaction term is
    ``eps_total - sum_j eps_j`` (wrapped differences).  Shares are projections on the total,
    ``s_j = mean(eps_j eps_total) / mean(eps_total^2)``, so ``sum_j s_j = 1`` exactly.  The
    dominant harmonics come from :func:`quaderr.error_spectrum` (exact) for each cause and from
    :func:`quaderr.spectrum_of` for the interaction.
    """
    if not isinstance(d, Distortion):
        raise TypeError(f"d must be a Distortion, got {type(d).__name__}")
    if d.batch_shape:
        raise InputError(f"d must be a single Distortion, got batch shape {d.batch_shape}")
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 64:
        raise InputError(f"n_samples must be an integer >= 64, got {n_samples!r}")
    if isinstance(n_harmonics, bool) or not isinstance(n_harmonics, int) or not (
        1 <= n_harmonics < n_samples // 2
    ):
        raise InputError(
            f"n_harmonics must be an integer in [1, n_samples/2), got {n_harmonics!r}"
        )
    theta = 2 * np.pi * np.arange(n_samples) / n_samples
    total_raw = exact_error(theta, d)
    causes = _causes(d)
    raw = {name: exact_error(theta, dj) for name, _, dj in causes}
    interaction = wrap(total_raw - sum(raw.values(), np.zeros(n_samples)))

    def centre(e: FloatArray) -> FloatArray:
        return np.asarray(e - e.mean() if remove_mean else e, dtype=np.float64)

    total = centre(total_raw)
    power = float(np.mean(total * total))
    errors = {name: centre(e) for name, e in raw.items()}
    errors["interaction"] = centre(interaction)
    contributions = []
    for name, label, dj in causes:
        e = errors[name]
        spectrum = error_spectrum(dj, n_harmonics)
        contributions.append(Contribution(
            name=name,
            label=label,
            peak_to_peak=float(np.ptp(e)),
            rms=float(math.sqrt(np.mean(e * e))),
            share=float(np.mean(e * total) / power) if power > 0 else 0.0,
            dominant=_dominant(np.asarray(spectrum.amplitude, dtype=np.float64)),
        ))
    e = errors["interaction"]
    spectrum = spectrum_of(e, n_harmonics)
    contributions.append(Contribution(
        name="interaction",
        label="interaction of the causes",
        peak_to_peak=float(np.ptp(e)),
        rms=float(math.sqrt(np.mean(e * e))),
        share=float(np.mean(e * total) / power) if power > 0 else 0.0,
        dominant=_dominant(np.asarray(spectrum.amplitude, dtype=np.float64)),
    ))
    return Attribution(
        distortion=d,
        contributions=tuple(contributions),
        total_peak_to_peak=float(np.ptp(total)),
        total_rms=float(math.sqrt(power)),
        theta=theta,
        total=total,
        errors=errors,
        remove_mean=remove_mean,
    )
