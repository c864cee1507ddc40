"""Route geometry shared by map matching and route following: a polyline in a local metric frame with its
cumulative length, projection of a point onto it (nearest point, distance along, signed offset), and the
great-circle initial bearing of seed 001 eq. 1."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from wayfinder.domain.geo import LocalFrame


def initial_bearing_deg(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Seed 001 eq. 1: the great-circle initial bearing from point 1 to point 2, clockwise from north."""
    t1, t2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dl = math.radians(lon2_deg - lon1_deg)
    x = math.cos(t2) * math.sin(dl)
    y = math.cos(t1) * math.sin(t2) - math.sin(t1) * math.cos(t2) * math.cos(dl)
    return math.degrees(math.atan2(x, y)) % 360.0


@dataclass(frozen=True)
class Projection:
    segment: int
    x_m: float
    y_m: float
    along_m: float  # distance along the polyline from its start
    cross_m: float  # distance from the point to the polyline
    offset_m: float  # the same, signed: positive right of the route's direction


class RouteLine:
    """A polyline in a local frame, with its cumulative length, for projecting points onto it."""

    def __init__(self, frame: LocalFrame, points: Sequence[tuple[float, float]]) -> None:
        if len(points) < 2:
            raise ValueError("a route line needs at least two points")
        self.points = list(points)
        self.xy = np.array([frame.to_xy(lat, lon) for lat, lon in points])
        self.cum_m = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.xy, axis=0), axis=1))])

    @property
    def length_m(self) -> float:
        return float(self.cum_m[-1])

    def project(self, x_m: float, y_m: float, first: int = 0, last: int | None = None) -> Projection:
        """The nearest point on segments first..last (inclusive; segment i runs from point i to i + 1)."""
        last = len(self.xy) - 2 if last is None else min(last, len(self.xy) - 2)
        first = max(0, min(first, last))
        a, b = self.xy[first : last + 1], self.xy[first + 1 : last + 2]
        d = b - a
        seg_len2 = np.maximum((d * d).sum(axis=1), 1e-12)
        t = np.clip(((np.array([x_m, y_m]) - a) * d).sum(axis=1) / seg_len2, 0.0, 1.0)
        foot = a + d * t[:, None]
        dist = np.hypot(foot[:, 0] - x_m, foot[:, 1] - y_m)
        i = int(np.argmin(dist))
        if t[i] >= 1.0 and i + 1 < len(t) and dist[i + 1] <= dist[i] + 1e-9:
            i += 1  # at a vertex: the segment that leaves it, the way the route goes on (a missed turn faces it)
        seg = first + i
        along = self.cum_m[seg] + t[i] * math.sqrt(seg_len2[i])
        left = d[i, 0] * (y_m - foot[i, 1]) - d[i, 1] * (x_m - foot[i, 0]) > 0
        return Projection(
            seg,
            float(foot[i, 0]),
            float(foot[i, 1]),
            float(along),
            float(dist[i]),
            -float(dist[i]) if left else float(dist[i]),
        )
