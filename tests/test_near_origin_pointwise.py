"""exact_error next to the origin, pointwise, against the 30-digit oracle and against atan2.

The population: curves that pass 1e-3 .. 1e-12 from the origin (the offsets set so that
``z(theta_0)`` is that small), half with one large high-order harmonic (amplitude 0.5 .. 3,
order 2 .. 15, where the root form of exact_error lost up to 50x (numpy) and 3000x (compiled)
the accuracy of atan2 of the signals), half with ordinary ones (1e-4 .. 0.1).  Samples on a
grid of steps of ``dist / |z'|`` around ``theta_0`` and at random angles.

The bound (README, docs/theory.md 6.10): ``max(1e-9 deg, 1e-13 deg S / |z|)``,
``S = sum|gamma_k|`` (``1e-13 deg = 7.9 EPS``), and never worse than atan2 of the float64
signals: per curve within 2x its worst deviation (in units of ``max(1e-9 deg, EPS S / |z|)``),
over the population within its worst.
"""

from __future__ import annotations

import mpmath as mp
import numpy as np
import pytest

from oracle import _gammas
from quaderr import Distortion, angle_error, exact_error, wrap
from quaderr.model._kernels import available, use_kernels

EPS = float(np.finfo(np.float64).eps)
FLOOR = np.radians(1e-9)
PROMISE = np.radians(1e-13)  # times S / |z|
MODES = ["numpy", "numba"] if available() else ["numpy"]


def _truth(d: Distortion, theta: np.ndarray) -> np.ndarray:
    """Arg w at the float angles, 30 digits, from the exact float parameters (tests/oracle.py)."""
    with mp.workdps(30):
        g = _gammas(d)
        order = max(abs(k) for k in g)
        out = []
        for t in theta:
            u = mp.expj(mp.mpf(float(t)))
            value = mp.mpc(0)
            for k in range(order, -order - 1, -1):
                value = value * u + g.get(k, 0)
            out.append(float(mp.arg(value * mp.expj(-(order + 1) * mp.mpf(float(t))))))
    return np.array(out)


def _member(rng: np.random.Generator, large: bool) -> tuple[Distortion, np.ndarray]:
    order = int(rng.integers(2, 16))
    if large:
        harmonics = {order: (float(rng.uniform(0.5, 3.0)), float(rng.uniform(-np.pi, np.pi)))}
    else:
        picks = rng.choice(np.arange(2, order + 1), size=min(3, order - 1), replace=False)
        harmonics = {int(k): (float(10 ** rng.uniform(-4, -1)), float(rng.uniform(-np.pi, np.pi)))
                     for k in picks}
    side = "cos_harmonics" if rng.random() < 0.5 else "sin_harmonics"
    base = {"cos_amplitude": float(rng.uniform(0.7, 1.3)),
            "sin_amplitude": float(rng.uniform(0.7, 1.3)),
            "cos_phase": float(rng.normal(0, 0.1)), "sin_phase": float(rng.normal(0, 0.1)),
            side: harmonics}
    t0 = float(rng.uniform(-np.pi, np.pi))
    s0, c0 = Distortion(**base).signals(np.array([t0]))  # type: ignore[arg-type]
    dist = 10 ** rng.uniform(-12, -3)
    phi = rng.uniform(-np.pi, np.pi)
    d = Distortion(cos_offset=float(dist * np.cos(phi) - c0[0]),
                   sin_offset=float(dist * np.sin(phi) - s0[0]), **base)  # type: ignore[arg-type]
    s1, c1 = d.signals(np.array([t0, t0 + 1e-6]))
    step = dist / (np.hypot(s1[1] - s1[0], c1[1] - c1[0]) / 1e-6)
    grid = np.array([-10, -3, -1, -0.3, 0, 0.3, 1, 3, 10])
    return d, np.concatenate([t0 + step * grid, rng.uniform(-np.pi, np.pi, 4)])


MEMBERS = [_member(np.random.default_rng(seed), large=seed % 2 == 0) for seed in range(40)]


def _deviations(d: Distortion, theta: np.ndarray, mode: str) -> tuple[np.ndarray, ...]:
    truth = _truth(d, theta)
    sin, cos = d.signals(theta)
    size = np.hypot(sin, cos)
    scale = float(np.sum(np.abs(d.laurent_coefficients())))
    with use_kernels(mode):  # type: ignore[arg-type]
        exact = np.abs(wrap(exact_error(theta, d) - truth))
    atan2 = np.abs(wrap(angle_error(theta, d) - truth))
    unit = np.maximum(FLOOR, EPS * scale / size)
    bound = np.maximum(FLOOR, PROMISE * scale / size)
    return exact, atan2, unit, bound


@pytest.mark.parametrize("mode", MODES)
def test_population_within_the_bound_and_as_good_as_atan2(mode: str) -> None:
    worst_exact = worst_atan2 = 0.0
    for i, (d, theta) in enumerate(MEMBERS):
        exact, atan2, unit, bound = _deviations(d, theta, mode)
        assert np.all(exact <= bound), (i, float(np.max(exact / bound)))
        curve_exact, curve_atan2 = float(np.max(exact / unit)), float(np.max(atan2 / unit))
        # per curve: within 2x atan2's worst (or 2 units where atan2 happens to be exact)
        assert curve_exact <= 2.0 * max(curve_atan2, 1.0), (i, curve_exact, curve_atan2)
        worst_exact, worst_atan2 = max(worst_exact, curve_exact), max(worst_atan2, curve_atan2)
    assert worst_exact <= worst_atan2


REVIEWED = Distortion(
    cos_offset=0.08751522531611747, sin_offset=-0.11589823686362706,
    cos_amplitude=1.071567666489978, sin_amplitude=0.9711178610307626,
    cos_phase=0.06789868856740876, sin_phase=-0.03990321651418975,
    cos_harmonics={15: (2.8461349493766064, 1.9105371567235414)})


@pytest.mark.parametrize("mode", MODES)
def test_the_reviewed_order_15_curve(mode: str) -> None:
    """Issue 7 review: 5.9e-6 deg off at |z| = 5.5e-8 where atan2 of the signals is 6.1e-7 off."""
    theta = 0.1595335792613634 + 1.6e-8 * np.arange(-4.0, 5.0)
    exact, atan2, unit, bound = _deviations(REVIEWED, theta, mode)
    assert np.all(exact <= bound)
    assert float(np.max(exact / unit)) <= 2.0 * max(float(np.max(atan2 / unit)), 1.0)


def test_compiled_expansion_exact_away_from_the_origin() -> None:
    """The compiled path's A(w), B(v) of the order-15 curve, far from the origin.

    Expanded in float64, ``prod (1 - rho_j w)`` of 15 roots near the circle rounded its
    coefficients by ``~2^15`` times their size: 4e-12 rad at |z| = 0.5, where the numpy path
    (the factors one by one) is within 2e-15 rad.
    """
    if "numba" not in MODES:
        pytest.skip("numba is not installed")
    theta = np.linspace(-np.pi, np.pi, 4001)
    sin, cos = REVIEWED.signals(theta)
    far = np.hypot(sin, cos) > 0.2
    with use_kernels("numba"):
        fast = exact_error(theta[far], REVIEWED)
    with use_kernels("numpy"):
        reference = exact_error(theta[far], REVIEWED)
    assert float(np.max(np.abs(wrap(fast - reference)))) <= 1e-13  # test_kernels.PATHS_AGREE


@pytest.mark.parametrize("mode", MODES)
def test_guarded_rows_of_a_batch_match_their_single_members(mode: str) -> None:
    """The guard is per row: guarded, unguarded and shared/own theta rows as one by one."""
    fields = {name: getattr(REVIEWED, name) for name in (
        "sin_offset", "cos_amplitude", "sin_amplitude", "cos_phase", "sin_phase")}
    offsets = np.array([REVIEWED.cos_offset, 0.3, REVIEWED.cos_offset + 1e-9])
    theta = np.concatenate([0.1595335792613634 + 1.6e-8 * np.arange(-4.0, 5.0),
                            np.linspace(-3, 3, 50)])
    own = np.stack([theta, theta[::-1], theta])
    batch = Distortion(cos_offset=offsets, cos_harmonics=REVIEWED.cos_harmonics, **fields)
    with use_kernels(mode):  # type: ignore[arg-type]
        shared, paired = exact_error(theta, batch), exact_error(own, batch)
        for i, offset in enumerate(offsets):
            member = Distortion(cos_offset=float(offset), cos_harmonics=REVIEWED.cos_harmonics,
                                **fields)
            np.testing.assert_array_equal(shared[i], exact_error(theta, member))
            np.testing.assert_array_equal(paired[i], exact_error(own[i], member))
