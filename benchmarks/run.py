"""Benchmarks of the exact error model, each figure measured side by side in one run.

1. ``angle_error`` / ``exact_error`` on 10^7 samples against the numpy one-liner a competent
   user writes (signals with ``cos(theta)`` computed once, ``np.arctan2``, wrap) and bare
   ``np.arctan2`` on arrays of the same size.  Beside each time: the largest deviation from a
   long-double (80-bit, 64-bit mantissa) evaluation of the same error on 10^5 of the samples,
   and the peak extra memory of the call (tracemalloc, beyond its output).
2. ``error_spectrum`` on a batch of 10^5 distortions (16 harmonics; first-harmonic ones, then
   one of every winding class) against the paper's method done well: the sampled error of the
   whole batch as one ``(batch, N)`` array and one batched ``rfft``.  N is the smallest power
   of two at which the FFT is as accurate as the exact method on that population, or, if none
   is, the largest power of two whose ``(batch, N)`` working set fits the memory budget
   (``--fft-memory-mib``).  Accuracy is measured for both sides against a converged jump-aware
   FFT reference (``tests/reference.py``) on the first 1000 distortions of the batch.

Every contender is timed the same way: the call only (inputs prepared before), the same
number of repeats, the median; the pointwise cases in interleaved rounds, each ratio the median
of the per-round ratios.  Ratios compare figures of this run only.  The pointwise benchmark
runs twice: on a first-harmonic distortion and on one with input harmonics 2 and 3 in both
channels; ``angle_error`` / ``exact_error`` run on the compiled kernels of the ``fast`` extra
(numba, when installed; target >= 0.5x bare arctan2) and on the numpy path.
Usage: python benchmarks/run.py [--json] [--quick] [--fft-memory-mib MIB]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import tracemalloc
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from quaderr import Distortion, __version__, angle_error, error_spectrum, exact_error
from quaderr.model._kernels import available, use_kernels
from quaderr.model.theory import winding_class
from reference import converged_reference_spectrum

#: Accuracy subset: distortions compared with the converged reference.
ACCURACY_SUBSET = 1000
#: Below this (radians) the converged reference cannot tell errors apart: its own refinement
#: stops when two successive grids agree to 1e-14 rad.
REFERENCE_RESOLUTION = 1e-14


def median_time(fn: Callable[[], Any], repeats: int) -> float:
    """Median wall time of ``fn()`` over ``repeats`` calls (one untimed warm-up call first)."""
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def peak_extra_bytes(fn: Callable[[], Any]) -> tuple[int, Any]:
    """Peak memory traced during ``fn()`` beyond its output, and the output."""
    tracemalloc.start()
    out = fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    size = sum(a.nbytes for a in out) if isinstance(out, tuple) else out.nbytes
    return int(peak - size), out


# ============================================================================ pointwise
#: Input harmonics of the second pointwise case: order -> (amplitude, phase) in Sin and Cos.
SIN_HARMONICS = {2: (0.01, 0.3), 3: (0.005, -0.2)}
COS_HARMONICS = {2: (0.004, 1.1), 3: (0.006, 0.1)}


def bench_pointwise(n: int, repeats: int, harmonics: bool = False) -> dict[str, Any]:
    """angle_error / exact_error (compiled and numpy path) vs the one-liner and bare arctan2.

    The cases are timed in interleaved rounds (each once per round, after one warm-up call);
    times are medians over the rounds and each ratio is the median of its per-round ratios.
    """
    rng = np.random.default_rng(1)
    theta = rng.uniform(-np.pi, np.pi, n)
    other = rng.uniform(-1, 1, n)
    a0, b0, b1, phi_s, dc = 0.01, -0.02, 1.02, 0.01, 0.01
    sin_h = SIN_HARMONICS if harmonics else {}
    cos_h = COS_HARMONICS if harmonics else {}
    d = Distortion(cos_offset=a0, sin_offset=b0, sin_amplitude=b1, sin_phase=phi_s,
                   common_cos=dc, sin_harmonics=sin_h, cos_harmonics=cos_h)

    def one_liner() -> np.ndarray:
        ct = np.cos(theta)
        s = b0 + b1 * np.sin(theta + phi_s) + dc * ct
        c = a0 + (1.0 + dc) * ct
        for k, (amp, ph) in sin_h.items():
            s += amp * np.sin(k * theta + ph)
        for k, (amp, ph) in cos_h.items():
            c += amp * np.cos(k * theta + ph)
        return (np.arctan2(s, c) - theta + np.pi) % (2 * np.pi) - np.pi

    fast: Literal["numba", "numpy"] = "numba" if available() else "numpy"
    cases: dict[str, Callable[[], np.ndarray]] = {
        "numpy one-liner": one_liner,
        "bare np.arctan2": lambda: np.arctan2(theta, other),
        "angle_error": use_kernels(fast)(lambda: angle_error(theta, d)),
        "exact_error": use_kernels(fast)(lambda: exact_error(theta, d)),
        "angle_error (numpy path)": use_kernels("numpy")(lambda: angle_error(theta, d)),
        "exact_error (numpy path)": use_kernels("numpy")(lambda: exact_error(theta, d)),
    }
    # accuracy of what is timed: against the same error in long double on 10^5 samples
    m = min(n, 10**5)
    t = theta[:m].astype(np.longdouble)
    pi = np.longdouble(np.pi)
    s_ld = np.longdouble(b0) + np.longdouble(b1) * np.sin(t + np.longdouble(phi_s)) + dc * np.cos(t)
    c_ld = np.longdouble(a0) + (1 + np.longdouble(dc)) * np.cos(t)
    for k, (amp, ph) in sin_h.items():
        s_ld += np.longdouble(amp) * np.sin(k * t + np.longdouble(ph))
    for k, (amp, ph) in cos_h.items():
        c_ld += np.longdouble(amp) * np.cos(k * t + np.longdouble(ph))
    reference = (np.arctan2(s_ld, c_ld) - t + pi) % (2 * pi) - pi
    for fn in cases.values():
        fn()  # warm up (and load the compiled kernels)
    times: dict[str, list[float]] = {name: [] for name in cases}
    for _ in range(repeats):
        for name, fn in cases.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    base = np.array(times["numpy one-liner"])
    limit = np.array(times["bare np.arctan2"])
    rows: dict[str, dict[str, Any]] = {}
    for name, fn in cases.items():
        seconds = float(np.median(times[name]))
        extra, out = peak_extra_bytes(fn)
        if name == "bare np.arctan2":
            accuracy = None  # not the error: the throughput limit of atan2 itself
        else:
            diff = out[:m].astype(np.longdouble) - reference
            diff -= 2 * pi * np.round(diff / (2 * pi))
            accuracy = float(np.degrees(float(np.max(np.abs(diff)))))
        rows[name] = {
            "seconds": seconds,
            "msamples_per_s": n / seconds / 1e6,
            "extra_memory_mib": extra / 2**20,
            "max_error_deg": accuracy,
            "speed_vs_one_liner": float(np.median(base / np.array(times[name]))),
            "speed_vs_arctan2": float(np.median(limit / np.array(times[name]))),
        }
    for name in ("angle_error", "exact_error"):
        rows[name]["target_vs_arctan2"] = 0.5
        rows[name]["meets_target"] = bool(rows[name]["speed_vs_arctan2"] >= 0.5)
    return {"samples": n, "repeats": repeats, "accuracy_samples": m, "kernels": fast,
            "harmonics": {"sin": {str(k): v for k, v in sin_h.items()},
                          "cos": {str(k): v for k, v in cos_h.items()}},
            "load_average": list(os.getloadavg()), "rows": rows}


# ============================================================================ spectrum
def fft_spectrum(d: Distortion, n_harmonics: int, n_fft: int) -> tuple[np.ndarray, np.ndarray]:
    """The paper's method, batched: the sampled error of every distortion, one rfft.

    ``eps_k = arg(z(theta_k) e^{-i theta_k})`` (the wrapped error without a separate wrap) on
    ``theta_k = 2 pi k / N``; ``X = rfft(eps) / N``; ``dc = Re X_0``, ``|H_n| = 2 |X_n|``.
    """
    theta = 2 * np.pi * np.arange(n_fft) / n_fft
    ct, st = np.cos(theta), np.sin(theta)
    s, c = d.signals(theta)
    eps = np.arctan2(s * ct - c * st, c * ct + s * st)
    del s, c
    x = np.fft.rfft(eps, axis=-1) / n_fft
    return x[:, 0].real, 2 * np.abs(x[:, 1 : n_harmonics + 1])


def spectrum_error(dc: np.ndarray, amp: np.ndarray, ref_dc: np.ndarray, ref_h: np.ndarray) -> float:
    """Largest deviation (rad) of DC and harmonic amplitudes from the reference."""
    return float(max(np.max(np.abs(dc - ref_dc)), np.max(np.abs(amp - np.abs(ref_h)))))


def fft_bytes_per_point(d: Distortion, n_harmonics: int) -> float:
    """Peak traced bytes of :func:`fft_spectrum` per (distortion x sample), measured."""
    rows, n_fft = min(64, d.batch_shape[0]), 1024
    extra, _ = peak_extra_bytes(lambda: fft_spectrum(d[:rows], n_harmonics, n_fft))
    return extra / (rows * n_fft)


def choose_fft_size(
    d: Distortion, n_harmonics: int, target: float, ref: tuple[np.ndarray, np.ndarray],
    budget_bytes: float,
) -> dict[str, Any]:
    """Smallest power of two reaching ``target`` on the subset, else the largest that fits."""
    batch = d.batch_shape[0]
    per_point = fft_bytes_per_point(d, n_harmonics)
    largest = 2 * n_harmonics + 2
    while batch * (2 * largest) * per_point <= budget_bytes:
        largest *= 2
    sub = d[:ACCURACY_SUBSET]
    tried = {}
    n_fft = 1 << int(np.ceil(np.log2(2 * n_harmonics + 2)))
    while True:
        error = spectrum_error(*fft_spectrum(sub, n_harmonics, n_fft), *ref)
        tried[n_fft] = error
        if error <= target:
            reason = "smallest power of two reaching the exact method's accuracy"
            break
        if n_fft >= largest:
            reason = (
                f"largest power of two whose (batch, N) working set fits {budget_bytes / 2**20:.0f}"
                " MiB; the exact method's accuracy is not reached"
            )
            break
        n_fft *= 2
    return {
        "n_fft": n_fft,
        "reason": reason,
        "bytes_per_point": per_point,
        "working_set_mib": batch * n_fft * per_point / 2**20,
        "error_by_n_fft_deg": {str(k): float(np.degrees(v)) for k, v in tried.items()},
    }


def bench_spectrum(d: Distortion, label: str, repeats: int, budget_bytes: float) -> dict[str, Any]:
    n = d.batch_shape[0]
    n_harm = 16
    sub = d[:ACCURACY_SUBSET]
    ref_dc, ref_h = converged_reference_spectrum(sub, n_harm)
    spec = error_spectrum(sub, n_harm)
    exact_err = spectrum_error(np.asarray(spec.dc), np.asarray(spec.amplitude), ref_dc, ref_h)
    target = max(exact_err, REFERENCE_RESOLUTION)
    choice = choose_fft_size(d, n_harm, target, (ref_dc, ref_h), budget_bytes)
    n_fft = choice["n_fft"]
    fft_err = choice["error_by_n_fft_deg"][str(n_fft)]
    exact_s = median_time(lambda: error_spectrum(d, n_harm), repeats)
    fft_s = median_time(lambda: fft_spectrum(d, n_harm, n_fft), repeats)
    classes = np.bincount(winding_class(d), minlength=3).tolist()
    return {
        "batch": label,
        "distortions": n,
        "harmonics": n_harm,
        "repeats": repeats,
        "winding_classes_m0_m1_m2": classes,
        "accuracy_subset": sub.batch_shape[0],
        "exact_s": exact_s,
        "exact_us_per_distortion": exact_s / n * 1e6,
        "max_error_exact_deg": float(np.degrees(exact_err)),
        "fft_s": fft_s,
        "fft_us_per_distortion": fft_s / n * 1e6,
        "max_error_fft_deg": fft_err,
        "fft": choice,
        "speedup": fft_s / exact_s,
    }


def first_harmonic_batch(n: int, rng: np.random.Generator) -> Distortion:
    return Distortion(
        cos_offset=rng.normal(0, 0.05, n), sin_offset=rng.normal(0, 0.05, n),
        sin_amplitude=rng.uniform(0.8, 1.2, n), sin_phase=rng.normal(0, 0.1, n),
        cos_phase=rng.normal(0, 0.1, n), common_cos=rng.normal(0, 0.02, n),
        common_sin=rng.normal(0, 0.02, n),
    )


def every_class_batch(n: int, rng: np.random.Generator) -> Distortion:
    kind = np.arange(n) % 3  # interleave so that any prefix holds every class
    offset = np.where(kind == 1, rng.uniform(1.2, 3, n), rng.normal(0, 0.1, n))
    ratio = np.where(kind == 2, -rng.uniform(0.5, 1.5, n), rng.uniform(0.7, 1.3, n))
    return Distortion(
        cos_offset=offset, sin_offset=rng.normal(0, 0.1, n), sin_amplitude=ratio,
        sin_phase=rng.normal(0, 0.2, n), common_cos=rng.normal(0, 0.05, n),
    )


# ============================================================================ output
def count_text(n: int) -> str:
    """``10^7`` for a power of ten, else the number."""
    exponent = round(np.log10(n)) if n > 0 else 0
    return f"10^{exponent}" if 10**exponent == n else str(n)


def readme_rows(results: dict[str, Any]) -> list[dict[str, str]]:
    """Rows of the README benchmark table (``benchmarks/readme_table.py``), from the figures."""
    out = []
    for key, label in (("pointwise", ""), ("pointwise_harmonics", ", input harmonics 2, 3")):
        point = results[key]
        rows = point["rows"]
        n = point["samples"]
        one = rows["numpy one-liner"]
        bare = rows["bare np.arctan2"]
        kernel = "compiled" if point["kernels"] == "numba" else "numpy (numba missing)"
        for name in ("angle_error", "exact_error"):
            r = rows[name]
            slow = rows[f"{name} (numpy path)"]
            out.append({
                "what": f"`{name}`, {count_text(n)} samples{label}",
                "quaderr": f"{r['msamples_per_s']:.0f} M samples/s = "
                           f"{r['speed_vs_arctan2']:.2f}x bare `np.arctan2` ({kernel}; numpy "
                           f"path {slow['speed_vs_arctan2']:.2f}x), "
                           f"{r['speed_vs_one_liner']:.1f}x the one-liner, max error "
                           f"{r['max_error_deg']:.1e} deg (numpy path "
                           f"{slow['max_error_deg']:.1e}), extra memory "
                           f"{r['extra_memory_mib']:.1f} MiB",
                "baseline": f"numpy one-liner (cos once): {one['msamples_per_s']:.0f} M/s, max "
                            f"error {one['max_error_deg']:.1e} deg, "
                            f"{one['extra_memory_mib']:.0f} MiB; bare `np.arctan2` "
                            f"{bare['msamples_per_s']:.0f} M/s",
            })
    for row in results["spectrum"]:
        fft = row["fft"]
        out.append({
            "what": f"`error_spectrum`, {count_text(row['distortions'])} {row['batch']} "
                    f"distortions, {row['harmonics']} harmonics",
            "quaderr": f"{row['exact_us_per_distortion']:.2f} us each, max error "
                       f"{row['max_error_exact_deg']:.1e} deg ({row['speedup']:.1f}x the FFT's "
                       "speed)",
            "baseline": f"batched FFT, N = {fft['n_fft']} ({fft['reason'].split(';')[0]}): "
                        f"{row['fft_us_per_distortion']:.2f} us each, max error "
                        f"{row['max_error_fft_deg']:.1e} deg",
        })
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print JSON instead of tables")
    parser.add_argument("--quick", action="store_true", help="smaller sizes (smoke test)")
    parser.add_argument("--fft-memory-mib", type=float, default=2048.0,
                        help="memory budget of the batched FFT's (batch, N) working set")
    args = parser.parse_args()
    n_points = 10**6 if args.quick else 10**7
    n_batch = 10**4 if args.quick else 10**5
    repeats = 3 if args.quick else 7
    budget = args.fft_memory_mib * 2**20
    rng = np.random.default_rng(2026)
    results: dict[str, Any] = {
        "benchmark": "run.py",
        "quaderr_version": __version__,
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")},
        "pointwise": bench_pointwise(n_points, repeats),
        "pointwise_harmonics": bench_pointwise(n_points, repeats, harmonics=True),
        "spectrum": [
            bench_spectrum(first_harmonic_batch(n_batch, rng), "first-harmonic", repeats, budget),
            bench_spectrum(every_class_batch(n_batch, rng), "every-winding-class", repeats,
                           budget),
        ],
    }
    results["readme_rows"] = readme_rows(results)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    from rich.console import Console
    from rich.table import Table

    console = Console(width=160)
    for key, label in (("pointwise", "first-harmonic distortion"),
                       ("pointwise_harmonics", "with input harmonics 2 and 3")):
        point = results["pointwise"] if key == "pointwise" else results[key]
        table = Table(title=f"Pointwise error on {n_points:.0e} samples, {label} (median of "
                            f"{repeats} interleaved rounds; kernels: {point['kernels']}; load "
                            f"{point['load_average'][0]:.1f})")
        for col in ("method", "s", "Msamples/s", "vs one-liner", "vs np.arctan2", "target",
                    "max error (deg)", "extra MiB"):
            table.add_column(col, justify="right")
        for name, row in point["rows"].items():
            err = row["max_error_deg"]
            target = ("" if "target_vs_arctan2" not in row else
                      f">= {row['target_vs_arctan2']} {'ok' if row['meets_target'] else 'MISS'}")
            table.add_row(
                name, f"{row['seconds']:.3f}", f"{row['msamples_per_s']:.1f}",
                f"{row['speed_vs_one_liner']:.2f}x", f"{row['speed_vs_arctan2']:.2f}x", target,
                "-" if err is None else f"{err:.1e}", f"{row['extra_memory_mib']:.1f}",
            )
        console.print(table)
    table = Table(title=f"error_spectrum (16 harmonics) vs the batched FFT (median of {repeats})")
    for col in ("batch", "N", "classes m=0/1/2", "exact us/dist", "max err exact (deg)",
                "FFT N", "FFT us/dist", "max err FFT (deg)", "exact vs FFT"):
        table.add_column(col, justify="right")
    for row in results["spectrum"]:
        table.add_row(
            row["batch"], str(row["distortions"]),
            "/".join(map(str, row["winding_classes_m0_m1_m2"])),
            f"{row['exact_us_per_distortion']:.2f}", f"{row['max_error_exact_deg']:.1e}",
            str(row["fft"]["n_fft"]), f"{row['fft_us_per_distortion']:.2f}",
            f"{row['max_error_fft_deg']:.1e}", f"{row['speedup']:.1f}x",
        )
    console.print(table)
    for row in results["spectrum"]:
        errors = ", ".join(f"{k}: {v:.1e}" for k, v in row["fft"]["error_by_n_fft_deg"].items())
        console.print(f"{row['batch']}: FFT N = {row['fft']['n_fft']} ({row['fft']['reason']}); "
                      f"max error (deg) by N: {errors}")


if __name__ == "__main__":
    main()
