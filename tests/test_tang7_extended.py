"""The 40-digit spectrum path (model/_extended_spectrum.py): threads, and its bounds' rigour."""

from __future__ import annotations

import threading

import mpmath as mp
import numpy as np

from quaderr import Distortion
from quaderr.model._extended_spectrum import spectrum_mp


def _cusp() -> Distortion:
    """A cusp ``1e-12`` from the origin: ``w ~ a + (1 + i)(1 - cos theta)`` (theory.md 6.8)."""
    return Distortion.from_laurent({-1: -0.5 - 0.5j, 0: 1 + 1j, 1: 1e-12 - 0.5 - 0.5j})


def test_spectrum_mp_is_thread_safe_at_different_precisions() -> None:
    """mpmath's precision is process-global: two threads escalating at 40 and 60 digits at once
    must each get exactly what they get alone (their bounds scale with their own ``2^-prec``,
    so a computation rounded at the other's precision shows in the bound), and the caller's
    precision must be left as it was."""
    d = _cusp()
    alone = {dps: spectrum_mp(d, 4, dps=dps) for dps in (40, 60)}
    assert alone[60].bound < 1e-10 * alone[40].bound  # the precisions tell apart
    before = mp.mp.prec
    results: dict[int, list[object]] = {40: [], 60: []}

    def work(dps: int) -> None:
        for _ in range(6):
            results[dps].append(spectrum_mp(d, 4, dps=dps))

    threads = [threading.Thread(target=work, args=(dps,)) for dps in (40, 60)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert mp.mp.prec == before
    for dps, found in results.items():
        assert len(found) == 6
        for r in found:
            assert r.bound == alone[dps].bound  # type: ignore[attr-defined]
            assert r.rms_bound == alone[dps].rms_bound  # type: ignore[attr-defined]
            assert r.dc == alone[dps].dc  # type: ignore[attr-defined]
            assert np.array_equal(r.harmonics, alone[dps].harmonics)  # type: ignore[attr-defined]
