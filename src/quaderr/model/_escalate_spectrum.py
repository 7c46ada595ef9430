"""The spectrum and the rms of the members float64 cannot decide, from extended precision.

Next to a cusp of the curve (a near-double root of ``u^K z`` straddling the unit circle) the
rounding of the Laurent coefficients alone moves the spectrum by ``EPS / delta``, and next to a
tangency of the curve to the negative real axis (a near-double zero of ``Im w``) it moves the
crossings by ``sigma_f / |f'|`` or leaves their pair undecided: beyond the 1e-9 deg promised,
and no float64 method does better (docs/theory.md 6.5, 6.8).  The members whose float64 bound
says so are recomputed one by one from their exact parameters at 40 digits
(:func:`quaderr.model._extended_spectrum.spectrum_mp`, docs/theory.md 6.9), and their DC,
harmonics and rms replaced; only where even 40 digits cannot decide (the curve passes within about
``1e-40 S`` of the origin, ``S`` the parameters' magnitudes) does a warning remain.  The float64
path of every other member is untouched: the trigger is one comparison per member.
"""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from quaderr._warnings import JumpUncertaintyWarning
from quaderr.model.distortion import Distortion

__all__ = ["ESCALATE_FRACTION", "Escalation", "escalate", "root_rows", "spectrum_rows"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]
IntArray = NDArray[np.int64]

#: A member is recomputed in extended precision where the float64 bound on what the rounding of
#: ``z`` moves its spectrum, through single roots (``JumpPoints.root_uncertainty``, a cusp,
#: docs/theory.md 6.8) plus through the crossings' positions and undecided tangencies
#: (``JumpPoints.uncertainty``, 6.5), exceeds this fraction of ``SPECTRUM_TOL``.  Below it the
#: float64 result stands: those bounds then leave ``3/4`` of the promise to the Parseval sum's
#: (``error_metrics`` escalates a member whose Parseval bound alone exceeds the promise), and
#: the float64 warning (``theory.warn_uncertain``, at the whole promise) can no longer fire.
#: A fraction of 1 (no margin) would leave a member with a bound just under the promise and a
#: Parseval bound beside it over the promise in total, undecided, where 40 digits decide it.
ESCALATE_FRACTION = 0.25

_J = TypeVar("_J")


def root_rows(root_uncertainty: FloatArray, tol: float) -> IntArray:
    """Flat indices of the members whose float64 bound exceeds ``ESCALATE_FRACTION tol``."""
    flat = np.asarray(root_uncertainty, dtype=np.float64).reshape(-1)
    return np.flatnonzero(flat > ESCALATE_FRACTION * tol).astype(np.int64)


def spectrum_rows(jumps: Any, tol: float) -> IntArray:
    """The members to escalate: float64 bound ``uncertainty + root_uncertainty`` over the trigger.

    ``jumps`` is a :class:`quaderr.model.theory.JumpPoints`: a cusp (the root bound) and a
    crossing next to a tangency (the jump bound) alike, so that the float64 spectrum warning is
    left to nothing that 40 digits decide.
    """
    return root_rows(np.asarray(jumps.uncertainty) + np.asarray(jumps.root_uncertainty), tol)


@dataclass(frozen=True)
class Escalation:
    """Members recomputed exactly (flat indices ``rows``) and their float64-rounded results.

    Attributes
    ----------
    rows : int ndarray
        Flat batch indices whose values below replace the float64 ones.
    attempted : int ndarray
        Every flat index tried (``rows`` and those left to float64, already warned about).
    dc, rms, bound, rms_bound : ndarray, shape ``(len(rows),)``
        DC, rms, and the proven bounds on their extended values (radians).
    harmonics : complex ndarray, shape ``(len(rows), n_harmonics)``
    """

    rows: IntArray
    attempted: IntArray
    dc: FloatArray
    harmonics: ComplexArray
    rms: FloatArray
    bound: FloatArray
    rms_bound: FloatArray

    def settle(self, jumps: _J) -> _J:
        """``jumps`` with the uncertainties of every attempted member replaced.

        ``jumps`` is a :class:`quaderr.model.theory.JumpPoints`.  Recomputed members get their
        exact bound, members left to float64 0 (:func:`escalate` has warned about them), so the
        float64 warning (``theory.warn_uncertain``) fires only for the members never tried.
        """
        if self.attempted.size == 0:
            return jumps
        fields: dict[str, Any] = {}
        for name in ("uncertainty", "root_uncertainty"):
            value = np.array(getattr(jumps, name), dtype=np.float64)
            flat = value.reshape(-1)
            flat[self.attempted] = 0.0
            if name == "root_uncertainty":
                flat[self.rows] = self.bound
            fields[name] = value
        return dataclasses.replace(jumps, **fields)  # type: ignore[type-var]


def escalate(
    d: Distortion,
    rows: IntArray,
    n_harmonics: int,
    *,
    tol: float,
    float_bound: FloatArray,
    caller: str,
    stacklevel: int,
) -> Escalation:
    """Recompute the members ``rows`` (flat indices of ``d``) at 40 digits where that decides them.

    A member is replaced where the extended computation decides every root's side, every
    crossing and its direction, and its proven bounds are below ``tol / 2`` (the rounding to
    float64 adds an ulp).  Members it cannot decide keep their float64 values, and a
    :class:`JumpUncertaintyWarning` (for the worst of them) states how close the curve passes to
    the origin and ``float_bound`` (the float64 bound of each flat member: the jump and root
    uncertainties, docs/theory.md 6.8), which still covers them.

    Returns
    -------
    Escalation
        The replaced members only.
    """
    shape = d.batch_shape
    kept: list[int] = []
    results = []
    left: list[tuple[int, str, float]] = []
    if rows.size:
        from quaderr.model._extended import DEFAULT_DPS
        from quaderr.model._extended_spectrum import spectrum_mp

        for i in rows:
            member = d[np.unravel_index(int(i), shape)] if shape else d
            try:
                result = spectrum_mp(member, n_harmonics)
            except (ValueError, ArithmeticError) as exc:
                # no convergence of the root finder (InputError), or an exactly repeated root
                # (a radius over a zero distance): the member stays with float64, warned
                left.append((int(i), f"{type(exc).__name__}: {exc}", float("nan")))
                continue
            if result.undecided:
                left.append((int(i), result.undecided, result.distance))
            elif max(result.bound, result.rms_bound) > tol / 2:
                left.append((int(i), f"its {DEFAULT_DPS}-digit bound is "
                                     f"{max(result.bound, result.rms_bound):.3g} rad",
                             result.distance))
            else:
                kept.append(int(i))
                results.append(result)
    if left:
        flat_bound = np.asarray(float_bound, dtype=np.float64).reshape(-1)
        index, reason, distance = max(left, key=lambda item: flat_bound[item[0]])
        position = tuple(int(j) for j in np.unravel_index(index, shape))
        where = f" (batch member {position})" if shape else ""
        what = (
            f"the curve passes within about {distance:.2g} S of the origin (S = the sum of the "
            f"parameters' magnitudes), closer than even extended precision resolves"
            if np.isfinite(distance)
            else "the extended-precision recomputation of this cusp failed"
        )
        warnings.warn(
            f"{caller}{where}: {what} ({reason}); the DC, harmonics and rms are uncertain by up "
            f"to {flat_bound[index]:.3g} rad",
            JumpUncertaintyWarning,
            stacklevel=stacklevel,
        )
    return Escalation(
        rows=np.array(kept, dtype=np.int64),
        attempted=np.asarray(rows, dtype=np.int64).reshape(-1),
        dc=np.array([r.dc for r in results], dtype=np.float64),
        harmonics=np.array([r.harmonics for r in results], dtype=np.complex128).reshape(
            len(results), n_harmonics),
        rms=np.array([r.rms for r in results], dtype=np.float64),
        bound=np.array([r.bound for r in results], dtype=np.float64),
        rms_bound=np.array([r.rms_bound for r in results], dtype=np.float64),
    )
