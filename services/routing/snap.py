"""Nearest vertex and nearest point on an edge, with scipy cKDTree on local metric coordinates (x east, y north
around the map's centre; seed 001 §3.1 grids the map for the same reason: search a neighbourhood, not the map).

Edges are indexed by the midpoints of pieces of every geometry segment at most SAMPLE_SPACING_M long, so every
point of a segment is within half that of one of its samples; the nearest segment is then exact: after checking
the segments of the k nearest samples, any closer segment would need a sample within best + spacing / 2, and a
ball query of that radius finds it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from wayfinder.domain.walk_graph import WalkGraph, haversine_m

SAMPLE_SPACING_M = 20.0
K_SAMPLES = 8


@dataclass(frozen=True)
class EdgeSnap:
    edge: int
    segment: int  # index of the geometry segment within the edge
    lat_deg: float
    lon_deg: float
    offset_m: float  # along the edge from its u end (great-circle, as the edge's length)
    distance_m: float  # from the query point


class SpatialIndex:
    def __init__(self, graph: WalkGraph, snap_to: np.ndarray | None = None) -> None:
        """snap_to: the edges a point may snap to (bool per edge; default all)."""
        self.graph = graph
        vx, vy = graph.local_xy(graph.v_lat, graph.v_lon)
        self._vertices = cKDTree(np.column_stack([vx, vy]))
        gx, gy = graph.local_xy(graph.g_lat, graph.g_lon)
        start = np.ones(len(gx), bool)
        start[graph.g_ptr[1:] - 1] = False  # an edge's last point starts no segment
        seg_edge = np.repeat(np.arange(graph.n_edges), np.diff(graph.g_ptr) - 1)
        s = np.flatnonzero(start)
        seg_len = haversine_m(graph.g_lat[s], graph.g_lon[s], graph.g_lat[s + 1], graph.g_lon[s + 1])
        first = np.concatenate([[True], seg_edge[1:] != seg_edge[:-1]])
        cum = np.cumsum(seg_len) - seg_len
        keep = np.ones(len(s), bool) if snap_to is None else snap_to[seg_edge]
        self._seg_offset = (cum - np.maximum.accumulate(np.where(first, cum, 0.0)))[keep]
        self._start, self._seg_edge = s[keep], seg_edge[keep]
        s, e = self._start, self._start + 1
        self._ax, self._ay, self._dx, self._dy = gx[s], gy[s], gx[e] - gx[s], gy[e] - gy[s]
        pieces = np.maximum(1, np.ceil(np.hypot(self._dx, self._dy) / SAMPLE_SPACING_M)).astype(np.int64)
        owner = np.repeat(np.arange(len(s)), pieces)
        frac = (np.arange(len(owner)) - np.repeat(np.cumsum(pieces) - pieces, pieces) + 0.5) / pieces[owner]
        self._samples = cKDTree(
            np.column_stack([self._ax[owner] + frac * self._dx[owner], self._ay[owner] + frac * self._dy[owner]])
        )
        self._sample_seg = owner

    def nearest_vertex(self, lat_deg: float, lon_deg: float) -> tuple[int, float]:
        """The closest vertex and its distance in metres."""
        x, y = self.graph.frame.to_xy(lat_deg, lon_deg)
        distance, vertex = self._vertices.query((x, y))
        return int(vertex), float(distance)

    def _closest(self, segs: np.ndarray, x: float, y: float) -> tuple[int, float, float]:
        """Among segments, the closest one, the fraction along it and the distance."""
        dx, dy = self._dx[segs], self._dy[segs]
        frac = np.clip(
            ((x - self._ax[segs]) * dx + (y - self._ay[segs]) * dy) / np.maximum(dx * dx + dy * dy, 1e-12), 0.0, 1.0
        )
        dist = np.hypot(self._ax[segs] + frac * dx - x, self._ay[segs] + frac * dy - y)
        i = int(np.argmin(dist))
        return int(segs[i]), float(frac[i]), float(dist[i])

    def snap(self, lat_deg: float, lon_deg: float) -> EdgeSnap:
        """The closest point on any edge."""
        x, y = self.graph.frame.to_xy(lat_deg, lon_deg)
        near, idx = self._samples.query((x, y), k=min(K_SAMPLES, self._samples.n))
        seg, frac, dist = self._closest(np.unique(self._sample_seg[np.atleast_1d(idx)]), x, y)
        radius = dist + SAMPLE_SPACING_M / 2
        if np.atleast_1d(near)[-1] <= radius:
            seg, frac, dist = self._closest(
                np.unique(self._sample_seg[self._samples.query_ball_point((x, y), radius)]), x, y
            )
        px, py = self._ax[seg] + frac * self._dx[seg], self._ay[seg] + frac * self._dy[seg]
        lat, lon = self.graph.frame.to_latlon(px, py)
        p = self._start[seg]
        along = float(haversine_m(self.graph.g_lat[p], self.graph.g_lon[p], lat, lon))
        edge = int(self._seg_edge[seg])
        offset = min(float(self._seg_offset[seg]) + along, float(self.graph.e_len[edge]))
        return EdgeSnap(edge, int(p - self.graph.g_ptr[edge]), lat, lon, offset, dist)
