"""quaderr calibrate on a recording too large for memory, against its floor and a baseline.

Writes a synthetic recording (sin, cos, reference; float64; 1000 samples per turn, an offset,
an amplitude error and a 3rd harmonic, noise 7e-4) of ``--samples`` samples chunk by chunk, as
an uncompressed NPZ (2.4 GB for 10^8 samples) or a Parquet file, and a small one of
``--small`` samples.  On each file, each as a fresh subprocess:

* floor: a plain chunked read of the three arrays (numpy slices of the NPZ members,
  ``pyarrow.parquet`` record batches) plus one ``np.arctan2`` pass;
* baseline: the same chunked read plus the normal equations of a *fixed* K = 3 harmonic model
  by design-matrix products (columns by angle addition, ``X.T @ X`` and ``X.T @ Y`` in BLAS):
  what a competent numpy user writes, doing less than calibrate (no choice of K, no
  assessment);
* ``quaderr calibrate FILE -o cal.json`` (harmonic model, K chosen automatically up to 15,
  plus the assessment against the reference: two passes over the file, the second needing the
  fitted calibration; the Fourier moments, the arc histogram and the assessment's statistics
  by the numba kernels when the ``fast`` extra is installed).

``--prefetch-ab`` also runs this tree's calibrate with ``QUADERR_PREFETCH=1`` (a reader
thread decodes the next chunk while the current one is fitted or checked; off by default), to
show what the thread gives on the machine at hand.  ``--before-src DIR`` also
runs ``quaderr calibrate`` from another source tree (e.g. the main branch's ``src``, as
``PYTHONPATH``) on the same files, interleaved with this tree's run, so that a change is
measured before and after under the same load.  ``--repeat N`` runs every measurement N
times, interleaved, and keeps the median wall and CPU time of each.

Per-sample costs are ``(time on the large file - time on the small one) / (difference of
samples)``, so the process start and imports do not count.  Targets: calibrate faster than the
baseline and within 10x of the floor.  Peak RSS (``ru_maxrss`` of each child, from
``os.wait4``) must stay far below the data size.  ``--correct`` also runs ``quaderr correct``
on the large file (it writes one CSV row per sample: minutes at 10^8).

Usage: python benchmarks/bench_large_recording.py [--samples N] [--small N]
       [--format npz|parquet] [--dir DIR] [--json] [--correct] [--before-src DIR] [--repeat N]
       [--prefetch-ab]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from quaderr import Distortion

CHUNK = 1_000_000
TARGET_FLOOR_FACTOR = 10.0


def _chunks(n: int):
    d = Distortion(cos_offset=0.01, sin_amplitude=1.02, cos_harmonics={3: (0.004, 0.2)})
    rng = np.random.default_rng(0)
    for start in range(0, n, CHUNK):
        m = min(CHUNK, n - start)
        ref = (start + np.arange(m)) * (2 * np.pi / 1000.0)  # 1000 samples per turn
        s, c = d.signals(ref)
        yield (s + 7e-4 * rng.standard_normal(m), c + 7e-4 * rng.standard_normal(m),
               np.mod(ref, 2 * np.pi))


def write(path: Path, n: int, kind: str) -> None:
    if kind == "npz":
        with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for index, name in enumerate(("sin", "cos", "reference")):
                with zf.open(f"{name}.npy", "w", force_zip64=True) as handle:
                    header = {"descr": "<f8", "fortran_order": False, "shape": (n,)}
                    np.lib.format.write_array_header_2_0(handle, header)
                    for chunk in _chunks(n):
                        handle.write(chunk[index].tobytes())
    else:
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([("sin", pa.float64()), ("cos", pa.float64()),
                            ("reference", pa.float64())])
        with pq.ParquetWriter(path, schema) as writer:  # row groups of CHUNK rows (24 MB)
            for s, c, r in _chunks(n):
                writer.write_table(pa.table({"sin": s, "cos": c, "reference": r}),
                                   row_group_size=CHUNK)


# A plain chunked reader, shared by the floor and the baseline (no quaderr code).
PLAIN_READER = r"""
import json, resource, struct, sys, time, zipfile
import numpy as np
path, what = sys.argv[1], sys.argv[2]
CHUNK = 1_000_000

def npz_chunks(path):
    offsets = {}
    with zipfile.ZipFile(path) as zf, open(path, "rb") as raw:
        for info in zf.infolist():
            raw.seek(info.header_offset)
            local = raw.read(30)
            name_len, extra_len = struct.unpack("<HH", local[26:30])
            raw.seek(info.header_offset + 30 + name_len + extra_len)
            np.lib.format.read_magic(raw)
            shape, _, dtype = np.lib.format.read_array_header_2_0(raw)
            offsets[info.filename[:-4]] = raw.tell()
    n = shape[0]
    handles = {k: open(path, "rb") for k in ("sin", "cos", "reference")}
    for k, h in handles.items():
        h.seek(offsets[k])
    for start in range(0, n, CHUNK):
        m = min(CHUNK, n - start)
        yield tuple(np.fromfile(handles[k], dtype="<f8", count=m)
                    for k in ("sin", "cos", "reference"))

def parquet_chunks(path):
    import pyarrow.parquet as pq
    # row group by row group without pre-buffering: bounded memory (pre-buffered
    # iter_batches over the whole file grows to GiBs)
    parquet = pq.ParquetFile(path, pre_buffer=False)
    for group in range(parquet.num_row_groups):
        for batch in parquet.iter_batches(batch_size=CHUNK, row_groups=[group],
                                          columns=["sin", "cos", "reference"]):
            yield tuple(batch.column(i).to_numpy() for i in range(3))

chunks = npz_chunks(path) if path.endswith(".npz") else parquet_chunks(path)
start = time.perf_counter()
total = 0
if what == "floor":
    acc = 0.0
    for s, c, r in chunks:
        acc += float(np.arctan2(s, c)[-1])
        total += s.size
else:  # fixed K = 3 normal equations by design-matrix products
    K = 3
    gram = np.zeros((2 * K + 1, 2 * K + 1))
    rhs = np.zeros((2 * K + 1, 2))
    for s, c, r in chunks:
        design = np.empty((r.size, 2 * K + 1))
        design[:, 0] = 1.0
        c1, s1 = np.cos(r), np.sin(r)
        ck, sk = c1, s1
        for k in range(1, K + 1):
            design[:, 2 * k - 1] = ck
            design[:, 2 * k] = sk
            ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
        gram += design.T @ design
        rhs += design.T @ np.column_stack([s, c])
        total += r.size
    coef = np.linalg.solve(gram, rhs)
print(json.dumps({"samples": total, "seconds": time.perf_counter() - start}))
"""


def run_child(args: list[str], folder: Path, src: str | None = None,
              extra_env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Run ``python ARGS`` in a fresh process: wall seconds, peak RSS (MiB), stdout.

    ``src``: a source tree put first on the child's ``PYTHONPATH``; ``extra_env``: more
    environment variables.  The child's CPU seconds (user + system, from the same rusage) are
    kept in ``LAST_CPU``.
    """
    out_path, err_path = folder / "child.out", folder / "child.err"
    env = {**os.environ, "CI": "true", **(extra_env or {})}
    if src is not None:
        env["PYTHONPATH"] = os.pathsep.join([src, *filter(None, [env.get("PYTHONPATH")])])
    with out_path.open("w") as out, err_path.open("w") as err:
        start = time.perf_counter()
        process = subprocess.Popen([sys.executable, *args], stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(process.pid, 0)  # reaps the child with its own rusage
        seconds = time.perf_counter() - start
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(args)} failed:\n{err_path.read_text()}")
    LAST_CPU[0] = usage.ru_utime + usage.ru_stime
    return seconds, usage.ru_maxrss / 1024, out_path.read_text()


LAST_CPU = [0.0]


def cli(args: list[str]) -> list[str]:
    return ["-c", "import sys; from quaderr.cli import main; sys.exit(main())", *args]


def _numbers(value: Any) -> list[float]:
    """The numbers of a JSON value, depth first (the parameters of a distortion)."""
    if isinstance(value, dict):
        return [x for key in sorted(value) for x in _numbers(value[key])]
    if isinstance(value, list):
        return [x for item in value for x in _numbers(item)]
    return [float(value)] if isinstance(value, int | float) else []


def _median_run(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """The median wall and CPU of repeated runs (the largest peak RSS), with every time kept."""
    row = dict(runs[0])
    for key in ("wall_s", "cpu_s", "inner_s"):
        if key in row:
            row[key] = float(np.median([r[key] for r in runs]))
    row["peak_rss_mib"] = max(r["peak_rss_mib"] for r in runs)
    row["repeats"] = {key: [r[key] for r in runs] for key in ("wall_s", "cpu_s")}
    return row


def measure(path: Path, folder: Path, before_src: str | None = None,
            repeat: int = 1, prefetch_ab: bool = False) -> dict[str, Any]:
    whats = (["floor", "baseline", "calibrate"] + (["calibrate_before"] if before_src else [])
             + (["calibrate_prefetch"] if prefetch_ab else []))
    runs: dict[str, list[dict[str, Any]]] = {what: [] for what in whats}
    calibrations: dict[str, Any] = {}
    for _ in range(repeat):  # interleaved: each repeat runs every measurement once
        for what in whats:
            if what in ("floor", "baseline"):
                seconds, rss, text = run_child(["-c", PLAIN_READER, str(path), what], folder)
                runs[what].append({"wall_s": seconds, "cpu_s": LAST_CPU[0],
                                   "inner_s": json.loads(text)["seconds"],
                                   "peak_rss_mib": rss})
                continue
            cal = folder / f"{path.stem}.{what}.json"
            seconds, rss, text = run_child(
                cli(["calibrate", str(path), "-o", str(cal), "--reference-unit", "rad",
                     "--model", "harmonic", "--force"]), folder,
                before_src if what == "calibrate_before" else None,
                {"QUADERR_PREFETCH": "1"} if what == "calibrate_prefetch" else None)
            runs[what].append({"wall_s": seconds, "cpu_s": LAST_CPU[0], "peak_rss_mib": rss,
                               "summary": text.splitlines()[0] if text else ""})
            calibrations[what] = json.loads(cal.read_text())
            if what == "calibrate":
                cal.replace(folder / f"{path.stem}.json")  # for --correct
            else:
                cal.unlink()
    row: dict[str, Any] = {what: _median_run(runs[what]) for what in whats}
    row["calibration"] = calibrations["calibrate"]
    if before_src:
        row["calibration_before"] = calibrations["calibrate_before"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000_000)
    parser.add_argument("--small", type=int, default=1_000_000)
    parser.add_argument("--format", choices=("npz", "parquet"), default="npz")
    parser.add_argument("--dir", type=Path, default=None)
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--correct", action="store_true")
    parser.add_argument("--before-src", default=None,
                        help="also run quaderr calibrate from this source tree (PYTHONPATH)")
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--prefetch-ab", action="store_true",
                        help="also run calibrate with QUADERR_PREFETCH=1 (a reader thread)")
    args = parser.parse_args()
    result: dict[str, Any] = {"format": args.format, "samples": args.samples,
                              "small": args.small}
    with tempfile.TemporaryDirectory(dir=args.dir) as folder_name:
        folder = Path(folder_name)
        runs = {}
        for label, n in (("small", args.small), ("large", args.samples)):
            path = folder / f"{label}.{args.format}"
            start = time.perf_counter()
            write(path, n, args.format)
            runs[label] = {"samples": n, "file_gib": path.stat().st_size / 2**30,
                           "write_s": time.perf_counter() - start,
                           **measure(path, folder, args.before_src, args.repeat,
                                     args.prefetch_ab)}
            if label == "large" and args.correct:
                out = folder / "out.csv"
                seconds, rss, _ = run_child(
                    cli(["correct", str(path), "--calibration", str(folder / "large.json"),
                         "-o", str(out), "--reference-unit", "rad"]), folder)
                runs[label]["correct"] = {"wall_s": seconds, "peak_rss_mib": rss,
                                          "csv_gib": out.stat().st_size / 2**30}
                out.unlink()
            path.unlink()
    dn = args.samples - args.small
    whats = ("floor", "baseline", "calibrate") + (
        ("calibrate_before",) if args.before_src else ()) + (
        ("calibrate_prefetch",) if args.prefetch_ab else ())
    per_sample = {
        what: (runs["large"][what]["wall_s"] - runs["small"][what]["wall_s"]) / dn * 1e9
        for what in whats
    }
    result["repeat"] = args.repeat
    if args.before_src:
        result["before_src"] = args.before_src
        before, after = (runs["large"][key] for key in ("calibration_before", "calibration"))
        # the same file, fitted by both trees: the calibrations must agree (to rounding)
        result["before_after_same_model"] = bool(
            before["model"] == after["model"]
            and before["distortion"].keys() == after["distortion"].keys())
        result["before_after_max_parameter_difference"] = max(
            (abs(a - b) for a, b in zip(_numbers(before["distortion"]),
                                        _numbers(after["distortion"]), strict=False)),
            default=0.0)
    result["runs"] = {k: {kk: vv for kk, vv in v.items()
                          if kk not in ("calibration", "calibration_before")}
                      for k, v in runs.items()}
    result["harmonics_chosen"] = runs["large"]["calibration"]["distortion"].get(
        "cos_harmonics", {}) and max(
        int(k) for k in {**runs["large"]["calibration"]["distortion"]["cos_harmonics"],
                         **runs["large"]["calibration"]["distortion"]["sin_harmonics"]})
    result["ns_per_sample"] = per_sample
    result["cpu_ns_per_sample"] = {
        what: (runs["large"][what]["cpu_s"] - runs["small"][what]["cpu_s"]) / dn * 1e9
        for what in whats
    }
    result["calibrate_vs_baseline"] = per_sample["baseline"] / per_sample["calibrate"]
    result["calibrate_over_floor"] = per_sample["calibrate"] / per_sample["floor"]
    result["meets_targets"] = bool(result["calibrate_vs_baseline"] > 1.0
                                   and result["calibrate_over_floor"] <= TARGET_FLOOR_FACTOR)
    cpu_ns = result["cpu_ns_per_sample"]
    result["cpu_calibrate_vs_baseline"] = cpu_ns["baseline"] / cpu_ns["calibrate"]
    result["cpu_calibrate_over_floor"] = cpu_ns["calibrate"] / cpu_ns["floor"]
    result["meets_targets_cpu"] = bool(result["cpu_calibrate_vs_baseline"] > 1.0
                                       and result["cpu_calibrate_over_floor"]
                                       <= TARGET_FLOOR_FACTOR)
    large = runs["large"]
    result["benchmark"] = "bench_large_recording.py"
    result["date"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    result["machine"] = {"platform": platform.platform(), "cpus": os.cpu_count(),
                         "numpy": np.__version__,
                         "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                         "load_1min": os.getloadavg()[0]}
    result["readme_rows"] = [{
        "what": f"`quaderr calibrate` (harmonic, auto K <= 15), {args.samples:.0e} samples, "
                f"{args.format.upper()} ({large['file_gib']:.1f} GiB); per sample = (large - "
                "small file) / samples".replace("1e+08", "10^8"),
        "quaderr": f"{per_sample['calibrate']:.0f} ns/sample wall, {cpu_ns['calibrate']:.0f} "
                   f"CPU (K = {result['harmonics_chosen']}), peak RSS "
                   f"{large['calibrate']['peak_rss_mib']:.0f} MiB; "
                   f"{result['calibrate_vs_baseline']:.2f}x the baseline's speed "
                   f"({result['cpu_calibrate_vs_baseline']:.2f}x in CPU), "
                   f"{result['calibrate_over_floor']:.1f}x the floor's time "
                   f"({result['cpu_calibrate_over_floor']:.1f}x in CPU)",
        "baseline": f"chunked read + fixed-K=3 normal equations: {per_sample['baseline']:.0f} "
                    f"ns/sample wall, {cpu_ns['baseline']:.0f} CPU, "
                    f"{large['baseline']['peak_rss_mib']:.0f} MiB; floor (read + arctan2): "
                    f"{per_sample['floor']:.1f} wall, {cpu_ns['floor']:.1f} CPU",
    }]
    if args.json:
        print(json.dumps(result, indent=2))
        return
    large = runs["large"]
    print(f"{args.format}: {args.samples:.0e} samples ({large['file_gib']:.2f} GiB), small file "
          f"{args.small:.0e}; per-sample cost = (large - small) / difference of samples")
    print(f"{'':34s} {'ns/sample':>10s} {'large wall s':>13s} {'peak RSS MiB':>13s}")
    for what, name in (("floor", "floor: chunked read + arctan2"),
                       ("baseline", "baseline: read + fixed-K=3 normal eq."),
                       ("calibrate", "quaderr calibrate (auto K <= 15)")):
        print(f"{name:34s} {per_sample[what]:10.1f} {large[what]['wall_s']:13.1f} "
              f"{large[what]['peak_rss_mib']:13.0f}")
    print(f"calibrate is {result['calibrate_vs_baseline']:.2f}x the baseline's speed (target > 1)"
          f" and {result['calibrate_over_floor']:.1f}x the floor's time (target <= "
          f"{TARGET_FLOOR_FACTOR:.0f}); K chosen: {result['harmonics_chosen']}")
    cpu = result["cpu_ns_per_sample"]
    print(f"CPU time per sample (user + system, less sensitive to a shared machine): floor "
          f"{cpu['floor']:.1f} ns, baseline {cpu['baseline']:.1f} ns, calibrate "
          f"{cpu['calibrate']:.1f} ns: calibrate {cpu['baseline'] / cpu['calibrate']:.2f}x the "
          f"baseline's speed, {cpu['calibrate'] / cpu['floor']:.1f}x the floor's")
    if args.before_src:
        print(f"quaderr calibrate from {args.before_src} (same files, interleaved): "
              f"{per_sample['calibrate_before']:.1f} ns/sample wall, "
              f"{cpu['calibrate_before']:.1f} CPU, peak RSS "
              f"{large['calibrate_before']['peak_rss_mib']:.0f} MiB; this tree is "
              f"{per_sample['calibrate_before'] / per_sample['calibrate']:.2f}x its speed "
              f"({cpu['calibrate_before'] / cpu['calibrate']:.2f}x in CPU)")
    if args.prefetch_ab:
        print(f"quaderr calibrate with the reader thread (QUADERR_PREFETCH=1): "
              f"{per_sample['calibrate_prefetch']:.1f} ns/sample wall, "
              f"{cpu['calibrate_prefetch']:.1f} CPU; the reader thread gives "
              f"{per_sample['calibrate'] / per_sample['calibrate_prefetch']:.2f}x the speed in "
              f"wall, {cpu['calibrate'] / cpu['calibrate_prefetch']:.2f}x in CPU")
    print(f"calibrate said: {large['calibrate']['summary']}")
    if "correct" in large:
        c = large["correct"]
        print(f"quaderr correct: {c['wall_s']:.1f} s, peak RSS {c['peak_rss_mib']:.0f} MiB, "
              f"{c['csv_gib']:.2f} GiB of CSV")


if __name__ == "__main__":
    main()
