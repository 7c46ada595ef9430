"""Throughput and accuracy of Calibration.correct, side by side with its baselines, in one run.

The calibrations are fitted to the packaged RM44 recording tests/data/rm44/xs_250u.csv (ellipse
and harmonic model); the timed arrays are 10^7 samples of the fitted harmonic signal model plus
noise of the recording's size, so every method sees the same realistic data.

Methods timed on the same arrays (each allocates its output):

* bare ``np.arctan2(sin, cos)``: the baseline of the targets (no correction at all);
* numpy one-liner ellipse correction: the same affine map written as a plain expression
  (N-sized temporaries), then ``np.arctan2``;
* ``Calibration.correct`` with the ellipse model (target >= 0.9x of bare arctan2);
* one-liner ellipse + ``np.interp`` on the same correction table (a common peer approach);
* ``Calibration.correct`` with the harmonic model (target >= 0.8x of bare arctan2).

``Calibration.correct`` runs twice per model: on the compiled numba kernel of the ``fast``
extra (``set_kernels("numba")``; the targets apply to these rows; without numba they run the
numpy path and say so) and on the numpy path (``set_kernels("numpy")``, the fallback).  In the
default ``auto`` mode a process switches to the compiled kernel after its first 2^25 samples
of large calls (see quaderr.model._kernels).  The first call of
the compiled kernel in a fresh process is timed separately in subprocesses: with numba's cache
as installed (warm) and with an empty cache directory (cold: the compilation itself).

Accuracy: the maximum error against the exact inverse on noise-free model samples, and the
peak extra memory of each call beyond its output (tracemalloc).  The methods are timed in
interleaved rounds (each once per round); times are medians over rounds and each ratio is the
median of its per-round ratios, so it compares figures of this run only.

Usage: python benchmarks/bench_correct.py [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from quaderr.model._kernels import available, use_kernels
from quaderr.sensor.calibration import Calibration
from quaderr.sensor.recording import read_recording

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "rm44" / "xs_250u.csv"
TARGETS = {"Calibration.correct (ellipse)": 0.9, "Calibration.correct (harmonic)": 0.8}
FIRST_CALL = """
import time, numpy as np
start = time.perf_counter()
from quaderr import Distortion
from quaderr.model._kernels import set_kernels
from quaderr.sensor.calibration import Calibration
set_kernels("numpy")
cal = Calibration.from_distortion(Distortion(cos_harmonics={2: (0.002, 0.3)}))
s = np.random.default_rng(0).uniform(-1, 1, (2, 1 << 16))
set_kernels("numba")
ready = time.perf_counter()
cal.correct(s[0], s[1])
first = time.perf_counter()
cal.correct(s[0], s[1])
print(ready - start, first - ready, time.perf_counter() - first)
"""


def first_call_seconds(cold: bool) -> dict[str, float]:
    """Seconds of import + set-up, first and second compiled call (harmonic), fresh process.

    The first call imports numba and loads (warm) or compiles (cold) the kernel; the set-up
    runs on numpy.
    """
    env = dict(os.environ, QUADERR_KERNELS="auto")
    with tempfile.TemporaryDirectory() as cache:
        if cold:
            env["NUMBA_CACHE_DIR"] = cache
        done = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True,
                              text=True, check=True, env=env)
    setup, first, second = (float(v) for v in done.stdout.split())
    return {"setup_s": setup, "first_call_s": first, "second_call_s": second}


def numpy_path(fn: Callable[[], Any]) -> Callable[[], Any]:
    """``fn`` run with the numpy kernels (the fallback of the compiled ones)."""
    return use_kernels("numpy")(fn)


def peak_extra_bytes(fn: Callable[[], np.ndarray]) -> int:
    tracemalloc.start()
    try:
        out = fn()
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return int(peak - out.nbytes)


def one_liner_ellipse(cal: Calibration) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    a0, b0, h11, h21, h12, h22 = cal.affine

    def run(s: np.ndarray, c: np.ndarray) -> np.ndarray:
        x = c - a0
        y = s - b0
        return np.arctan2(h21 * x + h22 * y, h11 * x + h12 * y)

    return run


def interp_peer(cal: Calibration) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """Ellipse one-liner, then np.interp on the calibration's own table nodes."""
    table = cal.table()
    assert table is not None
    assert cal.table_size is not None
    slope, intercept = table
    size = cal.table_size
    nodes = -math.pi + 2 * math.pi * np.arange(size + 1) / size
    values = slope * nodes + intercept  # psi at the nodes
    values[-1] = slope[-2] * nodes[-1] + intercept[-2]
    ellipse = one_liner_ellipse(cal)

    def run(s: np.ndarray, c: np.ndarray) -> np.ndarray:
        return np.interp(ellipse(s, c), nodes, values)

    return run


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--quick", action="store_true", help="10^6 samples, fewer repeats")
    args = parser.parse_args()
    n = 1_000_000 if args.quick else 10_000_000
    repeats = 5 if args.quick else 9

    recording = read_recording(DATA, preset="rm44")
    harmonic = Calibration.fit(recording, model="harmonic")
    ellipse = Calibration.fit(recording, model="ellipse")
    noise = float(harmonic.info["noise_rms"])

    rng = np.random.default_rng(2024)
    theta = rng.uniform(-math.pi, math.pi, n)
    s, c = harmonic.distortion.signals(theta)
    sin = s + noise * rng.standard_normal(n)
    cos = c + noise * rng.standard_normal(n)
    # Exact truth for accuracy: noise-free model samples and their known angle.
    theta_exact = np.linspace(-math.pi, math.pi, 200_001)
    s_exact, c_exact = harmonic.distortion.signals(theta_exact)
    psi_exact = harmonic.direction * (theta_exact - harmonic.reference_offset)
    ellipse_exact = Calibration.from_distortion(
        harmonic.distortion.replace(cos_harmonics={}, sin_harmonics={}),
        direction=harmonic.direction,
        reference_offset=harmonic.reference_offset,
    )
    s_ell, c_ell = ellipse_exact.distortion.signals(theta_exact)

    has_numba = available()
    fast = "numba" if has_numba else "numpy"
    one_liner = one_liner_ellipse(ellipse)
    interp = interp_peer(harmonic)
    cases: dict[str, tuple[Callable[[], np.ndarray], Callable[[], float] | None]] = {
        "bare np.arctan2": (lambda: np.arctan2(sin, cos), None),
        "numpy one-liner ellipse": (
            lambda: one_liner(sin, cos),
            lambda: _max_err(one_liner_ellipse(ellipse_exact)(s_ell, c_ell), psi_exact),
        ),
        "Calibration.correct (ellipse)": (
            use_kernels(fast)(lambda: ellipse.correct(sin, cos)),
            use_kernels(fast)(lambda: _max_err(ellipse_exact.correct(s_ell, c_ell), psi_exact)),
        ),
        "Calibration.correct (ellipse, numpy path)": (
            numpy_path(lambda: ellipse.correct(sin, cos)),
            numpy_path(lambda: _max_err(ellipse_exact.correct(s_ell, c_ell), psi_exact)),
        ),
        "one-liner ellipse + np.interp table": (
            lambda: interp(sin, cos),
            lambda: _max_err(interp(s_exact, c_exact), psi_exact),
        ),
        "Calibration.correct (harmonic)": (
            use_kernels(fast)(lambda: harmonic.correct(sin, cos)),
            use_kernels(fast)(lambda: _max_err(harmonic.correct(s_exact, c_exact), psi_exact)),
        ),
        "Calibration.correct (harmonic, numpy path)": (
            numpy_path(lambda: harmonic.correct(sin, cos)),
            numpy_path(lambda: _max_err(harmonic.correct(s_exact, c_exact), psi_exact)),
        ),
    }
    # The two paths of each model agree (wrapped difference, radians, on the timed arrays).
    agreement = {
        model: float(np.max(np.abs(_wrapped(
            use_kernels(fast)(lambda c=cal: c.correct(sin, cos))()
            - numpy_path(lambda c=cal: c.correct(sin, cos))()))))
        for model, cal in (("ellipse", ellipse), ("harmonic", harmonic))
    }
    # What is timed is correct: the one-liner equals the chunked ellipse correction.
    check = np.abs(
        np.angle(
            np.exp(
                1j
                * (one_liner(sin[:10000], cos[:10000]) - ellipse.correct(sin[:10000], cos[:10000]))
            )
        )
    )
    assert float(check.max()) < 1e-12
    # Interleaved rounds: every method is timed once per round, so a change of machine load
    # hits all of them alike; ratios are medians of the per-round ratios.
    for fn, _ in cases.values():
        fn()  # warm up
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, (fn, _) in cases.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    base = np.array(times["bare np.arctan2"])
    rows: dict[str, dict[str, Any]] = {}
    for name, (fn, accuracy) in cases.items():
        seconds = float(np.median(times[name]))
        row: dict[str, Any] = {
            "seconds": seconds,
            "msamples_per_s": n / seconds / 1e6,
            "ratio_vs_arctan2": float(np.median(base / np.array(times[name]))),
            "extra_bytes": peak_extra_bytes(fn),
            "max_error_rad": accuracy() if accuracy is not None else None,
        }
        if name in TARGETS:
            row["target"] = TARGETS[name]
            row["meets_target"] = bool(row["ratio_vs_arctan2"] >= TARGETS[name])
        rows[name] = row
    result = {
        "benchmark": "bench_correct.py",
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "machine": {"cpus": os.cpu_count(), "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
                    "load_average": list(os.getloadavg())},
        "kernels": "compiled (numba)" if has_numba else "numpy (numba not installed)",
        "paths_max_difference_rad": agreement,
        "first_call": (
            {"warm_cache": first_call_seconds(False), "cold_cache": first_call_seconds(True)}
            if has_numba else None
        ),
        "samples": n,
        "repeats": repeats,
        "harmonics": harmonic.harmonics,
        "table_size": harmonic.table_size,
        "table_error_rad": harmonic.table_error,
        "rows": rows,
    }
    if args.json:
        print(json.dumps(result, indent=2))
        return
    print(
        f"Calibration.correct on {n:.0e} samples (RM44 xs_250u fit: K = {harmonic.harmonics}, "
        f"table {harmonic.table_size} cells, stated table error {harmonic.table_error:.2g} rad); "
        f"medians of {repeats} interleaved rounds; kernels: {result['kernels']}; load "
        f"{os.getloadavg()[0]:.1f}"
    )
    print(
        f"{'method':44s} {'Msamples/s':>10s} {'x arctan2':>9s} {'target':>7s} "
        f"{'extra MB':>9s} {'max err [rad]':>14s}"
    )
    for name, row in rows.items():
        target = (
            f"{'>=' + str(row['target']):>5s} {'ok' if row['meets_target'] else 'MISS'}"
            if "target" in row
            else ""
        )
        err = "" if row["max_error_rad"] is None else f"{row['max_error_rad']:.2e}"
        print(
            f"{name:44s} {row['msamples_per_s']:10.1f} {row['ratio_vs_arctan2']:9.2f} "
            f"{target:>7s} {row['extra_bytes'] / 1e6:9.2f} {err:>14s}"
        )
    print("max err: against the exact inverse on noise-free model samples (ellipse rows: on")
    print("the fundamental model, which is all they invert); extra MB: peak beyond the output.")
    print("compiled vs numpy path, max |difference| on the timed arrays: "
          + ", ".join(f"{k} {v:.1e} rad" for k, v in agreement.items()))
    if result["first_call"] is not None:
        for label, row in result["first_call"].items():
            print(f"first compiled call in a fresh process ({label}): import + set-up "
                  f"{row['setup_s']:.2f} s, first call {row['first_call_s']:.2f} s, second "
                  f"{row['second_call_s'] * 1e3:.1f} ms (2^16 samples)")


def _wrapped(d: np.ndarray) -> np.ndarray:
    return d - 2 * math.pi * np.round(d / (2 * math.pi))


def _max_err(psi: np.ndarray, truth: np.ndarray) -> float:
    return float(np.max(np.abs(_wrapped(psi - truth))))


if __name__ == "__main__":
    main()
