"""The polar cumulative grid (seed 002 §4.1, §4.3): points above the ground plane and below the height
limit, projected onto the plane and counted per bin; bins under the point threshold are empty."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from services.depth.ground import Plane
from wayfinder.domain.polar_grid import Layout

OBSTACLE_MIN_HEIGHT_M = 0.12  # above the RANSAC inlier band: not ground
# Stereo depth error grows with range (and a 0.5-degree plane error is 3.5 cm at 4 m): the minimum
# height of an obstacle point rises with it, or the far band fills with ground noise.
OBSTACLE_HEIGHT_PER_M = 0.05
HEAD_LEVEL_M = 1.2  # a white cane does not find what is higher
# "Nothing below" needs the space below to have been seen: ground (or anything low) in the same sector no
# farther than this beyond the obstacle. Close up, a wall's or a car's lower part is below the field of view
# and only its top is seen; that is not a head-level obstacle.
LOW_SEEN_M, LOW_SEEN_BEYOND_M = 0.5, 0.5
# Beside the seed's point threshold, a bin needs points covering this much surface (each point stands for its
# pixel footprint at its depth). Close up a point is a few square millimetres: a patch of mismatched disparities
# (a brick wall's period aliased into the disparity search) is hundreds of points there but a hand's breadth.
MIN_BIN_AREA_M2 = 0.02
SEED_THRESHOLD_POINTS = 500  # seed 002: at 640x480
SEED_PIXELS = 640 * 480
# A bin's range is that of its nearest surface, not its nearest point: the nearest run of a share of the point
# threshold within NEAREST_DEPTH_M, spanning NEAREST_RISE_M of height, ranged at its first quarter. Stray matches in
# front of a thing (a row of a zebra's stripes matched a period off, a thing's disparity carried along the rows
# beside its top into the far ground's) were 5-50 points 0.5-1.2 m nearer than the pole or the person they lay
# beside, in a run of one or two image rows (heights within 5 cm), and the nearest was the bin's range: "obstacle
# ahead 2.5 m" for a person at 3.3. A horizontal run is what stereo cannot range anyway (no disparity along a
# horizontal edge). A bin with no such surface keeps its nearest point.
NEAREST_SHARE, NEAREST_DEPTH_M, NEAREST_RISE_M = 0.5, 0.3, 0.1


def point_threshold(width_px: int, height_px: int, step: int) -> int:
    """The seed's 500-point threshold, scaled with resolution and the point subsampling."""
    return max(3, round(SEED_THRESHOLD_POINTS * width_px * height_px / SEED_PIXELS / (step * step)))


@dataclass(frozen=True)
class Ground2D:
    """Points in the ground frame: forward and right along the plane, height above it."""

    forward_m: np.ndarray
    right_m: np.ndarray
    height_m: np.ndarray

    @property
    def range_m(self) -> np.ndarray:
        return np.hypot(self.forward_m, self.right_m)

    @property
    def azimuth_deg(self) -> np.ndarray:
        return np.degrees(np.arctan2(self.right_m, self.forward_m))


def to_ground(points: np.ndarray, plane: Plane) -> Ground2D:
    n = plane.normal
    forward = np.array([0.0, 0.0, 1.0]) - n[2] * n
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, n)
    foot = -plane.offset_m * n  # the camera's foot on the plane; ranges are measured from it
    rel = points - foot
    return Ground2D(rel @ forward, rel @ right, plane.height(points))


@dataclass(frozen=True)
class BinCounts:
    layout: Layout
    body: np.ndarray  # (sectors, bands) points from the obstacle minimum to HEAD_LEVEL_M
    head: np.ndarray  # points from HEAD_LEVEL_M to the height limit
    nearest_m: np.ndarray  # range of the nearest surface of such points per bin (NEAREST_SHARE; inf if none)
    threshold: int
    confirmed: np.ndarray | None = None  # bins allowed to be occupied (see Persistence); None: all
    below_seen: np.ndarray | None = None  # bins whose space below head level was in view (LOW_SEEN_M); None: all
    area_m2: np.ndarray | None = None  # surface the bin's points cover (MIN_BIN_AREA_M2); None: not measured
    held: np.ndarray | None = None  # bins occupied from the frames before (see Persistence); None: none

    @property
    def count(self) -> np.ndarray:
        return self.body + self.head

    @property
    def over(self) -> np.ndarray:
        """Over the point threshold (and the area, where measured) in this frame."""
        over = self.count >= self.threshold
        return over if self.area_m2 is None else over & (self.area_m2 >= MIN_BIN_AREA_M2)

    @property
    def occupied(self) -> np.ndarray:
        occupied = self.over if self.confirmed is None else self.over & self.confirmed
        return occupied if self.held is None else occupied | self.held

    @property
    def head_only(self) -> np.ndarray:
        """Occupied by what hangs at head height with nothing below: what the cane misses."""
        hangs = self.occupied & (self.head >= self.threshold) & (self.body < self.threshold)
        return hangs if self.below_seen is None else hangs & self.below_seen


class Persistence:
    """A bin over the threshold in one frame only is stereo speckle more often than an obstacle: a bin counts
    when it is over the threshold in two frames running, or at once when over STRONG_FACTOR times it (a near,
    large object costs no frame of delay). Beyond FAR_M a bin counts only after FAR_FRAMES running, however strong:
    there the ground 4-5 m off, misread by 2 px of disparity (1.5 m of range at that distance), rises 0.3-0.8 m
    over the plane in a patch as large as an obstacle's, in one frame out of 50 at a kerb or on a crossing (dark,
    smooth asphalt), and each such frame was an "obstacle ahead" beep: 22.8 false cues a minute at crossing_car's
    crossing. Two frames more there cost 0.13 s at 15 Hz, 13 cm at walking pace, of at least 2 m of warning.
    And an obstacle last seen within NEAR_HOLD_M does not vanish in a few frames: it has come too near to match
    (within half the search's nearest range, about 0.2 m, or out of one camera's view), where a passer-by walking
    into the user, or a trunk brushed past, leaves no match. Its bin stays occupied at its last range for
    NEAR_HOLD_FRAMES."""

    STRONG_FACTOR = 2
    FAR_M, FAR_FRAMES = 2.0, 3
    NEAR_HOLD_M = 0.8
    NEAR_HOLD_FRAMES = 3  # 0.2 s at 15 Hz: at walking pace, 25 cm

    def __init__(self) -> None:
        self._running: np.ndarray | None = None  # frames running each bin has been over the threshold
        self._near_m: np.ndarray | None = None  # nearest range of last frame's occupied bins (inf elsewhere)
        self._held_frames: np.ndarray | None = None

    def confirm(self, counts: BinCounts) -> BinCounts:
        over = counts.over
        if (
            self._running is None
            or self._near_m is None
            or self._held_frames is None
            or self._running.shape != over.shape
        ):
            self._running, self._near_m = np.zeros(over.shape, int), np.full(over.shape, np.inf)
            self._held_frames = np.zeros(over.shape, int)
        self._running = np.where(over, self._running + 1, 0)
        far = np.asarray(counts.layout.range_edges_m[:-1])[None, :] >= self.FAR_M
        near_confirmed = (self._running >= 2) | (counts.count >= self.STRONG_FACTOR * counts.threshold)
        confirmed = replace(counts, confirmed=np.where(far, self._running >= self.FAR_FRAMES, near_confirmed))
        seen = confirmed.occupied
        held = ~seen & (self._near_m < self.NEAR_HOLD_M) & (self._held_frames < self.NEAR_HOLD_FRAMES)
        self._held_frames = np.where(held, self._held_frames + 1, 0)
        nearest_m = np.where(held, self._near_m, counts.nearest_m)
        self._near_m = np.where(seen | held, nearest_m, np.inf)
        return replace(confirmed, held=held, nearest_m=nearest_m)


def obstacle_points(g: Ground2D, height_limit_m: float) -> np.ndarray:
    """Mask of the points that belong to obstacles: above the ground's noise, below the height limit."""
    floor = np.maximum(OBSTACLE_MIN_HEIGHT_M, 0.05 + OBSTACLE_HEIGHT_PER_M * g.range_m)
    return (g.height_m > floor) & (g.height_m < height_limit_m)


def accumulate(
    g: Ground2D, layout: Layout, height_limit_m: float, threshold: int, point_area_m2: np.ndarray | None = None
) -> BinCounts:
    """Per-bin counts; `point_area_m2` (one per point: its pixel footprint) adds the area test."""
    keep = obstacle_points(g, height_limit_m)
    sector, band = layout.bin_of(g.azimuth_deg[keep], g.range_m[keep])
    inside = sector >= 0
    sector, band = sector[inside], band[inside]
    heights, ranges = g.height_m[keep][inside], g.range_m[keep][inside]
    shape = (layout.sectors, layout.ranges)
    flat = sector * layout.ranges + band
    size = shape[0] * shape[1]
    head = heights >= HEAD_LEVEL_M
    body_counts = np.bincount(flat[~head], minlength=size).reshape(shape)
    head_counts = np.bincount(flat[head], minlength=size).reshape(shape)
    points = max(3, round(NEAREST_SHARE * threshold))
    nearest = _nearest_surface_m(flat, ranges, heights, size, points).reshape(shape)
    low = g.height_m < LOW_SEEN_M
    low_sector, _ = layout.bin_of(g.azimuth_deg[low], g.range_m[low])
    nearest_low = np.full(layout.sectors, np.inf)
    np.minimum.at(nearest_low, low_sector[low_sector >= 0], g.range_m[low][low_sector >= 0])
    below_seen = nearest_low[:, None] <= nearest + LOW_SEEN_BEYOND_M
    area = (
        None
        if point_area_m2 is None
        else np.bincount(flat, weights=point_area_m2[keep][inside], minlength=size).reshape(shape)
    )
    return BinCounts(layout, body_counts, head_counts, nearest, threshold, below_seen=below_seen, area_m2=area)


def _nearest_surface_m(flat: np.ndarray, ranges: np.ndarray, heights: np.ndarray, size: int, points: int) -> np.ndarray:
    """Per bin, the range of the first quarter of the nearest run of `points` of its points within NEAREST_DEPTH_M
    that spans NEAREST_RISE_M of height; where there is none, the nearest point's (inf for an empty bin)."""
    order = np.argsort(flat * (1.0 + ranges.max(initial=0.0)) + ranges)  # by bin, then by range
    f, r, h = flat[order], ranges[order], heights[order]
    nearest = np.full(size, np.inf)
    first = np.r_[True, f[1:] != f[:-1]] if len(f) else np.zeros(0, bool)
    nearest[f[first]] = r[first]
    i = np.arange(max(0, len(f) - points + 1))
    j = i + points - 1
    dense = i[(f[j] == f[i]) & (r[j] - r[i] <= NEAREST_DEPTH_M)]
    dense_bin = f[dense]
    for b in np.unique(dense_bin):
        # Nearest first; the first dense run is a surface but where stray rows lie in front of one.
        start = next((k for k in dense[dense_bin == b] if np.ptp(h[k : k + points]) >= NEAREST_RISE_M), None)
        if start is not None:
            nearest[b] = r[start + points // 4]  # the surface's front, past a stray point or two before it
    return nearest
