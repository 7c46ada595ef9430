"""The lot's summary: counts, yield with its 95 % interval, failures per limit, quantiles."""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
from scipy import stats

from quaderr.fleet.limits import Limits
from quaderr.fleet.table import numeric_columns

__all__ = ["QUANTILES", "bias_summary", "clopper_pearson", "summarize", "summary_json"]

#: Quantiles of every figure in the summary.
QUANTILES: tuple[float, ...] = (0.01, 0.05, 0.5, 0.95, 0.99)


def clopper_pearson(passed: int, total: int, level: float = 0.95) -> tuple[float, float]:
    """Exact (Clopper-Pearson) confidence interval of a binomial proportion.

    Notes
    -----
    ``lo = B^{-1}(a/2; k, n-k+1)`` and ``hi = B^{-1}(1-a/2; k+1, n-k)`` with ``a = 1 - level``
    and ``B^{-1}`` the beta quantile; ``lo = 0`` for ``k = 0`` and ``hi = 1`` for ``k = n``.
    """
    if total <= 0:
        return (math.nan, math.nan)
    alpha = 1.0 - level
    lo = 0.0 if passed == 0 else float(stats.beta.ppf(alpha / 2, passed, total - passed + 1))
    hi = 1.0 if passed == total else float(stats.beta.ppf(1 - alpha / 2, passed + 1,
                                                          total - passed))
    return lo, hi


def _finite(values: Sequence[Any]) -> np.ndarray:
    array = np.array([np.nan if v is None else float(v) for v in values], dtype=np.float64)
    return array[np.isfinite(array)]


def summarize(table: pa.Table, limits: Limits | None = None) -> dict[str, Any]:
    """Summary of a per-unit table (JSON-safe).

    Returns
    -------
    dict
        ``counts`` (units, ok, failed, pass, fail), ``yield`` (passing / ok units, with
        ``yield_ci95``: Clopper-Pearson), ``yield_all_units`` (failed units counted as
        rejects, with its interval), ``limits`` (each limit and how many ok units fail it,
        ``most_failing``), ``quantiles`` ({figure: {"0.5": ..}} over the ok units, with
        ``min``, ``max``, ``mean`` and ``n``) and ``failures`` (reason -> count).
    """
    limits = limits or Limits()
    rows = table.to_pylist()
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [r for r in rows if r.get("status") != "ok"]
    passing = sum(1 for r in ok if r.get("verdict") == "pass")
    out: dict[str, Any] = {
        "error_after": "out of sample: interleaved K-fold (quaderr.sensor.cross_validate), "
                       "as quaderr analyze reports it",
        "yield_definition": "units passing every limit / units measured (status ok)",
        "counts": {"units": len(rows), "ok": len(ok), "failed": len(failed),
                   "pass": passing if len(limits) else None,
                   "fail": len(ok) - passing if len(limits) else None},
    }
    if len(limits) and ok:
        out["yield"] = passing / len(ok)
        out["yield_ci95"] = list(clopper_pearson(passing, len(ok)))
        out["yield_all_units"] = passing / len(rows)
        out["yield_all_units_ci95"] = list(clopper_pearson(passing, len(rows)))
    else:
        out["yield"] = None
        out["yield_ci95"] = None
        out["yield_all_units"] = None
        out["yield_all_units_ci95"] = None
    counts = {limit.figure: sum(1 for r in ok if r.get(f"limit_{limit.figure}") is False)
              for limit in limits.items}
    out["limits"] = [{"figure": limit.figure, "min": limit.minimum, "max": limit.maximum,
                      "failing": counts[limit.figure],
                      "failing_fraction": counts[limit.figure] / len(ok) if ok else None}
                     for limit in limits.items]
    worst = max(counts.items(), key=lambda item: item[1], default=None)
    out["most_failing"] = worst[0] if worst is not None and worst[1] > 0 else None
    quantiles: dict[str, Any] = {}
    for name in numeric_columns(table):
        values = _finite([r.get(name) for r in ok])
        if values.size == 0:
            continue
        q = np.quantile(values, QUANTILES)
        quantiles[name] = {"n": int(values.size), "min": float(values.min()),
                           "max": float(values.max()), "mean": float(values.mean()),
                           **{f"{p:g}": float(v) for p, v in zip(QUANTILES, q, strict=True)}}
    out["quantiles"] = quantiles
    reasons: dict[str, int] = {}
    for r in failed:
        reason = str(r.get("error") or "unknown").split(":")[0] if str(
            r.get("error") or "").startswith("duplicate") else str(r.get("error") or "unknown")
        reasons[reason] = reasons.get(reason, 0) + 1
    out["failures"] = reasons
    out["front_end_bias"] = bias_summary(ok)
    return out


def bias_summary(ok: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """How many ok units were rail-referenced, their median centre, and one line saying so.

    Returns ``units`` (with a bias), ``of`` (ok units), ``removed`` (of them centred),
    ``cos_centre_median``/``sin_centre_median`` (over the biased units; None without any),
    ``reason`` (the most common reason kind) and ``line``.
    """
    biased = [r for r in ok if r.get("bias_detected")]
    removed = sum(1 for r in biased if r.get("bias_removed"))
    out: dict[str, Any] = {"units": len(biased), "of": len(ok), "removed": removed,
                           "cos_centre_median": None, "sin_centre_median": None}
    if not biased:
        out["line"] = f"no front-end bias: the centres of all {len(ok)} ok units are sensor offsets"
        return out
    cos_c = float(np.median([float(r["bias_cos_centre"]) for r in biased]))
    sin_c = float(np.median([float(r["bias_sin_centre"]) for r in biased]))
    outside = sum(1 for r in biased if r.get("bias_origin_inside") is False)
    why = (f"the zero point outside the Lissajous curve in {outside}"
           + (f", offsets above half the amplitude in {len(biased) - outside}"
              if outside < len(biased) else ""))
    if removed == len(biased):
        then = "their figures are those of the centred signals (--no-centre keeps the bias)"
    elif removed == 0:
        then = "kept in their figures (--no-centre)"
    else:  # pragma: no cover - one run centres all or none
        then = f"{removed} of them centred"
    out.update(cos_centre_median=cos_c, sin_centre_median=sin_c,
               line=(f"{len(biased)} of {len(ok)} units rail-referenced: centre ~ "
                     f"({cos_c:.4g}, {sin_c:.4g}) (cos, sin; median) treated as a front-end "
                     f"bias ({why}); {then}"))
    return out


def summary_json(summary: dict[str, Any]) -> str:
    """``summary.json`` text (NaN written as null)."""
    def clean(value: Any) -> Any:
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [clean(v) for v in value]
        return value

    return json.dumps(clean(summary), indent=2, allow_nan=False) + "\n"
