"""Independent reference computations for the tests (no use of quaderr.model.theory).

``jump_aware_fft`` is the brute-force spectrum of theory.md section 0: sample the wrapped error
``eps = atan2(Sin cos t - Cos sin t, Cos cos t + Sin sin t)`` on a uniform grid, find each jump by
bisection on atan2 itself, subtract it as a sawtooth, FFT the (now smooth) rest, and add back the
sawtooth's textbook series ``(J/pi) sum_n sin(n (t - t_j)) / n``.
"""

from __future__ import annotations

import numpy as np

from quaderr import Distortion


def _eps(d: Distortion, theta: np.ndarray) -> np.ndarray:
    s, c = d.signals(theta)
    ct, st = np.cos(theta), np.sin(theta)
    return np.arctan2(s * ct - c * st, c * ct + s * st)


def jump_aware_fft(
    d: Distortion, n_harmonics: int, n_samples: int = 2**14, offset: float = 0.1234567
) -> tuple[float, np.ndarray]:
    """DC and complex harmonics H_1..H_n (sine convention) of one distortion's wrapped error.

    The grid is shifted by ``offset`` grid steps so that no sample falls exactly on a jump
    of the simple test cases (theta = 0, pi/2, ...).
    """
    assert d.batch_shape == ()
    step = 2 * np.pi / n_samples
    theta = step * (np.arange(n_samples) + offset)
    eps = _eps(d, theta)
    diff = np.diff(np.concatenate([eps, eps[:1]]))
    idx = np.flatnonzero(np.abs(diff) > 0.75 * np.pi)
    # Jump size: a multiple of pi (2 pi at a crossing, pi where the curve meets the origin).
    sizes = np.pi * np.round(diff[idx] / np.pi)
    lo = theta[idx].copy()
    hi = lo + step
    left = eps[idx]
    right = eps[(idx + 1) % n_samples]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        val = _eps(d, mid)
        go_right = np.abs(val - left) < np.abs(val - right)
        lo = np.where(go_right, mid, lo)
        hi = np.where(go_right, hi, mid)
    where = 0.5 * (lo + hi)
    saw = np.zeros_like(theta)
    for t_j, j_j in zip(where, sizes, strict=True):
        saw += j_j * (0.5 - np.mod(theta - t_j, 2 * np.pi) / (2 * np.pi))
    smooth = eps - saw
    n = np.arange(1, n_harmonics + 1)
    x = np.fft.fft(smooth) / n_samples
    # Undo the grid shift: X_n(true) = X_n(fft) * e^{-i n * offset * step}.
    x_n = x[1 : n_harmonics + 1] * np.exp(-1j * n * offset * step)
    harmonics = 2j * x_n
    for t_j, j_j in zip(where, sizes, strict=True):
        harmonics = harmonics + (j_j / np.pi) * np.exp(-1j * n * t_j) / n
    return float(x[0].real), harmonics


def _eps_rows(d: Distortion, theta: np.ndarray) -> np.ndarray:
    """Wrapped error for a batch ``d`` (shape (B,)) at per-row angles ``theta`` (B, n)."""
    s, c = d.signals(theta)
    ct, st = np.cos(theta), np.sin(theta)
    return np.arctan2(s * ct - c * st, c * ct + s * st)


def jump_aware_fft_batch(
    d: Distortion, n_harmonics: int, n_samples: int = 2**14, offset: float = 0.1234567,
    rows_per_block: int = 128,
) -> tuple[np.ndarray, np.ndarray]:
    """Batched :func:`jump_aware_fft` for a 1-D batch; returns dc (B,) and H (B, n)."""
    (batch,) = d.batch_shape
    step = 2 * np.pi / n_samples
    grid = step * (np.arange(n_samples) + offset)
    n = np.arange(1, n_harmonics + 1)
    dc = np.empty(batch)
    harmonics = np.empty((batch, n_harmonics), dtype=complex)
    for r0 in range(0, batch, rows_per_block):
        r1 = min(r0 + rows_per_block, batch)
        sub = d[r0:r1]
        rows = r1 - r0
        theta = np.broadcast_to(grid, (rows, n_samples))
        eps = _eps_rows(sub, theta)
        diff = np.diff(np.concatenate([eps, eps[:, :1]], axis=1), axis=1)
        row, idx = np.nonzero(np.abs(diff) > 0.75 * np.pi)
        sizes = np.pi * np.round(diff[row, idx] / np.pi)
        lo = grid[idx].copy()
        hi = lo + step
        left = eps[row, idx]
        right = eps[row, (idx + 1) % n_samples]
        members = sub[row] if row.size else None
        for _ in range(60):
            if members is None:
                break
            mid = 0.5 * (lo + hi)
            val = _eps_rows(members, mid[:, None])[:, 0]
            go_right = np.abs(val - left) < np.abs(val - right)
            lo = np.where(go_right, mid, lo)
            hi = np.where(go_right, hi, mid)
        where = 0.5 * (lo + hi)
        smooth = eps.copy()
        for k in range(row.size):
            smooth[row[k]] -= sizes[k] * (0.5 - np.mod(grid - where[k], 2 * np.pi) / (2 * np.pi))
        x = np.fft.rfft(smooth, axis=1) / n_samples
        dc[r0:r1] = x[:, 0].real
        h = 2j * x[:, 1 : n_harmonics + 1] * np.exp(-1j * n * offset * step)
        for k in range(row.size):
            h[row[k]] += (sizes[k] / np.pi) * np.exp(-1j * n * where[k]) / n
        harmonics[r0:r1] = h
    return dc, harmonics


def converged_reference_spectrum(
    d: Distortion, n_harmonics: int, tol: float = 1e-14
) -> tuple[np.ndarray, np.ndarray]:
    """Jump-aware FFT refined until two successive grids agree to ``tol`` (radians).

    The smooth remainder's coefficients decay like |r|^n for the root r nearest the unit circle,
    so a few rows need a finer grid; this self-consistency check finds them without the theory.
    Rows still unconverged at 2^21 samples raise.
    """
    size = 2**12
    dc_prev, h_prev = jump_aware_fft_batch(d, n_harmonics, size)
    rows = np.arange(d.batch_shape[0])
    dc_out, h_out = dc_prev.copy(), h_prev.copy()
    while rows.size:
        size *= 2 if size < 2**13 else 4
        if size > 2**21:
            raise AssertionError(f"reference FFT did not converge for members {rows.tolist()}")
        block = max(1, min(128, 2**21 // size))
        dc_new, h_new = jump_aware_fft_batch(d[rows], n_harmonics, size, rows_per_block=block)
        dc_out[rows], h_out[rows] = dc_new, h_new
        change = np.maximum(
            np.abs(dc_new - dc_prev), np.max(np.abs(h_new - h_prev), axis=-1)
        )
        keep = change > tol
        rows, dc_prev, h_prev = rows[keep], dc_new[keep], h_new[keep]
    return dc_out, h_out
