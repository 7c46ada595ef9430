"""Cost of escalating tangency members of the spectrum to 40 digits (issue 7).

The trigger of ``_escalate_spectrum.spectrum_rows`` adds the jump bound to the cusp bound, so
members next to a tangency of the curve to the negative real axis are recomputed at 40 digits.
This measures, interleaved in one run (median of repeats):

* a 10^4 random batch through ``error_spectrum`` and ``error_metrics`` with the new trigger and
  with the old one (root bound only): the ordinary batch must not slow down;
* one tangency member with the new trigger (escalated, exact) and the old one (float64, warned),
  against one ordinary member.

Run: ``OPENBLAS_NUM_THREADS=1 python benchmarks/bench_tangency_escalation.py``
"""

from __future__ import annotations

import os
import statistics
import time
import warnings
from collections.abc import Callable

import numpy as np

from quaderr import Distortion, error_spectrum
from quaderr.model import error_metrics, metrics, theory
from quaderr.model._escalate_spectrum import root_rows, spectrum_rows

REPEATS = 5


def _batch(size: int, seed: int = 20261215) -> Distortion:
    rng = np.random.default_rng(seed)
    return Distortion(
        cos_offset=rng.normal(0, 0.15, size), sin_offset=rng.normal(0, 0.15, size),
        cos_amplitude=rng.uniform(0.4, 1.6, size), sin_amplitude=rng.uniform(0.4, 1.6, size),
        cos_phase=rng.uniform(-0.8, 0.8, size), sin_phase=rng.uniform(-0.8, 0.8, size),
        common_cos=rng.normal(0, 0.1, size), common_sin=rng.normal(0, 0.1, size),
        sin_harmonics={2: (rng.uniform(0, 0.25, size), rng.uniform(-np.pi, np.pi, size))},
        cos_harmonics={3: (rng.uniform(0, 0.25, size), rng.uniform(-np.pi, np.pi, size))},
    )


def _tangent(delta: float) -> Distortion:
    base = Distortion(sin_amplitude=1.2, sin_phase=0.2, cos_harmonics={2: (0.25, 0.4)})
    top = 0.32651890127625427
    return Distortion.from_laurent(base.laurent_coefficients() * np.exp(1j * (np.pi - top + delta)))


def _old_rows(jumps: object, tol: float) -> np.ndarray:
    return root_rows(jumps.root_uncertainty, tol)  # type: ignore[attr-defined]


def _with_trigger(rows: Callable[[object, float], np.ndarray], call: Callable[[], object]) -> float:
    theory.spectrum_rows = rows  # type: ignore[assignment]
    metrics.spectrum_rows = rows  # type: ignore[assignment]
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            start = time.perf_counter()
            call()
            return time.perf_counter() - start
    finally:
        theory.spectrum_rows = spectrum_rows
        metrics.spectrum_rows = spectrum_rows


def _interleaved(call: Callable[[], object]) -> tuple[float, float]:
    new, old = [], []
    for _ in range(REPEATS):
        new.append(_with_trigger(spectrum_rows, call))
        old.append(_with_trigger(_old_rows, call))
    return statistics.median(new), statistics.median(old)


def main() -> None:
    print(f"load: {os.getloadavg()}")
    batch = _batch(10_000)
    jumps = theory.jump_points(batch)
    n_new = spectrum_rows(jumps, theory.SPECTRUM_TOL).size
    n_old = _old_rows(jumps, theory.SPECTRUM_TOL).size
    print(f"10^4 random batch: {n_new} members escalated (new trigger), {n_old} (old)")
    for name, call in (("error_spectrum(batch, 16)", lambda: error_spectrum(batch, 16)),
                       ("error_metrics(batch)", lambda: error_metrics(batch))):
        new, old = _interleaved(call)
        print(f"{name}: new {new:.3f} s, old {old:.3f} s, ratio new/old {new / old:.3f}")
    member, ordinary = _tangent(1e-13), _batch(1)[0]
    for name, d in (("tangency 1e-13", member), ("ordinary member", ordinary)):
        new, old = _interleaved(lambda d=d: error_spectrum(d, 16))  # type: ignore[misc]
        print(f"{name}, error_spectrum(d, 16): new {1e3 * new:.1f} ms, old {1e3 * old:.1f} ms")
    new, _ = _interleaved(lambda: error_spectrum(member, 16))
    base, _ = _interleaved(lambda: error_spectrum(ordinary, 16))
    print(f"escalated tangency member / ordinary member: {new / base:.1f}x")
    print(f"load: {os.getloadavg()}")


if __name__ == "__main__":
    main()
