"""Which street each edge is part of, for turn-by-turn: its own name, or for an unnamed sidewalk
(footway=sidewalk) the name of the road it runs beside, so walking from a street's sidewalk onto the street (or
its named sidewalk) is not a new street. A sidewalk takes the name that at least half of its points find on the
nearest road within SIDEWALK_ROAD_MAX_M running within PARALLEL_MAX_DEG of it; beside no such road it stays
unnamed."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from services.routing import osm_tags as t
from wayfinder.domain.walk_graph import WalkGraph

SIDEWALK_ROAD_MAX_M = 20.0
PARALLEL_MAX_DEG = 30.0
SAMPLE_M = 5.0
K_NEAREST = 16
ROADS = [t.HIGHWAYS.index(h) for h in t.HIGHWAYS if h in t.ROAD_HIGHWAYS]


def _samples(graph: WalkGraph, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Points at most SAMPLE_M apart along the edges' segments: (x, y), the segment's axis (0-180 deg), the edge."""
    gx, gy = graph.local_xy(graph.g_lat, graph.g_lon)
    is_start = np.ones(len(gx), bool)
    is_start[graph.g_ptr[1:] - 1] = False  # an edge's last point starts no segment
    start = np.flatnonzero(is_start)
    seg_edge = np.repeat(np.arange(graph.n_edges), np.diff(graph.g_ptr) - 1)
    wanted = np.zeros(graph.n_edges, bool)
    wanted[edges] = True
    start, seg_edge = start[wanted[seg_edge]], seg_edge[wanted[seg_edge]]
    dx, dy = gx[start + 1] - gx[start], gy[start + 1] - gy[start]
    pieces = np.maximum(1, np.ceil(np.hypot(dx, dy) / SAMPLE_M)).astype(np.int64)
    owner = np.repeat(np.arange(len(start)), pieces)
    frac = (np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 0.5) / pieces[owner]
    xy = np.column_stack([gx[start][owner] + frac * dx[owner], gy[start][owner] + frac * dy[owner]])
    return xy, np.degrees(np.arctan2(dx, dy))[owner] % 180.0, seg_edge[owner]


def followed_streets(graph: WalkGraph) -> np.ndarray:
    """Per edge, the string id of the street it is part of (0: none known)."""
    streets = graph.edge["name"].astype(np.int32)
    sidewalks = np.flatnonzero((graph.edge["footway"] == t.FOOTWAYS.index("sidewalk")) & (streets == 0))
    roads = np.flatnonzero((streets > 0) & np.isin(graph.edge["highway"], ROADS) & (graph.edge["crossing"] == 0))
    if not len(sidewalks) or not len(roads):
        return streets
    road_xy, road_axis, road_edge = _samples(graph, roads)
    side_xy, side_axis, side_edge = _samples(graph, sidewalks)
    k = min(K_NEAREST, len(road_xy))
    dist, near = cKDTree(road_xy).query(side_xy, k=list(range(1, k + 1)), distance_upper_bound=SIDEWALK_ROAD_MAX_M)
    near = np.minimum(near, len(road_xy) - 1)  # no neighbour within the bound: index n, distance inf
    skew = np.abs((side_axis[:, None] - road_axis[near] + 90.0) % 180.0 - 90.0)
    ok = np.isfinite(dist) & (skew <= PARALLEL_MAX_DEG)
    found = ok.any(axis=1)
    names = streets[road_edge[near[found, ok[found].argmax(axis=1)]]].astype(np.int64)
    pairs, votes = np.unique(side_edge[found] * len(graph.strings) + names, return_counts=True)
    edge, name = pairs // len(graph.strings), pairs % len(graph.strings)
    best = np.lexsort((-votes, edge))
    first = best[np.concatenate([[True], edge[best][1:] != edge[best][:-1]])]
    sure = 2 * votes[first] >= np.bincount(side_edge, minlength=graph.n_edges)[edge[first]]
    streets[edge[first][sure]] = name[first][sure]
    return streets
