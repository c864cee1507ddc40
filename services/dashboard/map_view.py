"""The loaded walking graph as the page draws it (every edge's geometry as a line of lat/lon points, crossings and
steps marked), and the checks a destination needs: is a point on the map, which mapped name does a search mean."""

from __future__ import annotations

import gzip
import json
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from wayfinder.domain.place_names import NameIndex, NameMatch
from wayfinder.domain.walk_graph import WalkGraph

# Routing snaps a destination to the nearest walkway within this distance; a point further from every mapped
# walkway is off the map (the graph's geometry points are at most a few tens of metres apart on long edges, so the
# check errs towards accepting a point routing will then answer "no walkway near").
OFF_MAP_M = 150.0
DECIMALS = 6  # 0.1 m


class DestinationError(ValueError):
    """A destination the map cannot take: off the map, or a name it does not hold; the message is one line."""


@dataclass(frozen=True)
class Destination:
    argument: str  # UserCommand.argument: "lat,lon" or the mapped name
    lat_deg: float
    lon_deg: float
    name: str = ""


class MapView:
    def __init__(self, graph: WalkGraph) -> None:
        self.graph = graph
        self.names = NameIndex(graph)
        x, y = graph.local_xy(graph.g_lat, graph.g_lon)
        self._points = cKDTree(np.column_stack([x, y]))
        self._json_gz = gzip.compress(json.dumps(self._drawing(), separators=(",", ":")).encode(), 6)

    def _drawing(self) -> dict:
        g = self.graph
        kind = g.meta["tables"]["footway"]
        crossing, steps = kind.index("crossing"), g.meta["tables"]["highway"].index("steps")
        lat, lon = np.round(g.g_lat, DECIMALS), np.round(g.g_lon, DECIMALS)
        lines = []
        for e in range(g.n_edges):
            a, b = int(g.g_ptr[e]), int(g.g_ptr[e + 1])
            mark = "c" if g.edge["footway"][e] == crossing else "s" if g.edge["highway"][e] == steps else ""
            lines.append([mark, *np.column_stack([lat[a:b], lon[a:b]]).ravel().tolist()])
        lat0, lon0 = g.meta["frame"]
        return {
            "source": g.meta.get("source", ""),
            "centre": [lat0, lon0],
            "bounds": [float(g.g_lat.min()), float(g.g_lon.min()), float(g.g_lat.max()), float(g.g_lon.max())],
            "lines": lines,
        }

    def drawing_gzip(self) -> bytes:
        """The drawing as gzipped JSON: {source, centre, bounds, lines: [[mark, lat, lon, lat, lon, ...]]}."""
        return self._json_gz

    def distance_m(self, lat_deg: float, lon_deg: float) -> float:
        """From the point to the nearest mapped walkway point."""
        x, y = self.graph.local_xy(np.asarray(lat_deg), np.asarray(lon_deg))
        return float(self._points.query([float(x), float(y)])[0])

    def point(self, lat_deg: float, lon_deg: float) -> Destination:
        if not (-90 <= lat_deg <= 90 and -180 <= lon_deg <= 180):
            raise DestinationError(f"not a position: {lat_deg}, {lon_deg}")
        off = self.distance_m(lat_deg, lon_deg)
        if off > OFF_MAP_M:
            raise DestinationError(
                f"{lat_deg:.6f}, {lon_deg:.6f} is off the map: {off:.0f} m from the nearest walkway "
                f"(at most {OFF_MAP_M:.0f} m)"
            )
        return Destination(f"{lat_deg:.7f},{lon_deg:.7f}", lat_deg, lon_deg)

    def named(self, query: str, near: tuple[float, float] | None) -> Destination:
        match: NameMatch | None = self.names.find(query, near)
        if match is None:
            close = self.names.suggestions(query)
            hint = f" (did you mean {', '.join(close)}?)" if close else ""
            raise DestinationError(f"no street or place named {query!r} on the map{hint}")
        return Destination(match.name, match.lat_deg, match.lon_deg, match.name)

    def search(self, query: str) -> list[str]:
        return self.names.matching(query)
