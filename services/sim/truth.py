"""Ground truth around the walker: each object's bearing and range, and which lie in each polar bin."""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np
from shapely.geometry import Point

from services.sim.world import HEAD_LEVEL_M, Thing, World
from wayfinder.domain.geo import heading_of, wrap_deg
from wayfinder.domain.polar_grid import Layout
from wayfinder.msgs import truth_pb2

HEIGHT_LIMIT_M = 1.9  # seed 002: obstacles above this do not concern the user
WALL_ID = 1_000_000  # object id of building walls in the grid truth
WALL_SAMPLE_M = 0.25


def relative(thing: Thing, x: float, y: float, heading_deg: float) -> tuple[float, float]:
    """Bearing (positive right of heading) and range from (x, y) to the thing's nearest point."""
    footprint = thing.footprint()
    me = Point(x, y)
    rng = footprint.distance(me)
    if rng == 0:
        return 0.0, 0.0
    nearest = footprint.exterior.interpolate(footprint.exterior.project(me))
    return wrap_deg(heading_of(nearest.x - x, nearest.y - y) - heading_deg), rng


def objects(
    world: World, things: list[Thing], t_s: float, x: float, y: float, heading_deg: float
) -> truth_pb2.TrueObjects:
    msg = truth_pb2.TrueObjects()
    for t in things:
        if not t.present(t_s):
            continue
        bearing, rng = relative(t, x, y, heading_deg)
        msg.objects.add(
            id=t.id,
            true_class=t.true_class,
            name=t.name,
            x_m=t.x_m,
            y_m=t.y_m,
            bottom_m=t.bottom_m,
            top_m=t.top_m,
            length_m=t.length_m,
            width_m=t.width_m,
            yaw_deg=t.yaw_deg,
            velocity_x_mps=t.velocity[0],
            velocity_y_mps=t.velocity[1],
            bearing_deg=bearing,
            range_m=rng,
            head_level=t.bottom_m >= HEAD_LEVEL_M - 0.3,
        )
    return msg


def _sample_points(thing: Thing, margin_m: float) -> np.ndarray:
    footprint = thing.footprint()
    ring = (footprint.buffer(margin_m) if margin_m > 0 else footprint).exterior
    n = max(8, math.ceil(ring.length / 0.05))
    return np.array([ring.interpolate(i / n, normalized=True).coords[0] for i in range(n)])


def grid(
    world: World,
    things: list[Thing],
    t_s: float,
    x: float,
    y: float,
    heading_deg: float,
    layout: Layout,
    margin_m: float = 0.0,
) -> truth_pb2.TrueGrid:
    """Objects in each bin: any part of an obstacle between the ground underfoot and the height limit (or within
    `margin_m` of one). Heights count from the walker's ground: from inside a pit its rim is a step up."""
    reach = layout.range_edges_m[-1]
    underfoot_z = world.ground_z(x, y)
    found: dict[tuple[int, int], dict[int, float]] = defaultdict(dict)

    def add(obj_id: int, pts: np.ndarray) -> None:
        d = pts - np.array([x, y])
        rng = np.hypot(d[:, 0], d[:, 1])
        az = (np.degrees(np.arctan2(d[:, 0], d[:, 1])) - heading_deg + 180) % 360 - 180
        sector, band = layout.bin_of(az, rng)
        for s, b, r in zip(sector, band, rng, strict=True):
            if s >= 0:
                key = (int(s), int(b))
                found[key][obj_id] = min(found[key].get(obj_id, math.inf), float(r))

    for t in things:
        if (
            t.present(t_s)
            and t.top_m - underfoot_z > 0.05
            and t.bottom_m - underfoot_z < HEIGHT_LIMIT_M
            and t.footprint().distance(Point(x, y)) <= reach
        ):
            add(t.id, _sample_points(t, margin_m))
    me = Point(x, y).buffer(reach)
    for poly, _ in world.buildings:
        poly = poly.buffer(margin_m) if margin_m > 0 else poly
        if poly.intersects(me):
            edge = poly.exterior.intersection(me)
            if edge.length > 0:
                n = max(2, math.ceil(edge.length / WALL_SAMPLE_M))
                add(WALL_ID, np.array([edge.interpolate(i / n, normalized=True).coords[0] for i in range(n + 1)]))
    msg = truth_pb2.TrueGrid(layout=layout.name)
    for (s, b), objs in sorted(found.items()):
        msg.bins.add(sector_index=s, range_index=b, object_ids=sorted(objs), nearest_range_m=min(objs.values()))
    return msg
