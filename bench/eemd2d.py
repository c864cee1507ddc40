"""A 2D EEMD reference for seed 000's Table 1: the same ensemble (trials, noise, IMFs removed, sifting
passes) as PH-EEMD, but with 2D extrema (8-neighbourhood) and 2D cubic envelopes (Clough-Tocher over the
scattered extrema, nearest value outside their hull). Only the bench uses it: it is the slow baseline."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CloughTocher2DInterpolator, NearestNDInterpolator
from scipy.ndimage import maximum_filter, minimum_filter

from services.depth.phemd import NOISE_STD, SIFTS, TRIALS


def _envelope(img: np.ndarray, mask: np.ndarray, grid: tuple[np.ndarray, np.ndarray]) -> np.ndarray | None:
    pts = np.argwhere(mask)
    if len(pts) < 4:
        return None
    vals = img[mask]
    surface = CloughTocher2DInterpolator(pts, vals)(*grid)
    holes = ~np.isfinite(surface)
    if holes.any():
        surface[holes] = NearestNDInterpolator(pts, vals)(grid[0][holes], grid[1][holes])
    return surface


def _imf(img: np.ndarray, grid) -> np.ndarray:
    h = img.copy()
    for _ in range(SIFTS):
        upper = _envelope(h, maximum_filter(h, 3) == h, grid)
        lower = _envelope(h, minimum_filter(h, 3) == h, grid)
        if upper is None or lower is None:
            break
        h -= (upper + lower) / 2
    return h


def eemd2d_remove_first(img: np.ndarray, drop: int = 2, trials: int = TRIALS, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    grid = tuple(np.mgrid[0 : img.shape[0], 0 : img.shape[1]])
    sigma = NOISE_STD * float(np.std(img))
    removed = np.zeros(img.shape)
    for _ in range(trials):
        residue = img + rng.normal(0, sigma, img.shape)
        for _ in range(drop):
            c = _imf(residue, grid)
            removed += c
            residue -= c
    return img - removed / trials
