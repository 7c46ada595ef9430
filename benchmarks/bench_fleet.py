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
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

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


def cpu_seconds() -> float:
    """CPU time (user + system) of this process and all its descendants (Dask's workers)."""
    import psutil

    total = 0.0
    me = psutil.Process()
    for item in [me, *me.children(recursive=True)]:
        try:
            times = item.cpu_times()
        except psutil.Error:
            continue
        total += times.user + times.system
    return total


def warm_up(kind: str, folder: Path, client: object) -> None:
    """The same first unit, once, in every contender (imports, caches) before the timing."""
    from quaderr.fleet import run
    from quaderr.fleet.engine import process_batch
    from quaderr.fleet.unit import UnitOptions, sha256_of

    paths = sorted(folder.glob("unit-*.csv"))
    out = Path(tempfile.mkdtemp(prefix=f"warm-{kind}-", dir=folder.parent.parent))
    if kind == "plain":
        plain_loop(paths, out)
    elif kind == "serial":
        run([folder], out=out, workers=1)
    else:  # the task itself on every worker, the client's side through run()
        batch = [(0, str(paths[0]), sha256_of(paths[0]))]
        workers = list(client.scheduler_info()["workers"])  # type: ignore[attr-defined]
        for address in workers:
            client.submit(process_batch, batch, UnitOptions(), pure=False,  # type: ignore[attr-defined]
                          workers=[address]).result()
        run([folder], out=out, client=client)
    shutil.rmtree(out)


def child(kind: str, folder: Path, repeats: int, workers: int) -> dict[str, Any]:
    """One configuration, in this (fresh) process."""
    paths = sorted(folder.glob("unit-*.csv"))
    times = []
    result: dict[str, Any] = {"kind": kind, "loadavg_before": os.getloadavg()[0]}
    client = cluster = None
    from quaderr.fleet import run  # imports outside the timed region

    if kind == "cluster":
        from distributed import Client

        from quaderr.fleet.engine import local_cluster

        start = time.perf_counter()
        cluster = local_cluster(workers)  # the cluster `quaderr fleet` starts
        client = Client(cluster)
        client.wait_for_workers(workers)
        result["startup_s"] = time.perf_counter() - start
    warm_up(kind, folder.parent / "warm-up", client)
    figures: dict[str, float] = {}
    cpu = []
    for repeat in range(repeats):
        out = Path(tempfile.mkdtemp(prefix=f"bench-{kind}-", dir=folder.parent))
        cpu_start = cpu_seconds()
        start = time.perf_counter()
        if kind == "plain":
            figures = plain_loop(paths, out)
        else:
            table = run([folder], out=out, workers=1 if kind == "serial" else None,
                        client=client)
            figures = {r["name"]: r["error_after_rms_deg"] for r in table.to_pylist()}
        times.append(time.perf_counter() - start)
        cpu.append(cpu_seconds() - cpu_start)
        shutil.rmtree(out)
        del repeat
    result["seconds"] = float(np.median(times))
    result["units"] = len(paths)
    result["units_per_s"] = len(paths) / result["seconds"]
    result["cpu_ms_per_unit"] = 1e3 * float(np.median(cpu)) / len(paths)
    result["peak_rss_mib"] = _maxrss_mib()
    result["figures"] = figures
    result["loadavg_after"] = os.getloadavg()[0]
    if client is not None:
        peaks = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        result["worker_peak_rss_mib"] = sorted(peaks.values())
        client.close()
        assert cluster is not None
        cluster.close()
    return result


#: BLAS/OpenMP on one thread in every contender: Dask gives its workers one thread, and the
#: loop gets the same (a threaded BLAS on a shared 2-core machine also spins at random).
THREADS = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")}


def child_env() -> dict[str, str]:
    return {**os.environ, **THREADS,
            "PYTHONPATH": str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", "")}


def run_child(kind: str, folder: Path, repeats: int, workers: int = 1) -> dict[str, Any]:
    env = child_env()
    text = subprocess.run(
        [sys.executable, __file__, "--child", kind, "--dir", str(folder), "--repeats",
         str(repeats), "--workers", str(workers)],
        check=True, capture_output=True, text=True, env=env).stdout
    return json.loads(text.strip().splitlines()[-1])


def end_to_end(folder: Path, out: Path) -> dict[str, float]:
    import psutil

    env = child_env()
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


def readme_rows(data: dict[str, Any]) -> list[dict[str, str]]:
    """The README table's rows, formatted from the figures just measured."""
    rows = []
    results, ratios = data["results"], data["ratios"]
    if results:
        plain, serial = results["plain loop"], results["fleet --workers 1"]
        one, two = results["LocalCluster 1 worker"], results["LocalCluster 2 workers"]
        memory = [*one["worker_peak_rss_mib"], *two["worker_peak_rss_mib"]]
        loads = [x for r in data["rounds"] for x in (r["loadavg_before"], r["loadavg_after"])]
        rows.append({
            "what": f"`quaderr.fleet`, {data['units']} units x {data['samples']} samples, "
                    "LocalCluster of 1 / 2 workers",
            "quaderr": f"1 worker {one['units_per_s']:.1f} units/s = "
                       f"{ratios['LocalCluster 1 / plain']:.2f}x the loop (target >= 0.8x); "
                       f"2 workers {two['units_per_s']:.1f} units/s = "
                       f"{ratios['LocalCluster 2 / LocalCluster 1']:.2f}x 1 worker (target "
                       f">= 1.6x); CPU per unit (median over the rounds, workers included) "
                       f"{one['cpu_ms_per_unit']:.1f} / {two['cpu_ms_per_unit']:.1f} ms; peak "
                       f"memory {min(memory):.0f}-{max(memory):.0f} MiB per worker",
            "baseline": f"plain loop (`read_recording`, `Calibration.fit`, `cross_validate`, "
                        f"`to_json`) {plain['units_per_s']:.1f} units/s, "
                        f"{plain['cpu_ms_per_unit']:.1f} ms CPU per unit; `--workers 1` "
                        f"{serial['units_per_s']:.1f} ({ratios['fleet --workers 1 / plain']:.2f}x);"
                        f" same per-unit figures (max diff "
                        f"{max(r['max_abs_diff_vs_plain_deg'] for r in results.values()):.1g} "
                        f"deg); load average {min(loads):.1f}-{max(loads):.1f}",
        })
    big = data["big"]
    if big is not None:
        row = {"what": f"`quaderr fleet DIR --out OUT`, {big['units']} units end to end "
                       "(default cluster, report included)",
               "quaderr": f"{big['seconds']:.0f} s ({big['units_per_s']:.1f} units/s), peak "
                          f"memory of the process tree {big['peak_rss_total_mib']:.0f} MiB "
                          f"(largest process {big['peak_rss_largest_process_mib']:.0f} MiB)",
               "baseline": f"load average {big['loadavg_before']:.1f} before, "
                           f"{big['loadavg_after']:.1f} after"}
        if results:
            rate = results["plain loop"]["units_per_s"]
            row["baseline"] = (f"the plain loop at its rate above: {big['units'] / rate:.0f} s "
                               f"(projected); {row['baseline']}")
        rows.append(row)
    return rows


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
    started, load_start = time.time(), os.getloadavg()[0]
    base = args.dir or Path(tempfile.mkdtemp(prefix="bench-fleet-"))
    configs = [("plain loop", "plain", 1), ("fleet --workers 1", "serial", 1),
               ("LocalCluster 1 worker", "cluster", 1), ("LocalCluster 2 workers", "cluster", 2)]
    results: dict[str, dict[str, Any]] = {}
    ratios: dict[str, float] = {}
    rounds: list[dict[str, Any]] = []
    if not args.skip_small:
        per_round = math.ceil(args.units / args.rounds)
        if not (base / "units" / "warm-up").is_dir():
            make_units(base / "units" / "warm-up", 1, args.samples, seed=99)
        folders = []
        for k in range(args.rounds):
            folder = base / "units" / f"round-{k}-{per_round}x{args.samples}"
            if not folder.is_dir():
                make_units(folder, per_round, args.samples, seed=100 + k)
            folders.append(folder)
        rates: dict[str, list[float]] = {name: [] for name, _, _ in configs}
        figures: dict[str, dict[str, float]] = {name: {} for name, _, _ in configs}
        for k, folder in enumerate(folders):  # every round runs every configuration, the
            order = configs[k % 4:] + configs[:k % 4]  # order rotated
            record: dict[str, Any] = {"round": k, "loadavg_before": os.getloadavg()[0],
                                      "units_per_s": {}}
            for name, kind, workers in order:
                item = run_child(kind, folder, args.repeats, workers)
                total = results.setdefault(name, {"seconds": 0.0, "units": 0,
                                                  "peak_rss_mib": 0.0})
                total["seconds"] += item["seconds"]
                total["units"] += item["units"]
                total["peak_rss_mib"] = max(total["peak_rss_mib"], item["peak_rss_mib"])
                if "worker_peak_rss_mib" in item:
                    total["worker_peak_rss_mib"] = [round(max(a, b), 1) for a, b in zip(
                        item["worker_peak_rss_mib"],
                        total.get("worker_peak_rss_mib", [0.0] * workers), strict=True)]
                    total.setdefault("startup_s", []).append(item["startup_s"])
                total.setdefault("round_cpu_ms_per_unit", []).append(
                    round(item["cpu_ms_per_unit"], 2))
                rates[name].append(item["units_per_s"])
                figures[name].update(item["figures"])
                record["units_per_s"][name] = round(item["units_per_s"], 3)
            record["loadavg_after"] = os.getloadavg()[0]
            rounds.append(record)
            print(f"(round {k}: load {record['loadavg_before']:.1f} -> "
                  f"{record['loadavg_after']:.1f}; units/s {record['units_per_s']})",
                  file=sys.stderr)
        reference = figures["plain loop"]
        for name, total in results.items():
            total["units_per_s"] = total["units"] / total["seconds"]
            total["round_units_per_s"] = [round(r, 3) for r in rates[name]]
            total["cpu_ms_per_unit"] = float(np.median(total["round_cpu_ms_per_unit"]))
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
        folder = base / f"units-{args.big}x{args.samples}"
        if not folder.is_dir():
            start = time.perf_counter()
            make_units(folder, args.big, args.samples, seed=2)
            print(f"(wrote {args.big} units in {time.perf_counter() - start:.0f} s)",
                  file=sys.stderr)
        before = os.getloadavg()[0]
        out = base / f"out-{args.big}"
        shutil.rmtree(out, ignore_errors=True)
        big = end_to_end(folder, out)
        big.update(units=args.big, units_per_s=args.big / big["seconds"],
                   loadavg_before=before, loadavg_after=os.getloadavg()[0])
    load = os.getloadavg()
    data: dict[str, Any] = {
        "benchmark": "bench_fleet.py",
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(started)),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "blas_threads": THREADS["OPENBLAS_NUM_THREADS"],
                    "load_1min_start": load_start, "load_1min": load[0]},
        "units": args.units if results else 0, "samples": args.samples,
        "results": results, "ratios": ratios, "rounds": rounds, "big": big,
        "targets": {"LocalCluster 1 / plain": 0.8, "LocalCluster 2 / LocalCluster 1": 1.6},
        "loadavg": load,
    }
    data["readme_rows"] = readme_rows(data)
    if args.json:
        print(json.dumps(data, indent=2))
        return
    print(f"{data['units']} units x {args.samples} samples; {os.cpu_count()} cores; "
          f"load average {load[0]:.1f} (other processes share the machine)")
    print(f"{'configuration':<26}{'units/s':>9}{'CPU ms/unit':>13}{'peak RSS MiB':>14}  "
          "workers' peak RSS MiB   max |diff| vs plain (deg)")
    for name, item in results.items():
        workers = item.get("worker_peak_rss_mib", "")
        startup = (f" (start-up {max(item['startup_s']):.1f} s)"
                   if "startup_s" in item else "")
        print(f"{name:<26}{item['units_per_s']:>9.2f}{item['cpu_ms_per_unit']:>13.1f}"
              f"{item['peak_rss_mib']:>14.0f}  "
              f"{workers!s:<24}{item['max_abs_diff_vs_plain_deg']:.2g}{startup}")
    for name, value in ratios.items():
        target = data["targets"].get(name)
        verdict = "" if target is None else (
            f"  target >= {target}: {'met' if value >= target else 'missed'}")
        print(f"{name:<34}{value:.3f} (median over the rounds){verdict}")
    if big is not None:
        print(f"quaderr fleet end to end, {args.big} units: {big['seconds']:.0f} s "
              f"({big['units_per_s']:.1f} units/s), peak RSS of the process tree "
              f"{big['peak_rss_total_mib']:.0f} MiB (largest process "
              f"{big['peak_rss_largest_process_mib']:.0f} MiB); load "
              f"{big['loadavg_before']:.1f} -> {big['loadavg_after']:.1f}")


if __name__ == "__main__":
    main()
