"""Fleets for the fleet tests: simulated good units plus one file of every kind of damage."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

from quaderr import Distortion
from quaderr.fleet import simulate_recordings

#: Damaged files and the words their failed row's reason must contain.
FAULTS: dict[str, str] = {
    "f-empty.csv": "empty",
    "f-truncated.csv": "line break",
    "f-binary.csv": "binary",
    "f-nan.csv": "not finite",
    "f-partial.csv": "covers only",
    "w-duplicate.csv": "duplicate",
    "f-header-only.csv": "samples",
}


def good_distortions(n: int, seed: int = 7) -> Distortion:
    """``n`` mildly distorted units (offsets, amplitude mismatch, quadrature error, a 3rd
    harmonic), seeded."""
    rng = np.random.default_rng(seed)
    return Distortion(
        cos_offset=rng.normal(0, 0.01, n),
        sin_offset=rng.normal(0, 0.01, n),
        sin_amplitude=1 + rng.normal(0, 0.02, n),
        sin_phase=np.radians(rng.normal(0, 0.5, n)),
        cos_harmonics={3: (np.abs(rng.normal(0, 0.004, n)), rng.uniform(-np.pi, np.pi, n))},
    )


def make_faults(folder: Path, good: Path) -> dict[Path, str]:
    """Write the damaged files next to a good recording ``good``; return {path: reason}."""
    text = good.read_text()
    lines = text.splitlines()
    paths = {}
    (folder / "f-empty.csv").write_bytes(b"")
    # cut in the middle of a number of the last line: no line break at the end
    cut = text.rstrip("\n")
    (folder / "f-truncated.csv").write_text(cut[: len(cut) - 7])
    rng = np.random.default_rng(3)
    (folder / "f-binary.csv").write_bytes(bytes(rng.integers(0, 256, 4000, dtype=np.uint8)))
    header, rows = lines[0], lines[1:]
    nan_rows = [",".join(["nan" if i else f for i, f in enumerate(r.split(","))]) for r in rows]
    (folder / "f-nan.csv").write_text("\n".join([header, *nan_rows]) + "\n")
    (folder / "f-partial.csv").write_text("\n".join([header, *rows[: len(rows) // 5]]) + "\n")
    shutil.copyfile(good, folder / "w-duplicate.csv")
    (folder / "f-header-only.csv").write_text(header + "\n")
    for name, reason in FAULTS.items():
        paths[folder / name] = reason
    return paths


def make_fleet(folder: Path, n_good: int, *, seed: int = 7, samples: int = 400,
               faults: bool = True) -> tuple[list[Path], dict[Path, str]]:
    """``n_good`` simulated units (``unit-*.csv``) and, optionally, the damaged files."""
    good = simulate_recordings(good_distortions(n_good, seed), folder, samples=samples,
                               noise=2e-4, rng=seed)
    bad = make_faults(folder, good[0]) if faults else {}
    return good, bad
