"""Loosen each tolerance constant of the exact model 100x and report which test fails (issue 7).

Run from the repository root: ``python tests/mutation_check.py``.  Each mutation rewrites one
assignment in the source, runs the model tests (first failure stops), and restores the file.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "src" / "quaderr" / "model"
TESTS = ["tests/test_edges.py", "tests/test_theory.py", "tests/test_metrics.py",
         "tests/test_spectrum.py", "tests/test_error.py", "tests/test_accuracy.py"]
if len(sys.argv) > 1:  # only the mutations whose label contains this text
    ONLY = sys.argv[1]
else:
    ONLY = ""
# (file, regex of the assignment's right-hand side, replacement, description)
MUTATIONS = [
    ("theory.py", r"^NEGLIGIBLE = EPS \* EPS$", "NEGLIGIBLE = 100 * EPS * EPS",
     "NEGLIGIBLE x100"),
    ("theory.py", r"^NEGLIGIBLE = EPS \* EPS$", "NEGLIGIBLE = 0.0",
     "NEGLIGIBLE -> 0 (tightened)"),
    ("theory.py", r"bad = np.any\(residual > 4 \* \(n_roots",
     "bad = np.any(residual > 400 * (n_roots", "Aberth trigger residual x100"),
    ("theory.py", r"gap <= np.sqrt\(EPS\)", "gap <= 0.01 * np.sqrt(EPS)",
     "Aberth trigger gap /100"),
    ("metrics.py", r"^DILOG_TERMS = 60$", "DILOG_TERMS = 1", "DILOG_TERMS 60 -> 1"),
    ("theory.py", r"^ORIGIN_FACTOR = 2.0$", "ORIGIN_FACTOR = 200.0", "ORIGIN_FACTOR x100"),
    ("theory.py", r"^SPECTRUM_TOL = np.radians\(1e-9\)$", "SPECTRUM_TOL = np.radians(1e-7)",
     "SPECTRUM_TOL x100"),
    ("theory.py", r"steps: int = 2\) -> ComplexArray:\n    \"\"\"A few",
     "steps: int = 0) -> ComplexArray:\n    \"\"\"A few", "Newton polish steps 2 -> 0"),
    ("_trig.py", r"^HORNER_FACTOR = 4.0$", "HORNER_FACTOR = 400.0", "HORNER_FACTOR x100"),
    ("_trig.py", r"^BRACKET_ITERATIONS = 80$", "BRACKET_ITERATIONS = 1", "BRACKET_ITERATIONS /80"),
    ("_trig.py", r"poly_err = \(degree \+ 2\) \* EPS", "poly_err = 100 * (degree + 2) * EPS",
     "coefficient rounding of p x100"),
    ("_trig.py", r"ulp2 = 2.0 \* np.spacing", "ulp2 = 200.0 * np.spacing",
     "Newton stop 2 ulp x100"),
    ("metrics.py", r"^PEAK_TOL = np.radians\(1e-6\)$", "PEAK_TOL = np.radians(1e-4)",
     "PEAK_TOL x100"),
    ("metrics.py", r"^PARSEVAL_FACTOR = 64.0$", "PARSEVAL_FACTOR = 6400.0", "PARSEVAL_FACTOR x100"),
    ("spectrum.py", r"^PHASE_FLOOR = 1e-15$", "PHASE_FLOOR = 1e-13", "PHASE_FLOOR x100"),
]


def main() -> int:
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    rows = []
    for name, pattern, replacement, label in MUTATIONS:
        if ONLY not in label:
            continue
        path = MODEL / name
        original = path.read_text()
        mutated, count = re.subn(pattern, replacement, original, flags=re.M)
        if count != 1:
            rows.append((label, f"pattern not found ({count})"))
            continue
        path.write_text(mutated)
        try:
            run = subprocess.run(
                [sys.executable, "-m", "pytest", *TESTS, "-x", "-q", "-p", "no:cacheprovider"],
                cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800,
            )
        finally:
            path.write_text(original)
        failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", run.stdout, flags=re.M)
        rows.append((label, failed[0] if failed else "NOTHING FAILED"))
        print(f"{label:34s} {rows[-1][1]}", flush=True)
    return 0 if all("NOTHING" not in r[1] and "not found" not in r[1] for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
