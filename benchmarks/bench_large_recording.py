"""Reading a recording too large for memory: 10^8 samples in bounded memory.

Writes a synthetic recording (sin, cos, reference; float64) of ``--samples`` samples chunk by
chunk, as an uncompressed NPZ (2.4 GB for 10^8 samples), a Parquet file or a CSV file, then
reads it back in a fresh process with :func:`quaderr.sensor.recording.iter_recording` and
accumulates the normal equations of the harmonic model (K = 3) chunk by chunk, which is all a
harmonic fit needs.  Reports the reading throughput and the peak resident memory (``ru_maxrss``)
of the reading process, which must stay far below the size of the data.

Then runs the two commands end to end on the same file, each as a fresh subprocess:
``quaderr calibrate FILE -o cal.json`` (harmonic model, automatic K, plus the assessment
against the reference) and ``quaderr correct FILE --calibration cal.json -o out.csv`` (one CSV
row per sample), and reports each one's wall time and peak RSS (``ru_maxrss`` of that child,
from ``os.wait4``); the target is below 1 GB.  ``--skip-cli`` skips them.
Usage: python benchmarks/bench_large_recording.py [--samples N] [--format npz|parquet|csv]
       [--dir DIR] [--skip-cli]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

from quaderr import Distortion

CHUNK = 1_000_000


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
    elif kind == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        schema = pa.schema([("sin", pa.float64()), ("cos", pa.float64()),
                            ("reference", pa.float64())])
        with pq.ParquetWriter(path, schema) as writer:
            for s, c, r in _chunks(n):
                writer.write_table(pa.table({"sin": s, "cos": c, "reference": r}))
    else:
        with path.open("w") as handle:
            handle.write("sin,cos,reference\n")
            for s, c, r in _chunks(n):
                np.savetxt(handle, np.column_stack([s, c, r]), delimiter=",", fmt="%.9g")


READER = r"""
import json, resource, sys, time
import numpy as np
from quaderr.sensor.recording import iter_recording
from quaderr.sensor.lstsq import normal_equations
path, unit = sys.argv[1], sys.argv[2]
start = time.perf_counter()
total = 0
gram = 0
for chunk in iter_recording(path, reference_unit=unit, chunk_size=1_000_000):
    g, rhs, yy = normal_equations(chunk.reference, (chunk.sin, chunk.cos), 3)
    gram = gram + g
    total += chunk.n_samples
elapsed = time.perf_counter() - start
print(json.dumps({"samples": total, "seconds": elapsed,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def run_cli(args: list[str], folder: Path) -> tuple[float, float, str]:
    """Run ``quaderr ARGS`` in a fresh process: wall seconds, peak RSS (MiB), stdout."""
    out_path, err_path = folder / "cli.out", folder / "cli.err"
    with out_path.open("w") as out, err_path.open("w") as err:
        start = time.perf_counter()
        process = subprocess.Popen(
            [sys.executable, "-c",
             "import sys; from quaderr.cli import main; sys.exit(main())", *args],
            stdout=out, stderr=err,
        )
        _, status, usage = os.wait4(process.pid, 0)  # reaps the child with its own rusage
        seconds = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise SystemExit(f"quaderr {' '.join(args)} failed:\n{err_path.read_text()}")
    return seconds, usage.ru_maxrss / 1024, out_path.read_text()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000_000)
    parser.add_argument("--format", choices=("npz", "parquet", "csv"), default="npz")
    parser.add_argument("--dir", type=Path, default=None)
    parser.add_argument("--skip-cli", action="store_true")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(dir=args.dir) as folder:
        path = Path(folder) / f"large.{args.format}"
        start = time.perf_counter()
        write(path, args.samples, args.format)
        written = time.perf_counter() - start
        size = path.stat().st_size
        result = json.loads(subprocess.run(
            [sys.executable, "-c", READER, str(path), "rad"], check=True, capture_output=True,
            text=True,
        ).stdout)
        cli: dict[str, tuple[float, float]] = {}
        if not args.skip_cli:
            cal, out = Path(folder) / "cal.json", Path(folder) / "out.csv"
            common = ["--reference-unit", "rad"]
            seconds, rss, text = run_cli(["calibrate", str(path), "-o", str(cal), *common],
                                         Path(folder))
            cli["calibrate"] = (seconds, rss)
            print(text.splitlines()[0])
            seconds, rss, _ = run_cli(["correct", str(path), "--calibration", str(cal), "-o",
                                       str(out), *common], Path(folder))
            cli["correct"] = (seconds, rss)
            with out.open() as handle:
                rows = sum(1 for _ in handle) - 1
            out_size = out.stat().st_size
            assert rows == args.samples, (rows, args.samples)
    data_mb = args.samples * 3 * 8 / 2**20
    print(f"{args.format}: {args.samples:.0e} samples, file {size / 2**30:.2f} GiB "
          f"(written in {written:.1f} s)")
    print(f"read + harmonic normal equations: {result['seconds']:.1f} s = "
          f"{result['samples'] / result['seconds'] / 1e6:.1f} M samples/s")
    print(f"peak RSS of the reading process: {result['peak_rss_mb']:.0f} MiB "
          f"(the samples alone are {data_mb:.0f} MiB as float64)")
    assert result["samples"] == args.samples
    for name, (seconds, rss) in cli.items():
        print(f"quaderr {name}: {seconds:.1f} s = {args.samples / seconds / 1e6:.2f} M samples/s,"
              f" peak RSS {rss:.0f} MiB ({'below' if rss < 1024 else 'ABOVE'} the 1 GiB target;"
              f" {rss / data_mb:.3f} of the samples' size)")
    if "correct" in cli:
        print(f"quaderr correct wrote {rows} rows, {out_size / 2**30:.2f} GiB of CSV")


if __name__ == "__main__":
    main()
