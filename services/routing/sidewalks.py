"""Sidewalks for roads mapped only as a centre line: each such road becomes a walk along either side, and the
sides meet only where the map says one may cross (a crossing node, a crossing way) or at a junction.

OpenStreetMap often maps a street as one line, with its sidewalks in tags or not at all. Walked as that line, a
route cannot know which side the walker is on, so it never says "cross" where it must: a walk from the south
sidewalk to a door on the north one ran along the centre line with no crossing in it. Here a road whose
sidewalks are tagged on both sides or not tagged (an urban street has them: the simulator's world assumes the
same) is split into a left and a right edge, offset from the centre line by half the carriageway plus half a
sidewalk. Every vertex on such a road becomes one corner per angular gap between its split roads, placed on the
gap's bisector at the sidewalk's offset from both; the other ways at the vertex (footways, crossing ways, roads
walked as a line) join the corner of the gap they leave through. Corners are joined across a split road by a
crossing edge only at a crossing node (its tags), where a crossing way meets the road (that way's tags; it
carries its own crossing's cost already), at a junction of three or more split roads (an unmarked crossing of
the road it crosses), and round a street's end (a corner either side of it). Sidewalks tagged separate (mapped
as their own ways), on one side only, or absent stay as they were: one line."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field, replace

import numpy as np

from services.routing import osm_tags as t
from wayfinder.domain.walk_graph import WalkGraph, csr_arcs, haversine_m

SPLIT_HIGHWAYS = frozenset(
    {
        "residential",
        "unclassified",
        "tertiary",
        "tertiary_link",
        "secondary",
        "secondary_link",
        "primary",
        "primary_link",
    }
)  # living streets, service roads and tracks are shared or have no sidewalks
SPLIT_SIDEWALKS = frozenset({"both", "unknown"})
LANE_WIDTH_M = 3.2
SIDEWALK_WIDTH_M = 2.0
ARM_REACH_M = 4.0  # an arm's direction at a vertex: toward its first point at least this far along it
MAX_CORNER_FACTOR = 3.0  # a corner in a sharp gap lies at most this many sidewalk offsets from the vertex


def carriageway_m(tags: dict[str, str]) -> float:
    """Kerb to kerb: the width tag, else the lanes (one for a oneway road without a lanes tag, else two)."""
    width = t.number(tags.get("width"))
    if math.isfinite(width) and width > 0:
        return width
    lanes = t.number(tags.get("lanes"))
    if not (math.isfinite(lanes) and lanes > 0):
        lanes = 1.0 if tags.get("oneway") in ("yes", "1", "-1") else 2.0
    return lanes * LANE_WIDTH_M


def split_edges(graph: WalkGraph) -> np.ndarray:
    """Which edges are roads walked along both sides (bool per edge)."""
    edge = graph.edge
    highway = np.isin(edge["highway"], [t.HIGHWAYS.index(h) for h in SPLIT_HIGHWAYS if h in t.HIGHWAYS])
    sidewalk = np.isin(edge["sidewalk"], [t.SIDEWALKS.index(s) for s in SPLIT_SIDEWALKS])
    return highway & sidewalk & (edge["crossing"] == 0) & (edge["footway"] == t.FOOTWAYS.index("none"))


@dataclass
class _Arm:
    """One end of an edge at a vertex."""

    edge: int
    at_u: bool  # the edge's u end is at this vertex
    angle: float  # radians, counter-clockwise from east, leaving the vertex
    split: bool
    corner: int = -1  # the new vertex this end joins; for a split arm, the corner counter-clockwise of it
    cw_corner: int = -1  # a split arm's corner clockwise of it


@dataclass
class _Crossing:
    edge: int  # in the new graph
    road: int  # the old edge of the split road it crosses
    node: int  # the old vertex, when it is a crossing node; else -1
    way: int  # the old edge of a crossing way that meets the road there; else -1


@dataclass
class _Build:
    """The new graph's vertices and edges, as lists; v_from and e_from: the old vertex or edge each stands for."""

    v_x: list[float] = field(default_factory=list)
    v_y: list[float] = field(default_factory=list)
    v_from: list[int] = field(default_factory=list)
    corner: list[bool] = field(default_factory=list)
    e_u: list[int] = field(default_factory=list)
    e_v: list[int] = field(default_factory=list)
    e_from: list[int] = field(default_factory=list)  # -1: a crossing made here
    e_geom: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)  # x, y, OSM node ids
    crossings: list[_Crossing] = field(default_factory=list)

    def vertex(self, x: float, y: float, old: int, corner: bool) -> int:
        self.v_x.append(x)
        self.v_y.append(y)
        self.v_from.append(old)
        self.corner.append(corner)
        return len(self.v_x) - 1

    def edge(self, u: int, v: int, old: int, x: np.ndarray, y: np.ndarray, osm: np.ndarray) -> int:
        x, y = x.copy(), y.copy()
        x[0], y[0], x[-1], y[-1] = self.v_x[u], self.v_y[u], self.v_x[v], self.v_y[v]
        self.e_u.append(u)
        self.e_v.append(v)
        self.e_from.append(old)
        self.e_geom.append((x, y, osm))
        return len(self.e_u) - 1


def add_sidewalks(graph: WalkGraph) -> WalkGraph:
    """The graph with its split roads (split_edges) walked along either side."""
    split = split_edges(graph)
    if not split.any():
        return graph
    offset = graph.edge["carriageway_m"] / 2 + SIDEWALK_WIDTH_M / 2  # every road's carriageway is known (mapbuild)
    gx, gy = graph.local_xy(graph.g_lat, graph.g_lon)
    geom = [(gx[a:b], gy[a:b], graph.g_osm[a:b]) for a, b in itertools.pairwise(graph.g_ptr)]
    arms = _arms(graph, geom, split)
    crossing_way = graph.edge["crossing"] > 0
    out = _Build()
    vx, vy = graph.local_xy(graph.v_lat, graph.v_lon)
    for vertex, at in enumerate(arms):
        xy = (float(vx[vertex]), float(vy[vertex]))
        if any(a.split for a in at):
            crossing_node = vertex if graph.vertex["crossing"][vertex] > 0 else -1
            _corners(out, vertex, at, xy, offset, crossing_node, [a.edge for a in at if crossing_way[a.edge]])
        else:
            new = out.vertex(*xy, vertex, corner=False)
            for arm in at:
                arm.corner = new
    ends = {(a.edge, a.at_u): a for at in arms for a in at}
    for e, (x, y, osm) in enumerate(geom):
        start, end = ends[(e, True)], ends[(e, False)]
        if not split[e]:
            out.edge(start.corner, end.corner, e, x, y, osm)
            continue
        left_x, left_y = _offset_line(x, y, offset[e])
        right_x, right_y = _offset_line(x, y, -offset[e])
        out.edge(start.corner, end.cw_corner, e, left_x, left_y, osm)  # at v the left side is clockwise of it
        out.edge(start.cw_corner, end.corner, e, right_x, right_y, osm)
    return _assemble(graph, out)


def _arms(graph: WalkGraph, geom: list, split: np.ndarray) -> list[list[_Arm]]:
    """Per vertex, its edges' ends sorted counter-clockwise."""
    arms: list[list[_Arm]] = [[] for _ in range(graph.n_vertices)]
    for e, (x, y, _) in enumerate(geom):
        for at_u, vertex, px, py in ((True, graph.e_u[e], x, y), (False, graph.e_v[e], x[::-1], y[::-1])):
            far = np.hypot(px - px[0], py - py[0]) >= ARM_REACH_M
            i = int(np.argmax(far)) if far.any() else len(px) - 1
            arms[vertex].append(_Arm(e, at_u, math.atan2(py[i] - py[0], px[i] - px[0]), bool(split[e])))
    for at in arms:
        at.sort(key=lambda a: a.angle)
    return arms


def _corners(
    out: _Build,
    vertex: int,
    at: list[_Arm],
    xy: tuple[float, float],
    offset: np.ndarray,
    crossing_node: int,
    crossing_ways: list[int],
) -> None:
    """The corners at a vertex on split roads, which arm ends join which, and the crossings between them."""
    splits = [a for a in at if a.split]
    if len(splits) == 1:  # a street's end: a corner either side, and round the end is a crossing
        arm, d = splits[0], float(offset[splits[0].edge])
        arm.corner, arm.cw_corner = (
            out.vertex(xy[0] + d * math.cos(arm.angle + turn), xy[1] + d * math.sin(arm.angle + turn), vertex, True)
            for turn in (math.pi / 2, -math.pi / 2)
        )
        for other in at:
            if not other.split:
                other.corner = arm.corner if 0 < (other.angle - arm.angle) % (2 * math.pi) < math.pi else arm.cw_corner
        _cross(out, [(arm.corner, arm.cw_corner, arm.edge)], crossing_node, crossing_ways)
        return
    for i, arm in enumerate(splits):
        nxt = splits[(i + 1) % len(splits)]
        gap = (nxt.angle - arm.angle) % (2 * math.pi)
        d = float(max(offset[arm.edge], offset[nxt.edge]))
        r = min(d / max(math.sin(gap / 2), 1e-9), MAX_CORNER_FACTOR * d)
        bisector = arm.angle + gap / 2
        arm.corner = out.vertex(xy[0] + r * math.cos(bisector), xy[1] + r * math.sin(bisector), vertex, True)
    for i, arm in enumerate(splits):
        arm.cw_corner = splits[i - 1].corner
    first = at.index(splits[0])
    for k in range(1, len(at)):  # every other arm joins the corner counter-clockwise of the split arm before it
        arm = at[(first + k) % len(at)]
        if not arm.split:
            arm.corner = at[(first + k - 1) % len(at)].corner
    if len(splits) >= 3 or crossing_node >= 0 or crossing_ways:
        pairs = {tuple(sorted((a.cw_corner, a.corner))): a.edge for a in splits}  # two split arms: one pair
        _cross(out, [(a, b, road) for (a, b), road in pairs.items()], crossing_node, crossing_ways)


def _cross(out: _Build, pairs: list[tuple[int, int, int]], crossing_node: int, crossing_ways: list[int]) -> None:
    """A crossing edge between each pair of corners, across the split road given with it."""
    for a, b, road in pairs:
        x, y = np.array([out.v_x[a], out.v_x[b]]), np.array([out.v_y[a], out.v_y[b]])
        new = out.edge(a, b, -1, x, y, np.zeros(2, np.int64))
        out.crossings.append(_Crossing(new, road, crossing_node, crossing_ways[0] if crossing_ways else -1))


def _offset_line(x: np.ndarray, y: np.ndarray, d: float) -> tuple[np.ndarray, np.ndarray]:
    """The polyline moved d metres to its left (negative: right), each point along its mean normal."""
    dx, dy = np.diff(x), np.diff(y)
    length = np.maximum(np.hypot(dx, dy), 1e-9)
    nx, ny = -dy / length, dx / length
    px = np.concatenate([[nx[0]], nx[:-1] + nx[1:], [nx[-1]]])
    py = np.concatenate([[ny[0]], ny[:-1] + ny[1:], [ny[-1]]])
    norm = np.maximum(np.hypot(px, py), 1e-9)
    return x + d * px / norm, y + d * py / norm


def _crossing_record(graph: WalkGraph, crossing: _Crossing) -> np.void:
    """A made crossing's tags: the crossing way's (its cost is already on that way), else the crossing node's,
    else an unmarked crossing; it crosses the split road's lanes, speed and name."""
    road = graph.edge[crossing.road]
    if crossing.way >= 0:
        rec = graph.edge[crossing.way].copy()
        rec["crossing_share"] = 0.0
    else:
        rec = np.zeros(1, graph.edge.dtype)[0]
        for name in rec.dtype.names or ():
            kind = rec.dtype[name].kind
            rec[name] = np.nan if kind == "f" else -1 if rec.dtype[name] == np.int8 else 0  # way_id 0: no OSM way
        rec["highway"], rec["footway"], rec["crossing_share"] = (
            t.code(t.HIGHWAYS, "footway"),
            t.code(t.FOOTWAYS, "crossing"),
            1.0,
        )
        rec["crossing"] = t.CROSSINGS.index("unmarked")
        if crossing.node >= 0:
            node = graph.vertex[crossing.node]
            for name in node.dtype.names or ():
                rec[name] = node[name]
    rec["crossed_lanes"], rec["crossed_maxspeed_kmh"] = road["lanes"], road["maxspeed_kmh"]
    rec["crossed_name"] = rec["crossed_name"] or road["name"]
    return rec


def _assemble(graph: WalkGraph, out: _Build) -> WalkGraph:
    v_from = np.array(out.v_from, np.int64)
    v_lat, v_lon = graph.latlon(np.array(out.v_x), np.array(out.v_y))
    vertex = graph.vertex[v_from].copy()
    corner = np.array(out.corner)
    for name in ("crossing", "crossing_type", "crossed_name"):
        vertex[name][corner] = 0  # a corner is no crossing: the crossing edges between corners are
    edge = graph.edge[np.maximum(np.array(out.e_from, np.int64), 0)].copy()
    for crossing in out.crossings:
        edge[crossing.edge] = _crossing_record(graph, crossing)
    g_lat, g_lon = graph.latlon(np.concatenate([g[0] for g in out.e_geom]), np.concatenate([g[1] for g in out.e_geom]))
    g_ptr = np.concatenate([[0], np.cumsum([len(g[0]) for g in out.e_geom])]).astype(np.int64)
    seg = haversine_m(g_lat[:-1], g_lon[:-1], g_lat[1:], g_lon[1:])
    seg[g_ptr[1:-1] - 1] = 0.0  # no segment between one edge's last point and the next one's first
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    e_u, e_v = np.array(out.e_u, np.int32), np.array(out.e_v, np.int32)
    indptr, heads, arc_edge = csr_arcs(len(v_from), e_u, e_v)
    return replace(
        graph,
        v_lat=v_lat,
        v_lon=v_lon,
        v_osm=graph.v_osm[v_from],
        vertex=vertex,
        e_u=e_u,
        e_v=e_v,
        e_len=cum[g_ptr[1:] - 1] - cum[g_ptr[:-1]],
        edge=edge,
        g_ptr=g_ptr,
        g_lat=g_lat,
        g_lon=g_lon,
        g_osm=np.concatenate([g[2] for g in out.e_geom]),
        indptr=indptr,
        heads=heads,
        arc_edge=arc_edge,
    )
