"""Ellipse fit of 10^6 noisy samples: quaderr.fit_ellipse against lsq-ellipse and scikit-image.

For each seed a known ellipse (offsets, amplitude ratio, phase difference) is sampled at 10^6
random angles with Gaussian noise on both channels.  Each method fits the same arrays; we time
the call only (median over repeats) and compare the fitted parameters with the truth.  All
three results are mapped to the same five parameters through the shape matrix
``Q = M M^T`` of ``(Cos - A0, Sin - B0) = M (cos t, sin t)``::

    A1 = sqrt(Q11),  B1 = sqrt(Q22),  phase difference = asin(Q12 / (A1 B1))

so no method is judged on a parametrisation it does not use.  Errors are reported as rms over
the seeds, also in units of quaderr's own reported standard error.

Peers: lsq-ellipse (``LsqEllipse``, Halir-Flusser direct fit) and scikit-image
(``EllipseModel``).  They are in the ``test`` extra, so the README install command brings them.
Every method is timed the same way: the call only, the same repeats, the median (one
untimed warm-up call first).
Usage: python benchmarks/bench_ellipse.py [--samples N] [--seeds S] [--repeats R] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from quaderr import Distortion, __version__, fit_ellipse

NAMES = ("cos_offset", "sin_offset", "cos_amplitude", "sin_amplitude", "phase_difference")


def median_time(fn: Callable[[], Any], repeats: int) -> tuple[float, Any]:
    result = fn()  # warm-up, untimed
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)), result


def params_from_axes(cx: float, cy: float, a: float, b: float, phi: float) -> np.ndarray:
    """(A0, B0, A1, B1, delta) of an ellipse given by centre, semi-axes and orientation."""
    rot = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    q = rot @ np.diag([a * a, b * b]) @ rot.T
    a1, b1 = math.sqrt(q[0, 0]), math.sqrt(q[1, 1])
    return np.array([cx, cy, a1, b1, math.asin(q[0, 1] / (a1 * b1))])


def params_from_distortion(d: Distortion) -> np.ndarray:
    a1, b1 = float(d.cos_amplitude), float(d.sin_amplitude)
    delta = float(d.sin_phase) - float(d.cos_phase)
    return np.array([float(d.cos_offset), float(d.sin_offset), a1, b1, delta])


def lsq_ellipse(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    import ellipse  # lsq-ellipse

    centre, width, height, phi = ellipse.LsqEllipse().fit(np.column_stack([x, y])).as_parameters()
    return params_from_axes(float(centre[0]), float(centre[1]), float(width), float(height),
                            float(phi))


def skimage_ellipse(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    from skimage.measure import EllipseModel

    data = np.column_stack([x, y])
    if hasattr(EllipseModel, "from_estimate"):
        model = EllipseModel.from_estimate(data)
        (cx, cy), (a, b), phi = model.center, model.axis_lengths, model.theta
    else:  # scikit-image < 0.26
        model = EllipseModel()
        model.estimate(data)
        cx, cy, a, b, phi = model.params
    return params_from_axes(float(cx), float(cy), float(a), float(b), float(phi))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--noise", type=float, default=1e-3)
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args()

    methods: dict[str, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
        "quaderr.fit_ellipse": lambda x, y: params_from_distortion(fit_ellipse(y, x).distortion),
        "  (exact orthogonal feet)": lambda x, y: params_from_distortion(
            fit_ellipse(y, x, foot_steps=1).distortion
        ),
        "lsq-ellipse": lsq_ellipse,
        "scikit-image EllipseModel": skimage_ellipse,
    }
    times: dict[str, list[float]] = {m: [] for m in methods}
    errors: dict[str, list[np.ndarray]] = {m: [] for m in methods}
    stderrs: list[np.ndarray] = []
    for seed in range(args.seeds):
        rng = np.random.default_rng(seed)
        truth = Distortion(
            cos_offset=rng.uniform(-0.02, 0.02), sin_offset=rng.uniform(-0.02, 0.02),
            cos_amplitude=1.0, sin_amplitude=rng.uniform(1.02, 1.08),
            cos_phase=rng.uniform(-0.03, 0.0), sin_phase=rng.uniform(0.0, 0.03),
        )
        theta = rng.uniform(0, 2 * np.pi, args.samples)
        s, c = truth.signals(theta)
        s = s + args.noise * rng.standard_normal(args.samples)
        c = c + args.noise * rng.standard_normal(args.samples)
        true = params_from_distortion(truth)
        fit = fit_ellipse(s, c)
        stderrs.append(np.array([fit.stderr[n] for n in NAMES]))
        for name, method in methods.items():
            elapsed, est = median_time(lambda m=method, x=c, y=s: m(x, y), args.repeats)
            times[name].append(elapsed)
            errors[name].append(est - true)

    se = np.sqrt(np.mean(np.square(stderrs), axis=0))
    rows = {}
    for name in methods:
        rms = np.sqrt(np.mean(np.square(errors[name]), axis=0))
        rows[name.strip(" ()")] = {
            "seconds": float(np.median(times[name])),
            "rms_error": dict(zip(NAMES, map(float, rms), strict=True)),
            "rms_error_over_stderr": dict(zip(NAMES, map(float, rms / se), strict=True)),
        }
    base = rows["quaderr.fit_ellipse"]["seconds"]
    for row in rows.values():
        row["time_vs_quaderr"] = row["seconds"] / base
    results = {
        "benchmark": "bench_ellipse.py",
        "quaderr_version": __version__,
        "date": time.strftime("%Y-%m-%d", time.gmtime()),
        "machine": {"platform": platform.platform(), "cpus": os.cpu_count(),
                    "numpy": np.__version__,
                    "blas_threads": os.environ.get("OPENBLAS_NUM_THREADS")},
        "samples": args.samples, "seeds": args.seeds, "repeats": args.repeats,
        "noise": args.noise,
        "quaderr_stderr": dict(zip(NAMES, map(float, se), strict=True)),
        "rows": rows,
    }
    results["readme_rows"] = [readme_row(results)]
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(f"Ellipse fit of {args.samples:.0e} samples, noise {args.noise:g} per channel, "
          f"{args.seeds} seeds x {args.repeats} repeats (median times)")
    print(f"{'method':28s} {'time (s)':>10s} {'vs quaderr':>11s}   "
          + "  ".join(f"{n:>16s}" for n in NAMES))
    for name in methods:
        row = rows[name.strip(" ()")]
        print(f"{name:28s} {row['seconds']:10.4f} {row['time_vs_quaderr']:10.2f}x   "
              + "  ".join(f"{row['rms_error'][n]:9.2e} ({row['rms_error_over_stderr'][n]:4.2f})"
                          for n in NAMES))
    print("parameter columns: rms error over seeds (in units of quaderr's reported standard "
          "error); the phase difference in rad")


def count_text(n: int) -> str:
    """``10^6`` for a power of ten, else the number."""
    exponent = round(math.log10(n)) if n > 0 else 0
    return f"10^{exponent}" if 10**exponent == n else str(n)


def readme_row(results: dict[str, Any]) -> dict[str, str]:
    """The README table row (``benchmarks/readme_table.py``), from the measured figures."""
    rows = results["rows"]

    def worst(name: str) -> float:
        return max(rows[name]["rms_error_over_stderr"].values())

    q = rows["quaderr.fit_ellipse"]
    peers = [n for n in rows if n not in ("quaderr.fit_ellipse", "exact orthogonal feet")]
    return {
        "what": f"`fit_ellipse`, {count_text(results['samples'])} noisy samples",
        "quaderr": f"{q['seconds'] * 1e3:.0f} ms, parameter rms error <= "
                   f"{worst('quaderr.fit_ellipse'):.2f} x its standard error",
        "baseline": ", ".join(
            f"{n} {rows[n]['seconds'] * 1e3:.0f} ms ({rows[n]['time_vs_quaderr']:.2f}x quaderr's "
            f"time), <= {worst(n):.2f} x" for n in peers
        ),
    }


if __name__ == "__main__":
    main()
