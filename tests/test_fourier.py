"""The O(K) Fourier moments against the direct design-matrix products."""

from __future__ import annotations

import numpy as np
import pytest

from quaderr.sensor import _fourier_kernel as _kernel
from quaderr.sensor import fourier
from quaderr.sensor.fourier import FourierMoments, fourier_rows, gram_from_moments


def _direct(t: np.ndarray, order: int) -> np.ndarray:
    """The design with every column from np.cos / np.sin (independent of the recurrence)."""
    k = np.arange(1, order + 1)
    design = np.empty((t.size, 2 * order + 1))
    design[:, 0] = 1.0
    design[:, 1::2] = np.cos(np.outer(t, k))
    design[:, 2::2] = np.sin(np.outer(t, k))
    return design


def _scaled_error(fast: np.ndarray, direct: np.ndarray) -> float:
    """Entrywise error over the Cauchy-Schwarz scale sqrt(G_jj G_kk) of each entry."""
    diag = np.sqrt(np.diag(direct))
    return float(np.max(np.abs(fast - direct) / np.outer(diag, diag)))


needs_numba = pytest.mark.skipif(not _kernel.AVAILABLE, reason="numba (extra 'fast') absent")
BACKENDS = [False, pytest.param(True, marks=needs_numba)]


@pytest.mark.parametrize("compiled", BACKENDS)
@pytest.mark.parametrize("order", [1, 15, 40])
@pytest.mark.parametrize("arc", [2 * np.pi * 0.3, 2 * np.pi * 0.97, 2 * np.pi * 5])
def test_gram_and_rhs_equal_the_direct_products(order: int, arc: float, compiled: bool) -> None:
    rng = np.random.default_rng(order)
    n = 5003  # not a multiple of the block
    t = np.sort(rng.uniform(-1.0, -1.0 + arc, n))
    ys = rng.standard_normal((n, 2)) + np.column_stack([np.sin(3 * t), np.cos(t)])
    moments = FourierMoments(order, 2, compiled=compiled)
    moments.add(t[:1234], ys[:1234])
    moments.add(t[1234:], ys[1234:])
    design = _direct(t, order)
    gram = design.T @ design
    # 1e-12 relative: the recurrence (k * eps per row) and the sums (n * eps) are both far
    # below it even at K = 40; a wrong sign or index in any identity is O(1).
    assert _scaled_error(moments.gram(), gram) < 1e-12
    rhs = design.T @ ys
    scale = np.sqrt(np.outer(np.diag(gram), np.sum(ys**2, axis=0)))
    assert float(np.max(np.abs(moments.rhs() - rhs) / scale)) < 1e-12
    for lower in (1, order // 2 or 1):
        p = 2 * lower + 1
        assert _scaled_error(moments.gram(lower), gram[:p, :p]) < 1e-12


@needs_numba
def test_compiled_kernel_equals_the_numpy_path_with_a_pilot(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # the harmonic fit's use: channels about a pilot, Y'^T Y' too; and the default choice
    # under the package's "auto" switch (the suite itself runs on QUADERR_KERNELS=numpy)
    monkeypatch.setattr(fourier, "kernels_mode", lambda: "auto")
    rng = np.random.default_rng(5)
    n = fourier.COMPILED_MIN + 777
    t = rng.uniform(-30.0, 30.0, n)
    ys = (rng.standard_normal(n), rng.standard_normal(n) + 2.0)
    pilot = rng.standard_normal((3, 2))
    numpy_path = FourierMoments(15, 2, compiled=False)
    numpy_path.add(t, ys, pilot)
    default = FourierMoments(15, 2)
    default.add(t, ys, pilot)
    for other in (default,):
        assert _scaled_error(other.gram(), numpy_path.gram()) < 1e-13
        scale = np.sqrt(n * numpy_path.yy)
        assert float(np.max(np.abs(other.rhs() - numpy_path.rhs()) / scale)) < 1e-13
        np.testing.assert_allclose(other.yy, numpy_path.yy, rtol=1e-13)
    # a different result (a sign flipped in the kernel) would not pass; nor would a copy of
    # the numpy path pass for the kernel: the default took the kernel for this many samples
    assert not np.array_equal(default.cross, numpy_path.cross)


def test_compiled_needs_numba(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(_kernel, "AVAILABLE", False)
    monkeypatch.setattr(fourier, "kernels_mode", lambda: "auto")
    with pytest.raises(ValueError, match="needs numba"):
        FourierMoments(3, 2, compiled=True)
    # the default falls back to numpy
    moments = FourierMoments(3, 2)
    t = np.linspace(0.0, 7.0, fourier.COMPILED_MIN)
    moments.add(t, (np.sin(t), np.cos(t)))
    assert moments.cos_sums[0] == t.size


def test_partial_arc_gram_is_ill_conditioned_yet_matches() -> None:
    # a fifth of a turn at K = 15: the Gram matrix is numerically singular, its entries are not
    t = np.linspace(0.2, 0.2 + 2 * np.pi / 5, 4000)
    moments = FourierMoments(15, 1)
    moments.add(t, np.ones((t.size, 1)))
    gram = _direct(t, 15).T @ _direct(t, 15)
    assert np.linalg.cond(gram) > 1e12
    assert _scaled_error(moments.gram(), gram) < 1e-12


def test_rows_follow_cos_and_sin() -> None:
    t = np.linspace(-50, 50, 1001)
    rows = fourier_rows(t, 12)
    k = np.arange(13)[:, None]
    np.testing.assert_allclose(rows[:13], np.cos(k * t), atol=1e-13)
    np.testing.assert_allclose(rows[13:], np.sin(k * t), atol=1e-13)


def test_gram_from_moments_of_a_single_sample() -> None:
    # one sample: G = x x^T exactly, from the moments cos(m t), sin(m t)
    t = 0.7
    m = np.arange(7)
    gram = gram_from_moments(np.cos(m * t), np.sin(m * t), 3)
    x = _direct(np.array([t]), 3)[0]
    np.testing.assert_allclose(gram, np.outer(x, x), atol=1e-15)


def test_order_must_be_positive() -> None:
    with pytest.raises(ValueError, match="order must be >= 1"):
        FourierMoments(0, 2)


# The automatic K on the 24 RM44 recordings, as chosen with the direct X^T X construction
# before the O(K) moments replaced it (recorded with the code of commit 664de73).
RM44_K = {
    "xd_000u.csv": 6, "xd_250u.csv": 6, "xd_500u.csv": 7, "xd_750u.csv": 7, "xd_999u.csv": 7,
    "xs_000u.csv": 6, "xs_025u.csv": 6, "xs_050u.csv": 6, "xs_075u.csv": 9, "xs_100u.csv": 6,
    "xs_125u.csv": 6, "xs_150u.csv": 6, "xs_175u.csv": 6, "xs_200u.csv": 6, "xs_225u.csv": 6,
    "xs_250u.csv": 6, "xs_275u.csv": 6, "xs_300u.csv": 8, "xs_325u.csv": 6, "xs_350u.csv": 6,
    "xs_375u.csv": 6, "xs_400u.csv": 6, "xs_425u.csv": 7, "xs_450u.csv": 6,
}


@pytest.mark.parametrize("name", sorted(RM44_K))
def test_automatic_k_on_rm44_is_unchanged_and_bic_matches_lstsq(name: str) -> None:
    from pathlib import Path

    from quaderr.sensor import fit_harmonic, read_recording

    rec = read_recording(Path(__file__).parent / "data" / "rm44" / name, preset="rm44")
    assert rec.reference is not None
    fit = fit_harmonic(rec.sin, rec.cos, rec.reference)
    assert fit.harmonics == RM44_K[name]
    # the BIC at the minimum and its neighbours against an independent least-squares solve
    # on the explicit design (abs 1e-6 on values of order 1e4)
    n = rec.n_samples
    ys = np.column_stack([rec.sin, rec.cos])
    chosen = fit.harmonics
    for k, value in fit.bic.items():
        if abs(k - chosen) > 1:
            continue
        design = _direct(rec.reference, k)
        _, rss, _, _ = np.linalg.lstsq(design, ys, rcond=None)
        p = 2 * k + 1
        direct = 2 * n * np.log(rss.sum() / (2 * n)) + 2 * p * np.log(2 * n)
        assert value == pytest.approx(direct, abs=1e-6)


@needs_numba
def test_the_package_switch_chooses_the_moments_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """QUADERR_KERNELS=numpy keeps the moments on numpy even for large calls; "numba" takes
    the kernel even for small ones (the same switch as the model's kernels)."""
    t = np.linspace(0.0, 7.0, fourier.COMPILED_MIN)
    ys = (np.sin(t), np.cos(t) + 0.5)
    reference = FourierMoments(3, 2, compiled=False)
    reference.add(t, ys)
    for mode, expect_kernel in (("numpy", False), ("numba", True)):
        monkeypatch.setattr(fourier, "kernels_mode", lambda mode=mode: mode)
        moments = FourierMoments(3, 2)
        moments.add(t, ys)
        assert (not np.array_equal(moments.cross, reference.cross)) == expect_kernel, mode
