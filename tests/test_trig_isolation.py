"""Certified zero isolation of ``quaderr.model._isolation.trig_zeros`` at its own edges (issue 7).

``trig_zeros`` promises *every* real zero of a real trigonometric polynomial ``g`` (module
docstring of ``_isolation``): the Weierstrass disks of ``p(t) = (1 + t^2)^P g(s + 2 atan t)`` hold
the roots of the exact ``p``, one disk with a sign change is one zero, two merged disks are
decided at their extremum, three or more are sampled densely.  The cases here sit where those
steps are needed, and each is checked against the zeros of the same ``g`` (its float
coefficients taken exactly) from mpmath at 50 digits:

* a near-triple zero, whose three disks merge (the dense sampling ``16 m + 1``, and the
  coefficient-rounding term of the disks, which sets how wide the merged interval is);
* the half-angle shift ``s`` forced into a near-tangency, where the constant coefficient
  ``p(0) = g(s)`` is all cancellation (the coefficient-rounding term ``poly_err``).
"""

from __future__ import annotations

import warnings

import mpmath as mp
import numpy as np
import pytest

from oracle import mp_polyroots
from quaderr._warnings import JumpUncertaintyWarning, QuaderrWarning
from quaderr.model import Distortion, _isolation, _trig, error_metrics
from quaderr.model.metrics import PEAK_TOL
from quaderr.model.theory import jump_points

DPS = 50
EPS = float(np.finfo(np.float64).eps)


def _true_zeros(c: np.ndarray) -> np.ndarray:
    """Real zeros in ``[0, 2 pi)`` of ``g = sum_p c[p + P] e^{i p theta}`` (mpmath, 50 digits).

    They are the roots of ``u^P g`` on the unit circle; a real trigonometric polynomial's
    simple real zeros are exactly on it, the other roots come in pairs ``r, 1/conj(r)`` off it.
    """
    with mp.workdps(DPS):
        coeffs = [mp.mpc(complex(x)) for x in c]
        roots = mp_polyroots(coeffs, maxsteps=400, extraprec=4 * DPS)
        on = [r for r in roots if abs(abs(r) - 1) < mp.mpf(10) ** (-DPS // 2)]
        return np.sort([float(mp.arg(r) % (2 * mp.pi)) for r in on])


def _slope(c: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """``|g'(theta)|`` in mpmath."""
    half = (c.size - 1) // 2
    with mp.workdps(DPS):
        out = []
        for th in theta:
            u = mp.expj(mp.mpf(float(th)))
            out.append(abs(float(mp.re(sum(
                mp.mpc(complex(cp)) * 1j * p * u**p
                for p, cp in zip(range(-half, half + 1), c, strict=True))))))
    return np.array(out)


def _found(c: np.ndarray) -> tuple[np.ndarray, float]:
    zeros = _isolation.trig_zeros(c[None])
    angle = zeros.angle[0]
    return np.sort(angle[np.isfinite(angle)]), float(zeros.unresolved[0])


def _hermitian(c: np.ndarray) -> np.ndarray:
    return (c + np.conj(c[::-1])) / 2


def _near_triple(eps: float) -> np.ndarray:
    """``g = sin x (sin^2 x - eps) (1 + 0.7436 cos(theta + 0.3886))``, ``x = theta - 0.5843``.

    Two near-triple zeros (at ``x = 0`` and ``x = pi``), each three simple zeros ``sqrt(eps)``
    apart; the last factor (positive) breaks the symmetry between them.
    """
    theta0 = 0.5843
    sin_x = np.array([-np.exp(1j * theta0) / 2j, 0.0, np.exp(-1j * theta0) / 2j])
    sin2_x = np.array([-np.exp(2j * theta0) / 4, 0, 0.5 - eps, 0, -np.exp(-2j * theta0) / 4])
    tilt = np.array([0.7436 / 2 * np.exp(-0.3886j), 1.0, 0.7436 / 2 * np.exp(0.3886j)])
    return _hermitian(np.convolve(np.convolve(sin_x, sin2_x), tilt))


def _check_all_zeros(c: np.ndarray, got: np.ndarray, shift: float = 0.0) -> None:
    truth = _true_zeros(c)
    assert got.size == truth.size, (got, truth)
    # Each zero to within twice the rounding bound of g over its slope (the float64 limit),
    # plus, for a shift s, the rounding of the phases s p of the shifted coefficients.
    half = (c.size - 1) // 2
    sigma = float(_trig.error_bound(c[None])[0]) + EPS * abs(shift) * half * np.sum(np.abs(c))
    assert np.all(np.abs(got - truth) <= 2 * sigma / _slope(c, truth)), (got - truth)


@pytest.mark.parametrize("eps", [3.7e-9, 1.8e-9])
def test_near_triple_zero_keeps_all_three(eps: float) -> None:
    """_isolation dense sampling (``16 m + 1`` points) and the coefficient-rounding term of the
    disks.

    The three zeros of each cluster are ``sqrt(eps)`` = 6e-5 and 4e-5 apart, and the extrema of
    ``g`` between them are at least 3.8 and 1.3 times the rounding bound ``sigma`` away from 0
    (so float64 decides all six zeros); yet their disks merge into one interval of three disks,
    which is sampled densely.  With ``16 m + 1 -> m + 1`` samples (at 1.8e-9) the three zeros
    of a cluster fall between two samples and only one is found; with the coefficient-rounding
    term 100x larger (at 3.7e-9) the merged interval is so wide that even ``16 m + 1`` samples
    skip two of them.
    """
    c = _near_triple(eps)
    got, unresolved = _found(c)
    _check_all_zeros(c, got)
    assert got.size == 6
    assert unresolved == 0.0


@pytest.mark.parametrize("offset", [-1e-3, -1e-9, 1e-12, 1e-6])
@pytest.mark.parametrize("which", [0, 1])
def test_isolation_holds_for_any_shift(
    monkeypatch: pytest.MonkeyPatch, which: int, offset: float
) -> None:
    """_isolation coefficient rounding of ``p`` (``poly_err``): the disks hold the roots of the
    exact ``p``, whatever the half-angle shift ``s``.

    ``_choose_shift`` keeps ``g(s)`` and ``g(s + pi)`` far from zero for conditioning only;
    the inclusion must hold for any ``s`` with ``g(s) g(s + pi) != 0``.  Here ``s`` is forced
    next to one zero of a near-tangency (``g = 1 - 1e-6 + cos(theta + 0.7)``, zeros 2.8e-3
    apart): ``p(0) = g(s)`` is then 1e-6 of the terms it is summed from, and its rounding moves
    the close pair of roots of ``p`` by more than the disks would allow without the
    ``(degree + 2) EPS sum |c| |M|`` term.  With that term 100x smaller the pair's disks miss
    the real axis and both zeros are lost.
    """
    c = np.array([0.5 * np.exp(-0.7j), 1.0 - 1e-6, 0.5 * np.exp(0.7j)])
    truth = _true_zeros(c)
    assert truth.size == 2
    shift = truth[which] + offset
    monkeypatch.setattr(_isolation, "_choose_shift", lambda sub: np.full(sub.shape[0], shift))
    got, unresolved = _found(c)
    _check_all_zeros(c, got)
    # The extremum between them is -1e-6, far beyond rounding: both zeros are certain.
    assert unresolved == 0.0


@pytest.mark.parametrize(("phase", "turns"), [(0.3, 3), (1.1, 8), (0.3, 8), (2.0, 8)])
def test_isolation_holds_for_far_shifts(
    monkeypatch: pytest.MonkeyPatch, phase: float, turns: int
) -> None:
    """_isolation interval widening ``8 EPS (1 + |end|)`` at both ends of each interval.

    ``theta = s + 2 atan(t)`` holds for every real ``s``; its rounding grows with ``|s|``,
    which is why each end is widened relative to its size.  The shift that ``_choose_shift``
    picks lies in ``[0.73, 3.88]``, where that rounding (at most about 6 EPS) stays below the
    disks' own theta-radius (at least 8 EPS, from their coefficient-rounding term), so the
    widening is not what keeps a zero there.  Here the shift is moved by ``turns`` whole turns
    (``|s|`` = 20 and 50: half an ulp of the end is 8 and 16 EPS) next to a zero of
    ``g = cos(theta + phase)``: with either end widened 100x less the zero falls outside its
    interval and is lost (the first two cases lose it at the lower end, the others at the
    upper end).  The zeros themselves are then only as accurate as the shifted phases
    ``s p`` (about ``|s| EPS``), which the check allows for.
    """
    c = np.array([0.5 * np.exp(-1j * phase), 0.0, 0.5 * np.exp(1j * phase)])
    truth = _true_zeros(c)
    assert truth.size == 2
    shift = truth[0] + 2 * np.pi * turns + 1e-10
    monkeypatch.setattr(_isolation, "_choose_shift", lambda sub: np.full(sub.shape[0], shift))
    got, unresolved = _found(c)
    _check_all_zeros(c, got, shift)
    assert unresolved == 0.0


def _near_triple_at_one(eps: float) -> np.ndarray:
    """``g = sin x (sin^2 x - eps)``, ``x = theta - 1``: two near-triple zeros, no tilt."""
    sin_x = np.array([-np.exp(1j) / 2j, 0.0, np.exp(-1j) / 2j])
    sin2_x = np.array([-np.exp(2j) / 4, 0, 0.5 - eps, 0, -np.exp(-2j) / 4])
    return _hermitian(np.convolve(sin_x, sin2_x))


@pytest.mark.parametrize("eps", np.geomspace(1e-8, 1e-12, 41).tolist())
def test_dense_group_is_exact_or_unresolved(eps: float) -> None:
    """_isolation dense sampling: a group of 3+ disks is either counted right or flagged.

    Below ``eps`` ~ 6e-10 the extrema of ``g`` between the three zeros of a cluster
    (``2 eps^1.5 / 3^1.5``) sink below the rounding bound ``sigma`` = 1.7e-14 and float64
    cannot decide how many zeros there are (mpmath, on the same float coefficients, finds 6 or
    2).  The dense branch used to return 2 (or an odd 5) with ``unresolved = 0``; it must now
    return the mpmath count with ``unresolved == 0`` or flag the group.
    """
    c = _near_triple_at_one(eps)
    got, unresolved = _found(c)
    truth = _true_zeros(c)
    assert unresolved > 0.0 or got.size == truth.size, (eps, got.size, truth.size)
    if unresolved == 0.0:
        _check_all_zeros(c, got)
    else:
        # The flag is no larger than the merged interval of a cluster (a few 1e-3 rad here).
        assert unresolved < 0.1


def test_reproducer_is_flagged() -> None:
    """The reported case (extremum 1.1e-15 against sigma 1.7e-14): 2 of 6 zeros, now flagged."""
    c = _near_triple_at_one(2.04e-10)
    got, unresolved = _found(c)
    assert _true_zeros(c).size == 6
    assert got.size == 6 or unresolved > 0.0
    assert unresolved > 0.0


def _crossing_distortion(eps: float) -> Distortion:
    """``w = z e^{-i theta} = -1 + 0.5 i g``, ``g`` of :func:`_near_triple_at_one`.

    ``Re w = -1``: every zero of ``Im w = g / 2`` is a crossing of the negative real axis.
    """
    c = _near_triple_at_one(eps)
    gamma = {p + 1: 0.5j * c[p + 3] for p in range(-3, 4)}
    gamma[1] -= 1.0
    return Distortion.from_laurent(gamma)


def test_unresolved_dense_group_of_crossings_is_escalated() -> None:
    """An undecided dense group of ``Im w`` reaches the jump uncertainty and the 40-digit path.

    At ``eps = 2.04e-10`` the six crossings of the two near-triple clusters are undecidable in
    float64; ``jump_points`` must count the group's window (twice its width, as for a pair) in
    ``uncertainty``, which sends the member to extended precision (docs/theory.md 6.9): the DC
    and the rms then come out as the oracle's, with no warning.
    """
    from oracle import Oracle
    d = _crossing_distortion(2.04e-10)
    gamma = d.laurent_coefficients()[None]
    dd = np.zeros((1, gamma.shape[-1] + 2), dtype=np.complex128)
    dd[:, : gamma.shape[-1]] = gamma
    zeros = _isolation.trig_zeros((dd - np.conj(dd[:, ::-1])) / 2j)
    assert zeros.unresolved[0] > 0.0
    jumps = jump_points(d)
    assert float(jumps.uncertainty) >= 2.0 * zeros.unresolved[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error", JumpUncertaintyWarning)
        metrics = error_metrics(d)
    dc, _, rms = Oracle(d).spectrum(1)
    assert abs(float(metrics.dc) - dc) <= np.radians(1e-9)
    assert abs(float(metrics.rms) - rms) <= np.radians(1e-9)


def _stationary_distortion(eps: float) -> Distortion:
    """``w = 1 + i h``, ``h = ((eps - 3/4) cos x + cos 3x / 12) / 2``, ``x = theta - 1``.

    Then ``Im(conj(w) w') = h' = sin x (sin^2 x - eps) / 2``: the stationary points of the
    error ``atan h`` form two near-triple clusters, and the peak is ``atan((2/3 - eps) / 2)``.
    """
    d = {0: 1.0 + 0j}
    for k, a in ((1, 0.5 * (eps - 0.75)), (3, 0.5 / 12)):
        d[k] = d.get(k, 0) + 0.5j * a * np.exp(-1j * k)
        d[-k] = d.get(-k, 0) + 0.5j * a * np.exp(1j * k)
    return Distortion.from_laurent({p + 1: v for p, v in d.items()})


@pytest.mark.parametrize("eps", np.geomspace(1e-8, 1e-12, 9).tolist())
def test_near_triple_stationary_points_exact_or_warned(eps: float) -> None:
    """Peak search over near-triple stationary points: exact to PEAK_TOL, or a QuaderrWarning.

    Where the dense group of ``Im(conj w w')`` is undecided, eps at the group's window stands
    in for the stationary points in it, and a warning is due when the window may hide more
    than PEAK_TOL; either way no wrong peak goes out silently.
    """
    d = _stationary_distortion(eps)
    truth = np.arctan((2.0 / 3.0 - eps) / 2.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        peak = float(error_metrics(d).peak)
    warned = any(issubclass(w.category, QuaderrWarning) for w in caught)
    assert warned or abs(peak - truth) <= PEAK_TOL, (peak, truth)
    assert abs(peak - truth) <= 1e-12


@pytest.mark.parametrize("pad", [5, 12])
def test_zero_padded_rows_keep_their_zeros(pad: int) -> None:
    """_isolation: exactly zero top harmonics are solved at the row's own degree.

    A member of order 3 in a batch of order 8 or 15 gets its coefficients zero-padded; at the
    padded degree its half-angle polynomial has ``pad``-fold roots at ``t = +-i``, whose disks
    reached the real axis: without the trim 2 of the 6 zeros were found in 12 (pad 5) and 25
    (pad 12) of 25 members, with windows of 3.2 rad flagged.  Now the padded row gives what the
    unpadded one gives.
    """
    for eps in np.geomspace(1e-6, 1e-12, 13):
        c = _near_triple_at_one(eps)
        alone, unresolved = _found(c)
        padded, unresolved_p = _found(np.concatenate([np.zeros(pad), c, np.zeros(pad)]))
        assert unresolved_p < 1e-2
        if unresolved == 0.0 and unresolved_p == 0.0:
            assert padded.size == alone.size
            assert np.max(np.abs(padded - alone), initial=0.0) < 1e-9


def _near_triple_at(eps: float, theta0: float) -> np.ndarray:
    """``g = sin x (sin^2 x - eps)``, ``x = theta - theta0``."""
    e1, e2 = np.exp(1j * theta0), np.exp(2j * theta0)
    sin_x = np.array([-e1 / 2j, 0.0, np.conj(e1) / 2j])
    sin2_x = np.array([-e2 / 4, 0, 0.5 - eps, 0, -np.conj(e2) / 4])
    return _hermitian(np.convolve(sin_x, sin2_x))


@pytest.mark.parametrize("theta0", [6.2, 3.1])
def test_dense_certificates_at_their_rounding_limit(theta0: float) -> None:
    """_isolation dense branch, rounding of its certificates (docs/theory.md 6.2).

    Near-triple zeros at ``theta0`` (6.2: samples where the float spacing of theta is largest)
    with ``eps`` swept across the limit where the extrema between the three zeros of a cluster,
    ``2 (eps / 3)^1.5``, pass the rounding bound ``sigma``: each member is counted as mpmath
    counts it (zeros to ``2 sigma / |g'|``) or flagged, and members decided with extrema
    within 1 .. 2 sigma are among them (the certificates are used at their limit).
    """
    at_limit = 0
    for eps in np.geomspace(4e-9, 3e-10, 17):
        c = _near_triple_at(eps, theta0)
        got, unresolved = _found(c)
        truth = _true_zeros(c)
        sigma = float(_trig.error_bound(c[None])[0])
        ratio = 2 * (eps / 3) ** 1.5 / sigma
        if unresolved == 0.0:
            _check_all_zeros(c, got)
            assert got.size == truth.size == 6
            at_limit += 1.0 < ratio <= 2.0
        else:
            assert unresolved < 0.1
    assert at_limit >= 3
