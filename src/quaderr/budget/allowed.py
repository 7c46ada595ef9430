"""Allowed tolerances: the largest tolerances whose exact worst case meets the target."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from quaderr.budget.spec import BudgetSpec, Tolerance
from quaderr.budget.worst import WorstCase, worst_case

__all__ = ["Allowed", "allowed_alone", "allowed_scale", "allowed_tolerances"]

Progress = Callable[[int], None]

#: A half-width of 180 deg already covers every phase.
_FULL_CIRCLE_DEG = 180.0


@dataclass(frozen=True)
class Allowed:
    """Allowed tolerances for the target.

    Attributes
    ----------
    alone : dict
        Key -> largest half-width ``t`` (spec units) with the worst case over nominal +- t,
        only that key varying, within the target; None when the target holds over the whole
        range (a phase over the full circle, or any value up to ``cap`` times the spec's own
        width).
    scale_all : float or None
        Largest factor ``s`` for all tolerances together (None: no limit up to ``cap``).
    rel_tol : float
        Relative accuracy of the roots (the returned value meets the target; ``1 + rel_tol``
        times it does not).
    """

    alone: dict[str, float | None]
    scale_all: float | None
    rel_tol: float


def _largest(
    worst: Callable[[float], WorstCase],
    target: float,
    start: float,
    cap: float,
    rel_tol: float,
) -> float | None:
    """Largest ``t`` in ``[0, cap]`` with ``worst(t) <= target``, to ``rel_tol`` (monotone).

    Bracketing by doubling (or halving) from ``start``, then Illinois regula falsi on
    ``worst(t) - target`` (each new point kept ``rel_tol/3`` inside the bracket, so the bracket
    closes from both sides) until ``[a, b]`` has ``b / a <= 1 + rel_tol``; returns the
    feasible end ``a``.
    """
    if worst(0.0).value > target:
        return 0.0
    t = min(start, cap)
    if worst(t).value <= target:
        a = t
        while True:
            if a >= cap:
                return None
            b = min(2.0 * a, cap)
            if worst(b).value > target:
                break
            a = b
    else:
        b = t
        a = t / 2.0
        while worst(a).value > target:
            b = a
            a /= 2.0
            if a < 1e-300:
                return 0.0
    ga, gb = worst(a).value - target, worst(b).value - target
    side = 0
    while b / a > 1.0 + rel_tol:
        guard = 1.0 + rel_tol / 3.0
        lo_guard, hi_guard = a * guard, b / guard
        x = a - ga * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        x = min(max(x, lo_guard), hi_guard) if lo_guard < hi_guard else math.sqrt(a * b)
        gx = worst(x).value - target
        if gx <= 0.0:
            a, ga = x, gx
            if side == -1:
                gb /= 2.0  # Illinois: the same end moved twice, halve the other's weight
            side = -1
        else:
            b, gb = x, gx
            if side == 1:
                ga /= 2.0
            side = 1
    return a


def allowed_alone(
    spec: BudgetSpec,
    key: str,
    *,
    rel_tol: float = 1e-3,
    cap: float = 1e4,
    rng: int = 0,
) -> float | None:
    """Largest symmetric half-width ``t`` for ``key`` alone (others at nominal), spec units.

    Phases (``_deg`` keys) stop at 180 deg (the full circle); other keys at ``cap`` times the
    spec's own half-width.
    """
    tol = spec.tolerances[key]
    width = max(abs(tol.lo), abs(tol.hi))
    angle = key.endswith("_deg")
    start = width if width > 0 else (1.0 if angle else 1e-3)
    limit = _FULL_CIRCLE_DEG if angle else cap * start

    def worst(t: float) -> WorstCase:
        return worst_case(
            spec.with_tolerances({key: Tolerance.symmetric(t)}),
            rng=rng,
            n_random=256,
            max_rounds=1,
            de_maxiter=30,
        )

    return _largest(worst, spec.target, min(start, limit), limit, rel_tol)


def allowed_scale(
    spec: BudgetSpec,
    *,
    rel_tol: float = 1e-3,
    cap: float = 1e4,
    rng: int = 0,
    progress: Progress | None = None,
) -> float | None:
    """Largest factor ``s`` with the worst case of all tolerances scaled by ``s`` in the target.

    ``uniform [lo, hi]`` becomes ``[s lo, s hi]``, a sigma ``s sigma``, a limit ``s limit``.
    Each worst case starts also from the previous one's worst point, scaled.
    """
    history: list[tuple[float, WorstCase]] = []

    def worst(s: float) -> WorstCase:
        starts = []
        if history and history[-1][0] > 0:
            s0, w0 = history[-1]
            starts.append({k: v * s / s0 for k, v in w0.at.items()})
        result = worst_case(
            spec.with_tolerances({k: spec.tolerances[k].scaled(s) for k in spec.keys}),
            rng=rng,
            max_rounds=1,
            starts=starts,
        )
        history.append((s, result))
        if progress is not None:
            progress(1)
        return result

    return _largest(worst, spec.target, 1.0, cap, rel_tol)


def allowed_tolerances(
    spec: BudgetSpec,
    *,
    rel_tol: float = 1e-3,
    rng: int = 0,
    progress: Progress | None = None,
) -> Allowed:
    """Allowed tolerance of every key alone, and the common scale factor (exact worst cases)."""
    alone: dict[str, float | None] = {}
    for key in spec.keys:
        alone[key] = allowed_alone(spec, key, rel_tol=rel_tol, rng=rng)
        if progress is not None:
            progress(1)
    return Allowed(alone, allowed_scale(spec, rel_tol=rel_tol, rng=rng), rel_tol)
