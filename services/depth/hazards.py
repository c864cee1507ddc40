"""Beyond the seeds, what their users asked for: drop-offs, kerbs and holes in the walking corridor,
found as ground lower than the plane by more than a kerb, or ground missing where it should be seen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.depth.grid import OBSTACLE_MIN_HEIGHT_M, Ground2D

CORRIDOR_HALF_WIDTH_M = 0.6
CORRIDOR_FROM_M, CORRIDOR_TO_M = 0.5, 4.0
BAND_M = 0.25
MIN_POINTS = 12
# Stereo depth noise and a degree of plane pitch put flat ground 4-10 cm "below" the plane at 2-3 m: the depth a
# drop needs grows with range (a 12 cm kerb is still found from 2 m, a 20 cm drop from 6 m).
DROP_PER_M = 0.02


@dataclass(frozen=True)
class Drop:
    range_m: float
    depth_m: float  # how far below the plane; 0 where the ground is missing altogether
    kind: str  # "drop" (measured below the plane) or "missing" (no ground seen)


def drops(g: Ground2D, kerb_m: float, min_points: int = MIN_POINTS) -> list[Drop]:
    """Negative obstacles in the corridor, nearest first (at most one of each kind)."""
    in_corridor = (np.abs(g.right_m) < CORRIDOR_HALF_WIDTH_M) & (g.forward_m > CORRIDOR_FROM_M) \
        & (g.forward_m < CORRIDOR_TO_M)
    fwd, h = g.forward_m[in_corridor], g.height_m[in_corridor]
    edges = np.arange(CORRIDOR_FROM_M, CORRIDOR_TO_M + BAND_M / 2, BAND_M)
    band = np.digitize(fwd, edges) - 1
    n_bands = len(edges) - 1
    low = h < -(kerb_m + DROP_PER_M * fwd)
    low_counts = np.bincount(band[low], minlength=n_bands)[:n_bands]
    # Only ground (or lower) says the ground goes on: a pole or a branch near the camera is not ground seen,
    # and the ground under it, hidden below the field of view, is not missing.
    all_counts = np.bincount(band[h < OBSTACLE_MIN_HEIGHT_M], minlength=n_bands)[:n_bands]
    found: list[Drop] = []
    hits = np.flatnonzero(low_counts >= min_points)
    if len(hits):
        b = int(hits[0])
        sel = low & (band == b)
        found.append(Drop(float(fwd[sel].min()), float(-np.median(h[sel])), "drop"))
    seen = np.flatnonzero(all_counts >= min_points)
    if len(seen):
        # Ground seen, then a stretch with (almost) nothing: the ground ends (edge, hole, stairs down).
        first, last = int(seen[0]), int(seen[-1])
        for b in range(first + 1, last + 1):
            if all_counts[b] < min_points // 3 and all_counts[b - 1] >= min_points:
                found.append(Drop(float(edges[b]), 0.0, "missing"))
                break
    return sorted(found, key=lambda d: d.range_m)
