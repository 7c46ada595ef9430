"""Which of the paper's series describes the current distortion, and its two curves.

The paper's series each treat one kind of distortion: an amplitude ratio (eq. (14)), phase
shifts (eq. (19)), an offset of Cos (eq. (21)), of Sin (eq. (22)) or equal offsets of both
(eq. (23)), and a common signal ``Delta_c cos`` (eq. (26)) or ``Delta_s sin`` (eq. (27)).
:func:`match_equation` finds the kinds of distortion that are active; when exactly one is and
a registry entry (:data:`quaderr.paper.EQUATIONS`) covers it inside its stated domain, it
evaluates that entry as printed and as corrected on the page's grid.  Otherwise it says why no
equation applies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from quaderr.model import Distortion, theory, wrap
from quaderr.paper import EQUATIONS, DomainError

__all__ = ["PaperMatch", "active_kinds", "match_equation"]

FloatArray = NDArray[np.float64]

#: Terms summed at most (conditionally convergent series, ratios near 1).
MAX_TERMS = 400
#: Terms summed at least.
MIN_TERMS = 15
#: A geometric series is summed until ``ratio^n / n`` falls below this.
TERM_TOLERANCE = 1e-13

_KIND_WORDS = {
    "offset": "offsets",
    "amplitude": "an amplitude mismatch",
    "phase": "phase shifts",
    "common_cos": "a common signal Delta_c cos",
    "common_sin": "a common signal Delta_s sin",
    "harmonics": "input harmonics",
}


@dataclass(frozen=True, eq=False)
class PaperMatch:
    """The paper equation that describes a distortion, or why none does.

    Attributes
    ----------
    kinds : tuple of str
        The active kinds of distortion (``offset``, ``amplitude``, ``phase``, ``common_cos``,
        ``common_sin``, ``harmonics``).
    eq_id : str or None
        Registry key of the applicable entry (e.g. ``"21b"``), None when none applies.
    number : str or None
        The paper's label, e.g. ``"(21), |A0/A1| <= 1"``.
    params : dict
        The entry's symbols and their values (radians for angles).
    printed_text, corrected_text : str
        The formulas as text ("" when none applies).
    has_correction : bool
        Whether the registry holds an erratum for the printed formula.
    n_terms : int
        Series terms summed.
    printed, corrected : ndarray or None
        The two series on the grid (radians, wrapped); None when none applies.
    printed_deviation, corrected_deviation : float
        ``max |wrap(series - exact)|`` on the grid (radians; ``inf`` where the series diverges),
        leaving out the samples within JUMP_MARGIN of a jump of the error.
    printed_rms, corrected_rms : float
        The rms of ``wrap(series - exact)`` on the same samples.
    reason : str
        One sentence: which equation applies and how well, or why none does.
    """

    kinds: tuple[str, ...]
    eq_id: str | None
    number: str | None
    params: dict[str, float]
    printed_text: str
    corrected_text: str
    has_correction: bool
    n_terms: int
    printed: FloatArray | None
    corrected: FloatArray | None
    printed_deviation: float
    corrected_deviation: float
    printed_rms: float
    corrected_rms: float
    reason: str


def active_kinds(d: Distortion) -> tuple[str, ...]:
    """The kinds of distortion present in the single distortion ``d``."""
    kinds = []
    if float(d.cos_offset) != 0.0 or float(d.sin_offset) != 0.0:
        kinds.append("offset")
    if float(d.cos_amplitude) != float(d.sin_amplitude):
        kinds.append("amplitude")
    if float(d.cos_phase) != 0.0 or float(d.sin_phase) != 0.0:
        kinds.append("phase")
    if float(d.common_cos) != 0.0:
        kinds.append("common_cos")
    if float(d.common_sin) != 0.0:
        kinds.append("common_sin")
    terms = [*d.cos_harmonics.values(), *d.sin_harmonics.values()]
    if any(float(amplitude) != 0.0 for amplitude, _ in terms):
        kinds.append("harmonics")
    return tuple(kinds)


def _candidates(d: Distortion, kind: str) -> tuple[tuple[str, ...], dict[str, float], str]:
    """Registry entries that may describe the single ``kind`` of ``d``, their params, a note."""
    a0, b0 = float(d.cos_offset), float(d.sin_offset)
    a1, b1 = float(d.cos_amplitude), float(d.sin_amplitude)
    if kind == "amplitude":
        return ("14",), {"B1": b1, "A1": a1}, ""
    if kind == "phase":
        return ("19",), {"phi_s": float(d.sin_phase), "phi_c": float(d.cos_phase)}, ""
    if kind == "common_cos":
        return ("26",), {"Delta_c": float(d.common_cos), "A1": a1}, ""
    if kind == "common_sin":
        return ("27",), {"Delta_s": float(d.common_sin), "A1": a1}, ""
    if kind == "offset":
        if b0 == 0.0:
            return ("21b", "21a", "21c"), {"A0": a0, "A1": a1}, ""
        if a0 == 0.0:
            return ("22b", "22a", "22c"), {"B0": b0, "B1": b1}, ""
        if a0 == b0:
            return ("23b", "23a", "23c"), {"A0": a0, "A1": a1}, ""
        return (), {}, (
            "the paper has series for an offset of one channel (eqs. (21), (22)) and for equal "
            f"offsets (eq. (23)), not for A0 = {a0:.6g} and B0 = {b0:.6g} together"
        )
    return (), {}, "the paper has no series for input harmonics"


def _n_terms(ratio: float, convergence: str) -> int:
    if convergence != "geometric" or not ratio < 1.0:
        return MAX_TERMS
    if ratio == 0.0:
        return MIN_TERMS
    needed = math.log(TERM_TOLERANCE) / math.log(ratio)
    return int(min(MAX_TERMS, max(MIN_TERMS, math.ceil(needed))))


def _wrapped(series: FloatArray) -> FloatArray:
    """Wrapped to (-pi, pi]; NaN where a divergent series overflowed."""
    finite = np.isfinite(series)
    return np.where(finite, wrap(np.where(finite, series, 0.0)), np.nan)


#: Samples this close to a jump of the error are left out of the deviations (radians): a
#: Fourier series takes the mid value at a jump and rings beside it (Gibbs).
JUMP_MARGIN = math.radians(3.0)


def _away_from_jumps(d: Distortion, theta: FloatArray) -> NDArray[np.bool_]:
    """Grid points farther than JUMP_MARGIN from every jump of the wrapped error."""
    angles = np.asarray(theory.jump_points(d).angle, dtype=np.float64)
    angles = angles[np.isfinite(angles)]
    if angles.size == 0:
        return np.ones(theta.shape, dtype=bool)
    gap = np.abs(wrap(theta[:, None] - angles[None, :]))
    return np.asarray(np.min(gap, axis=-1) > JUMP_MARGIN)


def _deviation(series: FloatArray, exact: FloatArray,
               keep: NDArray[np.bool_]) -> tuple[float, float]:
    """Maximum and rms of ``wrap(series - exact)`` where ``keep``; ``inf`` if divergent."""
    if not np.all(np.isfinite(series)):
        return math.inf, math.inf
    gap = wrap(series - exact)[keep]
    return float(np.max(np.abs(gap))), float(math.sqrt(np.mean(gap * gap)))


def _deg(value: float) -> str:
    return "diverges" if not math.isfinite(value) else f"{math.degrees(value):.3g} deg"



def _none(kinds: tuple[str, ...], reason: str) -> PaperMatch:
    return PaperMatch(kinds=kinds, eq_id=None, number=None, params={}, printed_text="",
                      corrected_text="", has_correction=False, n_terms=0, printed=None,
                      corrected=None, printed_deviation=math.nan,
                      corrected_deviation=math.nan, printed_rms=math.nan,
                      corrected_rms=math.nan, reason=reason)


def match_equation(d: Distortion, theta: FloatArray, exact: FloatArray) -> PaperMatch:
    """The paper equation for ``d`` evaluated on ``theta``, or the reason none applies.

    Parameters
    ----------
    d : Distortion
        A single distortion.
    theta : ndarray, shape ``(n,)``
        The grid (radians).
    exact : ndarray, shape ``(n,)``
        The exact error of ``d`` on ``theta`` (radians), for the deviations.

    Notes
    -----
    A geometric series with ratio ``r`` (:meth:`quaderr.paper.PaperEquation.series_ratio`) is
    summed to ``n`` terms with ``r^n < 1e-13`` (at least 15, at most 400); conditionally
    convergent ones (outer offset branches) to 400 terms.  Both curves are wrapped to
    ``(-pi, pi]`` like the exact error.
    """
    kinds = active_kinds(d)
    if not kinds:
        return _none(kinds, "no distortion is active: the error is zero, and every series is 0")
    if len(kinds) > 1:
        words = ", ".join(_KIND_WORDS[k] for k in kinds)
        return _none(kinds, f"more than one kind of distortion is active ({words}); each of "
                            "the paper's series treats one kind alone")
    ids, params, note = _candidates(d, kinds[0])
    if not ids:
        return _none(kinds, note)
    for eq_id in ids:
        entry = EQUATIONS[eq_id]
        if bool(entry.in_domain(params)):
            break
    else:
        entry = EQUATIONS[ids[0]]
        domains = "; ".join(EQUATIONS[i].domain_text for i in ids)
        got = ", ".join(f"{k} = {v:.6g}" for k, v in params.items())
        label = entry.number.split(",")[0]
        return _none(kinds, f"eq. {label} does not apply: it is stated only for {domains}; "
                            f"here {got}")
    ratio = float(entry.series_ratio(params))
    n_terms = _n_terms(ratio, entry.convergence)
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            printed = _wrapped(entry.printed(theta, params, n_terms))
            corrected = _wrapped(entry.corrected(theta, params, n_terms))
    except DomainError as exc:  # pragma: no cover - in_domain was checked just above
        return _none(kinds, str(exc))
    keep = _away_from_jumps(d, theta)
    printed_deviation, printed_rms = _deviation(printed, exact, keep)
    corrected_deviation, corrected_rms = _deviation(corrected, exact, keep)
    how = "geometric" if entry.convergence == "geometric" else "conditionally convergent"
    if entry.has_correction:
        verdict = (f"deviation from the exact error as printed: max {_deg(printed_deviation)}, "
                   f"rms {_deg(printed_rms)}; corrected: max {_deg(corrected_deviation)}, "
                   f"rms {_deg(corrected_rms)}")
    else:
        verdict = (f"printed correctly (no erratum); deviation from the exact error: max "
                   f"{_deg(corrected_deviation)}, rms {_deg(corrected_rms)}")
    if not np.all(keep):
        verdict += (f" (farther than {math.degrees(JUMP_MARGIN):g} deg from the jumps, where a "
                    "Fourier series rings)")
    reason = f"eq. {entry.number} applies ({how}, {n_terms} terms): {verdict}"
    return PaperMatch(
        kinds=kinds,
        eq_id=entry.id,
        number=entry.number,
        params=dict(params),
        printed_text=entry.printed_formula.text,
        corrected_text=(entry.corrected_formula or entry.printed_formula).text,
        has_correction=entry.has_correction,
        n_terms=n_terms,
        printed=printed,
        corrected=corrected,
        printed_deviation=printed_deviation,
        corrected_deviation=corrected_deviation,
        printed_rms=printed_rms,
        corrected_rms=corrected_rms,
        reason=reason,
    )
