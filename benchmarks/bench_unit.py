"""Per-unit cost for fleets: read, fit, choose K, calibrate and assess one 1000-sample recording.

One RM44 recording of the thesis (tests/data/rm44, 1000 samples, preset rm44) goes through the
whole per-unit path on one core (BLAS limited to one thread before numpy loads):

* read: ``read_recording(path, preset="rm44")``;
* fit: ``fit_harmonic`` with the K that the automatic choice finds (a fixed-K fit);
* K selection: ``fit_harmonic(harmonics="auto")`` minus the fixed-K fit (the extra cost of
  trying K = 1..15 by BIC);
* calibration: ``Calibration.from_fit`` (the inverse table);
* assessment: ``Calibration.assess`` against the reference.

The total is read + automatic fit + calibration + assessment; target <= 5 ms median.
Every step is timed in interleaved rounds over all 24 recordings, by the wall clock and by the
process's CPU time (which preemption on a shared machine does not inflate); figures are medians.
Usage: python benchmarks/bench_unit.py [--json] [--rounds N] [--against SRC]

``--against SRC`` also times another checkout's code (its ``src`` folder, e.g. a worktree of
main for the before figure): two worker processes, one per code base, take turns round by
round (the same files, the same clock, the same minute), and the per-step medians and ratios
are printed (and stored under ``"against"`` with ``--json``).
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MKL_NUM_THREADS", "1")

import argparse
import json
import platform
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.sensor import Calibration, fit_harmonic, read_recording

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "rm44"
TARGET_MS = 5.0


def one_unit(path: Path, clock: Callable[[], float] = time.perf_counter) -> dict[str, float]:
    """Seconds of each step for one recording, by ``clock`` (wall or this process's CPU)."""
    times: dict[str, float] = {}
    start = clock()
    rec = read_recording(path, preset="rm44")
    times["read"] = clock() - start
    assert rec.reference is not None
    start = clock()
    auto = fit_harmonic(rec.sin, rec.cos, rec.reference, harmonics="auto")
    times["fit (auto K)"] = clock() - start
    start = clock()
    fit_harmonic(rec.sin, rec.cos, rec.reference, harmonics=auto.harmonics)
    times["fit (fixed K)"] = clock() - start
    start = clock()
    calibration = Calibration.from_fit(auto, n_samples=rec.n_samples)
    times["calibration"] = clock() - start
    start = clock()
    calibration.assess(rec.sin, rec.cos, rec.reference)
    times["assessment"] = clock() - start
    times["K selection"] = times["fit (auto K)"] - times["fit (fixed K)"]
    times["total"] = times["read"] + times["fit (auto K)"] + times["calibration"] + times[
        "assessment"]
    return times


STEPS = ("read", "fit (fixed K)", "K selection", "fit (auto K)", "calibration", "assessment",
         "total")


def _worker() -> None:
    """One round (wall, then CPU, per file) for every line on stdin; JSON lines out."""
    files = sorted(DATA.glob("*.csv"))
    for path in files:
        one_unit(path)  # warm up
    for _ in sys.stdin:
        wall = [one_unit(path) for path in files]
        cpu = [one_unit(path, time.process_time) for path in files]
        print(json.dumps({"wall": wall, "cpu": cpu}), flush=True)


def against(src: Path, rounds: int) -> dict[str, Any]:
    """Per-step medians (ms) of this checkout's code and of ``src``'s, in alternating rounds."""
    here = Path(__file__).resolve().parents[1] / "src"
    workers = {}
    for name, path in (("this", here), ("against", src)):
        env = {**os.environ, "PYTHONPATH": str(path)}
        workers[name] = subprocess.Popen(
            [sys.executable, __file__, "--worker"], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True, env=env,
        )
    runs: dict[str, dict[str, list[dict[str, float]]]] = {
        name: {"wall": [], "cpu": []} for name in workers}
    try:
        for _ in range(rounds):
            for name, worker in workers.items():
                assert worker.stdin is not None
                assert worker.stdout is not None
                worker.stdin.write("round\n")
                worker.stdin.flush()
                reply = json.loads(worker.stdout.readline())
                for clock in ("wall", "cpu"):
                    runs[name][clock] += reply[clock]
    finally:
        for worker in workers.values():
            assert worker.stdin is not None
            worker.stdin.close()
            worker.wait()
    out: dict[str, Any] = {"src": str(src), "rounds": rounds}
    for clock in ("wall", "cpu"):
        for name in workers:
            out[f"{name}_{clock}_median_ms"] = {
                step: 1e3 * float(np.median([r[step] for r in runs[name][clock]]))
                for step in STEPS}
        out[f"ratio_{clock}"] = {
            step: out[f"this_{clock}_median_ms"][step] / out[f"against_{clock}_median_ms"][step]
            for step in STEPS}
    return out


def _against_note(other: dict[str, Any] | None) -> str:
    """The README note on the code compared with (``--against``), if any."""
    if other is None:
        return ""
    return (f"; the code compared with (--against) "
            f"{other['against_cpu_median_ms']['total']:.2f} ms CPU in the same rounds, this "
            f"{other['this_cpu_median_ms']['total']:.2f} ms ({other['ratio_cpu']['total']:.2f}x)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--rounds", type=int, default=10)
    parser.add_argument("--against", type=Path, default=None,
                        help="another checkout's src folder, timed in alternating rounds")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        _worker()
        return
    load_before = os.getloadavg()[0]
    files = sorted(DATA.glob("*.csv"))
    for path in files:
        one_unit(path)  # warm up
    samples: dict[str, list[float]] = {}
    cpu: dict[str, list[float]] = {}
    for _ in range(args.rounds):  # wall and CPU rounds interleaved
        for path in files:
            for name, seconds in one_unit(path).items():
                samples.setdefault(name, []).append(seconds)
            for name, seconds in one_unit(path, time.process_time).items():
                cpu.setdefault(name, []).append(seconds)
    result: dict[str, Any] = {
        "benchmark": "bench_unit.py",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                    "load_1min": os.getloadavg()[0]},
        "recordings": len(files),
        "rounds": args.rounds,
        "median_ms": {name: 1e3 * float(np.median(v)) for name, v in samples.items()},
        "p90_ms": {name: 1e3 * float(np.percentile(v, 90)) for name, v in samples.items()},
        "cpu_median_ms": {name: 1e3 * float(np.median(v)) for name, v in cpu.items()},
        "target_ms": TARGET_MS,
    }
    if args.against is not None:
        result["against"] = against(args.against, args.rounds)
    result["machine"]["load_1min_start"] = load_before
    result["meets_target"] = bool(result["median_ms"]["total"] <= TARGET_MS)
    result["meets_target_cpu"] = bool(result["cpu_median_ms"]["total"] <= TARGET_MS)
    wall, cpu_ms = result["median_ms"], result["cpu_median_ms"]
    result["readme_rows"] = [{
        "what": "per unit for fleets: read + fit (auto K) + calibration + assessment of one "
                "1000-sample RM44 recording, one core (bench_unit.py)",
        "quaderr": f"{wall['total']:.2f} ms median wall, {cpu_ms['total']:.2f} ms CPU (read "
                   f"{cpu_ms['read']:.2f}, fit {cpu_ms['fit (fixed K)']:.2f}, K selection "
                   f"{cpu_ms['K selection']:.2f}, calibration {cpu_ms['calibration']:.2f}, "
                   f"assessment {cpu_ms['assessment']:.2f} ms CPU; 1-min load "
                   f"{result['machine']['load_1min']:.1f})",
        "baseline": f"target <= {TARGET_MS:.0f} ms" + _against_note(result.get("against")),
    }]
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(f"per unit (one 1000-sample RM44 recording, one core), {len(files)} files x "
          f"{args.rounds} rounds; load {result['machine']['load_1min']:.1f} on "
          f"{result['machine']['cpus']} CPUs")
    print(f"{'step':16s} {'median ms':>10s} {'p90 ms':>8s} {'CPU ms':>8s}")
    for name in STEPS:
        print(f"{name:16s} {wall[name]:10.3f} {result['p90_ms'][name]:8.3f} "
              f"{cpu_ms[name]:8.3f}")
    if args.against is not None:
        other = result["against"]
        print(f"\nalternating rounds against {other['src']} (CPU ms, median; ratio this/that)")
        print(f"{'step':16s} {'this':>8s} {'against':>8s} {'ratio':>6s}")
        for name in STEPS:
            print(f"{name:16s} {other['this_cpu_median_ms'][name]:8.3f} "
                  f"{other['against_cpu_median_ms'][name]:8.3f} "
                  f"{other['ratio_cpu'][name]:6.3f}")
    print(f"target: total <= {TARGET_MS} ms median: wall "
          f"{'ok' if result['meets_target'] else 'MISS'}, CPU (this process's own time, "
          f"what a shared machine does not inflate) "
          f"{'ok' if result['meets_target_cpu'] else 'MISS'}")


if __name__ == "__main__":
    main()
