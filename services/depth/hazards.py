"""Beyond the seeds, what their users asked for: drop-offs, kerbs and holes in the walking corridor,
found as ground lower than the plane by more than a kerb, or ground missing where it should be seen."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from services.depth.grid import OBSTACLE_MIN_HEIGHT_M, Ground2D

CORRIDOR_HALF_WIDTH_M = 0.6
# Ground lower than the plane is a drop only where the feet go: the body's half-width (0.25 m) and a margin. A
# kerb alongside the walk, 0.4-0.5 m to the left, lowered the corridor's outer strip in every band, and "urgent kerb
# ahead 1.5 m" came every few seconds on a straight sidewalk (issue 16: false kerb cues on flat ground).
PATH_HALF_WIDTH_M = 0.35
CORRIDOR_FROM_M, CORRIDOR_TO_M = 0.5, 4.0
BAND_M = 0.25
MIN_POINTS = 12
# Stereo depth noise and a degree of plane pitch put flat ground 4-10 cm "below" the plane at 2-3 m: the depth a
# drop needs grows with range, 1 cm per metre (a 12 cm kerb is found anywhere in the corridor's 4 m; the share
# and two-band tests below keep the noise out).
DROP_PER_M = 0.01
# Depth noise grows with range and its tail reaches 15-20 cm at 3 m on flat ground at 320x240: a dozen low points
# is noise, not a drop. Ground that does drop lowers most of a band, a hole half the corridor's width half of it.
# Shares are taken in strips across the path (see PATH_HALF_WIDTH_M), so a kerb crossing one side of it still counts.
# A pothole shorter than two bands (50 cm) is left to the cane.
LOW_SHARE = 0.4
STRIPS = 2


@dataclass(frozen=True)
class Drop:
    range_m: float
    depth_m: float  # how far below the plane; 0 where the ground is missing altogether
    kind: str  # "drop" (measured below the plane) or "missing" (no ground seen)


def drops(g: Ground2D, kerb_m: float, min_points: int = MIN_POINTS) -> list[Drop]:
    """Negative obstacles in the corridor, nearest first (at most one of each kind)."""
    in_corridor = (
        (np.abs(g.right_m) < CORRIDOR_HALF_WIDTH_M) & (g.forward_m > CORRIDOR_FROM_M) & (g.forward_m < CORRIDOR_TO_M)
    )
    fwd, h = g.forward_m[in_corridor], g.height_m[in_corridor]
    edges = np.arange(CORRIDOR_FROM_M, CORRIDOR_TO_M + BAND_M / 2, BAND_M)
    band = np.digitize(fwd, edges) - 1
    n_bands = len(edges) - 1
    right = g.right_m[in_corridor]
    strip = np.minimum(((right / PATH_HALF_WIDTH_M + 1) / 2 * STRIPS).astype(int), STRIPS - 1)
    in_path = np.abs(right) < PATH_HALF_WIDTH_M
    cell = np.where((band < n_bands) & in_path, band * STRIPS + strip, n_bands * STRIPS)
    low = h < -(kerb_m + DROP_PER_M * fwd)
    # Only ground (or lower) says the ground goes on: a pole or a branch near the camera is not ground seen,
    # and the ground under it, hidden below the field of view, is not missing.
    ground = h < OBSTACLE_MIN_HEIGHT_M
    low_cells = np.bincount(cell[low], minlength=n_bands * STRIPS + 1)[:-1].reshape(n_bands, STRIPS)
    ground_cells = np.bincount(cell[ground], minlength=n_bands * STRIPS + 1)[:-1].reshape(n_bands, STRIPS)
    all_counts = np.bincount(np.minimum(band[ground], n_bands), minlength=n_bands + 1)[:-1]
    found: list[Drop] = []
    low_cell = (low_cells >= min_points) & (low_cells >= LOW_SHARE * ground_cells)
    # Beyond a drop the ground stays low (a road, a pit's floor); noise lowers one band, not the next.
    stays_low = np.zeros_like(low_cell)
    stays_low[:-1] = low_cell[1:]
    hits = np.flatnonzero((low_cell & stays_low).any(axis=1))
    if len(hits):
        b = int(hits[0])
        sel = low & (band == b) & in_path
        found.append(Drop(float(fwd[sel].min()), float(-np.median(h[sel])), "drop"))
    seen = np.flatnonzero(all_counts >= min_points)
    if len(seen):
        # Ground seen, then a stretch with (almost) nothing: the ground ends (edge, hole, stairs down).
        # One band is not enough: SGBM's sub-pixel disparities crowd near whole pixels, which at 320x240 leaves
        # 2.8-3.1 m (8-9 px) all but empty on flat ground.
        first, last = int(seen[0]), int(seen[-1])
        empty = all_counts < min_points // 3
        for b in range(first + 1, min(last + 1, n_bands - 1)):
            if empty[b] and empty[b + 1] and all_counts[b - 1] >= min_points:
                found.append(Drop(float(edges[b]), 0.0, "missing"))
                break
    return sorted(found, key=lambda d: d.range_m)
