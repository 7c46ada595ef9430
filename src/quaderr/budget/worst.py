"""The exact worst case of the metric over the tolerance box.

The box: ``uniform`` ``[lo, hi]``, ``normal`` ``+-3 sigma``, ``truncnormal`` ``+-limit`` (offsets
from nominal).  The search never trusts one method:

1. every corner of the box (all ``2^m`` up to ``max_corner_dims`` active keys; beyond that a
   seeded random subset of corners) and the nominal point;
2. seeded random points of the box (interior maxima: phases and harmonic phases);
3. round 1, a batched projected-gradient ascent from the best distinct points of 1-2;
4. round 2 and later, scipy's ``differential_evolution`` (seeded, vectorised) followed by the
   same ascent from its best member; rounds repeat while a round still improves the best value
   by more than ``improvement_tol`` (at most ``max_rounds``).  With one or two active keys a
   dense grid (1025 points, or 65 x 65) and an ascent from its best points replace these
   rounds.

The result states the method and the improvement of the last round.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import differential_evolution

from quaderr._errors import InputError
from quaderr.budget.evaluate import metric_values
from quaderr.budget.spec import BudgetSpec

__all__ = ["WorstCase", "worst_case"]

FloatArray = NDArray[np.float64]
Progress = Callable[[int], None]


@dataclass(frozen=True)
class WorstCase:
    """The maximum of the metric over the tolerance box and where it is attained.

    Attributes
    ----------
    value : float
        The worst metric, radians.
    at : dict
        Every toleranced key -> offset from nominal (spec units) where it is attained.
    method : str
        How it was found (corners, random points, local ascent, differential evolution).
    rounds : tuple of (str, float)
        The best value (radians) after each stage, in order.
    last_improvement : float
        How much the last search round raised the best value (radians, >= 0).
    evaluations : int
        Exact metric evaluations spent.
    """

    value: float
    at: dict[str, float]
    method: str
    rounds: tuple[tuple[str, float], ...]
    last_improvement: float
    evaluations: int

    @property
    def value_deg(self) -> float:
        """The worst metric in degrees."""
        return float(np.degrees(self.value))


class _Objective:
    """The metric on normalised coordinates ``u`` in ``[0, 1]^m`` of the active keys."""

    def __init__(self, spec: BudgetSpec, chunk: int) -> None:
        self.spec = spec
        self.chunk = chunk
        lo = np.array([spec.tolerances[k].lo for k in spec.keys])
        hi = np.array([spec.tolerances[k].hi for k in spec.keys])
        self.lo, self.hi = lo, hi
        self.active = np.flatnonzero(hi > lo)
        self.count = 0
        self.best_value = -np.inf
        self.best_point = np.where(hi > lo, 0.5 * (lo + hi), lo)

    @property
    def dims(self) -> int:
        return int(self.active.size)

    def offsets(self, u: FloatArray) -> FloatArray:
        """Rows of offsets (all keys) for rows ``u`` of active normalised coordinates."""
        u = np.atleast_2d(u)
        out = np.broadcast_to(self.lo, (u.shape[0], self.lo.size)).copy()
        width = (self.hi - self.lo)[self.active]
        out[:, self.active] = self.lo[self.active] + np.clip(u, 0.0, 1.0) * width
        return out

    def __call__(self, u: FloatArray) -> FloatArray:
        points = self.offsets(u)
        values = metric_values(self.spec, points, chunk=self.chunk)
        self.count += values.size
        if values.size:
            i = int(np.argmax(values))
            if values[i] > self.best_value:
                self.best_value = float(values[i])
                self.best_point = points[i]
        return values


def _ascent(
    f: _Objective, starts: FloatArray, *, max_iter: int = 120, step0: float = 0.05
) -> None:
    """Batched projected-gradient ascent in ``[0, 1]^m`` (best point is tracked by ``f``).

    Each iteration evaluates, for every start, a trial step and the central-difference
    gradient there (one batched call); a start moves when the trial improves, its step grows
    by 1.6, else it shrinks by 0.3.  Gradient components that push out of the box are
    dropped (projection), and the step is measured in the infinity norm of the direction.
    """
    m = f.dims
    if m == 0 or starts.size == 0:
        return
    h = 1e-7
    eye = np.eye(m)

    def value_and_grad(u: FloatArray) -> tuple[FloatArray, FloatArray]:
        s = u.shape[0]
        up = np.clip(u[:, None, :] + h * eye, 0.0, 1.0)
        dn = np.clip(u[:, None, :] - h * eye, 0.0, 1.0)
        batch = np.concatenate([u[:, None, :], up, dn], axis=1).reshape(-1, m)
        values = f(batch).reshape(s, 2 * m + 1)
        spread = (up - dn)[:, np.arange(m), np.arange(m)]
        grad = (values[:, 1 : m + 1] - values[:, m + 1 :]) / spread
        return values[:, 0], grad

    u = np.clip(starts, 0.0, 1.0)
    fu, g = value_and_grad(u)
    step = np.full(u.shape[0], step0)
    alive = np.ones(u.shape[0], dtype=bool)
    for _ in range(max_iter):
        if not np.any(alive):
            break
        idx = np.flatnonzero(alive)
        gi = g[idx].copy()
        ui = u[idx]
        gi[(ui >= 1.0) & (gi > 0)] = 0.0
        gi[(ui <= 0.0) & (gi < 0)] = 0.0
        scale = np.max(np.abs(gi), axis=1)
        stuck = scale == 0
        direction = gi / np.where(stuck, 1.0, scale)[:, None]
        trial = np.clip(ui + step[idx, None] * direction, 0.0, 1.0)
        ft, gt = value_and_grad(trial)
        better = (ft > fu[idx]) & ~stuck
        moved = idx[better]
        u[moved], fu[moved], g[moved] = trial[better], ft[better], gt[better]
        step[moved] *= 1.6
        step[idx[~better]] *= 0.3
        alive = step > 1e-8
        alive[idx[stuck]] = False
        step = np.minimum(step, 0.5)


def _distinct_best(points: FloatArray, values: FloatArray, count: int) -> FloatArray:
    """Up to ``count`` of the best points, skipping near-duplicates (inf-distance < 0.05)."""
    chosen: list[FloatArray] = []
    for i in np.argsort(values)[::-1]:
        if len(chosen) >= count:
            break
        if all(np.max(np.abs(points[i] - c)) > 0.05 for c in chosen):
            chosen.append(points[i])
    return np.array(chosen) if chosen else np.empty((0, points.shape[1]))


def worst_case(
    spec: BudgetSpec,
    *,
    rng: np.random.Generator | int | None = 0,
    max_corner_dims: int = 16,
    n_random: int = 1024,
    n_starts: int = 8,
    max_rounds: int = 4,
    improvement_tol: float = 1e-10,
    de_maxiter: int = 60,
    chunk: int = 4096,
    starts: Sequence[Mapping[str, float]] = (),
    progress: Progress | None = None,
) -> WorstCase:
    """The maximum of the spec's metric over its tolerance box, exact, with its location.

    Parameters
    ----------
    spec : BudgetSpec
    rng : Generator, int or None
        Seed for the random points, random corners and differential evolution.
    max_corner_dims : int
        Try all ``2^m`` corners up to this many active keys; beyond, ``2^max_corner_dims``
        random corners.
    n_random : int
        Random interior points.
    n_starts : int
        Starting points of the first local-ascent round.
    max_rounds : int
        Most global rounds (differential evolution + ascent) after the first.
    improvement_tol : float
        A round improving the best value by at most this (radians) ends the search.
    de_maxiter : int
        Generations of each differential evolution.
    chunk : int
        Units per exact batched evaluation.
    starts : sequence of mappings, optional
        Extra starting points (offsets by key, clipped into the box) for the first ascent,
        e.g. the worst point of a neighbouring box.
    progress : callable, optional
        Called with 1 after each stage (``2 + max_rounds`` stages at most).

    Returns
    -------
    WorstCase

    Notes
    -----
    The metric ``M(x)`` (peak, peak-to-peak or rms from :func:`~quaderr.model.error_metrics`)
    is maximised over ``x in prod_j [lo_j, hi_j]``.  Corners catch the monotone parameters
    (offsets, amplitudes, small phase shifts), whose maximum sits on the boundary; phases that
    rotate a term (harmonic phases, large phase ranges) give interior maxima, reached by the
    random points and the local and global searches.  Peak and peak-to-peak are maxima over
    angle of smooth functions, so their kinks are convex-like and do not trap an ascent.
    """
    if not isinstance(spec, BudgetSpec):
        raise TypeError(f"spec must be a BudgetSpec, got {type(spec).__name__}")
    for name, value in (("n_random", n_random), ("n_starts", n_starts),
                        ("max_rounds", max_rounds), ("max_corner_dims", max_corner_dims)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise InputError(f"{name} must be an integer >= 0, got {value!r}")
    generator = np.random.default_rng(rng)
    f = _Objective(spec, chunk)
    m = f.dims
    rounds: list[tuple[str, float]] = []
    tick = progress or (lambda _n: None)

    if m == 0:
        f(np.empty((1, 0)))
        rounds.append(("single point", f.best_value))
        tick(1)
        return _result(f, "the box is a single point (no active tolerance)", rounds, 0.0)
    # nominal (clipped into the box) and the corners
    nominal = _normalised(f, np.zeros(f.lo.size))
    if m <= max_corner_dims:
        corners = np.array(list(itertools.product((0.0, 1.0), repeat=m)), dtype=np.float64)
        corner_text = f"all {corners.shape[0]} corners"
    else:
        count = 2**max_corner_dims
        corners = generator.integers(0, 2, size=(count, m)).astype(np.float64)
        corner_text = f"{count} random corners of {2**m}"
    first = np.vstack([nominal[None, :], corners.reshape(-1, m)])
    first_values = f(first)
    rounds.append(("corners", f.best_value))
    tick(1)
    random_points = generator.random((n_random, m))
    random_values = f(random_points)
    rounds.append(("random points", f.best_value))

    given = np.array(
        [_normalised(f, np.array([float(p.get(k, 0.0)) for k in spec.keys])) for p in starts]
    ).reshape(-1, m)
    if given.shape[0]:
        f(given)
    before_ascent = f.best_value
    start_points = np.vstack([
        given,
        _distinct_best(first, first_values, n_starts),
        _distinct_best(random_points, random_values, n_starts),
    ])
    _ascent(f, start_points)
    rounds.append(("local ascent", f.best_value))
    tick(1)
    last = f.best_value - before_ascent
    if given.shape[0]:
        methods_given = f" (+{given.shape[0]} given starts)"
    else:
        methods_given = ""
    methods = [
        corner_text,
        f"{n_random} random points{methods_given}",
        f"projected-gradient ascent from {len(start_points)} starts",
    ]
    de_rounds = 0
    if m <= 2 and max_rounds > 0:
        # low dimension: a dense grid is the global round (1025 points, or 65 x 65)
        before = f.best_value
        side = 1025 if m == 1 else 65
        axes = [np.linspace(0.0, 1.0, side)] * m
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, m)
        grid_values = f(grid)
        _ascent(f, _distinct_best(grid, grid_values, 4))
        last = f.best_value - before
        rounds.append((f"dense grid of {grid.shape[0]} points + ascent", f.best_value))
        methods.append(f"a dense grid of {grid.shape[0]} points + ascent from its best 4")
        tick(1)
        max_rounds = 0
    for r in range(max_rounds):
        before = f.best_value
        best_u = _normalised(f, f.best_point)
        popsize = 10
        init = generator.random((max(5, popsize * m), m))
        init[0] = best_u
        differential_evolution(
            lambda u: -f(np.asarray(u).T),
            bounds=[(0.0, 1.0)] * m,
            maxiter=de_maxiter,
            popsize=popsize,
            init=init,
            seed=generator,
            polish=False,
            vectorized=True,
            updating="deferred",
            tol=0.0,
            atol=0.0,
        )
        jitter = np.clip(best_u + 0.02 * generator.standard_normal(m), 0.0, 1.0)
        _ascent(f, np.vstack([_normalised(f, f.best_point), jitter]))
        de_rounds += 1
        last = f.best_value - before
        rounds.append((f"differential evolution + ascent, round {r + 1}", f.best_value))
        tick(1)
        if last <= improvement_tol:
            break
    if de_rounds:
        methods.append(f"{de_rounds} round(s) of differential evolution (seeded) + ascent")
    return _result(f, "; ".join(methods), rounds, max(last, 0.0))


def _normalised(f: _Objective, point: FloatArray) -> FloatArray:
    width = (f.hi - f.lo)[f.active]
    return np.clip((point[f.active] - f.lo[f.active]) / width, 0.0, 1.0)


def _result(
    f: _Objective, method: str, rounds: list[tuple[str, float]], last: float
) -> WorstCase:
    at = {k: float(v) for k, v in zip(f.spec.keys, f.best_point, strict=True)}
    return WorstCase(
        value=float(f.best_value),
        at=at,
        method=method,
        rounds=tuple(rounds),
        last_improvement=float(last),
        evaluations=f.count,
    )

