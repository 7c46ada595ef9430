"""Independent reference computations for the tests (no use of quaderr.theory).

``jump_aware_fft`` is the brute-force spectrum of theory.md section 0: sample the wrapped error
``eps = atan2(Sin cos t - Cos sin t, Cos cos t + Sin sin t)`` on a uniform grid, find each jump by
bisection on atan2 itself, subtract it as a sawtooth, FFT the (now smooth) rest, and add back the
sawtooth's textbook series ``(J/pi) sum_n sin(n (t - t_j)) / n``.
"""

from __future__ import annotations

import numpy as np

from quaderr import Distortion


def brute_error(d: Distortion, theta: np.ndarray) -> np.ndarray:
    """The wrapped error by definition, evaluated with plain numpy (no quaderr kernels)."""
    s, c = d.signals(theta)
    return np.arctan2(s, c) - theta - 2 * np.pi * np.round((np.arctan2(s, c) - theta) / (2 * np.pi))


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
