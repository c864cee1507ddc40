"""Seed 000's disparity filter: Peano-Hilbert EEMD. The image becomes a 1D signal along a Hilbert
curve (neighbours stay neighbours), ensemble EMD removes its first IMFs (noise and fine detail), and
the signal goes back to 2D along the same curve.

Fast because only what is removed is computed: the first `drop` IMFs, with a fixed number of sifting
passes (the standard stopping rule can run to its 1000-pass cap), and because the sifting loop
(extrema, natural cubic-spline envelopes on an even extension of the ends) is compiled with numba."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numba import njit

SIFTS = 10
TRIALS = 8
NOISE_STD = 0.1  # of the signal's standard deviation (seed 000), not of its range
MIRROR = 2  # extrema reflected at each end


@lru_cache(maxsize=8)
def hilbert_order(n: int) -> np.ndarray:
    """Flat pixel indices (row * n + col) of an n x n image in Hilbert-curve order (n a power of 2)."""
    if n & (n - 1):
        raise ValueError(f"Hilbert curve needs a power-of-two side, not {n}")
    d = np.arange(n * n)
    x = np.zeros_like(d)
    y = np.zeros_like(d)
    t = d.copy()
    s = 1
    while s < n:
        rx = (t // 2) & 1
        ry = (t ^ rx) & 1
        swap = ry == 0
        flip = swap & (rx == 1)
        x = np.where(flip, s - 1 - x, x)
        y = np.where(flip, s - 1 - y, y)
        x, y = np.where(swap, y, x), np.where(swap, x, y)
        x += s * rx
        y += s * ry
        t //= 4
        s *= 2
    return y * n + x


@njit(cache=True, nogil=True)  # the depth service runs it beside the grid thread
def _envelope(h: np.ndarray, want_max: bool, out: np.ndarray) -> bool:
    """Natural cubic spline through h's maxima (or minima), mirrored at both ends, into `out`.
    False when there are too few extrema. Compiled: this is the inner loop of every sift."""
    n = len(h)
    idx = np.empty(n, np.int64)
    k = 0
    for i in range(1, n - 1):
        if (want_max and h[i] > h[i - 1] and h[i] >= h[i + 1]) or (
            not want_max and h[i] < h[i - 1] and h[i] <= h[i + 1]
        ):
            idx[k] = i
            k += 1
    if k < MIRROR:
        return False
    m = k + 2 * MIRROR
    x = np.empty(m)
    y = np.empty(m)
    for j in range(MIRROR):  # even extension: reflect the first and last extrema about the ends
        x[j] = -idx[MIRROR - 1 - j]
        y[j] = h[idx[MIRROR - 1 - j]]
        x[m - 1 - j] = 2 * (n - 1) - idx[k - MIRROR + j]
        y[m - 1 - j] = h[idx[k - MIRROR + j]]
    for j in range(k):
        x[MIRROR + j] = idx[j]
        y[MIRROR + j] = h[idx[j]]
    # Second derivatives of the natural spline: a tridiagonal system, Thomas algorithm.
    d2 = np.zeros(m)
    c = np.zeros(m)
    r = np.zeros(m)
    for i in range(1, m - 1):
        h0, h1 = x[i] - x[i - 1], x[i + 1] - x[i]
        rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0)
        diag = 2.0 * (h0 + h1) - h0 * c[i - 1]
        c[i] = h1 / diag
        r[i] = (rhs - h0 * r[i - 1]) / diag
    for i in range(m - 2, 0, -1):
        d2[i] = r[i] - c[i] * d2[i + 1]
    seg = 0
    for t in range(n):
        while x[seg + 1] < t:
            seg += 1
        w = x[seg + 1] - x[seg]
        b = (t - x[seg]) / w
        a = 1.0 - b
        out[t] = a * y[seg] + b * y[seg + 1] + ((a * a * a - a) * d2[seg] + (b * b * b - b) * d2[seg + 1]) * w * w / 6.0
    return True


@njit(cache=True, nogil=True)
def _imf(signal: np.ndarray, sifts: int) -> np.ndarray:
    h = signal.copy()
    upper = np.empty(len(h))
    lower = np.empty(len(h))
    for _ in range(sifts):
        if not (_envelope(h, True, upper) and _envelope(h, False, lower)):
            break
        h -= (upper + lower) / 2.0
    return h


def first_imfs(signal: np.ndarray, count: int, sifts: int = SIFTS) -> np.ndarray:
    """The first `count` IMFs of `signal`, each after a fixed number of sifting passes."""
    residue = signal.astype(float).copy()
    imfs = []
    for _ in range(count):
        h = _imf(residue, sifts)
        imfs.append(h)
        residue -= h
    return np.array(imfs)


def eemd_remove_first(signal: np.ndarray, drop: int = 2, trials: int = TRIALS, seed: int = 0) -> np.ndarray:
    """The signal without its first `drop` ensemble-mean IMFs."""
    rng = np.random.default_rng(seed)
    sigma = NOISE_STD * float(np.std(signal))
    removed = np.zeros(len(signal))
    for _ in range(trials):
        removed += first_imfs(signal + rng.normal(0, sigma, len(signal)), drop).sum(axis=0)
    return signal - removed / trials


def filter_disparity(disp: np.ndarray, drop: int = 2, trials: int = TRIALS) -> np.ndarray:
    """PH-EEMD filtering of a square power-of-two disparity image (NaNs filled from the median first)."""
    n = disp.shape[0]
    if disp.shape != (n, n):
        raise ValueError(f"PH-EEMD works on square images, not {disp.shape[1]}x{disp.shape[0]}")
    filled = np.where(np.isfinite(disp), disp, np.nanmedian(disp) if np.isfinite(disp).any() else 0.0)
    order = hilbert_order(n)
    line = filled.ravel()[order]
    out = np.empty(n * n)
    out[order] = eemd_remove_first(line, drop, trials)
    return out.reshape(n, n).astype(np.float32)
