"""Loosen each tolerance constant and threshold of the exact model and report which test fails.

Issue 7: for every tolerance constant and threshold of ``quaderr.model`` (theory.py and its
root solver _polyroots.py, metrics.py, spectrum.py, _trig.py, _isolation.py, _stationary.py,
error.py), loosening it by 100x must make at least one test fail.

Run from the repository root::

    python tests/mutation_check.py [--markdown docs/mutation_table.md] [FILTER ...]

The committed table is kept as rows in ``docs/mutation_rows.json`` (the results of the last run
of each row) so that it can be regenerated in parts: ::

    python tests/mutation_check.py "PEAK_TOL" "DILOG" --update docs/mutation_rows.json

reruns only the rows whose text contains "PEAK_TOL" or "DILOG", replaces them in the JSON,
records which rows were rerun when (and on which commit) and rewrites docs/mutation_table.md
from the JSON.
``--update JSON --combine part*.json`` takes the rows of ``--rows`` files instead of running;
``--render JSON`` only rewrites the table from the JSON (after a row's label was edited there).
Rewriting docs/mutation_table.md also rewrites the README's sentence on it (between
``<!-- mutation-summary:begin -->`` and ``<!-- mutation-summary:end -->``, :func:`readme_summary`).

Each mutation rewrites one expression in the source, runs the model tests (``-x``: the first
failure stops), and restores the file byte for byte.  The default suite runs first; only if it
stays green is the suite run again with ``CI=true`` (the whole near-degenerate oracle
population).  "Loosened" means in the direction in which the code checks less or accepts more:
a larger acceptance threshold, a smaller safety margin, fewer iterations.  The exit status is 1
if any mutation leaves both suites green (or its pattern is not found).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = ROOT / "src" / "quaderr" / "model"
# Targeted, fast tests first; the slow population cross-check last.
TESTS = [
    "tests/test_escalate_peaks.py", "tests/test_tang7_tangency.py", "tests/test_tang7_extended.py",
    "tests/test_origin_tangency.py", "tests/test_trig_isolation.py",
    "tests/test_iso7_coeff_error.py", "tests/test_iso7_lone_disk.py",
    "tests/test_iso7_high_orders.py",
    "tests/test_stationary_edges.py", "tests/test_stat7c_stationary.py", "tests/test_cusp_edges.py",
    "tests/test_clus7_edges.py", "tests/test_float64_cluster_bounds.py",
    "tests/test_origin7_near_origin_rounding.py", "tests/test_origin_tangency.py",
    "tests/test_high_order_isolation.py",
    "tests/test_mutation_edges.py", "tests/test_edges.py", "tests/test_fast_paths.py",
    "tests/test_theory.py", "tests/test_metrics.py", "tests/test_spectrum.py",
    "tests/test_error.py", "tests/test_accuracy.py",
]

# (file, regex, replacement, constant, mutation tried)
MUTATIONS: list[tuple[str, str, str, str, str]] = [
    # ------------------------------------------------------ theory.py (root solver: _polyroots.py)
    ("_polyroots.py", r"^NEGLIGIBLE = EPS / 8$", "NEGLIGIBLE = 100 * EPS / 8",
     "_polyroots.NEGLIGIBLE (dropped end coefficients)", "EPS/8 -> x100"),
    ("_polyroots.py", r"^NEGLIGIBLE = EPS / 8$", "NEGLIGIBLE = 0.0",
     "_polyroots.NEGLIGIBLE (dropped end coefficients)", "-> 0 (tightened: nothing dropped)"),
    ("theory.py", r"^ORIGIN_FACTOR = 2.0$", "ORIGIN_FACTOR = 200.0",
     "theory.ORIGIN_FACTOR (through-origin band)", "2 -> 200 (x100)"),
    ("theory.py", r"<= ORIGIN_FACTOR \* sigma_w\[:, 0\]$", "<= 100 * ORIGIN_FACTOR * sigma_w[:, 0]",
     "theory curve on the real axis (sum |c_p| <= ORIGIN_FACTOR sigma_w)", "x100"),
    ("theory.py", r"> ORIGIN_FACTOR \* \(sigma_dw \+ drift\)\)",
     "> 0.01 * ORIGIN_FACTOR * (sigma_dw + drift))",
     "theory undecidable passage direction (|Im w'| bound)", "/100"),
    ("theory.py", r"^SPECTRUM_TOL = np.radians\(1e-9\)$", "SPECTRUM_TOL = np.radians(1e-7)",
     "theory.SPECTRUM_TOL (jump-uncertainty warning)", "1e-9 deg -> 1e-7 deg (x100)"),
    ("_polyroots.py", r"steps: int = 2\) -> ComplexArray:\n    \"\"\"A few",
     "steps: int = 0) -> ComplexArray:\n    \"\"\"A few",
     "_polyroots._polish steps (Newton polish of eigenvalues)", "2 -> 0"),
    ("_polyroots.py", r"bad = np.any\(residual > 4 \* \(n_roots",
     "bad = np.any(residual > 400 * (n_roots",
     "_polyroots.polynomial_roots Aberth trigger: residual", "4 (n+1) EPS -> x100"),
    ("_polyroots.py", r"^CLUSTER_FACTOR = 1e6$", "CLUSTER_FACTOR = 1e4",
     "_polyroots.CLUSTER_FACTOR (close roots kept as eigenvalues)", "1e6 -> 1e4 (/100)"),
    ("theory.py", r"uncertainty = 2.0 \* \(np.sum", "uncertainty = 0.02 * (np.sum",
     "theory.crossing_points uncertainty factor 2", "2 -> 0.02 (/100)"),
    ("theory.py", r"matters = has & \(low_re <= ORIGIN_FACTOR \* sigma_w",
     "matters = has & (low_re <= 0.01 * ORIGIN_FACTOR * sigma_w",
     "theory.crossing_points undecided window matters (Re w <= 2 sigma_w)", "/100"),
    ("_polyroots.py", r"noise = 4 \* \(n_roots \+ 1\) \* EPS \* np.abs\(ratio\) / rel",
     "noise = 0.04 * (n_roots + 1) * EPS * np.abs(ratio) / rel",
     "_polyroots._clustered Newton-step noise 4 (n+1) EPS", "/100"),
    # ------------------------------------------------------------------ _trig.py
    ("_trig.py", r"^HORNER_FACTOR = 4.0$", "HORNER_FACTOR = 400.0",
     "_trig.HORNER_FACTOR (rounding bound sigma)", "4 -> 400 (x100)"),
    ("_trig.py", r"^HORNER_FACTOR = 4.0$", "HORNER_FACTOR = 0.04",
     "_trig.HORNER_FACTOR (rounding bound sigma)", "4 -> 0.04 (/100)"),
    ("_trig.py", r"return np.flatnonzero\(~\(low > 4.0 \* sigma\)\)",
     "return np.flatnonzero(~(low > 0.04 * sigma))",
     "_trig.may_reach_left_half_plane margin 4 sigma", "/100"),
    ("_trig.py", r"def aberth\(coeffs: ComplexArray, iterations: int = 200\)",
     "def aberth(coeffs: ComplexArray, iterations: int = 2)",
     "_trig.aberth iterations", "200 -> 2"),
    ("_trig.py", r"np.abs\(step\) <= 4 \* EPS \* np.abs\(r\)\) \| \(rel <= 4 \*",
     "np.abs(step) <= 400 * EPS * np.abs(r)) | (rel <= 400 *",
     "_trig.aberth stop (step and residual 4 EPS)", "x100"),
    # ------------------------------------------------------------------ _isolation.py
    ("_isolation.py", r"^BRACKET_ITERATIONS = 80$", "BRACKET_ITERATIONS = 1",
     "_isolation.BRACKET_ITERATIONS", "80 -> 1"),
    ("_isolation.py", r"poly_err = \(degree \+ 2\) \* EPS", "poly_err = 0.01 * (degree + 2) * EPS",
     "_isolation coefficient rounding of p (inclusion disks)", "/100"),
    ("_isolation.py", r"poly_err = \(degree \+ 2\) \* EPS", "poly_err = 100 * (degree + 2) * EPS",
     "_isolation coefficient rounding of p (inclusion disks)", "x100 (wider disks)"),
    ("_isolation.py", r"real_touch = np.abs\(t.imag\) <= radius",
     "real_touch = np.abs(t.imag) <= 0.01 * radius",
     "_isolation inclusion radius (disk meets the real axis)", "/100"),
    ("_isolation.py", r"a - 8 \* EPS \* \(1", "a - 0.08 * EPS * (1",
     "_isolation interval widening 8 EPS (lower end)", "/100"),
    ("_isolation.py", r"b \+ 8 \* EPS \* \(1", "b + 0.08 * EPS * (1",
     "_isolation interval widening 8 EPS (upper end)", "/100"),
    ("_isolation.py", r"n_s = 16 \* int", "n_s = 1 * int",
     "_isolation dense sampling 16 m + 1 (3+ merged disks)", "16 -> 1"),
    ("_isolation.py", r"undecided = np.abs\(ge\) <= sig$", "undecided = np.abs(ge) <= 0.01 * sig",
     "_isolation undecided tangency |g(e)| <= sigma", "/100"),
    ("_isolation.py", r"ulp2 = 2.0 \* np.spacing", "ulp2 = 200.0 * np.spacing",
     "_isolation._bracket_solve stop (2 ulp)", "x100"),
    ("_isolation.py", r"sigma = sigma \+ np.sum\(sub_err, axis=-1\)",
     "sigma = sigma + 0.01 * np.sum(sub_err, axis=-1)",
     "_isolation coefficient error in sigma (coeff_error)", "/100"),
    ("_isolation.py", r"poly_err = poly_err \+ sub_err\[:, index, None\]",
     "poly_err = poly_err + 0.01 * sub_err[:, index, None]",
     "_isolation coefficient error in the disks (coeff_error)", "/100"),
    ("_isolation.py", r"wide_pair\[pairs\] = ~\(curv > third",
     "wide_pair[pairs] = ~(curv > 0.01 * third",
     "_isolation pair certificate (g' monotone: G3 (hi - lo) / 2 + sigma_2)", "/100"),
    # ------------------------------------------------------------------ _stationary.py
    ("_stationary.py", r"return np.asarray\(\(width \+ 8\) \* EPS",
     "return np.asarray(0.01 * (width + 8) * EPS",
     "_stationary coefficient rounding of Im(conj w w') ((n + 8) EPS)", "/100"),
    ("_stationary.py", r"return np.asarray\(\(width \+ 8\) \* EPS",
     "return np.asarray(0.0 * (width + 8) * EPS",
     "_stationary coefficient rounding of Im(conj w w') ((n + 8) EPS)", "-> 0 (dropped)"),
    ("_stationary.py", r"split = reach > tol / 4$", "split = reach > tol * 25",
     "_stationary window steps halved while reach > PEAK_TOL / 4", "x100"),
    ("_stationary.py", r"^WINDOW_MAX = 4096$", "WINDOW_MAX = 40",
     "_stationary.WINDOW_MAX (steps per window)", "4096 -> 40 (/100)"),
    ("_isolation.py", r"slack = gap \* gap / 8.0 \* \(1.0",
     "slack = 0.01 * gap * gap / 8.0 * (1.0",
     "_isolation dense-sampling Taylor slack h^2 / 8 (zero-free, monotone)", "/100"),
    ("_isolation.py", r"width_u = 2.0 \* np.sqrt\(2.0 \* sig / ",
     "width_u = 0.02 * np.sqrt(2.0 * sig / ",
     "_isolation undecided tangency width 2 sqrt(2 sigma / |g''|)", "/100"),
    # ------------------------------------------------------------------ metrics.py
    ("metrics.py", r"^PEAK_TOL = np.radians\(1e-6\)$", "PEAK_TOL = np.radians(1e-4)",
     "metrics.PEAK_TOL (sub-ulp window warning)", "1e-6 deg -> 1e-4 deg (x100)"),
    ("metrics.py", r"^DILOG_TERMS = 60$", "DILOG_TERMS = 1",
     "metrics.DILOG_TERMS", "60 -> 1"),
    ("metrics.py", r"^DILOG_PAIR = 0.5$", "DILOG_PAIR = 0.5 * 100 ** (1 / 61)",
     "metrics.DILOG_PAIR (pairs given a closed-form tail)",
     "0.5 -> 0.539 (remainder bound x100)"),
    ("metrics.py", r"^CLOSED_FORM_ULPS = float\(", "CLOSED_FORM_ULPS = 0.01 * float(",
     "metrics.CLOSED_FORM_ULPS (rounding bound of the Li2 pairs)", "/100"),
    ("metrics.py", r"^DIRECT_TERMS = 2\*\*16$", "DIRECT_TERMS = 2**16 // 100",
     "metrics.DIRECT_TERMS (direct Parseval sum of cancelling rows)", "/100"),
    ("metrics.py", r"target = max\(\(SPECTRUM_TOL / 4\) \*\* 2, SPECTRUM_TOL / 4 \* rms_floor\)",
     "target = max((SPECTRUM_TOL * 25) ** 2, SPECTRUM_TOL * 25 * rms_floor)",
     "metrics direct-sum truncation target (SPECTRUM_TOL / 4)", "x100"),
    ("metrics.py", r"narrow = np.where\(widest < spacing,",
     "narrow = np.where(widest < 0.01 * spacing,",
     "metrics window < spacing(2 pi) (peak warning)", "/100"),
    ("metrics.py", r"rounding\[series\] = \(\(3 \* \(DILOG_TERMS",
     "rounding[series] = 0.01 * ((3 * (DILOG_TERMS",
     "metrics remainder-series rounding bound (3 (N + count) + count + 4) EPS", "/100"),
    ("metrics.py", r"e_n = \(width \+ 3 \* n \+ 2\) \* EPS",
     "e_n = 0.01 * (width + 3 * n + 2) * EPS",
     "metrics rounding bound of the 60 direct terms (m + 3 n + 2) EPS", "/100"),
    ("metrics.py", r"e_n = EPS \* \(np.abs\(powers\) \* \(c.size \+ 4",
     "e_n = 0.01 * EPS * (np.abs(powers) * (c.size + 4",
     "metrics rounding bound of the direct sum (m + 4 + 2 n |log b|) EPS", "/100"),
    ("_stationary.py", r"w_low > 0, h \* \(f_at \+ f1_at \* h \+ f2 \* h \* h / 2\) / w_low\*\*2",
     "w_low > 0, 0.01 * h * (f_at + f1_at * h + f2 * h * h / 2) / w_low**2",
     "_stationary._undecided_stationary reach h |f| / |w|^2", "/100"),
    # ------------------------------------------------------------------ spectrum.py
    ("spectrum.py", r"^PHASE_FLOOR = 1e-15$", "PHASE_FLOOR = 1e-13",
     "spectrum.PHASE_FLOOR", "1e-15 -> 1e-13 (x100)"),
    # ------------------------------------------------------------------ error.py
    ("error.py", r"^_MAX_DEGREE = 6$", "_MAX_DEGREE = 600",
     "error._MAX_DEGREE (one-polynomial kernel)", "6 -> 600 (x100)"),
    # ------------------------------------------------------------------ _near_origin.py
    # ------------------------------------------------------------------ the escalation
    ("_escalate_spectrum.py", r"^ESCALATE_FRACTION = 0.25$", "ESCALATE_FRACTION = 25.0",
     "_escalate_spectrum.ESCALATE_FRACTION (40-digit escalation trigger)", "0.25 -> 25 (x100)"),
    ("_escalate_spectrum.py", r"max\(result.bound, result.rms_bound\) > tol / 2",
     "max(result.bound, result.rms_bound) > tol * 50",
     "_escalate_spectrum acceptance (40-digit bound <= tol / 2)", "x100"),
    ("_extended_spectrum.py", r"^COEFF_ULPS = 16$", "COEFF_ULPS = 0.16",
     "_extended_spectrum.COEFF_ULPS (coefficient rounding at 40 digits)", "/100"),
    ("_near_origin.py", r"unc = np.where\(valid, np.minimum\(np.pi, 2.0 \* sigma / size\)",
     "unc = np.where(valid, np.minimum(np.pi, 0.02 * sigma / size)",
     "_near_origin eps uncertainty 2 sigma_w / |w| (peak warning)", "/100"),
    ("_near_origin.py", r"unc = np.where\(valid, np.minimum\(np.pi, 2.0 \* sigma / size\)",
     "unc = np.where(valid, np.minimum(np.pi, 0.002 * sigma / size)",
     "_near_origin eps uncertainty 2 sigma_w / |w| (peak warning)", "/1000"),
    # ------------------------------------------------------------------ _escalate_peaks.py
    ("_escalate_peaks.py", r"^MAX_DPS = 160$", "MAX_DPS = 40",
     "_escalate_peaks.MAX_DPS (highest precision tried)", "160 -> 40 (one attempt)"),
    ("_escalate_peaks.py", r"^VALUE_SHARE = 0.01$", "VALUE_SHARE = 1.0",
     "_escalate_peaks.VALUE_SHARE (eps used where known to tol/100)", "x100"),
    ("_escalate_peaks.py", r"    return 2 \* order \+ 6$", "    return 0.01 * (2 * order + 6)",
     "_escalate_peaks sigma factor 2K + 6 (rounding at dps digits)", "/100"),
    # ------------------------------------------------------------------ _clusters.py
    ("_polyroots.py", r"abs\(half\) <= 2 \* abs\(a - e\)\):$", "abs(half) <= 200 * abs(a - e)):",
     "_polyroots._rebuild_pairs locality (2x the pair's gap)", "x100"),
    ("_clusters.py", r"\(np.abs\(modulus - 1.0\) <= radius\)",
     "(np.abs(modulus - 1.0) <= 0.01 * radius)",
     "_clusters roots counted within their radius of the circle", "/100"),
    ("_clusters.py", r"eta = HORNER_FACTOR \* coeffs.shape\[-1\] \* EPS",
     "eta = 0.01 * HORNER_FACTOR * coeffs.shape[-1] * EPS",
     "_clusters root radius (rounding of Q)", "/100"),
    ("_clusters.py", r"^WINDOW_RADII = 4.0$", "WINDOW_RADII = 0.04",
     "_clusters cusp window (4 radii each side)", "/100"),
    ("_clusters.py", r"bound\[b\] \+= width \* spread / np.pi$",
     "bound[b] += width * spread / (100 * np.pi)",
     "_clusters cluster window bound W S / pi (DC, H_n)", "/100"),
    ("_clusters.py", r"square\[b\] \+= width \* spread\*\*2 / TWO_PI$",
     "square[b] += width * spread**2 / (100 * TWO_PI)",
     "_clusters cluster window bound W S^2 / 2 pi (mean square)", "/100"),
    ("_clusters.py", r"            ratio <= 1.0,\n", "            ratio <= 100.0,\n",
     "_clusters near-pair switch eta <= h^2", "x100"),
    ("_clusters.py", r"            ratio <= 1.0,\n", "            ratio <= 0.01,\n",
     "_clusters near-pair switch eta <= h^2", "/100"),
    ("_clusters.py", r"link = gap <= 2 \* np.maximum", "link = gap <= 200 * np.maximum",
     "_clusters cusp pair test (gap <= 2 radii)", "x100"),
]

#: Why a row can stay green: the analysis behind each mutation that no test can catch, printed
#: under the table for the rows that stayed green (keyed by the constant's label).
NOTES: dict[str, str] = {
    "theory undecidable passage direction (|Im w'| bound)": (
        "Since the passages are settled by the error beside them (theory._settle_passages, "
        "docs/theory.md 6.4), the direction rule decides a single passage only where no window "
        "of up to half the gap to the next one has Arg w decided at both ends; otherwise the "
        "bound only decides which passages join a cluster window (docs/theory.md 6.8), where "
        "grouping more can only widen the stated bound. On exactly real curves "
        "(test_cusp_edges: one dip 0.5 .. 1e6 sigma deep, two dips) the computed Im w' is "
        "rounding noise far below 1 % of the bound, whose drift term (the root angle's error "
        "times |w''|) dominates, so /100 still groups them; where Im w' is above that noise its "
        "sign is the true direction and the rule is right either way. No case found where /100 "
        "moves a result beyond its stated bound."),
    "_clusters cluster window bound W S / pi (DC, H_n)": (
        "A proven bound (docs/theory.md 6.8) that reaches a user only where 40 digits cannot "
        "settle the member (model/_escalate_spectrum.py): in every cluster case built the "
        "members' own radii already exceed ESCALATE_FRACTION of the promise, so the row is "
        "recomputed whatever the window bound. Built there "
        "(tests/test_clus7_edges.py::test_two_exact_passes_in_one_cluster_window_are_covered: "
        "z = (1 + i)(cos theta - c), c = 1 - 2^-k, two exact passes 1.7e-7 and 6e-8 apart, "
        "truth in closed form at 40 digits): H_n is 3.4e-7 and 1.2e-7 rad off, the window "
        "bound 4.0e-6 and 3.5e-6 (12x and 30x), and the crossings' bound at the passes "
        "(6.1e-7) with the roots' radii (2.1e-7) covers the error alone, so /100 leaves it "
        "covered. On the 90 scanned contacts of before the true error was 9x to 3e4x below "
        "the bound. No case found where the window bound is the binding term within 100x."),
    "_clusters cluster window bound W S^2 / 2 pi (mean square)": (
        "Stated only where it exceeds the spectrum's bound, which covers the rms as well. On "
        "the exact double passes of tests/test_clus7_edges.py (one cluster window, 40 digits "
        "cannot settle them) the rms is 2.2e-7 and 7.7e-8 rad off, the window's rms bound "
        "1.4e-5 and 1.2e-5, and the spectrum's bound without the window (8.2e-7) covers the "
        "rms alone; exactly real curves come out exact and a +-pi sign flip leaves eps^2 "
        "unchanged. It covers a curve whose dip through the origin is undecidable (rms pi "
        "sqrt(W / 2 pi) against 0), for which no float64 case was constructed."),
    "_clusters cusp pair test (gap <= 2 radii)": (
        "Linking more (x100) only widens windows: each window's total is evaluated (D(b) - "
        "D(a)), so the corrections stay within the (larger) stated bound. The other direction "
        "(/100, linking less) was tried by hand and also stays green on "
        "tests/test_cusp_edges.py and tests/test_clus7_edges.py (90 passed): every near pair "
        "is now recomputed at 40 digits, so the link matters only for members 40 digits "
        "cannot settle (curves exactly through the origin). There x100 links two exact passes "
        "4.8e-7 apart (k = 45 in tests/test_clus7_edges.py, a known wrong value, xfail): "
        "still 9.5e-7 rad off but 9.2e-6 stated instead of 4.7e-8, i.e. more honest, not "
        "wrong."),
    "_polyroots._rebuild_pairs locality (2x the pair's gap)": (
        "Red since tests/test_clus7_edges.py::test_rebuilt_pair_is_never_worse_than_aberths: "
        "a close pair with a six-fold root 2.3 .. 2.6 half-gaps away turns the Newton step on "
        "p' away, and only this guard discards the rebuilt pair (x100: 0.13 and 0.21 from the "
        "exact roots, Aberth's 3.7e-8 and 6.6e-9). On the 76 re-solved rows of "
        "test_resolve_keeps_a_close_pair_exact the rebuilt roots moved at most 0.63x the "
        "pair's gap."),
    "_near_origin eps uncertainty 2 sigma_w / |w| (peak warning)": (
        "Red since tests/test_origin7_near_origin_rounding.py: a segment cusp turned to a "
        "generic angle, the worst of 3000 seeded candidates, whose float64 rounding of w at the "
        "dip is 0.0245 sigma_w (most curves: ~1e-3). 0.0215 sigma_w / PEAK_TOL from the origin, "
        "float64 alone misses its minimum by 1.14 PEAK_TOL; /100 (hidden 0.93 PEAK_TOL) keeps "
        "it from the extended path. The margin is 14 %, so on a platform whose libm rounds "
        "differently this row may stay green; the /1000 row is red on the cancelling pair of "
        "tests/test_escalate_peaks.py."),
    "_clusters roots counted within their radius of the circle": (
        "Red on clus7 (tests/test_clus7_edges.py::"
        "test_root_within_its_radius_of_the_circle_is_counted), green again on the merged code: "
        "the radial near-double root ~1e-7 from the circle that the test builds is left to "
        "float64 by /100 only through its root bound, and its crossing's jump bound (8e-8 .. "
        "1.1e-7 rad) now sends it to 40 digits on its own since tangency members are escalated "
        "as well (model/_escalate_spectrum.py: jump bound + root bound over a quarter of the "
        "promise). The two terms of the trigger guard the same member; the member comes out "
        "exact either way (1.3e-9 rad off in float64 alone). A case whose only alarm is this "
        "root term (no crossing next to it) was not built."),
    "theory.crossing_points undecided window matters (Re w <= 2 sigma_w)": (
        "The tangency through the origin that kept this row green is fixed "
        "(theory._settle_passages; tests/test_origin_tangency.py, 25 cases against the oracle), "
        "and the test is now rigorous: a tangency counts where its zeros may reach Re w <= "
        "ORIGIN_FACTOR sigma_w, with the reach |Re w'(e)| h + W2 h^2 / 2 over its width h. The "
        "band left is the rounding margin of the evaluated Re w, and next to the origin the "
        "reach (about |w'| sqrt(sigma / |Im w''|), 1e-7 against sigma_w ~ 1e-14) decides alone, "
        "so /100 drops only tangencies whose reach ends between 0.02 and 2 sigma_w right of the "
        "imaginary axis: a coincidence of relative measure sigma_w / reach (~1e-7), or a cusp "
        "(w' ~ 0 too), which the clusters bound (6.8). In every tangency built (offsets "
        "1e-14 .. 1e-9 from the origin, 1 .. 1000 ulp "
        "above or below) float64 decides the pair as the oracle does, so no result moves beyond "
        "its stated bound."),
    "_isolation undecided tangency |g(e)| <= sigma": (
        "Green in the default suite since tangency members are escalated (tang7; the CI=true "
        "suite not run, for time). /100 narrows the band in which a near-double zero of Im w "
        "(or of the stationary polynomial) counts as undecided. The test that caught it in run "
        "13 (test_cusp_edges::test_cusp_next_to_the_origin_is_exact_or_warned[pair...]) no "
        "longer exists under that name; the cusp and tangency cases now reach the 40-digit "
        "path through their root bound or the remaining jump bound and come out exact, and "
        "the float64 jump bound still covered the float64 error on the tangencies and dense "
        "groups of tests/test_tang7_tangency.py with the mutation. Not analysed further: "
        "whether some tangency with a bound under the trigger only because of /100 has a "
        "float64 error over the promise is open (none constructed)."),
}

#: Rows taken out of :data:`MUTATIONS` because the constant they loosened is gone from the code,
#: and why (printed under the table).
REMOVED: dict[str, str] = {
    "_extended.PARSEVAL_ULPS (Li2 sum rounding at 40 digits) | /100": (
        "The constant is gone (tang7). The 40-digit path's Parseval sum was bounded by a "
        "worst case of 32 ulps of (sum |c_a|)^2 pi^2/6, 8 orders below the promise (the row "
        "was green for that reason). It is now evaluated at 40 and at 80 digits "
        "(_extended_spectrum._mean_square), the 80-digit value used and the difference of the "
        "two taken as its bound, under the assumption that the 80-digit evaluation errs by at "
        "most half as much as the 40-digit one (docs/theory.md 6.9), which tests/"
        "test_tang7_extended.py checks against 160 digits and polylog's closed forms."),
    "metrics.SERIES_CUTOFF (end of the remainder series) | EPS/16 -> x100": (
        "The constant is gone (metrics._series_count). The remainder series of the Parseval "
        "pairs stopped where top^count <= EPS/16, a free choice that could not change a result "
        "beyond its stated bound, since the truncated rest is part of that bound (the row was "
        "green for that reason). The count is now the one that minimises the stated bound "
        "itself, (3 (N + c) + c + 4) EPS + top^c ((N+1)/(N+1+c))^2, over c = 0 .. "
        "ceil(log EPS / log top) (beyond that a term removes at most EPS of rest and adds "
        "4 EPS of rounding): 276 terms at top = 0.9 instead of 369, the rest at most 2.7 % of "
        "the bound. The bound it leaves is still checked against mpmath by tests/test_edges.py"
        "::test_parseval_series_rounding_bound_holds_on_cancelling_pairs, and the row that "
        "cuts that bound 100x stays."),
}


def _run(env: dict[str, str]) -> str | None:
    """The first failing test of the model suite under ``env``, or None."""
    run = subprocess.run(
        [sys.executable, "-m", "pytest", *TESTS, "-x", "-q", "-p", "no:cacheprovider"],
        cwd=ROOT, env=env, capture_output=True, text=True, timeout=3600,
    )
    failed = re.findall(r"^(?:FAILED|ERROR) (\S+)", run.stdout, flags=re.M)
    if failed:
        return failed[0]
    if run.returncode not in (0, 5):
        return f"pytest exit {run.returncode}"
    return None


Row = tuple[str, str, str, str]
DEFAULT_TABLE = ROOT / "docs" / "mutation_table.md"
README = ROOT / "README.md"
SUMMARY_BEGIN = "<!-- mutation-summary:begin -->"
SUMMARY_END = "<!-- mutation-summary:end -->"


def readme_summary(path: Path) -> str:
    """The README's sentence on the mutation table, computed from the table JSON ``path``.

    Counts the rows of :data:`MUTATIONS` by their last result there (red, green, not run or
    pattern not found) and names the green ones; tests/test_mutation_summary.py checks that the
    README holds exactly this.
    """
    data = json.loads(path.read_text())
    by_key = {(r["constant"], r["tried"]): r["failed"] for r in data["rows"]}
    results = [by_key.get((m[3], m[4]), "NOT RUN") for m in MUTATIONS]
    green = [f"{m[3]} ({m[4]})" for m, r in zip(MUTATIONS, results, strict=True)
             if r == "NOTHING FAILED"]
    broken = sum(r.startswith(("NOT RUN", "PATTERN")) for r in results)
    red = len(results) - len(green) - broken
    text = (f"Of the {len(results)} mutations of `docs/mutation_table.md` (generated by "
            f"`tests/mutation_check.py`), each loosening one tolerance or threshold of the model "
            f"100x (or tightening it, where so marked), {red} make a test fail")
    if green:
        verb = "leaves" if len(green) == 1 else "leave"
        text += (f"; {len(green)} {verb} every test green, each with its analysis there: "
                 + "; ".join(green))
    if broken:
        text += f"; {broken} were not run or no longer match the source"
    return text + "."


def write_readme_summary(path: Path, readme: Path = README) -> None:
    """Rewrite the block between the summary markers of ``readme`` from the table JSON."""
    text = readme.read_text()
    if text.count(SUMMARY_BEGIN) != 1 or text.count(SUMMARY_END) != 1:
        raise SystemExit(f"{readme}: needs one {SUMMARY_BEGIN} and one {SUMMARY_END}")
    head, rest = text.split(SUMMARY_BEGIN)
    _, tail = rest.split(SUMMARY_END)
    readme.write_text(f"{head}{SUMMARY_BEGIN}\n{readme_summary(path)}\n{SUMMARY_END}{tail}")


def _commit() -> str:
    """Short hash of HEAD, with ``+changes`` if src/ or tests/ differ from it."""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT,
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src", "tests"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return head + ("+changes" if dirty else "")


def _now() -> str:
    return datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")


def _mode(args: argparse.Namespace) -> str:
    if args.ci_only:
        return "CI=true only"
    return "default only" if args.default_only else "default, then CI=true"


def _load_parts(files: list[Path]) -> tuple[dict[tuple[str, str], Row], list[dict[str, object]]]:
    """Rows of ``--rows`` files (a later file's row replaces an earlier one) and their runs."""
    merged: dict[tuple[str, str], Row] = {}
    runs: list[dict[str, object]] = []
    for f in files:
        data = json.loads(f.read_text())
        rows = [(str(r[0]), str(r[1]), str(r[2]), str(r[3])) for r in data["rows"]]
        merged |= {(r[0], r[1]): r for r in rows}
        runs.append({"when": data.get("when", "unknown"), "commit": data.get("commit", "unknown"),
                     "mode": data.get("mode", "unknown"), "minutes": float(data["minutes"]),
                     "rows": [r[0] + " | " + r[1] for r in rows], "source": str(f)})
    return merged, runs


def _update(path: Path, new: dict[tuple[str, str], Row], run: dict[str, object],
            markdown: Path) -> int:
    """Replace rows of the table JSON ``path``, record ``run``, rewrite ``markdown`` from it."""
    data = json.loads(path.read_text()) if path.exists() else {"rows": [], "runs": []}
    runs: list[dict[str, object]] = list(data["runs"])
    runs.append(run)
    index = len(runs) - 1
    table = {(r["constant"], r["tried"]): r for r in data["rows"]}
    for key, row in new.items():
        table[key] = {"constant": row[0], "tried": row[1], "failed": row[2], "suite": row[3],
                      "run": index}
    order = {(m[3], m[4]): i for i, m in enumerate(MUTATIONS)}
    dropped = [f"{k[0]} | {k[1]}" for k in table if k not in order]
    if dropped:
        run["dropped (no longer in MUTATIONS)"] = dropped
    rows = [table[k] for k in sorted((k for k in table if k in order), key=order.__getitem__)]
    path.write_text(json.dumps({"rows": rows, "runs": runs}, indent=1) + "\n")
    return _render(path, markdown)


def _render(path: Path, markdown: Path) -> int:
    """Rewrite ``markdown`` from the table JSON ``path`` (no mutation is run)."""
    data = json.loads(path.read_text())
    rows, runs = data["rows"], data["runs"]
    order = {(m[3], m[4]): i for i, m in enumerate(MUTATIONS)}
    by_key = {(r["constant"], r["tried"]): r for r in rows}
    missing = [k for k in order if k not in by_key]
    lines: list[tuple[str, str, str, str, str]] = []
    for key in order:
        if key in by_key:
            r = by_key[key]
            lines.append((r["constant"], r["tried"], r["failed"], r["suite"], str(r["run"] + 1)))
        else:
            lines.append((*key, "NOT RUN", "-", "-"))
    history = ["## Runs", "",
               "The `run` column of the table refers to these runs (oldest first).", ""]
    for i, r in enumerate(runs):
        names = r.get("rows", [])
        if isinstance(names, list) and len(names) <= 6:
            what = "rows " + "; ".join(f"`{_cell(n)}`" for n in names)
        else:
            what = f"{len(names)} rows" if isinstance(names, list) else str(names)
        note = f" ({r['note']})" if "note" in r else ""
        minutes = r["minutes"]
        took = "time not recorded" if minutes is None else f"{float(str(minutes)):.1f} min"
        gone = r.get("dropped (no longer in MUTATIONS)")
        if isinstance(gone, list) and gone:
            note += "; dropped, no longer mutations: " + "; ".join(f"`{_cell(g)}`" for g in gone)
        history.append(f"{i + 1}. {r['when']}, commit `{r['commit']}`, {r['mode']}: {what}, "
                       f"{took}{note}")
    if missing:
        history += ["", f"{len(missing)} mutation(s) never run: see `NOT RUN` rows."]
    if markdown.resolve() == DEFAULT_TABLE.resolve():
        write_readme_summary(path)  # the README quotes the committed table, not a scratch one
    return _report(lines, None, markdown, history=history, source=path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("only", nargs="*", default=[],
                        help="run the mutations whose text contains any of these")
    parser.add_argument("--markdown", type=Path, help="write the table to this file")
    parser.add_argument("--default-only", action="store_true", help="skip the CI=true stage")
    parser.add_argument("--ci-only", action="store_true",
                        help="one stage, CI=true (it runs every default test too)")
    parser.add_argument("--start", type=int, default=0, help="first mutation index to run")
    parser.add_argument("--shard", default="1/1", help="K/N: run every N-th mutation from K")
    parser.add_argument("--rows", type=Path, help="write the rows as JSON (for --combine)")
    parser.add_argument("--combine", type=Path, nargs="*", help="table from --rows files only")
    parser.add_argument(
        "--update", type=Path, metavar="JSON",
        help="replace the rows run (or those of --combine files) in this table JSON "
             "(docs/mutation_rows.json) and rewrite --markdown (default docs/mutation_table.md) "
             "from it")
    parser.add_argument(
        "--render", type=Path, metavar="JSON",
        help="only rewrite --markdown (default docs/mutation_table.md) from this table JSON")
    args = parser.parse_args(argv)
    if args.render:
        return _render(args.render, args.markdown or DEFAULT_TABLE)
    if args.combine and args.update:
        parts, runs = _load_parts(args.combine)
        run = {"when": ", ".join(sorted({str(r["when"]) for r in runs})),
               "commit": ", ".join(sorted({str(r["commit"]) for r in runs})),
               "mode": ", ".join(sorted({str(r["mode"]) for r in runs})),
               "minutes": sum(float(str(r["minutes"])) for r in runs),
               "rows": sorted(f"{k[0]} | {k[1]}" for k in parts),
               "note": "from " + ", ".join(str(f) for f in args.combine)}
        return _update(args.update, parts, run, args.markdown or DEFAULT_TABLE)
    if args.combine:
        # a later file's row replaces an earlier one of the same mutation (a rerun)
        merged, runs = _load_parts(args.combine)
        minutes = sum(float(str(r["minutes"])) for r in runs)
        order = {(m[3], m[4]): i for i, m in enumerate(MUTATIONS)}
        for key in order:
            merged.setdefault(key, (*key, "NOT RUN in these parts", "-"))
        # rows of mutations no longer listed (their constant was removed from the code) are dropped
        rows = sorted((r for r in merged.values() if (r[0], r[1]) in order),
                      key=lambda r: order[(r[0], r[1])])
        return _report(rows, minutes, args.markdown)
    shard, shards = (int(v) for v in args.shard.split("/"))
    base = {k: v for k, v in os.environ.items() if k not in ("CI", "QUADERR_FULL_EDGES")}
    base |= {"PYTHONPATH": str(ROOT / "src"), "PYTHONDONTWRITEBYTECODE": "1"}
    rows: list[Row] = []
    when, commit = _now(), _commit()
    start = time.monotonic()
    for index, (name, pattern, replacement, constant, tried) in enumerate(MUTATIONS):
        if index < args.start or index % shards != shard - 1:
            continue
        if args.only and not any(f in f"{name} {constant} {tried}" for f in args.only):
            continue
        path = MODEL / name
        original = path.read_bytes()
        text = original.decode()
        mutated, count = re.subn(pattern, replacement, text, flags=re.M)
        if count != 1:
            rows.append((constant, tried, f"PATTERN FOUND {count} TIMES", "-"))
            print(rows[-1], flush=True)
            continue
        path.write_text(mutated)
        try:
            if args.ci_only:
                failed, suite = _run(base | {"CI": "true"}), "CI=true"
            else:
                failed, suite = _run(base), "default"
            if failed is None and not args.default_only and not args.ci_only:
                failed, suite = _run(base | {"CI": "true"}), "CI=true"
        finally:
            path.write_bytes(original)
        if path.read_bytes() != original:
            raise SystemExit(f"{path} was not restored")
        green = "CI=true" if args.ci_only else ("default (CI not run)" if args.default_only
                                                else "both")
        rows.append((constant, tried, failed or "NOTHING FAILED", suite if failed else green))
        print(" | ".join(rows[-1]), flush=True)
    minutes = (time.monotonic() - start) / 60
    if args.rows:
        args.rows.write_text(json.dumps({"rows": rows, "minutes": minutes, "when": when,
                                         "commit": commit, "mode": _mode(args)}, indent=1))
    if args.update:
        if not rows:
            raise SystemExit(f"no mutation matches {args.only}: nothing to update")
        run = {"when": when, "commit": commit, "mode": _mode(args), "minutes": minutes,
               "rows": [f"{r[0]} | {r[1]}" for r in rows]}
        if args.only:
            run["note"] = "filter " + " ".join(repr(f) for f in args.only)
        status = _update(args.update, {(r[0], r[1]): r for r in rows}, run,
                         args.markdown or DEFAULT_TABLE)
        return status if all(r[2] != "NOTHING FAILED" for r in rows) else 1
    return _report(rows, minutes, args.markdown)


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _report(rows: list[tuple[str, ...]], minutes: float | None, markdown: Path | None, *,
            history: list[str] | None = None, source: Path | None = None) -> int:
    ok = all(r[2] not in ("NOTHING FAILED",) and not r[2].startswith(("PATTERN", "NOT RUN"))
             for r in rows)
    if markdown:
        if source is not None:
            resolved = source.resolve()
            name = resolved.relative_to(ROOT) if resolved.is_relative_to(ROOT) else source
            how = [
                f"Generated from `{name}` (the last result of each row) by",
                f"`python tests/mutation_check.py FILTER --update {name}`, which reruns the rows",
                "whose text contains FILTER (one or more) and replaces them there",
                "(`--update ... --combine part*.json` takes the rows of `--rows` files instead).",
                "The `run` column says which run of the list under the table produced each",
                "row.  Do not edit by hand.  Each row loosens one tolerance",
            ]
        else:
            how = [
                "Generated by `python tests/mutation_check.py --markdown docs/mutation_table.md`",
                "(or in parts: `--shard K/N`, `--start I`, `--ci-only`, each with `--rows part."
                "json`,",
                "then `--combine part*.json --markdown docs/mutation_table.md`; a later part's "
                "row",
                "replaces an earlier one).  Do not edit by hand.  Each row loosens one tolerance",
            ]
        extra = " run |" if source is not None else ""
        lines = [
            "# Mutation table of the exact model (issue 7)",
            "",
            *how,
            "constant or threshold of `src/quaderr/model` (or tightens it, where so marked),",
            "runs the model tests with `-x` and restores the source: first the default suite",
            "and, only if that stays green, again with `CI=true` (the whole near-degenerate",
            "oracle population); with `--ci-only` the `CI=true` suite alone, which runs every",
            "default test too.  The suite column says which run failed (`both`: neither).",
            "\"Loosened\" is the direction in which the code checks less or accepts more.",
            "",
            f"| constant | mutation tried | first failing test | suite |{extra}",
            "|---|---|---|---|" + ("---|" if extra else ""),
            *(f"| {_cell(r[0])} | {_cell(r[1])} | `{r[2]}` | {r[3]} |"
              + (f" {r[4]} |" if extra else "") for r in rows),
            "",
            f"{len(rows)} mutations, {'all red' if ok else 'NOT all red'}"
            + (f"; {minutes:.0f} min of runs on this machine." if minutes is not None else "."),
            "",
        ]
        if history:
            lines += [*history, ""]
        green = [r for r in rows if r[2] == "NOTHING FAILED"]
        if green:
            lines += ["## Rows that stay green, and why", ""]
            for r in green:
                lines += [f"* **{r[0]}** ({r[1]}): {NOTES.get(r[0], 'not analysed yet.')}", ""]
        if REMOVED:
            lines += ["## Rows removed, and why", ""]
            lines += [line for key, why in REMOVED.items() for line in (f"* **{key}**: {why}", "")]
        markdown.write_text("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
