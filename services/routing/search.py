"""The router: snap origin and destination onto the nearest edges, run A* (astar.py) from the snapped point's two
edge ends to the destination's, weighted by a profile's costs (cost.py, cached per profile) and again by length
alone for the plain shortest path (seed 001 Fig. 4), and turn the best path into legs and instructions. With the
direction the user walks, setting off behind them costs TURN_AROUND_M more (Valhalla's and OSRM's origin heading).
Bad requests and unreachable destinations give a RouteResult with found=False and an error, never an exception."""

from __future__ import annotations

import math

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from services.routing import astar
from services.routing.cost import edge_costs
from services.routing.instruction_text import arrive
from services.routing.instructions import build_instructions
from services.routing.profile import Profile
from services.routing.route_result import Leg, RouteResult, Waypoint
from services.routing.snap import EdgeSnap, SpatialIndex
from services.routing.streets import followed_streets
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.place_names import NameIndex
from wayfinder.domain.route_line import initial_bearing_deg
from wayfinder.domain.walk_graph import WalkGraph

MAX_SNAP_M = 150.0
UNREACHABLE = "no route: destination not reachable on foot"
LatLonDeg = tuple[float, float]
# Setting off behind a walking user costs this many metres of the start edge more: turned around, a blind user has
# to find the new direction, and what looks shorter may be only as long (andorra_crossing_people: planned from a fix
# 2 m past a crossing, the route turned back to it while the walker went on to the zebra 30 m ahead, and the
# guidance led it onto the road). Only a heading within ALONG_DEG of the start edge's direction counts.
TURN_AROUND_M = 25.0
ALONG_DEG = 60.0


def _walk_ends(graph: WalkGraph) -> np.ndarray | None:
    """Where a walk may start or end: not inside a crossing (mid-road) or in a tunnel (a GNSS fix is not from
    there: in crossing_car a fix 10 m off put the walker in the tunnel beneath its street, 585 m from its
    destination); everywhere on a map that has nothing else."""
    ends = (graph.edge["crossing"] == 0) & (graph.edge["underground"] != 1)
    return ends if ends.any() else None


class Router:
    def __init__(self, graph: WalkGraph, max_snap_m: float = MAX_SNAP_M) -> None:
        self.graph = graph
        self.max_snap_m = max_snap_m
        self.index = SpatialIndex(graph, _walk_ends(graph))
        self.names = NameIndex(graph)
        self.streets = followed_streets(graph)
        self._xyz = astar.unit_xyz(graph.v_lat, graph.v_lon)
        self.component = connected_components(
            coo_matrix((np.ones(graph.n_edges), (graph.e_u, graph.e_v)), shape=(graph.n_vertices,) * 2), directed=False
        )[1]
        self._work = astar.Workspace(graph.n_vertices, len(graph.heads))
        self._length = (graph.e_len, graph.e_len[graph.arc_edge])
        self._costs: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        astar.warm_up()

    def costs(self, profile: Profile) -> tuple[np.ndarray, np.ndarray]:
        """The profile's cost per edge and per CSR arc, computed once per profile."""
        key = profile.model_dump_json()
        if key not in self._costs:
            cost = edge_costs(self.graph, profile)
            self._costs[key] = (cost, cost[self.graph.arc_edge])
        return self._costs[key]

    def route(
        self,
        origin: LatLonDeg,
        destination: LatLonDeg | None = None,
        destination_name: str = "",
        profile: Profile | None = None,
        heading_deg: float | None = None,
    ) -> RouteResult:
        """The accessible route from origin to a destination point, or to the place a name matches nearest origin;
        `heading_deg`: the direction the user walks, if known (a start behind them costs TURN_AROUND_M more)."""
        profile = profile or Profile()
        place = ""
        if destination is None:
            if not destination_name.strip():
                return RouteResult(False, "no route: no destination or destination name given")
            match = self.names.find(destination_name, near=origin)
            if match is None:
                return RouteResult(False, f"no route: no street or place named {destination_name.strip()!r} here")
            destination, place = (match.lat_deg, match.lon_deg), match.name
        start, end = self.index.snap(*origin), self.index.snap(*destination)
        for what, snap in (("origin", start), ("destination", end)):
            if snap.distance_m > self.max_snap_m:
                return RouteResult(
                    False,
                    f"no route: {what} is {snap.distance_m:.0f} m from the nearest walkable way "
                    f"(limit {self.max_snap_m:.0f} m)",
                )
        if self.component[self.graph.e_u[start.edge]] != self.component[self.graph.e_u[end.edge]]:
            return RouteResult(False, UNREACHABLE)
        found = self.search(start, end, *self.costs(profile), behind=self._behind(start, heading_deg))
        if found is None:
            return RouteResult(False, UNREACHABLE)
        cost, legs = found
        shortest = self.search(start, end, *self._length)
        if legs:
            waypoints, instructions = build_instructions(self.graph, legs, self.streets, place)
        else:  # already there
            waypoints = [Waypoint(end.lat_deg, end.lon_deg, 0, 0.0)]
            instructions = [arrive(0, place)]
        return RouteResult(
            True,
            "",
            waypoints,
            instructions,
            sum(leg.length_m for leg in legs),
            shortest[0] if shortest else np.nan,
            cost,
            start.distance_m,
            end.distance_m,
            place,
            profile.name,
            legs,
        )

    def _behind(self, start: EdgeSnap, heading_deg: float | None) -> int | None:
        """Which end of the start edge lies behind a user walking along it (0: u, 1: v); None without a heading or
        walking across the edge."""
        if heading_deg is None or not math.isfinite(heading_deg):
            return None
        lat, lon, _ = self._geometry(start.edge)
        i = min(start.segment, len(lat) - 2)
        off = abs(wrap_deg(heading_deg - initial_bearing_deg(lat[i], lon[i], lat[i + 1], lon[i + 1])))
        if off <= ALONG_DEG:
            return 0
        if off >= 180.0 - ALONG_DEG:
            return 1
        return None

    def search(
        self,
        start: EdgeSnap,
        end: EdgeSnap,
        edge_cost: np.ndarray,
        arc_cost: np.ndarray,
        behind: int | None = None,
    ) -> tuple[float, list[Leg]] | None:
        """Cheapest cost and legs between two snapped points, None when unreachable; `behind`: the start edge's end
        (0: u, 1: v) that setting off toward costs TURN_AROUND_M more."""
        g = self.graph
        so, sd = (edge_cost[e] / max(g.e_len[e], 1e-9) for e in (start.edge, end.edge))  # cost per metre
        sources = np.array([g.e_u[start.edge], g.e_v[start.edge]], np.int64)
        targets = np.array([g.e_u[end.edge], g.e_v[end.edge]], np.int64)
        source_cost = np.array([so * start.offset_m, so * (g.e_len[start.edge] - start.offset_m)])
        target_cost = np.array([sd * end.offset_m, sd * (g.e_len[end.edge] - end.offset_m)])
        direct = so * abs(end.offset_m - start.offset_m) if start.edge == end.edge else np.inf
        if behind is not None:
            source_cost[behind] += so * TURN_AROUND_M
            if start.edge == end.edge and (end.offset_m < start.offset_m) == (behind == 0):
                direct += so * TURN_AROUND_M
        best, target = self._astar(
            sources, source_cost, targets, target_cost, (end.lat_deg, end.lon_deg), direct, arc_cost
        )
        if not np.isfinite(best):
            return None
        if target < 0:
            leg = self._between(start, end)
            return float(best), [leg] if leg.length_m > 0 else []
        arcs, source = astar.walk_back(self._work.pred_arc, self._work.pred_vertex, target)
        legs = [self._partial(start, to_v=source == g.e_v[start.edge], reverse=False)]
        for arc in arcs:
            edge = int(g.arc_edge[arc])
            legs.append(self._whole(edge, forward=bool(g.heads[arc] == g.e_v[edge])))
        legs.append(self._partial(end, to_v=target == g.e_v[end.edge], reverse=True))
        return float(best), [leg for leg in legs if leg.length_m > 0]

    def _astar(
        self,
        sources: np.ndarray,
        source_cost: np.ndarray,
        targets: np.ndarray,
        target_cost: np.ndarray,
        target: LatLonDeg,
        bound: float,
        arc_cost: np.ndarray,
    ) -> tuple[float, int]:
        g, w = self.graph, self._work
        best, reached, _ = astar.astar(
            g.indptr,
            g.heads,
            arc_cost,
            self._xyz,
            astar.unit_xyz(*target),
            sources,
            source_cost,
            targets,
            target_cost,
            bound,
            w.g,
            w.pred_arc,
            w.pred_vertex,
            w.seen,
            w.closed,
            w.next_stamp(),
            w.heap_f,
            w.heap_v,
        )
        return float(best), int(reached)

    def vertex_cost(self, source: int, target: int, profile: Profile | None = None) -> float:
        """Cheapest cost between two vertices (by length alone without a profile), inf when unreachable."""
        arc_cost = self._length[1] if profile is None else self.costs(profile)[1]
        one = np.zeros(1)
        return self._astar(
            np.array([source]),
            one,
            np.array([target]),
            one,
            (self.graph.v_lat[target], self.graph.v_lon[target]),
            np.inf,
            arc_cost,
        )[0]

    def _geometry(self, edge: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.graph.g_ptr[edge], self.graph.g_ptr[edge + 1]
        return self.graph.g_lat[a:b], self.graph.g_lon[a:b], self.graph.g_osm[a:b]

    def _whole(self, edge: int, forward: bool) -> Leg:
        lat, lon, osm = self._geometry(edge)
        step = 1 if forward else -1
        return Leg(edge, forward, lat[::step], lon[::step], osm[::step], float(self.graph.e_len[edge]))

    def _partial(self, snap: EdgeSnap, to_v: bool, reverse: bool) -> Leg:
        """From the snapped point to one end of its edge (reverse: from that end to the point)."""
        lat, lon, osm = self._geometry(snap.edge)
        cut = slice(snap.segment + 1, None) if to_v else slice(snap.segment, None, -1)
        pts = [np.concatenate([[p], a[cut]]) for p, a in ((snap.lat_deg, lat), (snap.lon_deg, lon), (0, osm))]
        length = float(self.graph.e_len[snap.edge]) - snap.offset_m if to_v else snap.offset_m
        if reverse:
            return Leg(snap.edge, not to_v, *(p[::-1] for p in pts), length)
        return Leg(snap.edge, to_v, *pts, length)

    def _between(self, start: EdgeSnap, end: EdgeSnap) -> Leg:
        """Along one edge between two snapped points."""
        lat, lon, osm = self._geometry(start.edge)
        forward = end.offset_m >= start.offset_m
        a, b = (start, end) if forward else (end, start)
        inner = slice(a.segment + 1, b.segment + 1)
        pts = [
            np.concatenate([[pa], arr[inner], [pb]])
            for pa, pb, arr in ((a.lat_deg, b.lat_deg, lat), (a.lon_deg, b.lon_deg, lon), (0, 0, osm))
        ]
        step = 1 if forward else -1
        return Leg(start.edge, forward, *(p[::step] for p in pts), abs(end.offset_m - start.offset_m))
