"""Turn-by-turn instructions from a route's legs: depart, turns and bears, crossings (type, accessible signals,
tactile paving, the road crossed), steps, side-of-street changes, new street names, arrival.

Turns are measured between headings over WINDOW_M before and after each point, not between single segments, so
the vertex noise of a mapped sidewalk (small zig-zags a few metres long) cancels out; of several turns within
WINDOW_M only the sharpest is kept, and a turn next to a crossing, steps or a new street joins that instruction."""

from __future__ import annotations

import bisect
import math
from dataclasses import replace

import numpy as np

from services.routing import instruction_text as say
from services.routing import osm_tags as t
from services.routing.graph import WalkGraph, haversine_m
from services.routing.instruction_text import BEAR_MAX_DEG
from services.routing.route_result import Instruction, InstructionKind, Leg, Waypoint
from wayfinder.domain.geo import wrap_deg

WINDOW_M = 8.0
STRAIGHT_MAX_DEG = 20.0  # below: no instruction
SIDE_CHANGE_MAX_DEG = 45.0  # crossing then walking on in about the same direction: the other side of the street
STAGE_GAP_M = 20.0  # crossings closer than this are one crossing in stages
FOOT_HIGHWAYS = frozenset(
    t.HIGHWAYS.index(h)
    for h in ("footway", "pedestrian", "path", "steps", "corridor", "platform", "cycleway", "bridleway", "track")
)


class _Route:
    """The legs' points in order with distances, local metric coordinates and where each leg starts."""

    def __init__(self, graph: WalkGraph, legs: list[Leg]) -> None:
        lat, lon, osm, self.leg_start = [legs[0].lat[:1]], [legs[0].lon[:1]], [legs[0].osm[:1]], []
        for leg in legs:
            self.leg_start.append(sum(len(a) for a in lat) - 1)
            lat.append(leg.lat[1:])
            lon.append(leg.lon[1:])
            osm.append(leg.osm[1:])
        self.lat, self.lon, self.osm = np.concatenate(lat), np.concatenate(lon), np.concatenate(osm)
        seg = haversine_m(self.lat[:-1], self.lon[:-1], self.lat[1:], self.lon[1:])
        self.dist = np.concatenate([[0.0], np.cumsum(seg)])
        self.x, self.y = graph.local_xy(self.lat, self.lon)

    def headings(self, from_m: np.ndarray, to_m: np.ndarray) -> np.ndarray:
        """Compass headings between points at distances along the route, NaN where they are under 1 m apart."""
        a, b = np.maximum(from_m, 0.0), np.minimum(to_m, self.dist[-1])
        dx = np.interp(b, self.dist, self.x) - np.interp(a, self.dist, self.x)
        dy = np.interp(b, self.dist, self.y) - np.interp(a, self.dist, self.y)
        return np.where(np.hypot(dx, dy) > 1.0, np.degrees(np.arctan2(dx, dy)) % 360.0, np.nan)

    def heading(self, from_m: float, to_m: float) -> float | None:
        h = float(self.headings(np.array([from_m]), np.array([to_m]))[0])
        return None if math.isnan(h) else h


def _turns(route: _Route) -> dict[int, float]:
    """{point index: turn deg} of the sharpest turn in each WINDOW_M neighbourhood."""
    d = route.dist
    angle = (route.headings(d, d + WINDOW_M) - route.headings(d - WINDOW_M, d) + 180.0) % 360.0 - 180.0
    angle[[0, -1]] = np.nan
    candidates = np.flatnonzero(np.abs(np.nan_to_num(angle)) >= STRAIGHT_MAX_DEG)
    kept: list[float] = []
    out: dict[int, float] = {}
    for i in candidates[np.argsort(-np.abs(angle[candidates]), kind="stable")]:
        j = bisect.bisect(kept, d[i])
        if (j == 0 or d[i] - kept[j - 1] > WINDOW_M) and (j == len(kept) or kept[j] - d[i] > WINDOW_M):
            kept.insert(j, float(d[i]))
            out[int(i)] = float(angle[i])
    return dict(sorted(out.items()))


def _side_change(route: _Route, start: int, end: int) -> bool:
    """Walking along a street, crossing it, and walking on the same way: a change of side."""
    before = route.heading(route.dist[start] - WINDOW_M, route.dist[start])
    across = route.heading(route.dist[start], route.dist[end])
    after = route.heading(route.dist[end], route.dist[end] + WINDOW_M)
    if before is None or across is None or after is None:
        return False
    return abs(wrap_deg(after - before)) < SIDE_CHANGE_MAX_DEG and abs(wrap_deg(across - before)) >= 45.0


def _merge_stages(out: list[Instruction], dist: np.ndarray) -> list[Instruction]:
    """One instruction for a crossing in stages (islands, tram tracks): it has a signal or tactile paving only if
    every stage has; and no instruction for a new street name just before another instruction."""
    merged: list[Instruction] = []
    stages = 1
    for ins in out:
        prev = merged[-1] if merged else None
        near = prev is not None and dist[ins.waypoint_index] - dist[prev.waypoint_index] <= STAGE_GAP_M
        if near and prev.kind == InstructionKind.CONTINUE and ins.kind != InstructionKind.ARRIVE:
            merged.pop()
        elif near and prev.kind == ins.kind == InstructionKind.CROSSING:
            stages += 1
            both = replace(
                prev,
                street_name=prev.street_name or ins.street_name,
                signal_sound=prev.signal_sound and ins.signal_sound,
                signal_vibration=prev.signal_vibration and ins.signal_vibration,
                tactile_paving=prev.tactile_paving and ins.tactile_paving,
            )
            merged[-1] = replace(both, text=say.crossing_text(both, stages, False))
            continue
        stages = 1
        merged.append(ins)
    return merged


def build_instructions(
    graph: WalkGraph, legs: list[Leg], destination_name: str = ""
) -> tuple[list[Waypoint], list[Instruction]]:
    """Waypoints (every point of the legs) and instructions for a route of at least one leg."""
    route = _Route(graph, legs)
    waypoints = [
        Waypoint(float(a), float(b), int(c), float(d))
        for a, b, c, d in zip(route.lat, route.lon, route.osm, route.dist, strict=True)
    ]
    turns = _turns(route)
    turn_at = np.array(list(turns), dtype=np.int64)
    first = say.street(graph, legs[0].edge)
    heading = next(
        (h for h in (route.heading(0.0, WINDOW_M), route.heading(0.0, float(route.dist[-1]))) if h is not None), 0.0
    )
    out = [say.depart(heading, first)]
    current_name, crossing_from, crossing_end_m = first[0], 0, -np.inf
    edge, vertex_attrs = graph.edge, graph.vertex
    for k in range(1, len(legs)):
        a, b, index = legs[k - 1].edge, legs[k].edge, route.leg_start[k]
        lo, hi = np.searchsorted(route.dist[turn_at], route.dist[index] + np.array([-WINDOW_M, WINDOW_M]), "right")
        near = [int(i) for i in turn_at[lo:hi] if i in turns]
        angle = turns.pop(near[0]) if near else 0.0
        vertex = graph.e_v[a] if legs[k - 1].forward else graph.e_u[a]
        if abs(angle) <= BEAR_MAX_DEG and graph.indptr[vertex + 1] - graph.indptr[vertex] < 3:
            angle = 0.0  # no other way to take here: a bend, not a choice
        a_cross, b_cross = edge["crossing"][a] > 0, edge["crossing"][b] > 0
        on_foot = edge["highway"][a] in FOOT_HIGHWAYS and edge["highway"][b] in FOOT_HIGHWAYS
        street = say.street(graph, b)
        if (b_cross and not a_cross) or (vertex_attrs["crossing"][vertex] > 0 and not a_cross and on_foot):
            out.append(say.crossing(graph, index, angle, edge[b] if b_cross else vertex_attrs[vertex]))
            if route.dist[index] - crossing_end_m > STAGE_GAP_M:
                crossing_from = index
            crossing_end_m = route.dist[index]
        elif edge["highway"][b] == t.HIGHWAYS.index("steps") != edge["highway"][a]:
            out.append(say.steps(graph, index, angle, legs[k]))
        elif a_cross and not b_cross and _side_change(route, crossing_from, index):
            out.append(say.side_change(index, graph.text(edge["crossed_name"][a]), street))
        elif abs(angle) >= STRAIGHT_MAX_DEG:
            out.append(say.turn(index, angle, street))
        elif street[0] and street[0] != current_name:
            out.append(say.continue_onto(index, angle, street))
        crossing_end_m = route.dist[index] if a_cross and not b_cross else crossing_end_m
        current_name = street[0] or current_name
    for i, angle in ((i, a) for i, a in turns.items() if abs(a) > BEAR_MAX_DEG):  # corners along a way
        leg = int(np.searchsorted(route.leg_start, i, side="right")) - 1
        out.append(say.turn(i, angle, say.street(graph, legs[leg].edge)))
    out.append(say.arrive(len(waypoints) - 1, destination_name))
    out.sort(key=lambda i: (i.waypoint_index, i.kind != InstructionKind.DEPART, i.kind == InstructionKind.ARRIVE))
    return waypoints, _merge_stages(out, route.dist)
