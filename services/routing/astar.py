"""A* on the CSR arcs, compiled with numba: a binary heap with lazy deletion, per-vertex state reused across
queries through a visit stamp (no O(n) reset per query), and several sources and targets with their own extra
costs so a route can start and end part-way along an edge.

The heuristic is the straight 3D chord from a vertex to the target point on a sphere of radius EARTH_RADIUS_M.
The chord is never longer than the great-circle distance, and an edge's cost is never below its great-circle
length (cost.py), so the heuristic is admissible and consistent (the chord is a metric): the first time the
search pops a vertex its cost is final. It is scaled by 1 - 1e-9 so rounding in the two distance formulas
cannot make it overestimate."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from wayfinder.domain.geo import EARTH_RADIUS_M

HEURISTIC_SCALE = 1.0 - 1e-9


def unit_xyz(lat_deg: np.ndarray, lon_deg: np.ndarray) -> np.ndarray:
    """Points on the sphere of radius EARTH_RADIUS_M, (n, 3) float64."""
    lat, lon = np.radians(lat_deg), np.radians(lon_deg)
    return EARTH_RADIUS_M * np.stack([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)], axis=-1)


@njit(cache=True)
def _push(heap_f, heap_v, size, f, v):
    i = size
    while i > 0:
        parent = (i - 1) >> 1
        if heap_f[parent] <= f:
            break
        heap_f[i], heap_v[i] = heap_f[parent], heap_v[parent]
        i = parent
    heap_f[i], heap_v[i] = f, v
    return size + 1


@njit(cache=True)
def _pop(heap_f, heap_v, size):
    f, v = heap_f[0], heap_v[0]
    size -= 1
    last_f, last_v = heap_f[size], heap_v[size]
    i = 0
    while True:
        child = 2 * i + 1
        if child >= size:
            break
        if child + 1 < size and heap_f[child + 1] < heap_f[child]:
            child += 1
        if heap_f[child] >= last_f:
            break
        heap_f[i], heap_v[i] = heap_f[child], heap_v[child]
        i = child
    heap_f[i], heap_v[i] = last_f, last_v
    return f, v, size


@njit(cache=True)
def astar(
    indptr,
    heads,
    arc_cost,
    xyz,
    target_xyz,
    sources,
    source_cost,
    targets,
    target_cost,
    best_cost,
    g,
    pred_arc,
    pred_vertex,
    seen,
    closed,
    stamp,
    heap_f,
    heap_v,
):
    """Cheapest source -> target cost, the target reached (-1: none cheaper than best_cost), vertices settled."""
    tx, ty, tz = target_xyz[0], target_xyz[1], target_xyz[2]
    size = 0
    for k in range(len(sources)):
        s = sources[k]
        if seen[s] != stamp or source_cost[k] < g[s]:
            seen[s], g[s], pred_arc[s], pred_vertex[s] = stamp, source_cost[k], -1, -1
            h = np.sqrt((xyz[s, 0] - tx) ** 2 + (xyz[s, 1] - ty) ** 2 + (xyz[s, 2] - tz) ** 2) * HEURISTIC_SCALE
            size = _push(heap_f, heap_v, size, g[s] + h, s)
    best_target, settled = -1, 0
    while size > 0:
        f, v, size = _pop(heap_f, heap_v, size)
        if f >= best_cost:
            break
        if closed[v] == stamp:
            continue
        closed[v] = stamp
        settled += 1
        gv = g[v]
        for k in range(len(targets)):
            if targets[k] == v and gv + target_cost[k] < best_cost:
                best_cost, best_target = gv + target_cost[k], v
        for a in range(indptr[v], indptr[v + 1]):
            w = heads[a]
            if closed[w] == stamp:
                continue
            gw = gv + arc_cost[a]
            if seen[w] != stamp or gw < g[w]:
                seen[w], g[w], pred_arc[w], pred_vertex[w] = stamp, gw, a, v
                h = np.sqrt((xyz[w, 0] - tx) ** 2 + (xyz[w, 1] - ty) ** 2 + (xyz[w, 2] - tz) ** 2) * HEURISTIC_SCALE
                size = _push(heap_f, heap_v, size, gw + h, w)
    return best_cost, best_target, settled


@njit(cache=True)
def walk_back(pred_arc, pred_vertex, v):
    """Arcs from the search's source to v, in order, and the source vertex."""
    arcs = []
    while pred_arc[v] >= 0:
        arcs.append(pred_arc[v])
        v = pred_vertex[v]
    arcs.reverse()
    return np.array(arcs, dtype=np.int64), v


def warm_up() -> None:
    """Load (or compile, the first time) the kernels so that no route pays for it."""
    indptr, heads, cost = np.array([0, 1, 2]), np.array([1, 0], np.int32), np.ones(2)
    xyz, one, zero = unit_xyz(np.zeros(2), np.array([0.0, 1e-5])), np.array([0]), np.zeros(1)
    w = Workspace(2, 2)
    astar(
        indptr,
        heads,
        cost,
        xyz,
        xyz[1],
        one,
        zero,
        one + 1,
        zero,
        np.inf,
        w.g,
        w.pred_arc,
        w.pred_vertex,
        w.seen,
        w.closed,
        w.next_stamp(),
        w.heap_f,
        w.heap_v,
    )
    walk_back(w.pred_arc, w.pred_vertex, 1)


@dataclass
class Workspace:
    """Per-vertex search state reused across queries (one search at a time)."""

    n_vertices: int
    n_arcs: int
    stamp: int = 0
    g: np.ndarray = field(init=False)
    pred_arc: np.ndarray = field(init=False)
    pred_vertex: np.ndarray = field(init=False)
    seen: np.ndarray = field(init=False)
    closed: np.ndarray = field(init=False)
    heap_f: np.ndarray = field(init=False)
    heap_v: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        n = self.n_vertices
        self.g = np.zeros(n, np.float64)
        self.pred_arc, self.pred_vertex = np.full(n, -1, np.int64), np.full(n, -1, np.int64)
        self.seen, self.closed = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.heap_f, self.heap_v = np.zeros(self.n_arcs + 8, np.float64), np.zeros(self.n_arcs + 8, np.int64)

    def next_stamp(self) -> int:
        self.stamp += 1
        return self.stamp
