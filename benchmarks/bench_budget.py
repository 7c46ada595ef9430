"""Monte Carlo throughput of the exact batched metric against a batched numpy brute force.

The spec has 6 toleranced parameters (offsets, amplitudes, quadrature error, a common signal;
no input harmonics), so it is the typical budget of an encoder data sheet.  Units are drawn
once with ``BudgetSpec.sample`` (not timed); both methods then compute the peak error of the
same units:

* exact: :func:`quaderr.budget.metric_values` (``error_extrema`` for the peaks: stationary points as
  polynomial roots, chunks of 4096 units);
* brute force: what a competent numpy user writes: ``sin theta``/``cos theta`` on 4096 angles
  computed once, the channels by the angle-sum identity (no per-sample trigonometry),
  ``eps = arctan2(S cos - C sin, C cos + S sin)`` and ``max |eps|``, in blocks of 256 units
  (1M samples per block).

Accuracy of each side against a reference: 200 of the units on 2^18 angles with a golden-section
refinement of the largest sample (to ~1e-15 rad).  Times are medians of interleaved rounds; the
ratio is the median of the per-round ratios.  Last, 10^6 units of the spec through
``monte_carlo`` in chunks, with the peak traced memory (tracemalloc).

Usage: python benchmarks/bench_budget.py [--quick] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
import tracemalloc
from typing import Any

import numpy as np
from scipy.optimize import minimize_scalar

from quaderr.budget import BudgetSpec, metric_values, monte_carlo, parse_spec

SPEC = {
    "metric": "peak",
    "target_deg": 0.5,
    "tolerances": {
        "cos_offset": {"uniform": [-0.01, 0.01]},
        "sin_offset": {"uniform": [-0.01, 0.01]},
        "cos_amplitude": {"normal": 0.003},
        "sin_amplitude": {"normal": 0.003},
        "sin_phase_deg": {"truncnormal": [0.1, 0.3]},
        "common_cos": {"uniform": [-0.005, 0.005]},
    },
}
N_ANGLES = 4096


def channels(spec: BudgetSpec, x: np.ndarray) -> dict[str, np.ndarray]:
    """Absolute field values (radians) of units given as offset rows."""
    d = spec.distortion({k: x[:, j] for j, k in enumerate(spec.keys)})
    return {
        "a0": np.broadcast_to(d.cos_offset, (x.shape[0],)),
        "b0": np.broadcast_to(d.sin_offset, (x.shape[0],)),
        "a1": np.broadcast_to(d.cos_amplitude, (x.shape[0],)),
        "b1": np.broadcast_to(d.sin_amplitude, (x.shape[0],)),
        "pc": np.broadcast_to(d.cos_phase, (x.shape[0],)),
        "ps": np.broadcast_to(d.sin_phase, (x.shape[0],)),
        "dc": np.broadcast_to(d.common_cos, (x.shape[0],)),
        "ds": np.broadcast_to(d.common_sin, (x.shape[0],)),
    }


def brute_force(spec: BudgetSpec, x: np.ndarray, n_angles: int = N_ANGLES,
                block: int = 256) -> np.ndarray:
    """Peak |error| by sampling ``n_angles`` angles per unit, batched over units."""
    theta = np.linspace(0.0, 2 * np.pi, n_angles, endpoint=False)
    s, c = np.sin(theta), np.cos(theta)
    f = channels(spec, x)
    out = np.empty(x.shape[0])
    for i in range(0, x.shape[0], block):
        sl = slice(i, i + block)
        a0, b0, a1, b1 = (f[k][sl, None] for k in ("a0", "b0", "a1", "b1"))
        pc, ps, dc, ds = (f[k][sl, None] for k in ("pc", "ps", "dc", "ds"))
        common = dc * c + ds * s
        sin_sig = b0 + b1 * (s * np.cos(ps) + c * np.sin(ps)) + common
        cos_sig = a0 + a1 * (c * np.cos(pc) - s * np.sin(pc)) + common
        eps = np.arctan2(sin_sig * c - cos_sig * s, cos_sig * c + sin_sig * s)
        out[sl] = np.max(np.abs(eps), axis=1)
    return out


def reference_peak(spec: BudgetSpec, row: np.ndarray) -> float:
    """One unit's peak on 2^18 angles, its largest sample refined by golden section."""
    f = {k: float(v[0]) for k, v in channels(spec, row[None, :]).items()}

    def eps(t: np.ndarray) -> np.ndarray:
        s, c = np.sin(t), np.cos(t)
        common = f["dc"] * c + f["ds"] * s
        sin_sig = f["b0"] + f["b1"] * np.sin(t + f["ps"]) + common
        cos_sig = f["a0"] + f["a1"] * np.cos(t + f["pc"]) + common
        return np.arctan2(sin_sig * c - cos_sig * s, cos_sig * c + sin_sig * s)

    n = 2**18
    theta = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    values = np.abs(eps(theta))
    best = float(values.max())
    step = 2 * np.pi / n
    for i in np.argsort(values)[-4:]:
        r = minimize_scalar(lambda t: -abs(float(eps(np.array([t]))[0])),
                            bounds=(theta[i] - step, theta[i] + step), method="bounded",
                            options={"xatol": 1e-14})
        best = max(best, -float(r.fun))
    return best


def timed(fn: Any) -> tuple[float, Any]:
    start = time.perf_counter()
    result = fn()
    return time.perf_counter() - start, result


def readme_rows(figures: dict[str, Any]) -> list[dict[str, str]]:
    """The README table's row, formatted from the figures just measured."""
    return [{
        "what": f"budget Monte Carlo peak, 6-parameter spec, {figures['units']} units "
                f"(median of {figures['rounds']} interleaved rounds)",
        "quaderr": f"{figures['exact_units_per_s'] / 1e3:.0f} k units/s = "
                   f"{figures['speedup_exact_over_brute_force']:.1f}x the brute force, max error "
                   f"{figures['exact_max_abs_error_deg']:.1g} deg; {figures['chunked_units']:.0e}"
                   f" units in chunks of 4096: {figures['chunked_seconds']:.1f} s, "
                   f"{figures['chunked_peak_traced_MB']:.0f} MB peak traced memory",
        "baseline": f"numpy brute force on {figures['angles_per_unit_brute_force']} angles "
                    f"(sin/cos once): {figures['brute_force_units_per_s'] / 1e3:.1f} k units/s, "
                    f"max error {figures['brute_force_max_abs_error_deg']:.1g} deg",
    }]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer units and 10^5 in chunks")
    parser.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = parser.parse_args()
    spec = parse_spec(SPEC)
    n_units = 4096 if args.quick else 16384
    rounds = 3
    drawn = spec.sample(n_units, rng=1)
    x = np.column_stack([drawn[k] for k in spec.keys])

    exact_times, brute_times, ratios = [], [], []
    for _ in range(rounds):
        te, exact = timed(lambda: metric_values(spec, x))
        tb, brute = timed(lambda: brute_force(spec, x))
        exact_times.append(te)
        brute_times.append(tb)
        ratios.append(tb / te)

    subset = np.arange(0, n_units, n_units // 200)[:200]
    ref = np.array([reference_peak(spec, x[i]) for i in subset])
    exact_err = float(np.max(np.abs(exact[subset] - ref)))
    brute_err = float(np.max(np.abs(brute[subset] - ref)))
    brute_err_all = float(np.max(np.abs(brute - exact)))

    big = 100_000 if args.quick else 1_000_000
    tracemalloc.start()
    t_big, mc = timed(lambda: monte_carlo(spec, big, rng=0, chunk=4096, keep_offsets=False))
    _, peak_bytes = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    load_start = os.getloadavg()[0]
    figures: dict[str, Any] = {
        "benchmark": "bench_budget.py",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS", "unset"),
                    "load_1min_start": load_start},
        "quick": args.quick,
        "rounds": rounds,
        "units": n_units,
        "angles_per_unit_brute_force": N_ANGLES,
        "exact_units_per_s": n_units / float(np.median(exact_times)),
        "brute_force_units_per_s": n_units / float(np.median(brute_times)),
        "speedup_exact_over_brute_force": float(np.median(ratios)),
        "exact_max_abs_error_deg": math.degrees(exact_err),
        "brute_force_max_abs_error_deg": math.degrees(brute_err),
        "brute_force_max_abs_error_vs_exact_all_units_deg": math.degrees(brute_err_all),
        "chunked_units": big,
        "chunked_seconds": t_big,
        "chunked_units_per_s": big / t_big,
        "chunked_peak_traced_MB": peak_bytes / 1e6,
        "chunked_values_MB": mc.values.nbytes / 1e6,
        "chunked_yield": mc.yield_fraction,
    }
    figures["machine"]["load_1min_end"] = os.getloadavg()[0]
    figures["readme_rows"] = readme_rows(figures)
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"6-parameter spec, {n_units} units, median of {rounds} interleaved rounds")
    print(f"  exact (error_extrema): {figures['exact_units_per_s']:12.0f} units/s, "
          f"max error {figures['exact_max_abs_error_deg']:.2e} deg vs reference")
    print(f"  brute force {N_ANGLES} angles: {figures['brute_force_units_per_s']:12.0f} units/s, "
          f"max error {figures['brute_force_max_abs_error_deg']:.2e} deg vs reference "
          f"({figures['brute_force_max_abs_error_vs_exact_all_units_deg']:.2e} deg vs exact, "
          "all units)")
    print(f"  speed-up exact / brute force: {figures['speedup_exact_over_brute_force']:.2f}x "
          "(target >= 10x)")
    print(f"{big} units in chunks of 4096: {t_big:.1f} s ({figures['chunked_units_per_s']:.0f} "
          f"units/s), peak traced memory {figures['chunked_peak_traced_MB']:.1f} MB "
          f"(of which the kept metric values {figures['chunked_values_MB']:.1f} MB), "
          f"yield {100 * mc.yield_fraction:.2f} %")


if __name__ == "__main__":
    main()
