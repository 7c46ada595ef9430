"""The compiled (numba) kernels against the numpy path and against long-double references.

Both paths are checked here on the same inputs: the elementary functions of
quaderr.model._numba_kernels against 80-bit numpy, and angle_error, exact_error and
Calibration.correct run once with QUADERR_KERNELS=numpy semantics and once with the compiled
kernels forced (``set_kernels``), compared to the tolerances stated in the kernels' docstrings.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest

from quaderr import Distortion, InputError, angle_error, exact_error
from quaderr.model import _kernels
from quaderr.model._kernels import (
    LOAD_SAMPLES,
    MIN_SAMPLES,
    compiled,
    kernels_mode,
    set_kernels,
    use_kernels,
)
from quaderr.sensor.calibration import Calibration

numba_kernels = pytest.importorskip("quaderr.model._numba_kernels")

TWO_PI = 2.0 * math.pi
#: atan2_kernel's stated bound against the correctly rounded atan2, ulps (measured 2.31).
ATAN2_ULPS = 2.5
#: sincos_kernel's stated absolute bound (measured 1.2e-16).
SINCOS_ABS = 2.3e-16
#: angle_error / exact_error: compiled vs numpy, radians (a few ulps of the atan2 argument,
#: amplified near the origin of the signal curve; both are exact to rounding).
PATHS_AGREE = 1e-13

LD = np.longdouble


def wrapped_diff(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` wrapped to ``(-pi, pi]`` without losing the bits of small differences."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    return d - TWO_PI * np.round(d / TWO_PI)


@pytest.fixture
def forced() -> Iterator[None]:
    """Compiled kernels for every size during the test."""
    previous = set_kernels("numba")
    yield
    set_kernels(previous)


def both(fn, *args):  # type: ignore[no-untyped-def]
    """``fn(*args)`` on the numpy path and on the compiled path."""
    previous = set_kernels("numpy")
    try:
        reference = fn(*args)
        set_kernels("numba")
        fast = fn(*args)
    finally:
        set_kernels(previous)
    return reference, fast


# ---------------------------------------------------------------------------- elementary
def _special_pairs() -> tuple[np.ndarray, np.ndarray]:
    t8 = math.tan(math.pi / 8)
    ys = [0.0, -0.0, 0.0, -0.0, 1.0, -1.0, 1.0, 1.0, -1.0, 1e-300, -1e-300, 5e-324, 1e300,
          t8, t8 * (1 + 1e-16), 1.0, 3.0, -2.0, 1e-20]
    xs = [0.0, 0.0, -0.0, -0.0, 0.0, -0.0, 1.0, -1.0, -1.0, -1.0, -1.0, 1.0, 1e-300,
          1.0, 1.0, t8, -3.0, 2.0, -1.0]
    return np.array(ys), np.array(xs)


def test_atan2_kernel_within_its_stated_ulps_and_numpy_conventions() -> None:
    rng = np.random.default_rng(11)
    n = 400_000
    scale = 10.0 ** rng.uniform(-5, 5, n)
    y = rng.standard_normal(n) * scale
    x = rng.standard_normal(n)
    sy, sx = _special_pairs()
    y, x = np.concatenate([y, sy]), np.concatenate([x, sx])
    out = np.empty_like(y)
    numba_kernels.atan2_array(y, x, out)
    exact = np.arctan2(y.astype(LD), x.astype(LD))
    ulps = np.abs(out.astype(LD) - exact) / np.spacing(np.abs(exact.astype(np.float64)))
    nonzero = exact != 0
    assert float(np.max(ulps[nonzero])) <= ATAN2_ULPS
    # signed zeros, axes and the octant boundaries as numpy has them (exactly)
    np.testing.assert_array_equal(out[-sy.size:], np.arctan2(sy, sx))
    assert np.array_equal(np.signbit(out[-sy.size:]), np.signbit(np.arctan2(sy, sx)))


def test_sincos_kernel_within_its_stated_error_and_counts_what_it_cannot_do() -> None:
    rng = np.random.default_rng(12)
    theta = np.concatenate([
        rng.uniform(-math.pi, math.pi, 100_000),
        rng.uniform(-1e6, 1e6, 100_000),
        np.arange(-40, 41) * (math.pi / 4),  # quadrant boundaries
        [0.0, -0.0, 1e-300, numba_kernels.SINCOS_LIMIT, -numba_kernels.SINCOS_LIMIT],
    ])
    cos, sin = np.empty_like(theta), np.empty_like(theta)
    assert numba_kernels.sincos_array(theta, cos, sin) == 0
    t = theta.astype(LD)
    assert float(np.max(np.abs(cos - np.cos(t)))) <= SINCOS_ABS
    assert float(np.max(np.abs(sin - np.sin(t)))) <= SINCOS_ABS
    beyond = np.array([1.1e6, -2e7, np.nan, np.inf, 0.5])
    c2, s2 = np.empty(5), np.empty(5)
    assert numba_kernels.sincos_array(beyond, c2, s2) == 4


# ---------------------------------------------------------------------------- model paths
DISTORTIONS = {
    "fundamental": Distortion(cos_offset=0.01, sin_offset=-0.02, sin_amplitude=1.02,
                              sin_phase=0.01, common_cos=0.01),
    "origin outside": Distortion(cos_offset=1.5, sin_offset=0.2, sin_amplitude=0.8,
                                 sin_phase=0.2),
    "reversed": Distortion(sin_amplitude=-0.7, cos_phase=0.3, cos_offset=0.1),
    "harmonics": Distortion(cos_offset=0.01, sin_amplitude=1.02, sin_phase=0.01,
                            sin_harmonics={2: (0.01, 0.3), 3: (0.005, -0.2)},
                            cos_harmonics={3: (0.004, 0.1), 5: (0.002, 1.0)}),
    # angle_error: 2 harmonic slots above, 6 here and blocks for order 9; exact_error: degree
    # pairs (2, 0), (2, 2) above, (6, 4) for "harmonics" and order 5, (4, 2) here and the
    # blocked kernel for order 9 (10, 8)
    "order 3": Distortion(sin_amplitude=0.97, sin_harmonics={3: (0.02, 0.5)}, cos_offset=0.05),
    "order 5": Distortion(sin_amplitude=0.99, cos_offset=0.02, sin_harmonics={5: (0.01, 0.2)},
                          cos_harmonics={2: (0.003, 1.0), 4: (0.004, -0.3)}),
    "order 9": Distortion(sin_amplitude=1.01, cos_phase=0.02,
                          sin_harmonics={2: (0.01, 0.3), 9: (0.001, 1.0)},
                          cos_harmonics={4: (0.003, -0.4)}),
}


@pytest.mark.parametrize("name", list(DISTORTIONS))
@pytest.mark.parametrize("fn", [angle_error, exact_error])
def test_model_kernels_agree_with_numpy(name: str, fn) -> None:  # type: ignore[no-untyped-def]
    d = DISTORTIONS[name]
    rng = np.random.default_rng(13)
    theta = np.concatenate([rng.uniform(-20, 20, 20_000), [math.pi, -math.pi, 0.0]])
    reference, fast = both(fn, theta, d)
    assert fast.shape == reference.shape
    assert float(np.max(np.abs(wrapped_diff(fast, reference)))) <= PATHS_AGREE
    assert np.all(fast > -math.pi)
    assert np.all(fast <= math.pi)


@pytest.mark.parametrize("pair", [*numba_kernels.EXACT_DEGREES, (3, 0), (0, 5), (10, 8)])
def test_exact_kernels_evaluate_the_two_sided_product(pair: tuple[int, int]) -> None:
    """Each unrolled degree pair (and the blocked kernel for the others) against numpy complex
    arithmetic: ``arg(A(e^{-it}) B(e^{it}))``, with zero-padded leading coefficients."""
    rng = np.random.default_rng(16)
    deg_a, deg_b = pair
    rows, n = 3, 1500
    theta = rng.uniform(-30, 30, (rows, n))
    # roots well inside the unit circle: A and B stay away from 0 on it
    def poly(degree: int, first: np.ndarray) -> np.ndarray:
        coef = np.zeros((rows, degree + 1), dtype=complex)  # lowest degree first
        coef[:, 0] = first
        for _ in range(degree - 1):  # one degree less: the top coefficient stays zero (padding)
            root = 0.6 * rng.uniform(0, 1, rows) * np.exp(2j * np.pi * rng.uniform(0, 1, rows))
            coef[:, 1:] -= root[:, None] * coef[:, :-1].copy()
        return coef

    a_low = poly(deg_a, np.exp(1j * rng.uniform(-3, 3, rows)))
    b_low = poly(deg_b, np.ones(rows))
    w = np.exp(-1j * theta)
    polyval = np.polynomial.polynomial.polyval
    expected = np.angle([polyval(w[r], a_low[r]) * polyval(np.conj(w[r]), b_low[r])
                         for r in range(rows)])

    def parts(low: np.ndarray) -> np.ndarray:
        high = low[:, ::-1]
        return np.ascontiguousarray(np.stack([high.real, high.imag], axis=-1))

    out = np.empty((rows, n))
    assert numba_kernels.exact_error_rows(theta, parts(a_low), parts(b_low), out) == 0
    assert float(np.max(np.abs(wrapped_diff(out, expected)))) <= 1e-14
    assert np.all(out > -math.pi)
    blocked = np.empty((rows, n))
    numba_kernels._exact_blocked(theta, parts(a_low), parts(b_low), np.zeros(rows), blocked,
                                 np.empty(1, np.int64))
    assert float(np.max(np.abs(wrapped_diff(out, blocked)))) <= 4e-15  # FMA contractions differ
    # padding: the cheapest unrolled pair that holds the degrees, else the degrees themselves
    expected_pad = {(3, 0): (3, 1), (0, 5): (8, 8), (10, 8): (10, 8)}.get(pair, pair)
    assert numba_kernels.exact_degrees(deg_a, deg_b) == expected_pad


def test_exact_error_runs_compiled_beyond_eight_factors(
    forced: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Orders 5 and 9 (10 and 18 roots) take the compiled kernels, not the numpy fallback."""
    seen: list[tuple[int, int]] = []
    kernel = numba_kernels.exact_error_rows
    guarded = numba_kernels.exact_guarded_rows  # rows the near-origin guard watches

    def spy(theta, a, b, out):  # type: ignore[no-untyped-def]
        seen.append((a.shape[1] - 1, b.shape[1] - 1))
        return kernel(theta, a, b, out)

    def guarded_spy(theta, a, b, limit2, out):  # type: ignore[no-untyped-def]
        seen.append((a.shape[1] - 1, b.shape[1] - 1))
        return guarded(theta, a, b, limit2, out)

    monkeypatch.setattr(numba_kernels, "exact_error_rows", spy)
    monkeypatch.setattr(numba_kernels, "exact_guarded_rows", guarded_spy)
    theta = np.linspace(-4, 4, 101)
    for name in ("order 5", "order 9"):
        exact_error(theta, DISTORTIONS[name])
    assert seen == [(6, 4), (10, 8)]


def test_wide_vectors_only_change_the_features_numba_was_given() -> None:
    import numba

    features = numba.config.CPU_FEATURES
    if numba_kernels.WIDE_VECTORS:
        assert features.endswith(",-prefer-256-bit")
    # numba's code generator exists now: a second call changes nothing
    assert numba_kernels._prefer_512_bit_vectors() is False
    assert numba.config.CPU_FEATURES == features


def test_model_kernels_agree_on_a_batch_of_every_class(population: Distortion) -> None:
    d = population[:300]
    rng = np.random.default_rng(14)
    theta = rng.uniform(-math.pi, math.pi, (300, 64))
    for fn in (angle_error, exact_error):
        reference, fast = both(fn, theta, d)
        assert float(np.max(np.abs(wrapped_diff(fast, reference)))) <= 1e-11
        # one theta for the whole batch (broadcast rows)
        reference, fast = both(fn, theta[0], d)
        assert float(np.max(np.abs(wrapped_diff(fast, reference)))) <= 1e-11


def test_model_kernels_hand_large_angles_to_numpy(forced: None) -> None:
    d = DISTORTIONS["harmonics"]
    theta = np.array([0.3, 2e6, -5.0])  # 2e6 is beyond the compiled reduction
    for fn in (angle_error, exact_error):
        fast = fn(theta, d)
        set_kernels("numpy")
        reference = fn(theta, d)
        set_kernels("numba")
        np.testing.assert_array_equal(fast, reference)


# ---------------------------------------------------------------------------- correct paths
def _calibrations() -> dict[str, Calibration]:
    harmonic = Distortion(cos_offset=0.003, sin_offset=-0.002, cos_amplitude=0.42,
                          sin_amplitude=0.41, sin_phase=0.005,
                          cos_harmonics={2: (0.002, 0.3), 3: (0.0015, -1.0)},
                          sin_harmonics={2: (0.0018, 1.2)})
    return {
        "ellipse": Calibration.from_distortion(
            Distortion(cos_offset=0.05, sin_amplitude=0.9, sin_phase=0.04), direction=-1,
            reference_offset=0.7),
        "harmonic": Calibration.from_distortion(harmonic, direction=-1, reference_offset=0.4),
    }


@pytest.mark.parametrize("model", ["ellipse", "harmonic"])
def test_correct_kernels_agree_with_numpy(model: str) -> None:
    cal = _calibrations()[model]
    rng = np.random.default_rng(15)
    theta = rng.uniform(-math.pi, math.pi, 50_001)
    # include the seam psi = +-pi exactly
    theta[:3] = [0.4 - math.pi, 0.4 + math.pi, 0.4]
    s, c = cal.distortion.signals(theta)
    s = s + 1e-4 * rng.standard_normal(s.size)
    reference, fast = both(cal.correct, s, c)
    # the two atan2s differ by a few ulps; the table is continuous across its cells
    assert float(np.max(np.abs(wrapped_diff(fast, reference)))) <= 1e-14
    assert np.all(fast > -math.pi)
    assert np.all(fast <= math.pi)
    # any dtype and layout: the compiled path converts in chunks
    for conv in (lambda a: a.astype(np.float32), lambda a: a[::2], lambda a: (a * 1e4).astype(int)):
        r, f = both(cal.correct, conv(s), conv(c))
        assert float(np.max(np.abs(wrapped_diff(f, r)))) <= 1e-14
    out = np.empty((2, 25_000))
    fast2 = both(lambda a, b: cal.correct(a, b, out=out).copy(), s[:50_000].reshape(2, -1),
                 c[:50_000].reshape(2, -1))[1]
    np.testing.assert_array_equal(fast2.ravel(), fast[:50_000])


@pytest.mark.parametrize("model", ["ellipse", "harmonic"])
def test_correct_kernel_stays_within_the_stated_table_error(model: str, forced: None) -> None:
    cal = _calibrations()[model]
    psi = np.linspace(-math.pi, math.pi, 100_001)
    theta = cal.direction * psi + cal.reference_offset
    s, c = cal.distortion.signals(theta)
    err = wrapped_diff(cal.correct(s, c), psi)
    assert float(np.max(np.abs(err))) <= cal.table_error + 1e-12


# ---------------------------------------------------------------------------- the switch
def test_use_kernels_restores_the_mode_after_a_block_an_error_and_each_decorated_call() -> None:
    previous = kernels_mode()
    try:
        set_kernels("auto")
        with use_kernels("numpy") as mode:
            assert mode == "numpy"
            assert kernels_mode() == "numpy"
        assert kernels_mode() == "auto"
        with pytest.raises(RuntimeError), use_kernels("numba"):
            raise RuntimeError
        assert kernels_mode() == "auto"
        on_numpy = use_kernels("numpy")(kernels_mode)
        assert on_numpy() == "numpy"
        assert on_numpy() == "numpy"  # entered anew at each call
        assert kernels_mode() == "auto"
        with pytest.raises(InputError), use_kernels("gpu"):  # type: ignore[arg-type]
            pass
        assert kernels_mode() == "auto"
    finally:
        set_kernels(previous)


def test_switch_modes_threshold_and_errors(monkeypatch: pytest.MonkeyPatch) -> None:
    previous = kernels_mode()
    try:
        assert set_kernels("auto") == previous
        name = "quaderr.model._numba_kernels"
        # auto: numpy until large calls have brought LOAD_SAMPLES samples, then compiled
        monkeypatch.delitem(_kernels._state, f"module:{name}", raising=False)
        monkeypatch.setitem(_kernels._state, "seen", 0)
        monkeypatch.setattr(_kernels, "_numba_imported", lambda: False)
        assert compiled(name, MIN_SAMPLES - 1) is None
        assert compiled(name, LOAD_SAMPLES - MIN_SAMPLES) is None
        assert compiled(name, MIN_SAMPLES - 1) is None  # small calls do not count
        assert compiled(name, MIN_SAMPLES) is numba_kernels
        assert compiled(name, MIN_SAMPLES) is numba_kernels
        assert compiled(name, MIN_SAMPLES - 1) is None
        # numba imported already (its cost paid): the first large call loads the kernels
        monkeypatch.delitem(_kernels._state, f"module:{name}")
        monkeypatch.setitem(_kernels._state, "seen", 0)
        monkeypatch.setattr(_kernels, "_numba_imported", lambda: True)
        assert compiled(name, MIN_SAMPLES - 1) is None
        assert compiled(name, MIN_SAMPLES) is numba_kernels
        set_kernels("numpy")
        assert compiled("quaderr.model._numba_kernels", 10**9) is None
        set_kernels("numba")
        assert compiled("quaderr.model._numba_kernels", 1) is numba_kernels
        with pytest.raises(ImportError, match=r"QUADERR_KERNELS=numba.*quaderr\[fast\]"):
            compiled("quaderr.model._no_such_kernels", 1)
        assert not _kernels.available("quaderr.model._no_such_kernels")
        assert _kernels.available()
        set_kernels("auto")  # auto falls back to numpy where the kernels cannot load
        assert compiled("quaderr.model._no_such_kernels", LOAD_SAMPLES) is None
        with pytest.raises(InputError, match="kernels mode must be one of auto, numpy, numba"):
            set_kernels("fast")  # type: ignore[arg-type]
        monkeypatch.setenv("QUADERR_KERNELS", "numpy")
        monkeypatch.delitem(_kernels._state, "mode")
        assert kernels_mode() == "numpy"
        monkeypatch.setenv("QUADERR_KERNELS", "gpu")
        monkeypatch.delitem(_kernels._state, "mode")
        with pytest.raises(InputError, match=r"QUADERR_KERNELS must be one of.*'gpu'"):
            kernels_mode()
    finally:
        _kernels._state["mode"] = previous


def test_compiled_histogram_equals_the_numpy_bins() -> None:
    from quaderr.sensor import _fourier_kernel
    from quaderr.sensor.lstsq import ARC_BINS, angle_histogram

    rng = np.random.default_rng(11)
    # first turn, negative angles, many turns, bin edges and the ends of the turn
    edges = np.arange(-3 * ARC_BINS, 3 * ARC_BINS, 997) * (2 * np.pi / ARC_BINS)
    angles = np.concatenate([rng.uniform(0, 2 * np.pi, 5000), rng.uniform(-40.0, 40.0, 5000),
                             edges, [0.0, -0.0, 2 * np.pi, -2 * np.pi, np.nextafter(0, -1)]])
    counts = np.zeros(ARC_BINS, dtype=np.int64)
    _fourier_kernel.add_histogram(angles, counts)
    np.testing.assert_array_equal(counts, angle_histogram(angles))
    _fourier_kernel.add_histogram(angles[:10], counts)  # adds in place
    assert counts.sum() == angles.size + 10
