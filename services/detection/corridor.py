"""What stands in the walking corridor beyond depth's grid, one fix a frame, for tracking over the ground.

A person walking head-on at 1.4 m/s closes on a walker at 2.4 m/s. Depth's grid ends at 4 m: 1.7 s before contact,
too late to step aside (crowded_walkway: hit in 3 of 3 runs). Optical flow hardly tells them from the background
there: a head-on mover only grows, a few tenths of a pixel a frame more than what stands at its range. Its range
falling faster than the walker walks does tell, so the pair's disparity is matched over the part of the image where
the corridor lies from `near_m` to `far_m`, its points above the ground and within the corridor's half width kept,
and each group of them along it is a fix. Tracked over the ground like the other class-agnostic paths, a
static thing there keeps no velocity, and one coming toward the user is known to move 2-3 s before the grid reaches
it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wayfinder.domain.ground_plane import GroundPlane
from wayfinder.domain.stereo import Intrinsics

# Points are taken this far beyond `far_m` and the group's range is held to it: cut at `far_m` itself, a group there
# keeps only the near half of its noise and reads near (a person at 7 m at 6.2 m, with `far_m` 6.5).
BEYOND_FAR = 1.5


@dataclass(frozen=True)
class CorridorConfig:
    half_width_m: float = 0.75  # two bodies' radii and a margin: what is nearer the walk's line than this meets it
    near_m: float = 3.0  # depth's grid covers what is nearer (its bins to 4 m); the overlap keeps a track going
    far_m: float = 8.0  # 3.1 px of disparity at 320 px and 12 cm: a range to +-0.6 m
    # Above the ground by this much: a 2-degree error in the camera's pitch lifts the ground 0.35 m at 10 m.
    min_height_m: float = 0.4
    max_height_m: float = 2.1
    disparity_bin_px: float = 0.5  # twice the disparity's noise
    # A group needs this much matched surface: a person's front is about 0.7 m2, half of it matched.
    min_area_m2: float = 0.15
    # A group wider than this across the corridor is a wall, a bench or a parked car cut by the corridor's edges,
    # not a thing that comes: its middle slides along it as the corridor sweeps across it with the head (on
    # straight_sidewalk, a bench edged round read as coming at 1.4 m/s, and "step right" was said).
    max_width_m: float = 1.0


@dataclass(frozen=True)
class CorridorFix:
    bearing_deg: float  # positive right of the camera's forward direction
    range_m: float  # over the ground, from the camera's foot


def strip_bounds(
    k: Intrinsics, width_px: int, height_px: int, plane: GroundPlane, c: CorridorConfig
) -> tuple[int, int, int, int]:
    """Pixel bounds (x0, y0, x1, y1, exclusive) of the corridor from `near_m` on: from the image's top to the ground's
    row at `near_m`, and the columns of the half width at `near_m`."""
    forward, _ = plane.axes()
    n = np.asarray(plane.normal)
    ground = forward * c.near_m - n * plane.height_m  # the corridor's near end on the ground, in the camera frame
    bottom = k.cy + k.fy * ground[1] / ground[2] if ground[2] > 0 else height_px
    half = k.fx * c.half_width_m / c.near_m
    x0 = int(np.clip(math.floor(k.cx - half), 0, width_px - 2))
    x1 = int(np.clip(math.ceil(k.cx + half) + 1, x0 + 2, width_px))
    return x0, 0, x1, int(np.clip(math.ceil(bottom), 2, height_px))


def groups_in_corridor(
    disparity_px: np.ndarray,
    bounds: tuple[int, int, int, int],
    k: Intrinsics,
    plane: GroundPlane,
    c: CorridorConfig,
) -> list[CorridorFix]:
    """The groups of points in the corridor, nearest first, from the disparity over `bounds` (NaN or <= 0: no
    match): each with `min_area_m2` of surface or more, apart in disparity. All of them, not the nearest alone: when
    the nearest leaves the corridor (the walk bends past a bench), the next one is a fix of its own, not the same
    track jumping metres toward the walker (a "vehicle approaching" on a walk where nothing moves)."""
    x0, y0, _, _ = bounds
    rows, cols = np.nonzero(np.isfinite(disparity_px) & (disparity_px > 0))
    if not len(rows) or k.baseline_m <= 0:
        return []
    d = disparity_px[rows, cols]
    rows, cols = rows + y0, cols + x0
    z = k.fx * k.baseline_m / d
    points = np.stack([(cols - k.cx) * z / k.fx, (rows - k.cy) * z / k.fy, z], axis=1)
    forward_axis, right_axis = plane.axes()
    height = points @ np.asarray(plane.normal) + plane.height_m
    forward, right = points @ forward_axis, points @ right_axis
    keep = (
        (height >= c.min_height_m)
        & (height <= c.max_height_m)
        & (np.abs(right) <= c.half_width_m)
        & (forward >= c.near_m)
        & (forward <= c.far_m * BEYOND_FAR)
    )
    if not keep.any():
        return []
    d, z, rows, cols, right = d[keep], z[keep], rows[keep], cols[keep], right[keep]
    area = z * z / (k.fx * k.fy)  # each pixel's surface at its range
    bins = np.floor(d / c.disparity_bin_px).astype(np.intp)
    per_bin = np.bincount(bins, weights=area)
    window = np.convolve(per_bin, np.ones(3), mode="same")  # a bin and its neighbours: a group's depth spread
    fixes = []
    start = len(per_bin) - 1
    while True:
        enough = np.flatnonzero(window[: start + 1] >= c.min_area_m2)
        if not len(enough):
            return fixes
        # A group's peak: from the largest disparity with enough surface around it, on while the surface grows (a
        # group's near tail is noise, and its median there reads it half a metre near at 6 m).
        peak = int(enough[-1])
        while peak > 0 and per_bin[peak - 1] > per_bin[peak]:
            peak -= 1
        group = np.abs(bins - peak) <= 1
        disparity = float(np.median(d[group]))
        u, v, depth = float(np.median(cols[group])), float(np.median(rows[group])), k.fx * k.baseline_m / disparity
        point = np.array([(u - k.cx) * depth / k.fx, (v - k.cy) * depth / k.fy, depth])
        f, r = float(point @ forward_axis), float(point @ right_axis)
        if f > c.far_m:
            return fixes
        across = np.percentile(right[group], (10, 90))
        if across[1] - across[0] <= c.max_width_m:
            fixes.append(CorridorFix(math.degrees(math.atan2(r, f)), math.hypot(r, f)))
        start = peak - 3  # past this group's bins and the next one's near neighbour
