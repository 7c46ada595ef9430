"""Benchmarks of the exact error model (issue 2), each figure measured side by side in one run.

1. angle_error / exact_error throughput on 10^7 samples against the obvious numpy one-liner
   (signals, np.arctan2, wrap) and bare np.arctan2 on arrays of the same size; the peak extra
   memory of each call (tracemalloc, beyond its output) shows the chunking.
2. error_spectrum on a batch of 10^5 first-harmonic distortions (16 harmonics) against the
   paper's method: a 2^15-point FFT of the sampled error per distortion.
3. The same with a batch that contains every winding class.

Times are medians over repeats; ratios compare figures of this run only.
Usage: python benchmarks/run.py [--json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from quaderr import Distortion, angle_error, error_spectrum, exact_error, spectrum_of
from quaderr.model.theory import winding_class
from reference import converged_reference_spectrum


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def peak_extra_bytes(fn: Callable[[], np.ndarray]) -> int:
    tracemalloc.start()
    out = fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return int(peak - out.nbytes)


def bench_pointwise(n: int, repeats: int) -> dict[str, Any]:
    rng = np.random.default_rng(1)
    theta = rng.uniform(-np.pi, np.pi, n)
    other = rng.uniform(-1, 1, n)
    a0, b0, b1, phi_s, dc = 0.01, -0.02, 1.02, 0.01, 0.01
    d = Distortion(cos_offset=a0, sin_offset=b0, sin_amplitude=b1, sin_phase=phi_s, common_cos=dc)

    def one_liner() -> np.ndarray:
        s = b0 + b1 * np.sin(theta + phi_s) + dc * np.cos(theta)
        c = a0 + np.cos(theta) + dc * np.cos(theta)
        return (np.arctan2(s, c) - theta + np.pi) % (2 * np.pi) - np.pi

    cases = {
        "numpy one-liner": one_liner,
        "bare np.arctan2": lambda: np.arctan2(theta, other),
        "angle_error": lambda: angle_error(theta, d),
        "exact_error": lambda: exact_error(theta, d),
    }
    # correctness of what is timed
    ref = one_liner()
    for name in ("angle_error", "exact_error"):
        diff = np.angle(np.exp(1j * (cases[name]() - ref)))
        assert np.max(np.abs(diff)) < 1e-12, name
    rows = {}
    for name, fn in cases.items():
        seconds = median_time(fn, repeats)
        rows[name] = {
            "seconds": seconds,
            "msamples_per_s": n / seconds / 1e6,
            "extra_memory_mib": peak_extra_bytes(fn) / 2**20,
        }
    base = rows["numpy one-liner"]["seconds"]
    limit = rows["bare np.arctan2"]["seconds"]
    for row in rows.values():
        row["speed_vs_one_liner"] = base / row["seconds"]
        row["speed_vs_arctan2"] = limit / row["seconds"]
    return {"samples": n, "rows": rows}


def paper_fft_spectrum(d: Distortion, n_harmonics: int, n_fft: int = 2**15) -> tuple:
    """The paper author's method: sample eps on 2^15 points per distortion, FFT, read bins."""
    theta = 2 * np.pi * np.arange(n_fft) / n_fft
    dc = np.empty(d.batch_shape[0])
    amp = np.empty((d.batch_shape[0], n_harmonics))
    for i in range(d.batch_shape[0]):
        spec = spectrum_of(angle_error(theta, d[i]), n_harmonics)
        dc[i], amp[i] = spec.dc, spec.amplitude
    return dc, amp


def bench_spectrum(d: Distortion, label: str, fft_subset: int, repeats: int) -> dict[str, Any]:
    n = d.batch_shape[0]
    n_harm = 16
    exact_s = median_time(lambda: error_spectrum(d, n_harm), repeats)
    sub = d[:fft_subset]
    fft_s = median_time(lambda: paper_fft_spectrum(sub, n_harm), 1)
    per_exact = exact_s / n
    per_fft = fft_s / fft_subset
    # accuracy on the subset against a converged jump-aware reference
    ref_dc, ref_h = converged_reference_spectrum(sub, n_harm)
    spec = error_spectrum(sub, n_harm)
    fft_dc, fft_amp = paper_fft_spectrum(sub, n_harm)
    exact_err = max(
        np.max(np.abs(spec.dc - ref_dc)), np.max(np.abs(spec.amplitude - np.abs(ref_h)))
    )
    fft_err = max(np.max(np.abs(fft_dc - ref_dc)), np.max(np.abs(fft_amp - np.abs(ref_h))))
    classes = np.bincount(winding_class(d), minlength=3).tolist()
    return {
        "batch": label,
        "distortions": n,
        "winding_classes_m0_m1_m2": classes,
        "exact_total_s": exact_s,
        "exact_us_per_distortion": per_exact * 1e6,
        "fft_us_per_distortion": per_fft * 1e6,
        "fft_subset": fft_subset,
        "speedup": per_fft / per_exact,
        "max_error_exact_deg": float(np.degrees(exact_err)),
        "max_error_fft_2^15_deg": float(np.degrees(fft_err)),
    }


def first_harmonic_batch(n: int, rng: np.random.Generator) -> Distortion:
    return Distortion(
        cos_offset=rng.normal(0, 0.05, n), sin_offset=rng.normal(0, 0.05, n),
        sin_amplitude=rng.uniform(0.8, 1.2, n), sin_phase=rng.normal(0, 0.1, n),
        cos_phase=rng.normal(0, 0.1, n), common_cos=rng.normal(0, 0.02, n),
        common_sin=rng.normal(0, 0.02, n),
    )


def every_class_batch(n: int, rng: np.random.Generator) -> Distortion:
    third = n // 3
    kind = np.arange(n) % 3  # interleave so that any prefix holds every class
    offset = np.where(kind == 1, rng.uniform(1.2, 3, n), rng.normal(0, 0.1, n))
    ratio = np.where(kind == 2, -rng.uniform(0.5, 1.5, n), rng.uniform(0.7, 1.3, n))
    del third
    return Distortion(
        cos_offset=offset, sin_offset=rng.normal(0, 0.1, n), sin_amplitude=ratio,
        sin_phase=rng.normal(0, 0.2, n), common_cos=rng.normal(0, 0.05, n),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--quick", action="store_true", help="smaller sizes (smoke test)")
    args = parser.parse_args()
    n_points = 10**6 if args.quick else 10**7
    n_batch = 10**4 if args.quick else 10**5
    repeats = 3 if args.quick else 7
    rng = np.random.default_rng(2026)
    results = {
        "pointwise": bench_pointwise(n_points, repeats),
        "spectrum": [
            bench_spectrum(first_harmonic_batch(n_batch, rng), "first-harmonic", 200, repeats),
            bench_spectrum(every_class_batch(n_batch, rng), "every winding class", 200, repeats),
        ],
    }
    if args.json:
        print(json.dumps(results, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    console = Console(width=150)
    table = Table(title=f"Pointwise error on {n_points:.0e} samples (median of {repeats})")
    for col in ("method", "s", "Msamples/s", "vs one-liner", "vs np.arctan2", "extra MiB"):
        table.add_column(col, justify="right")
    for name, row in results["pointwise"]["rows"].items():
        table.add_row(
            name, f"{row['seconds']:.3f}", f"{row['msamples_per_s']:.1f}",
            f"{row['speed_vs_one_liner']:.2f}x", f"{row['speed_vs_arctan2']:.2f}x",
            f"{row['extra_memory_mib']:.1f}",
        )
    console.print(table)
    table = Table(title="error_spectrum (16 harmonics) vs 2^15-point FFT per distortion")
    for col in ("batch", "N", "classes m=0/1/2", "exact us/dist", "FFT us/dist", "speed-up",
                "max err exact (deg)", "max err FFT (deg)"):
        table.add_column(col, justify="right")
    for row in results["spectrum"]:
        table.add_row(
            row["batch"], str(row["distortions"]),
            "/".join(map(str, row["winding_classes_m0_m1_m2"])),
            f"{row['exact_us_per_distortion']:.2f}", f"{row['fft_us_per_distortion']:.0f}",
            f"{row['speedup']:.0f}x", f"{row['max_error_exact_deg']:.1e}",
            f"{row['max_error_fft_2^15_deg']:.1e}",
        )
    console.print(table)


if __name__ == "__main__":
    main()
