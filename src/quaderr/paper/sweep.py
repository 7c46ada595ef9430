"""Sweep one distortion parameter and record the error spectrum: the paper's method as an API.

The paper varies one parameter of eqs. (1)-(4) at a time, takes the FFT of the error and reads
the DC, amplitude and phase of each harmonic against the parameter (its *course*).
:func:`sweep` does the same, either exactly (``method="exact"``, the batched
:func:`~quaderr.model.spectrum.error_spectrum`) or as the paper did (``method="fft"``: sample the
brute-force :func:`~quaderr.model.error.angle_error` uniformly over one period and read the FFT bins
with :func:`~quaderr.model.spectrum.spectrum_of`).

Spectrum convention (sine form, eq. (7)): ``eps = dc + sum_n amplitude[n-1] sin(n theta +
phase[n-1])``, radians; ``H_n = amplitude e^{i phase}``; for the FFT ``X = fft(x)/N``,
``dc = Re X_0`` and ``H_n = 2i X_n``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from quaderr._errors import InputError
from quaderr.model.distortion import SCALAR_FIELDS, Distortion
from quaderr.model.error import angle_error
from quaderr.model.spectrum import error_spectrum, spectrum_of

__all__ = ["SweepResult", "sweep"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

Quantity = Literal["dc", "amplitude", "phase", "unwrapped_phase", "sin", "cos"]
_QUANTITIES = ("dc", "amplitude", "phase", "unwrapped_phase", "sin", "cos")
_HARMONIC_PARAM = re.compile(r"(cos|sin)_harmonics\[(\d+)\]\.(amplitude|phase)")


@dataclass(frozen=True)
class SweepResult:
    """Spectrum of the error along a one-parameter sweep.

    Attributes
    ----------
    parameter : str
        What was swept, e.g. ``"sin_phase"`` or ``"sin_amplitude / cos_amplitude"``.
    values : ndarray, shape ``(n,)``
        The swept values (radians for phases).
    dc : ndarray, shape ``(n,)``
        ``C0`` for each value, radians.
    amplitude, phase : ndarray, shape ``(n, n_harmonics)``
        ``C_m >= 0`` and ``phi_m in (-pi, pi]`` of harmonic order ``m = 1..n_harmonics``.
    method : {"exact", "fft"}
    n_samples : int or None
        Samples per period of the ``fft`` method (None for ``exact``).
    distortions : Distortion
        The batch of distortions, batch shape ``(n,)``.
    """

    parameter: str
    values: FloatArray
    dc: FloatArray
    amplitude: FloatArray
    phase: FloatArray
    method: Literal["exact", "fft"]
    n_samples: int | None
    distortions: Distortion

    @property
    def n_harmonics(self) -> int:
        """Number of harmonics recorded."""
        return int(self.amplitude.shape[-1])

    @property
    def harmonics(self) -> ComplexArray:
        """Complex ``H_m = C_m e^{i phi_m}``, shape ``(n, n_harmonics)``."""
        return np.asarray(self.amplitude * np.exp(1j * self.phase))

    def course(self, quantity: Quantity = "amplitude", order: int = 1) -> FloatArray:
        """One course against :attr:`values` (radians).

        Parameters
        ----------
        quantity : {"dc", "amplitude", "phase", "unwrapped_phase", "sin", "cos"}
            ``sin``/``cos`` are the components ``C_ms = C_m cos(phi_m)`` and
            ``C_mc = C_m sin(phi_m)`` of ``C_ms sin(m theta) + C_mc cos(m theta)`` (eq. (25));
            ``unwrapped_phase`` removes 2 pi jumps along the sweep.
        order : int
            Harmonic order ``m`` (ignored for ``dc``).
        """
        if quantity not in _QUANTITIES:
            raise InputError(
                f"quantity must be one of {', '.join(_QUANTITIES)}, got {quantity!r}"
            )
        if quantity == "dc":
            return self.dc
        if isinstance(order, bool) or not isinstance(order, int | np.integer) or not (
            1 <= order <= self.n_harmonics
        ):
            raise InputError(f"order must be an integer in [1, {self.n_harmonics}], got {order!r}")
        index = int(order) - 1
        if quantity == "amplitude":
            return self.amplitude[:, index]
        if quantity == "phase":
            return self.phase[:, index]
        if quantity == "unwrapped_phase":
            return np.unwrap(self.phase[:, index])
        h = self.harmonics[:, index]
        return np.asarray(h.real if quantity == "sin" else h.imag)


def _valid_parameters() -> str:
    fields = ", ".join(SCALAR_FIELDS)
    return (
        f"a scalar field ({fields}), a ratio 'field / field' such as "
        "'sin_amplitude / cos_amplitude', or 'cos_harmonics[k].amplitude' / "
        "'sin_harmonics[k].phase' with k >= 2"
    )


def _sweep_distortion(parameter: str, values: FloatArray, base: Distortion) -> Distortion:
    """The batch of distortions for the sweep (validates ``parameter``)."""
    text = parameter.strip()
    if text in SCALAR_FIELDS:
        return base.replace(**{text: values})
    if "/" in text:
        top, _, bottom = (part.strip() for part in text.partition("/"))
        if top in SCALAR_FIELDS and bottom in SCALAR_FIELDS and top != bottom:
            scale = float(getattr(base, bottom))
            if scale == 0.0:
                raise InputError(
                    f"sweep parameter {parameter!r}: base.{bottom} is 0, so the ratio is "
                    "undefined; give base a nonzero denominator"
                )
            return base.replace(**{top: values * scale})
    match = _HARMONIC_PARAM.fullmatch(text.replace(" ", ""))
    if match and int(match.group(2)) >= 2:
        channel, order, part = match.group(1), int(match.group(2)), match.group(3)
        name = f"{channel}_harmonics"
        mapping: dict[int, tuple[Any, Any]] = dict(getattr(base, name))
        amplitude, phase = mapping.get(order, (0.0, 0.0))
        mapping[order] = (values, phase) if part == "amplitude" else (amplitude, values)
        return base.replace(**{name: mapping})
    raise InputError(f"unknown sweep parameter {parameter!r}; valid are {_valid_parameters()}")


def sweep(
    parameter: str,
    values: ArrayLike,
    base: Distortion | None = None,
    *,
    n_harmonics: int = 15,
    method: Literal["exact", "fft"] = "exact",
    n_samples: int = 4096,
) -> SweepResult:
    """Sweep one parameter of ``base`` and return the error spectrum along the sweep.

    Parameters
    ----------
    parameter : str
        A scalar :class:`Distortion` field (``"sin_phase"``), a ratio of two
        (``"sin_amplitude / cos_amplitude"``: the numerator is set to
        ``value * base.<denominator>``), or an input harmonic
        (``"cos_harmonics[3].amplitude"``, ``"sin_harmonics[2].phase"``).
    values : array_like, shape ``(n,)``
        The values to sweep (radians for phases).
    base : Distortion, optional
        The other parameters (a single distortion, not a batch).  Default: no distortion.
    n_harmonics : int
        Harmonic orders ``1..n_harmonics`` to record.
    method : {"exact", "fft"}
        ``exact``: :func:`error_spectrum` on the whole batch.  ``fft``: the paper's way, the FFT
        of ``n_samples`` samples of :func:`angle_error` at ``theta_k = 2 pi k / N``.
    n_samples : int
        Samples per period for ``method="fft"``; must exceed ``2 * n_harmonics``.

    Returns
    -------
    SweepResult

    Notes
    -----
    The FFT estimate aliases: ``X_n`` picks up ``X_{n + jN}``.  Where the error is smooth this is
    negligible; where it jumps (a winding or a zero of the signal) the bins carry an error of
    order ``1/N``, which is what the paper's FFT data carried too.
    """
    if not isinstance(parameter, str):
        raise TypeError(f"parameter must be a string, got {parameter!r}")
    base = Distortion() if base is None else base
    if not isinstance(base, Distortion):
        raise TypeError(f"base must be a Distortion, got {type(base).__name__}")
    if base.batch_shape != ():
        raise InputError(f"base must be a single Distortion, got batch shape {base.batch_shape}")
    if method not in ("exact", "fft"):
        raise InputError(f"method must be 'exact' or 'fft', got {method!r}")
    raw = np.asarray(values)
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"values must be real numbers, got {values!r:.80}")
    swept = raw.astype(np.float64).ravel() if raw.ndim <= 1 else None
    if swept is None:
        raise InputError(f"values must be 1-D, got shape {raw.shape}")
    if swept.size == 0:
        raise InputError("values must not be empty")
    if not np.all(np.isfinite(swept)):
        raise InputError("values must be finite")
    distortions = _sweep_distortion(parameter, swept, base)
    if method == "exact":
        spectrum = error_spectrum(distortions, n_harmonics)
        samples_used: int | None = None
    else:
        if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer):
            raise TypeError(f"n_samples must be an integer, got {n_samples!r}")
        if n_samples <= 2 * n_harmonics:
            raise InputError(
                f"n_samples must exceed 2 * n_harmonics = {2 * n_harmonics}, got {n_samples!r}"
            )
        theta = 2.0 * np.pi * np.arange(int(n_samples)) / int(n_samples)
        spectrum = spectrum_of(angle_error(theta, distortions), n_harmonics)
        samples_used = int(n_samples)
    return SweepResult(
        parameter=parameter.strip(),
        values=swept,
        dc=np.asarray(spectrum.dc, dtype=np.float64),
        amplitude=np.asarray(spectrum.amplitude, dtype=np.float64),
        phase=np.asarray(spectrum.phase, dtype=np.float64),
        method=method,
        n_samples=samples_used,
        distortions=distortions,
    )
