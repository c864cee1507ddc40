"""What stands up off the ground across the camera's whole view, as compact groups, for tracking over the ground.

The walking corridor (corridor.py) sees what comes head-on; people passing a metre or three beside the walker, or
crossing their path, are outside it, and the motion path sees little of one walking along the line of sight. Here
the pair's disparity over the view, from `near_m` to `far_m`, is kept where it stands 0.4 to 2.1 m above the level
ground, and binned by image column and disparity: a u-disparity map (Labayrade et al. 2002, Hu and Uchimura 2005).
There a thing standing at one range is a short horizontal run, and a wall or a parked car seen along its side is
a long slanted one, because its disparity changes along its length. Each connected cluster of the map is a group;
one as compact as a person or a cyclist (at most `max_width_m` across, `max_depth_m` along the line of sight) is a
fix, with the bearing of its middle column and the range of its median disparity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from wayfinder.domain.ground_plane import GroundPlane
from wayfinder.domain.stereo import Intrinsics

# Block matching widens a silhouette by about its block: a 0.15 m pole at 7 m, 4.5 px wide, matches over 9.
FATTENING_PX = 4.0


@dataclass(frozen=True)
class ViewConfig:
    near_m: float = 2.0  # depth's grid is sure of what is nearer; the overlap keeps a track going
    far_m: float = 8.0  # 3.1 px at 320 px and 12 cm: 0.25 m of range per 0.1 px of noise
    beyond_m: float = 10.0  # points are taken this far (a group just inside far_m keeps its far half of noise)
    min_height_m: float = 0.4  # above the level ground at the walker's feet ...
    # ... and this much more per metre ahead: a street that climbs 5 % (Monaco's do), or a head nodded down 3
    # degrees, lifts the ground 0.45 m at 9 m, and that strip of ground, always 9 m ahead, walks with the walker.
    rise_per_m: float = 0.05
    max_height_m: float = 2.1
    column_bin_px: int = 4  # 0.1 m at 7 m
    disparity_bin_px: float = 0.5  # twice the disparity's noise
    # A u-disparity cell counts when its points cover this much height in its columns (a person 0.9 m in each of the
    # two bins their depth falls in, at any range): the mixed pixels on a silhouette's edge, between a person and
    # the street behind them, cover a few tenths and would join the two into one cluster.
    min_cell_height_m: float = 0.3
    min_area_m2: float = 0.15  # a person's front is about 0.7 m2, half of it matched
    max_width_m: float = 1.2  # a person with a bag, a pram, a cyclist seen head-on
    # Narrower is a pole, a bollard or a sign's post: never what walks, and so thin that its few matched pixels
    # read a pixel off now and then (a pole 8-10 m ahead read as receding at 2.4 m/s).
    min_width_m: float = 0.3
    edge_px: int = 12  # a group nearer the matched view's edge than this is cut by it (see groups_in_view)
    max_depth_m: float = 2.0  # a cyclist seen from the side is 1.8 m long; a wall or a car's side is longer


@dataclass(frozen=True)
class ViewGroup:
    bearing_deg: float  # positive right of the camera's forward direction
    range_m: float  # over the ground, from the camera's foot
    width_m: float


def view_bounds(k: Intrinsics, width_px: int, height_px: int, plane: GroundPlane, c: ViewConfig) -> tuple[int, ...]:
    """Pixel bounds (x0, y0, x1, y1, exclusive) of the view from `near_m` on: every column, from the image's top to
    the ground's row at `near_m`."""
    forward, _ = plane.axes()
    ground = forward * c.near_m - np.asarray(plane.normal) * plane.height_m
    bottom = k.cy + k.fy * ground[1] / ground[2] if ground[2] > 0 else height_px
    return 0, 0, width_px, int(np.clip(math.ceil(bottom), 2, height_px))


def groups_in_view(
    disparity_px: np.ndarray, bounds: tuple[int, ...], k: Intrinsics, plane: GroundPlane, c: ViewConfig
) -> list[ViewGroup]:
    """The compact groups standing in the view, nearest first, from the disparity over `bounds` (NaN or <= 0: no
    match)."""
    x0, y0 = bounds[0], bounds[1]
    rows, cols = np.nonzero(np.isfinite(disparity_px) & (disparity_px > 0))
    if not len(rows) or k.baseline_m <= 0:
        return []
    # The columns matched at all: the first ones (no room to their left for the search) never are. A group cut by
    # either edge shows only a part of a thing, whose middle slides along it as the walker moves (a parked car's
    # side, seen at the edge, read as receding at 3 m/s).
    first_col, last_col = int(cols.min()) + x0, int(cols.max()) + x0
    d = disparity_px[rows, cols]
    rows, cols = rows + y0, cols + x0
    f_b = k.fx * k.baseline_m
    z = f_b / d
    points = np.stack([(cols - k.cx) * z / k.fx, (rows - k.cy) * z / k.fy, z], axis=1)
    forward_axis, right_axis = plane.axes()
    height = points @ np.asarray(plane.normal) + plane.height_m
    forward = points @ forward_axis
    # Not the street beyond: there a degree of head nod lifts the ground into the band, and the distant blob it
    # makes joins anyone in front of it through their silhouette's mixed pixels.
    keep = (
        (height >= c.min_height_m + c.rise_per_m * forward)
        & (height <= c.max_height_m)
        & (forward >= c.near_m)
        & (forward <= c.beyond_m)
    )
    if not keep.any():
        return []
    d, z, rows, cols = d[keep], z[keep], rows[keep], cols[keep]
    area = z * z / (k.fx * k.fy)  # each pixel's surface at its range
    u = cols // c.column_bin_px
    v = np.floor(d / c.disparity_bin_px).astype(np.intp)
    cells = np.zeros((int(v.max()) + 1, int(u.max()) + 1))
    np.add.at(cells, (v, u), z / (k.fy * c.column_bin_px))  # each pixel's height, shared by the cell's columns
    count, labels = cv2.connectedComponents((cells >= c.min_cell_height_m).astype(np.uint8), connectivity=8)
    member = labels[v, u]
    groups = []
    for label in range(1, count):
        mine = member == label
        if area[mine].sum() < c.min_area_m2:
            continue
        disparity = float(np.median(d[mine]))
        depth = f_b / disparity
        if depth > c.far_m:
            continue
        if cols[mine].min() < first_col + c.edge_px or cols[mine].max() > last_col - c.edge_px:
            continue
        bins = np.unique(v[mine])
        # A thing at one range spans the bins of its own depth and one more each way of noise; a wall or a car's
        # side seen along it spans many more.
        allowed = math.ceil(c.max_depth_m * f_b / (depth * depth) / c.disparity_bin_px) + 2
        across = np.percentile(cols[mine], (5, 95))
        width_m = max(0.0, float(across[1] - across[0]) - FATTENING_PX) * depth / k.fx
        if bins[-1] - bins[0] + 1 > allowed or not c.min_width_m <= width_m <= c.max_width_m:
            continue
        uc, vc = float(np.median(cols[mine])), float(np.median(rows[mine]))
        point = np.array([(uc - k.cx) * depth / k.fx, (vc - k.cy) * depth / k.fy, depth])
        f, r = float(point @ forward_axis), float(point @ right_axis)
        groups.append(ViewGroup(math.degrees(math.atan2(r, f)), math.hypot(r, f), width_m))
    return sorted(groups, key=lambda g: g.range_m)
