"""Turn-by-turn instructions from a route's legs: depart, turns and bears, crossings (type, accessible signals,
tactile paving, the road crossed), steps, side-of-street changes, new street names, arrival.

Turns are measured between headings over WINDOW_M before and after each point, not between single segments, so
the vertex noise of a mapped sidewalk (small zig-zags a few metres long) cancels out; of several turns within
WINDOW_M only the sharpest is kept, and a turn next to a crossing, steps or a new street joins that instruction.

A street is one name (split into many OSM ways; an unnamed sidewalk takes the name of the road it runs beside,
streets.py) or one unnamed way: a turn that stays on the street walked says so ("Turn left, staying on X"), and a
bear on it says nothing where no other way goes straighter. A turn or bear is said only at a junction, where
another way leaves besides the two walked, or on a crossing: a corner or hairpin inside a way, or where one way
runs on into the next and nothing else, is where the path leads (only a new name is said there, "Continue onto X");
a turn TURN_CROSS_M or less before a crossing joins it ("Turn left and cross X"). The first START_M after a start
(snapped next to a junction, it may touch another way for a few centimetres) get no instruction but crossings and
steps: the depart heads along the first street the route follows for START_M or more."""

from __future__ import annotations

import bisect
import math
from dataclasses import replace

import numpy as np

from services.routing import instruction_text as say
from services.routing import osm_tags as t
from services.routing.instruction_text import BEAR_MAX_DEG
from services.routing.route_result import Instruction, InstructionKind, Leg, Waypoint
from wayfinder.domain.geo import heading_of, wrap_deg
from wayfinder.domain.walk_graph import WalkGraph, haversine_m

WINDOW_M = 8.0
STRAIGHT_MAX_DEG = 20.0  # below: no instruction
SIDE_CHANGE_MAX_DEG = 45.0  # crossing then walking on in about the same direction: the other side of the street
STAGE_GAP_M = 20.0  # crossings closer than this are one crossing in stages
START_M = 5.0  # a start snapped next to a junction: legs and turns this close after it join the depart
TURN_CROSS_M = 5.0  # a turn this close before a crossing with no turn of its own joins it
FOOT_HIGHWAYS = frozenset(
    t.HIGHWAYS.index(h)
    for h in ("footway", "pedestrian", "path", "steps", "corridor", "platform", "cycleway", "bridleway", "track")
)


class _Route:
    """The legs' points in order with distances, local metric coordinates, where each leg starts, which street
    it is on, and where legs meet at a junction."""

    def __init__(self, graph: WalkGraph, legs: list[Leg], streets: np.ndarray) -> None:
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
        # Which legs are one street: one name (an unnamed sidewalk takes its road's, streets.py), or one OSM way.
        self.edges = [leg.edge for leg in legs]
        self.street_ids = [int(streets[leg.edge]) for leg in legs]
        self.street_keys = [
            (s, 0) if s else (0, int(graph.edge["way_id"][leg.edge]))
            for s, leg in zip(self.street_ids, legs, strict=True)
        ]
        # The vertex where each leg meets the next, and the points where another way leaves it: a choice of way.
        self.vertices = [int(graph.e_v[leg.edge] if leg.forward else graph.e_u[leg.edge]) for leg in legs[:-1]]
        self.junctions = {
            self.leg_start[k + 1] for k, v in enumerate(self.vertices) if graph.indptr[v + 1] - graph.indptr[v] > 2
        }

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

    def near(prev: Instruction, ins: Instruction) -> bool:
        return bool(dist[ins.waypoint_index] - dist[prev.waypoint_index] <= STAGE_GAP_M)

    for ins in out:
        prev = merged[-1] if merged else None
        if prev and near(prev, ins) and prev.kind == InstructionKind.CONTINUE and ins.kind != InstructionKind.ARRIVE:
            merged.pop()  # and a crossing just before it and one just after are still one crossing
            prev = merged[-1] if merged else None
        if prev and near(prev, ins) and prev.kind == ins.kind == InstructionKind.CROSSING:
            stages += 1
            both = replace(
                prev,
                street_name=_streets_crossed(prev.street_name, ins.street_name),
                signal_sound=prev.signal_sound and ins.signal_sound,
                signal_vibration=prev.signal_vibration and ins.signal_vibration,
                tactile_paving=prev.tactile_paving and ins.tactile_paving,
                traffic_from=prev.traffic_from if prev.traffic_from == ins.traffic_from else "",
            )
            merged[-1] = replace(both, text=say.crossing_text(both, stages, False))
            continue
        stages = 1
        merged.append(ins)
    return merged


def _streets_crossed(before: str, then: str) -> str:
    """The streets a crossing in stages crosses ("A and B" where a junction's side street follows a crossing)."""
    if not then or then in before.split(" and "):
        return before
    return f"{before} and {then}" if before else then


def _staying_words(graph: WalkGraph, route: _Route, before: int, after: int) -> tuple[str, str]:
    """The street walked on from leg before to leg after (the same leg round a corner): the mapped name of the
    way taken or else of the way left (not a sidewalk's borrowed name: the user has not heard it), else what the
    way taken is."""
    names = [graph.text(graph.edge["name"][route.edges[k]]) for k in (after, before)]
    name = next((n for n in names if n), "")
    return (name, name) if name else say.street(graph, route.edges[after])


def _way_heading(graph: WalkGraph, edge: int, vertex: int) -> float | None:
    """Compass heading of an edge over its first WINDOW_M from one of its ends, None under 1 m."""
    a, b = graph.g_ptr[edge], graph.g_ptr[edge + 1]
    step = 1 if graph.e_u[edge] == vertex else -1
    x, y = graph.local_xy(graph.g_lat[a:b][::step], graph.g_lon[a:b][::step])
    along = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(x), np.diff(y)))])
    to = min(WINDOW_M, float(along[-1]))
    dx, dy = float(np.interp(to, along, x) - x[0]), float(np.interp(to, along, y) - y[0])
    return heading_of(dx, dy) if math.hypot(dx, dy) > 1.0 else None


def _straightest(
    graph: WalkGraph, route: _Route, vertex: int, index: int, walked: tuple[int, int], angle: float
) -> bool:
    """No other way out of the vertex goes nearer straight on than the route's turn of angle."""
    before = route.heading(route.dist[index] - WINDOW_M, route.dist[index])
    if before is None:
        return True
    for arc in range(graph.indptr[vertex], graph.indptr[vertex + 1]):
        edge = int(graph.arc_edge[arc])
        out = None if edge in walked else _way_heading(graph, edge, vertex)
        if out is not None and abs(wrap_deg(out - before)) < abs(angle):
            return False
    return True


def _take_turn(route: _Route, turns: dict[int, float], turn_at: np.ndarray, index: int) -> float:
    """The turn near where two legs meet (taken out of turns; turn_at: where they all were)."""
    lo, hi = np.searchsorted(route.dist[turn_at], route.dist[index] + np.array([-WINDOW_M, WINDOW_M]), "right")
    near = [int(i) for i in turn_at[lo:hi] if i in turns]
    return turns.pop(near[0]) if near else 0.0


def _turn_to_cross(out: list[Instruction], route: _Route, index: int, angle: float) -> float:
    """A crossing's turn: its own, else that of a turn TURN_CROSS_M or less before it, which it replaces ("Turn
    left and cross X", not "Turn left onto the footpath" a metre before "Cross X"); not a turn just after another
    crossing, which would then vanish into that crossing's stages. A new street's name between them goes (as it
    would in _merge_stages)."""
    while (
        out
        and out[-1].kind == InstructionKind.CONTINUE
        and route.dist[index] - route.dist[out[-1].waypoint_index] <= TURN_CROSS_M
    ):
        out.pop()
    turn, before = (out[-1] if out else None), (out[-2] if len(out) > 1 else None)
    if turn is None or turn.kind not in (InstructionKind.TURN_LEFT, InstructionKind.TURN_RIGHT):
        return angle
    back_m = [route.dist[index] - route.dist[i.waypoint_index] for i in (before, turn) if i is not None]
    stage = before is not None and before.kind == InstructionKind.CROSSING and back_m[0] <= STAGE_GAP_M
    if abs(angle) > BEAR_MAX_DEG or back_m[-1] > TURN_CROSS_M or stage:
        return angle
    out.pop()
    return turn.turn_deg


def _turn_said(graph: WalkGraph, route: _Route, index: int, before: int, after: int) -> bool:
    """A turn at a point from leg before to leg after is said where another way leaves (a choice of way), or on
    or at the end of a crossing (open road, no edge to follow); elsewhere the path leads round it."""
    crossing = graph.edge["crossing"][[route.edges[before], route.edges[after]]] > 0
    return index in route.junctions or bool(crossing.any())


def _way_change(graph: WalkGraph, route: _Route, k: int, vertex: int, angle: float, current: int) -> Instruction | None:
    """Where leg k meets the one before, neither a crossing nor steps: where a turn is said, a turn onto another
    street, a turn or an ambiguous bear staying on the street walked; a new street name straight on or where the
    path leads round the corner (a name, not a turn to look for; current: the last named)."""
    a, b, index = route.edges[k - 1], route.edges[k], route.leg_start[k]
    street, said = say.street(graph, b), _turn_said(graph, route, index, k - 1, k)
    if route.street_keys[k] != route.street_keys[k - 1]:
        if said and abs(angle) >= STRAIGHT_MAX_DEG:
            return say.turn(index, angle, street)
        return say.continue_onto(index, angle, street) if street[0] and route.street_ids[k] != current else None
    if not said:
        return None
    if abs(angle) > BEAR_MAX_DEG or (
        abs(angle) >= STRAIGHT_MAX_DEG and not _straightest(graph, route, vertex, index, (a, b), angle)
    ):
        return say.turn(index, angle, _staying_words(graph, route, k - 1, k), staying=True)
    return None


def _meetings(graph: WalkGraph, route: _Route, legs: list[Leg], turns: dict[int, float]) -> list[Instruction]:
    """The instructions where one leg meets the next, each with the turn near it (taken out of turns); within
    START_M of the start only crossings and steps: the rest joins the depart."""
    turn_at = np.array(list(turns), dtype=np.int64)
    out: list[Instruction] = []
    current, crossing_from, crossing_end_m = route.street_ids[0], 0, -np.inf
    edge, vertex_attrs = graph.edge, graph.vertex
    for k in range(1, len(legs)):
        a, b, index, vertex = legs[k - 1].edge, legs[k].edge, route.leg_start[k], route.vertices[k - 1]
        a_cross, b_cross = edge["crossing"][a] > 0, edge["crossing"][b] > 0
        on_foot = edge["highway"][a] in FOOT_HIGHWAYS and edge["highway"][b] in FOOT_HIGHWAYS
        crossing = (b_cross and not a_cross) or (vertex_attrs["crossing"][vertex] > 0 and not a_cross and on_foot)
        steps = edge["highway"][b] == t.HIGHWAYS.index("steps") != edge["highway"][a]
        at_start = route.dist[index] < START_M and not (crossing or steps)
        angle = 0.0 if at_start else _take_turn(route, turns, turn_at, index)
        if crossing:
            angle = _turn_to_cross(out, route, index, angle)
            across = route.heading(route.dist[index], route.dist[index] + WINDOW_M)
            out.append(say.crossing(graph, index, angle, edge[b] if b_cross else vertex_attrs[vertex], across))
            if route.dist[index] - crossing_end_m > STAGE_GAP_M:
                crossing_from = index
            crossing_end_m = route.dist[index]
        elif steps:
            out.append(say.steps(graph, index, angle, legs[k]))
        elif at_start:
            pass  # a turn or a new name this close to the start is where the depart heads
        elif a_cross and not b_cross and _side_change(route, crossing_from, index):
            out.append(say.side_change(index, graph.text(edge["crossed_name"][a]), say.street(graph, b)))
        elif (ins := _way_change(graph, route, k, vertex, angle, current)) is not None:
            out.append(ins)
        crossing_end_m = route.dist[index] if a_cross and not b_cross else crossing_end_m
        current = route.street_ids[k] or current
    return out


def _corners(graph: WalkGraph, route: _Route, turns: dict[int, float]) -> list[Instruction]:
    """Turns sharper than a bear left over where no leg meets the next, or beside a meeting that took another,
    where a turn is said: a corner or hairpin inside a way is where the path leads, no instruction."""
    out = []
    for i, angle in turns.items():
        before, after = (int(np.searchsorted(route.leg_start, i, side)) - 1 for side in ("left", "right"))
        if abs(angle) <= BEAR_MAX_DEG or route.dist[i] < START_M or not _turn_said(graph, route, i, before, after):
            continue
        staying = route.street_keys[before] == route.street_keys[after]
        words = _staying_words(graph, route, before, after) if staying else say.street(graph, route.edges[after])
        out.append(say.turn(i, angle, words, staying))
    return out


def _depart(graph: WalkGraph, route: _Route, legs: list[Leg], first_m: float) -> Instruction:
    """Head off along the first street walked START_M or more that the route is on before the first instruction
    (else the one walked farthest): a start snapped beside a junction walks centimetres of another way first."""
    runs: list[tuple[int, float]] = []  # (first leg, metres) of each stretch along one street
    for k, key in enumerate(route.street_keys):
        if runs and route.street_keys[runs[-1][0]] == key:
            runs[-1] = (runs[-1][0], runs[-1][1] + legs[k].length_m)
        elif runs and route.dist[route.leg_start[k]] >= first_m:
            break
        else:
            runs.append((k, legs[k].length_m))
    lead = next((k for k, metres in runs if metres >= START_M), max(runs, key=lambda r: r[1])[0])
    from_m = float(route.dist[route.leg_start[lead]])
    from_m = from_m if from_m < START_M else 0.0
    ahead = route.heading(from_m, min(from_m + WINDOW_M, first_m))
    whole = route.heading(0.0, float(route.dist[-1]))
    heading = ahead if ahead is not None else whole if whole is not None else 0.0
    return say.depart(heading, say.street(graph, legs[lead].edge))


def build_instructions(
    graph: WalkGraph, legs: list[Leg], streets: np.ndarray, destination_name: str = ""
) -> tuple[list[Waypoint], list[Instruction]]:
    """Waypoints (every point of the legs) and instructions for a route of at least one leg; streets: per edge,
    the street it is part of (streets.followed_streets)."""
    route = _Route(graph, legs, streets)
    waypoints = [
        Waypoint(float(a), float(b), int(c), float(d))
        for a, b, c, d in zip(route.lat, route.lon, route.osm, route.dist, strict=True)
    ]
    turns = _turns(route)
    out = _meetings(graph, route, legs, turns) + _corners(graph, route, turns)
    out.append(say.arrive(len(waypoints) - 1, destination_name))
    out.sort(key=lambda i: (i.waypoint_index, i.kind == InstructionKind.ARRIVE))
    out = _merge_stages(out, route.dist)
    return waypoints, [_depart(graph, route, legs, float(route.dist[out[0].waypoint_index])), *out]
