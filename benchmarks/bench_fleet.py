"""Fleet throughput: units per second of the same per-unit work, four ways, then 10^4 units.

``--units`` simulated units of ``--samples`` samples (first-harmonic distortions: offsets,
amplitude mismatch, quadrature error; noise 2e-4; written before any timing) are processed:

1. **plain loop**: what a competent user writes without quaderr.fleet, one unit after another:
   ``read_recording``, ``Calibration.fit`` (harmonic, K by BIC), ``cross_validate`` (the
   out-of-sample error the fleet reports, reusing that calibration), ``to_json`` written;
2. ``quaderr.fleet.run(..., workers=1)``: the code behind ``quaderr fleet --workers 1`` (the
   serial loop; plus hashing, the failure handling and the Parquet batches);
3. a ``distributed.LocalCluster`` of 1 worker, then of 2 workers (single-threaded worker
   processes; the cluster's start-up is timed separately and left out of the throughput).

Each configuration runs in a fresh child process, timed around the call only (median of
``--repeats``), and reports its peak RSS (``ru_maxrss``); for the clusters, each worker's
peak RSS too.  The machine is shared, so the units are split into ``--rounds`` rounds and
every round runs all four configurations back to back (the order rotated from round to
round): the ratios are medians of the per-round ratios, which see the same load.  The
accuracy column compares the fleet's per-unit figures with the plain loop's.
Then ``quaderr fleet`` runs end to end as a subprocess on ``--big`` units (default: a local
cluster with one worker per core, the report included), with its wall time and the peak RSS
of its whole process tree (sampled every 0.2 s with psutil).

Usage: python benchmarks/bench_fleet.py [--units 1000] [--samples 1000] [--big 10000]
       [--repeats 1] [--dir DIR] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from quaderr import Distortion

ROOT = Path(__file__).resolve().parents[1]


def make_units(folder: Path, n: int, samples: int, seed: int = 1) -> list[Path]:
    from quaderr.fleet import simulate_recordings

    rng = np.random.default_rng(seed)
    d = Distortion(cos_offset=rng.normal(0, 0.01, n), sin_offset=rng.normal(0, 0.01, n),
                   sin_amplitude=1 + rng.normal(0, 0.01, n),
                   sin_phase=np.radians(rng.normal(0, 0.3, n)))
    return simulate_recordings(d, folder, samples=samples, noise=2e-4, rng=seed)


def _maxrss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def plain_loop(paths: list[Path], out: Path) -> dict[str, float]:
    from quaderr.sensor import Calibration, cross_validate, read_recording

    out.mkdir(parents=True, exist_ok=True)
    figures = {}
    for path in paths:
        recording = read_recording(path)
        calibration = Calibration.fit(recording)
        check = cross_validate(recording, calibration=calibration)
        (out / f"{path.stem}.json").write_text(calibration.to_json())
        figures[path.name] = math.degrees(check.rms_out_of_sample)
    return figures


def child(kind: str, folder: Path, repeats: int, workers: int) -> dict[str, object]:
    """One configuration, in this (fresh) process."""
    paths = sorted(folder.glob("unit-*.csv"))
    times = []
    result: dict[str, object] = {"kind": kind}
    client = cluster = None
    from quaderr.fleet import run  # imports outside the timed region
    from quaderr.sensor import Calibration, cross_validate, read_recording

    del Calibration, cross_validate, read_recording
    if kind == "cluster":
        from distributed import Client, LocalCluster

        start = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               dashboard_address=":0")
        client = Client(cluster)
        client.wait_for_workers(workers)
        # the workers import quaderr before the timing, as this process did above
        client.run(lambda: __import__("quaderr.fleet.unit"))
        result["startup_s"] = time.perf_counter() - start
    figures: dict[str, float] = {}
    for repeat in range(repeats):
        out = Path(tempfile.mkdtemp(prefix=f"bench-{kind}-", dir=folder.parent))
        start = time.perf_counter()
        if kind == "plain":
            figures = plain_loop(paths, out)
        else:
            table = run([folder], out=out, workers=1 if kind == "serial" else None,
                        client=client)
            figures = {r["name"]: r["error_after_rms_deg"] for r in table.to_pylist()}
        times.append(time.perf_counter() - start)
        shutil.rmtree(out)
        del repeat
    result["seconds"] = float(np.median(times))
    result["units"] = len(paths)
    result["units_per_s"] = len(paths) / result["seconds"]
    result["peak_rss_mib"] = _maxrss_mib()
    result["figures"] = figures
    if client is not None:
        peaks = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        result["worker_peak_rss_mib"] = sorted(peaks.values())
        client.close()
        assert cluster is not None
        cluster.close()
    return result


def run_child(kind: str, folder: Path, repeats: int, workers: int = 1) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep
           + os.environ.get("PYTHONPATH", "")}
    text = subprocess.run(
        [sys.executable, __file__, "--child", kind, "--dir", str(folder), "--repeats",
         str(repeats), "--workers", str(workers)],
        check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(text.strip().splitlines()[-1])


def end_to_end(folder: Path, out: Path) -> dict[str, float]:
    import psutil

    env = {**os.environ, "PYTHONPATH": str(ROOT / "src") + os.pathsep
           + os.environ.get("PYTHONPATH", "")}
    start = time.perf_counter()
    command = "import sys; from quaderr.cli import main; sys.exit(main())"
    process = subprocess.Popen([sys.executable, "-c", command, "fleet", str(folder),
                                "--out", str(out)], env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    parent = psutil.Process(process.pid)
    peak_total = peak_single = 0.0
    while process.poll() is None:
        try:
            tree = [parent, *parent.children(recursive=True)]
            rss = []
            for item in tree:
                try:
                    rss.append(item.memory_info().rss / 2**20)
                except psutil.Error:
                    pass
            peak_total = max(peak_total, sum(rss))
            peak_single = max(peak_single, max(rss, default=0.0))
        except psutil.Error:
            pass
        time.sleep(0.2)
    wall = time.perf_counter() - start
    if process.returncode != 0:
        raise RuntimeError(f"quaderr fleet exited with {process.returncode}")
    return {"seconds": wall, "peak_rss_total_mib": peak_total,
            "peak_rss_largest_process_mib": peak_single}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--units", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=1000)
    parser.add_argument("--big", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=4,
                        help="the units are split into this many rounds; each round runs "
                             "every configuration (order rotated), so that all face the "
                             "same load; ratios are medians over the rounds")
    parser.add_argument("--dir", type=Path, default=None)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--skip-small", action="store_true",
                        help="only the end-to-end run on --big units")
    parser.add_argument("--child", default=None)
    parser.add_argument("--workers", type=int, default=1)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(child(args.child, args.dir, args.repeats, args.workers)))
        return
    base = args.dir or Path(tempfile.mkdtemp(prefix="bench-fleet-"))
    configs = [("plain loop", "plain", 1), ("fleet --workers 1", "serial", 1),
               ("LocalCluster 1 worker", "cluster", 1), ("LocalCluster 2 workers", "cluster", 2)]
    results: dict[str, dict[str, object]] = {}
    ratios: dict[str, float] = {}
    if not args.skip_small:
        per_round = math.ceil(args.units / args.rounds)
        folders = []
        for k in range(args.rounds):
            folder = base / "units" / f"round-{k}"
            if not folder.is_dir():
                make_units(folder, per_round, args.samples, seed=100 + k)
            folders.append(folder)
        rates: dict[str, list[float]] = {name: [] for name, _, _ in configs}
        figures: dict[str, dict[str, float]] = {name: {} for name, _, _ in configs}
        for k, folder in enumerate(folders):  # every round runs every configuration, the
            for name, kind, workers in configs[k % 4:] + configs[:k % 4]:  # order rotated
                item = run_child(kind, folder, args.repeats, workers)
                total = results.setdefault(name, {"seconds": 0.0, "units": 0,
                                                  "peak_rss_mib": 0.0})
                total["seconds"] = float(total["seconds"]) + float(item["seconds"])  # type: ignore[arg-type]
                total["units"] = int(total["units"]) + int(item["units"])  # type: ignore[call-overload]
                total["peak_rss_mib"] = max(float(total["peak_rss_mib"]),  # type: ignore[arg-type]
                                            float(item["peak_rss_mib"]))  # type: ignore[arg-type]
                if "worker_peak_rss_mib" in item:
                    total["worker_peak_rss_mib"] = [round(max(a, b), 1) for a, b in zip(
                        item["worker_peak_rss_mib"],  # type: ignore[call-overload]
                        total.get("worker_peak_rss_mib", [0.0] * workers), strict=True)]
                    total.setdefault("startup_s", []).append(item["startup_s"])  # type: ignore[union-attr]
                rates[name].append(float(item["units_per_s"]))  # type: ignore[arg-type]
                figures[name].update(item["figures"])  # type: ignore[arg-type]
        reference = figures["plain loop"]
        for name, total in results.items():
            total["units_per_s"] = int(total["units"]) / float(total["seconds"])  # type: ignore[call-overload, arg-type]
            total["round_units_per_s"] = [round(r, 3) for r in rates[name]]
            total["max_abs_diff_vs_plain_deg"] = max(abs(figures[name][key] - reference[key])
                                                     for key in reference)

        def ratio(top: str, bottom: str) -> float:
            return float(np.median([a / b for a, b in zip(rates[top], rates[bottom],
                                                          strict=True)]))

        ratios = {
            "fleet --workers 1 / plain": ratio("fleet --workers 1", "plain loop"),
            "LocalCluster 1 / plain": ratio("LocalCluster 1 worker", "plain loop"),
            "LocalCluster 2 / LocalCluster 1": ratio("LocalCluster 2 workers",
                                                     "LocalCluster 1 worker"),
        }
    big: dict[str, float] | None = None
    if args.big:
        folder = base / f"units-{args.big}"
        if not folder.is_dir():
            start = time.perf_counter()
            make_units(folder, args.big, args.samples, seed=2)
            print(f"(wrote {args.big} units in {time.perf_counter() - start:.0f} s)",
                  file=sys.stderr)
        big = end_to_end(folder, base / f"out-{args.big}")
        big["units"] = args.big
        big["units_per_s"] = args.big / big["seconds"]
    load = os.getloadavg()
    if args.json:
        print(json.dumps({"results": results, "ratios": ratios, "big": big,
                          "loadavg": load, "cpus": os.cpu_count()}, indent=2))
        return
    print(f"{args.units if results else 0} units x {args.samples} samples; "
          f"{os.cpu_count()} cores; "
          f"load average {load[0]:.1f} (other processes share the machine)")
    print(f"{'configuration':<26}{'units/s':>9}{'peak RSS MiB':>14}  workers' peak RSS MiB"
          "   max |diff| vs plain (deg)")
    for name, item in results.items():
        workers = item.get("worker_peak_rss_mib", "")
        startup = (f" (start-up {max(item['startup_s']):.1f} s)"  # type: ignore[call-overload]
                   if "startup_s" in item else "")
        print(f"{name:<26}{item['units_per_s']:>9.2f}{item['peak_rss_mib']:>14.0f}  "
              f"{workers!s:<24}{item['max_abs_diff_vs_plain_deg']:.2g}{startup}")
    for name, value in ratios.items():
        print(f"{name:<34}{value:.3f} (median over the rounds)")
    if big is not None:
        print(f"quaderr fleet end to end, {args.big} units: {big['seconds']:.0f} s "
              f"({big['units_per_s']:.1f} units/s), peak RSS of the process tree "
              f"{big['peak_rss_total_mib']:.0f} MiB (largest process "
              f"{big['peak_rss_largest_process_mib']:.0f} MiB)")


if __name__ == "__main__":
    main()
