"""Reading a recording too large for memory: 10^8 samples in bounded memory.

Writes a synthetic recording (sin, cos, reference; float64) of ``--samples`` samples chunk by
chunk, as an uncompressed NPZ (2.4 GB for 10^8 samples), a Parquet file or a CSV file, then
reads it back in a fresh process with :func:`quaderr.io.iter_recording` and accumulates the
normal equations of the harmonic model (K = 3) chunk by chunk, which is all a harmonic fit
needs.  Reports the reading throughput and the peak resident memory (``ru_maxrss``) of the
reading process, which must stay far below the size of the data.
Usage: python benchmarks/bench_large_recording.py [--samples N] [--format npz|parquet|csv]
       [--dir DIR]
"""

from __future__ import annotations

import argparse
import json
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
from quaderr.io import iter_recording
from quaderr.estimate import _normal_equations
path, unit = sys.argv[1], sys.argv[2]
start = time.perf_counter()
total = 0
gram = 0
for chunk in iter_recording(path, reference_unit=unit, chunk_size=1_000_000):
    g, rhs, yy = _normal_equations(chunk.reference, (chunk.sin, chunk.cos), 3)
    gram = gram + g
    total += chunk.n_samples
elapsed = time.perf_counter() - start
print(json.dumps({"samples": total, "seconds": elapsed,
                  "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=100_000_000)
    parser.add_argument("--format", choices=("npz", "parquet", "csv"), default="npz")
    parser.add_argument("--dir", type=Path, default=None)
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
    data_mb = args.samples * 3 * 8 / 2**20
    print(f"{args.format}: {args.samples:.0e} samples, file {size / 2**30:.2f} GiB "
          f"(written in {written:.1f} s)")
    print(f"read + harmonic normal equations: {result['seconds']:.1f} s = "
          f"{result['samples'] / result['seconds'] / 1e6:.1f} M samples/s")
    print(f"peak RSS of the reading process: {result['peak_rss_mb']:.0f} MiB "
          f"(the samples alone are {data_mb:.0f} MiB as float64)")
    assert result["samples"] == args.samples


if __name__ == "__main__":
    main()
