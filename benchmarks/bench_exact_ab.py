"""exact_error of this checkout against another's, interleaved: the before/after of a change.

The cases of ``benchmarks/run.py``'s pointwise rows (the first-harmonic distortion and the one
with input harmonics 2 and 3) and two curves passing 1e-7 from the origin, whose rows the
near-origin guard of exact_error watches (harmonics 2, 3: an unrolled kernel; order 15: the
blocked one); ``--samples`` angles, default 10^6, on the compiled kernels and on the numpy
path, plus the per-call cost (64 samples, the fixed part: factorisation and set-up).
Two worker processes, one per code base (this checkout's ``src`` and ``--against SRC``, e.g. a
``git archive`` of main unpacked), take turns round by round, so both see the same machine load;
each times every case ``--repeats`` times by the process's CPU time (which preemption on a
shared machine does not inflate) and reports the median.  Printed: per case the medians over
the rounds and the median of the per-round ratios (this / against), and the 1-minute load.
Usage: python benchmarks/bench_exact_ab.py --against SRC [--rounds N] [--samples N] [--json]
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parents[1] / "src"
SIN_HARMONICS = {2: (0.01, 0.3), 3: (0.005, -0.2)}  # as benchmarks/run.py
COS_HARMONICS = {2: (0.004, 1.1), 3: (0.006, 0.1)}


def _near_origin(sin_harmonics: dict[int, tuple[float, float]],
                 cos_harmonics: dict[int, tuple[float, float]]) -> Any:
    """A curve 1e-7 from the origin (at theta = 0.7): every sample row is guarded."""
    from quaderr import Distortion

    shape: dict[str, Any] = {"sin_amplitude": 1.02, "sin_phase": 0.01,
                             "sin_harmonics": sin_harmonics, "cos_harmonics": cos_harmonics}
    sin, cos = Distortion(**shape).signals(np.array([0.7]))
    return Distortion(cos_offset=float(1e-7 - cos[0]), sin_offset=float(-sin[0]), **shape)


def worker(samples: int, repeats: int) -> dict[str, float]:
    """Median CPU seconds of each case with the quaderr found on sys.path."""
    from quaderr import Distortion, exact_error
    from quaderr.model._kernels import use_kernels

    rng = np.random.default_rng(1)
    theta = rng.uniform(-np.pi, np.pi, samples)
    small = theta[:64].copy()
    base: dict[str, Any] = {"cos_offset": 0.01, "sin_offset": -0.02, "sin_amplitude": 1.02,
                            "sin_phase": 0.01, "common_cos": 0.01}
    cases = {"first-harmonic": Distortion(**base),
             "harmonics 2, 3": Distortion(**base, sin_harmonics=SIN_HARMONICS,
                                          cos_harmonics=COS_HARMONICS),
             "near origin, harmonics 2, 3": _near_origin(SIN_HARMONICS, COS_HARMONICS),
             "near origin, order 15": _near_origin({15: (0.8, 0.3)}, {4: (0.01, -1.0)})}
    out: dict[str, float] = {}
    for label, d in cases.items():
        for mode in ("numba", "numpy"):
            for size, angles in ((samples, theta), (64, small)):
                with use_kernels(mode):  # type: ignore[arg-type]
                    exact_error(angles, d)  # warm up (and load the compiled kernels)
                    times = []
                    for _ in range(repeats if size == samples else 10 * repeats):
                        start = time.process_time()
                        exact_error(angles, d)
                        times.append(time.process_time() - start)
                out[f"{label}, {mode}, {size} samples"] = float(np.median(times))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, required=True, help="the other checkout's src")
    parser.add_argument("--rounds", type=int, default=8)
    parser.add_argument("--samples", type=int, default=10**6)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        print(json.dumps(worker(args.samples, args.repeats)))
        return
    sources = {"this": HERE, "against": args.against.resolve()}
    runs: dict[str, list[dict[str, float]]] = {name: [] for name in sources}
    loads = []
    for round_ in range(args.rounds):
        order = list(sources) if round_ % 2 == 0 else list(sources)[::-1]
        for name in order:
            env = dict(os.environ, PYTHONPATH=str(sources[name]))
            done = subprocess.run(
                [sys.executable, __file__, "--worker", "--against", str(args.against),
                 "--samples", str(args.samples), "--repeats", str(args.repeats)],
                env=env, capture_output=True, text=True, check=True)
            runs[name].append(json.loads(done.stdout.strip().splitlines()[-1]))
        loads.append(os.getloadavg()[0])
    rows = {}
    for case in runs["this"][0]:
        this = np.array([r[case] for r in runs["this"]])
        other = np.array([r[case] for r in runs["against"]])
        ratio = this / other
        rows[case] = {"this_s": float(np.median(this)), "against_s": float(np.median(other)),
                      "ratio": float(np.median(ratio)), "ratio_min": float(np.min(ratio)),
                      "ratio_max": float(np.max(ratio))}
    result = {"against": str(sources["against"]), "rounds": args.rounds,
              "samples": args.samples, "load_1min": loads, "rows": rows}
    if args.json:
        print(json.dumps(result, indent=2))
        return
    for case, row in rows.items():
        print(f"{case:40s} this {row['this_s'] * 1e3:9.3f} ms  against "
              f"{row['against_s'] * 1e3:9.3f} ms  ratio {row['ratio']:.3f} "
              f"[{row['ratio_min']:.3f} .. {row['ratio_max']:.3f}]")
    print("1-minute load per round:", " ".join(f"{x:.1f}" for x in loads))


if __name__ == "__main__":
    main()
