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


def _components(rng: np.random.Generator, count: int) -> list[tuple[mp.mpf, mp.mpc]]:
    """Parseval components as spectrum_mp builds them: ``(1, conj r)`` inside, ``(-1, 1/r)``
    outside (``|r|`` within 1e-1 .. 1e-12 of the circle), ``(+-2, e^{-i theta})`` for jumps."""
    out = []
    with mp.workdps(40):
        for _ in range(count):
            kind = rng.integers(3)
            angle = mp.mpf(float(rng.uniform(-np.pi, np.pi)))
            if kind == 2:
                out.append((mp.mpf(2 * rng.choice([-1, 1])), mp.expj(-angle)))
            else:
                gap = mp.mpf(10.0 ** float(rng.uniform(-12, -1)))
                r = (1 - gap if kind == 0 else 1 + gap) * mp.expj(angle)
                out.append((mp.mpf(1), mp.conj(r)) if kind == 0 else (mp.mpf(-1), 1 / r))
    return out


def test_parseval_difference_bounds_the_finer_evaluation() -> None:
    """The rms of the 40-digit path takes the Parseval sum at 80 digits and, as the bound on its
    error, its difference from the 40-digit sum (docs/theory.md 6.9), assuming the 80-digit
    evaluation errs by at most half as much as the 40-digit one.  Checked against 160 digits on
    components at 1e-1 .. 1e-12 from the circle and on it (jumps), where polylog is slowest to
    converge: the 80-digit sum is within half the difference of the 160-digit one, and the
    difference is not vacuous (the 40-digit sum's own error is at least a tenth of it)."""
    from quaderr.model._extended_spectrum import _mean_square

    rng = np.random.default_rng(7)
    for count in (2, 3, 5):
        parts = _components(rng, count)
        dc = mp.mpf(float(rng.uniform(-1, 1)))
        coarse, fine, finest = (_mean_square(parts, dc, dps) for dps in (40, 80, 160))
        with mp.workdps(160):
            difference = abs(coarse - fine)
            assert abs(fine - finest) <= difference / 2
            assert abs(coarse - finest) >= difference / 10
            assert difference <= mp.mpf(10) ** -35 * (1 + abs(finest))


def test_polylog_meets_known_identities_at_forty_digits() -> None:
    """The evidence for that assumption from closed forms: on the circle
    ``Re Li2(e^{i t}) = pi^2/6 - t (2 pi - t)/4`` (``0 <= t <= 2 pi``), inside
    ``Li2(x) + Li2(-x) = Li2(x^2) / 2``; mpmath's polylog at 40 digits meets both to a few
    units of ``10^-40`` of the value."""
    rng = np.random.default_rng(11)
    with mp.workdps(40):
        unit = mp.mpf(10) ** -40
        for t in rng.uniform(0, 2 * np.pi, 6):
            t = mp.mpf(float(t))
            closed = mp.pi**2 / 6 - t * (2 * mp.pi - t) / 4
            assert abs(mp.polylog(2, mp.expj(t)).real - closed) <= 10 * unit
        for gap, angle in zip(10.0 ** rng.uniform(-12, -1, 6), rng.uniform(-3, 3, 6),
                              strict=True):
            x = (1 - mp.mpf(float(gap))) * mp.expj(mp.mpf(float(angle)))
            left = mp.polylog(2, x) + mp.polylog(2, -x)
            assert abs(left - mp.polylog(2, x * x) / 2) <= 10 * unit * (1 + abs(left))
