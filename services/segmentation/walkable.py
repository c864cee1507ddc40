"""Seed 001's walkable area and path rectification (§3.2, Fig. 7) from one frame's segmentation.

1. Filter: a pixel whose winning class is less sure than `probability_min` is void.
2. Walkable = pavement, and zebra crossings found by their stripes on the road (crossings.py); a morphological
   opening removes specks and hair-thin links.
3. The region: of the walkable clusters touching the image's bottom edge (the ground nearest the feet), the one
   nearest the bottom centre. A pavement across the road, or one seen past a car, is not reachable: not walkable.
4. Polar form: ground points on rays from the camera's foot (every `ray_step_deg` across the view, every
   `range_step_m` out to `max_range_m`) are looked up in the region; a ray's walkable range ends where
   `gap_samples` in a row are not walkable (an obstacle's foot, the kerb), 0 when its nearest ground is not.
5. Rectified bearing: of the rays walkable for at least `clear_m` whose neighbours are too (a ray's width of
   margin, so the walker is not led along the kerb's very edge), the one nearest the route's bearing. Off the
   region altogether (on the road), the bearing of the nearest walkable ground instead, to get back onto it."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from services.segmentation.crossings import crossing_mask
from services.segmentation.labels import PAVEMENT, ROAD, VOID
from wayfinder.domain.ground_plane import Camera, GroundPlane, PolarSamples, ground_to_pixels


@dataclass(frozen=True)
class WalkableConfig:
    probability_min: float = 0.5
    opening_px: int = 5
    ray_step_deg: float = 5.0
    range_step_m: float = 0.25
    max_range_m: float = 10.0
    gap_samples: int = 2
    clear_m: float = 4.0
    corridor_half_m: float = 0.5  # the walking corridor straight ahead, for the walkable share and road ahead
    # Road ahead: the nearest row of the corridor at least this share road, and the next one too (a road across
    # the way). Any road in the corridor said "road ahead, 3 metres" on a straight sidewalk with the road 1.1 m to
    # the side: the head turned 10-20 degrees toward it, or a few misread pixels at the corridor's edge.
    road_across_share: float = 0.5
    corridor_m: float = 5.0
    feet_rows: float = 0.08  # the bottom share of rows and middle share of columns read as "underfoot"
    feet_columns: float = 0.3


@dataclass(frozen=True)
class Walkable:
    walkable: np.ndarray  # HxW bool, every walkable pixel (step 2)
    region: np.ndarray  # HxW bool, the reachable one (step 3)
    crossing: np.ndarray  # HxW bool, zebra crossings found
    road: np.ndarray  # HxW bool, road outside the crossings
    bearings_deg: np.ndarray
    ranges_m: np.ndarray  # walkable range per bearing
    end_labels: np.ndarray  # per bearing, the label where its walkable range ends (VOID: unsure, or out of view)
    route_bearing_deg: float
    rectified_bearing_deg: float
    on_pedestrian_surface: bool
    walkable_fraction: float
    road_ahead_range_m: float  # 0: none in the corridor
    road_edge_range_m: float  # 0: no road in view
    road_edge_bearing_deg: float
    crossing_range_m: float  # 0: none in the region

    @property
    def crossing_in_view(self) -> bool:
        return self.crossing_range_m > 0

    def range_at(self, bearing_deg: float) -> float:
        return float(self.ranges_m[np.argmin(np.abs(self.bearings_deg - bearing_deg))])


def filtered(labels: np.ndarray, probability: np.ndarray, probability_min: float) -> np.ndarray:
    return np.where(probability >= probability_min, labels, VOID).astype(np.uint8)


def opened(mask: np.ndarray, size_px: int) -> np.ndarray:
    if size_px <= 1:
        return mask
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size_px, size_px))
    return cv2.morphologyEx(mask.astype(np.uint8), cv2.MORPH_OPEN, kernel) > 0


def nearest_region(mask: np.ndarray) -> np.ndarray:
    """The cluster of `mask` touching the bottom row nearest its centre column (empty if none touches it)."""
    n, components = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    bottom = components[-1]
    columns = np.nonzero(bottom)[0]
    if n < 2 or columns.size == 0:
        return np.zeros(mask.shape, bool)
    centre = (mask.shape[1] - 1) / 2
    return components == bottom[columns[np.argmin(np.abs(columns - centre))]]


def ray_ranges(
    samples: PolarSamples, walkable: np.ndarray, gap_samples: int, labels: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Per bearing, how far the walkable samples reach before gap_samples non-walkable ones in a row, and the
    label of the first of those (VOID where the ray leaves the view first, or without `labels`)."""
    value = walkable[samples.v, samples.u] & samples.inside
    out = np.zeros(len(samples.bearings_deg))
    ends = np.full(len(out), VOID, np.uint8)
    for b in range(len(out)):
        seen = np.nonzero(samples.inside[b])[0]
        if seen.size == 0 or not value[b, seen[0]]:
            continue
        ok = value[b, seen]
        run = np.convolve(~ok, np.ones(gap_samples, int), mode="valid") >= gap_samples
        end = int(np.argmax(run)) if run.any() else ok.size
        last = seen[:end][ok[:end]]
        out[b] = samples.ranges_m[last[-1]] if last.size else 0.0
        if labels is not None and end < ok.size:
            ends[b] = labels[samples.v[b, seen[end]], samples.u[b, seen[end]]]
    return out, ends


def nearest_sample(samples: PolarSamples, mask: np.ndarray) -> tuple[float, float]:
    """(range, bearing) of the nearest polar sample on `mask`; (0, 0) when none is."""
    hit = mask[samples.v, samples.u] & samples.inside
    if not hit.any():
        return 0.0, 0.0
    ranges = np.where(hit, samples.ranges_m[None, :], np.inf)
    b, r = np.unravel_index(np.argmin(ranges), ranges.shape)
    return float(samples.ranges_m[r]), float(samples.bearings_deg[b])


def rectify(bearings_deg: np.ndarray, ranges_m: np.ndarray, route_bearing_deg: float, clear_m: float) -> float:
    """The clear bearing with clear neighbours nearest the route's (any clear one where none has both); the
    route's own where it lies outside the view or nothing is clear (nothing seen to correct it by)."""
    step = float(bearings_deg[1] - bearings_deg[0]) if len(bearings_deg) > 1 else 1.0
    if not bearings_deg[0] - step / 2 <= route_bearing_deg <= bearings_deg[-1] + step / 2:
        return route_bearing_deg
    clear = ranges_m >= clear_m
    if not clear.any():
        return route_bearing_deg
    padded = np.pad(clear, 1, mode="edge")  # the view's edge rays: their one neighbour
    margin = clear & padded[:-2] & padded[2:]
    clear = margin if margin.any() else clear
    candidates = bearings_deg[clear]
    best = np.argmin(np.abs(candidates - route_bearing_deg) + 1e-6 * np.abs(candidates))
    return float(candidates[best])


def analyse(
    bgr: np.ndarray,
    labels: np.ndarray,
    probability: np.ndarray,
    camera: Camera,
    plane: GroundPlane,
    route_bearing_deg: float = 0.0,
    config: WalkableConfig = WalkableConfig(),
) -> Walkable:
    """One frame: labels and probabilities at the frame's size (camera is the frame's), ground plane, route."""
    c = config
    sure = filtered(labels, probability, c.probability_min)
    crossing = crossing_mask(bgr, sure == ROAD)
    walkable = opened((sure == PAVEMENT) | crossing, c.opening_px)
    region = nearest_region(walkable)
    road = (sure == ROAD) & ~crossing
    samples = PolarSamples.of(camera, plane, c.ray_step_deg, c.range_step_m, c.max_range_m)
    ranges, end_labels = ray_ranges(samples, region, c.gap_samples, sure)
    if region.any():
        rectified = rectify(samples.bearings_deg, ranges, route_bearing_deg, c.clear_m)
    else:
        reach_m, bearing = nearest_sample(samples, walkable)
        rectified = bearing if reach_m > 0 else route_bearing_deg
    forward, right = np.meshgrid(
        np.arange(c.range_step_m, c.corridor_m + 1e-9, c.range_step_m),
        np.linspace(-c.corridor_half_m, c.corridor_half_m, 11),
    )
    u, v, inside = ground_to_pixels(camera, plane, forward, right)
    corridor_walkable = region[v, u] & inside
    road_in_corridor = road[v, u] & inside
    share = road_in_corridor.sum(axis=0) / np.maximum(inside.sum(axis=0), 1)
    across = (share >= c.road_across_share) & inside.any(axis=0)
    road_rows = np.flatnonzero(across & np.append(across[1:], True))
    h, w = region.shape
    rows, cols = max(1, round(h * c.feet_rows)), max(1, round(w * c.feet_columns / 2))
    feet = region[h - rows :, w // 2 - cols : w // 2 + cols]
    edge_m, edge_deg = nearest_sample(samples, road)
    crossing_m, _ = nearest_sample(samples, crossing & region)
    return Walkable(
        walkable=walkable,
        region=region,
        crossing=crossing,
        road=road,
        bearings_deg=samples.bearings_deg,
        ranges_m=ranges,
        end_labels=end_labels,
        route_bearing_deg=route_bearing_deg,
        rectified_bearing_deg=rectified,
        on_pedestrian_surface=bool(feet.mean() >= 0.5),
        walkable_fraction=float(corridor_walkable.sum() / max(int(inside.sum()), 1)),
        road_ahead_range_m=float(forward[0, road_rows[0]]) if len(road_rows) else 0.0,
        road_edge_range_m=edge_m,
        road_edge_bearing_deg=edge_deg,
        crossing_range_m=crossing_m,
    )
