"""The routing engine on real OpenStreetMap extracts (../shared/data/osm): maps build in reasonable time, A*
costs equal scipy's Dijkstra on random reachable pairs, routes between arbitrary points equal the best of the
snapped edges' ends, nearest vertex and nearest edge equal brute force, unreachable pairs give an error."""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from services.routing.instructions import STAGE_GAP_M
from services.routing.mapbuild import MapBuildReport, build_map
from services.routing.profile import load_profile
from services.routing.search import TURN_AROUND_M, UNREACHABLE, Router
from tests.helpers import bound_s, needs_shared
from wayfinder.domain.geo import LocalFrame, heading_of, wrap_deg
from wayfinder.domain.walk_graph import haversine_m, load_graph

OSM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "osm"
MAPS = ("monaco", "helsinki")

pytestmark = needs_shared("osm/monaco.osm.pbf", "osm/helsinki.osm.pbf")


@pytest.fixture(scope="session")
def built_maps(tmp_path_factory) -> dict[str, MapBuildReport]:
    out = tmp_path_factory.mktemp("maps")
    return {name: build_map(OSM / f"{name}.osm.pbf", out / f"{name}.graph.npz") for name in MAPS}


@pytest.fixture(scope="session")
def routers(built_maps: dict[str, MapBuildReport]) -> dict[str, Router]:
    built = {}
    for name, report in built_maps.items():
        assert report.vertices > 3000 and report.largest_component_share > 0.7
        built[name] = Router(load_graph(report.out))
    return built


@pytest.mark.realtime
@pytest.mark.parametrize("name", MAPS)
def test_maps_build_in_reasonable_time(built_maps, name):
    report = built_maps[name]
    assert report.seconds < bound_s(20), f"{name} took {report.seconds:.1f} s to build"


def dijkstra_matrix(router: Router, cost: np.ndarray) -> csr_matrix:
    """Both directions of every edge, the cheapest of parallel edges (csr_matrix would sum them)."""
    g = router.graph
    u, v = np.concatenate([g.e_u, g.e_v]), np.concatenate([g.e_v, g.e_u])
    c = np.concatenate([cost, cost])
    order = np.lexsort((c, v, u))
    u, v, c = u[order], v[order], c[order]
    first = np.concatenate([[True], (u[1:] != u[:-1]) | (v[1:] != v[:-1])])
    return csr_matrix((c[first], (u[first], v[first])), shape=(g.n_vertices,) * 2)


@pytest.mark.parametrize("name", MAPS)
@pytest.mark.unit
def test_astar_equals_dijkstra_on_random_reachable_pairs(routers, name):
    router = routers[name]
    profile = load_profile("default")
    rng = np.random.default_rng(6)
    sources = rng.choice(router.graph.n_vertices, 50, replace=False)
    dist = dijkstra(dijkstra_matrix(router, router.costs(profile)[0]), indices=sources)
    checked = 0
    for row, source in enumerate(sources):
        reachable = np.flatnonzero(np.isfinite(dist[row]))
        for target in rng.choice(reachable, 20):
            assert router.vertex_cost(int(source), int(target), profile) == pytest.approx(
                dist[row, target], rel=1e-9, abs=1e-6
            )
            checked += 1
    assert checked == 1000


@pytest.mark.parametrize("name", MAPS)
@pytest.mark.unit
def test_routes_between_points_equal_the_best_of_the_snapped_ends(routers, name):
    router = routers[name]
    g = router.graph
    cost = router.costs(load_profile("default"))[0]
    rng = np.random.default_rng(7)
    pairs = rng.choice(np.flatnonzero(router.component == np.bincount(router.component).argmax()), (60, 2))
    jitter = rng.normal(0, 0.0002, (60, 2, 2))  # ~20 m off the vertices
    points = np.stack([g.v_lat[pairs], g.v_lon[pairs]], axis=-1) + jitter
    snaps = [(router.index.snap(*o), router.index.snap(*d)) for o, d in points]
    ends = np.unique([[g.e_u[s.edge], g.e_v[s.edge]] for pair in snaps for s in pair])
    dist = dijkstra(dijkstra_matrix(router, cost), indices=ends)
    row = {v: i for i, v in enumerate(ends)}
    per_m = cost / np.maximum(g.e_len, 1e-9)
    routed = 0
    for (origin, destination), (start, end) in zip(points, snaps, strict=True):
        result = router.route(tuple(origin), tuple(destination))
        if router.component[g.e_u[start.edge]] != router.component[g.e_u[end.edge]]:  # jitter left the component
            assert not result.found and result.error == UNREACHABLE
            continue
        expect = min(
            per_m[start.edge] * a + dist[row[u], w] + per_m[end.edge] * b
            for u, a in ((g.e_u[start.edge], start.offset_m), (g.e_v[start.edge], g.e_len[start.edge] - start.offset_m))
            for w, b in ((g.e_u[end.edge], end.offset_m), (g.e_v[end.edge], g.e_len[end.edge] - end.offset_m))
        )
        if start.edge == end.edge:
            expect = min(expect, per_m[start.edge] * abs(end.offset_m - start.offset_m))
        assert result.found and result.cost == pytest.approx(expect, rel=1e-9, abs=1e-6)
        assert result.shortest_length_m <= result.length_m + 1e-6 <= result.cost + 2e-6
        lat = np.array([w.lat_deg for w in result.waypoints])
        lon = np.array([w.lon_deg for w in result.waypoints])
        walked = haversine_m(lat[:-1], lon[:-1], lat[1:], lon[1:]).sum()
        assert walked == pytest.approx(result.length_m, abs=0.01)
        assert result.instructions[0].kind == 1 and result.instructions[-1].kind == 10
        at_m = [result.waypoints[i.waypoint_index].distance_m for i in result.instructions]
        assert at_m == sorted(at_m)
        pairs_in_a_row = itertools.pairwise(zip(at_m, result.instructions, strict=True))
        assert all(b - a > STAGE_GAP_M for (a, i), (b, j) in pairs_in_a_row if i.kind == j.kind == 7)  # stages merged
        routed += 1
    assert routed >= 40


@pytest.mark.parametrize("name", MAPS)
@pytest.mark.unit
def test_nearest_vertex_and_edge_equal_brute_force(routers, name):
    router = routers[name]
    g = router.graph
    rng = np.random.default_rng(8)
    lat = rng.uniform(g.v_lat.min(), g.v_lat.max(), 200)
    lon = rng.uniform(g.v_lon.min(), g.v_lon.max(), 200)
    vx, vy = g.local_xy(g.v_lat, g.v_lon)
    gx, gy = g.local_xy(g.g_lat, g.g_lon)
    starts = np.ones(len(gx), bool)
    starts[g.g_ptr[1:] - 1] = False
    walk_end = (g.edge["crossing"] == 0) & (g.edge["underground"] != 1)  # no walk starts in a crossing or tunnel
    starts &= np.repeat(walk_end, np.diff(g.g_ptr))
    ax, ay, bx, by = gx[starts], gy[starts], gx[np.flatnonzero(starts) + 1], gy[np.flatnonzero(starts) + 1]
    for a, b in zip(lat, lon, strict=True):
        x, y = g.frame.to_xy(a, b)
        vertex, distance = router.index.nearest_vertex(a, b)
        assert distance == pytest.approx(np.hypot(vx - x, vy - y).min(), abs=1e-6)
        assert np.hypot(vx[vertex] - x, vy[vertex] - y) == pytest.approx(distance, abs=1e-9)
        t = np.clip(
            ((x - ax) * (bx - ax) + (y - ay) * (by - ay)) / np.maximum((bx - ax) ** 2 + (by - ay) ** 2, 1e-12), 0, 1
        )
        brute = np.hypot(ax + t * (bx - ax) - x, ay + t * (by - ay) - y).min()
        assert router.index.snap(a, b).distance_m == pytest.approx(brute, abs=1e-6)


@pytest.mark.unit
def test_unreachable_pair_gives_found_false(routers):
    router = routers["monaco"]
    g = router.graph
    big = np.bincount(router.component).argmax()
    inside = int(np.flatnonzero(router.component == big)[0])
    outside = np.flatnonzero(router.component != big)
    lone = int(outside[np.argmax(np.bincount(router.component[outside])[router.component[outside]])])
    result = router.route((g.v_lat[inside], g.v_lon[inside]), (g.v_lat[lone], g.v_lon[lone]))
    assert not result.found and result.error == UNREACHABLE and result.waypoints == []
    assert router.vertex_cost(inside, lone) == np.inf


def _sets_off_deg(result) -> float:
    """The bearing from a route's start to its first waypoint 1 m or more along it."""
    first = result.waypoints[0]
    frame = LocalFrame(first.lat_deg, first.lon_deg)
    away = next(w for w in result.waypoints if w.distance_m >= 1.0)
    return heading_of(*frame.to_xy(away.lat_deg, away.lon_deg))


@pytest.mark.unit
@needs_shared("osm/andorra.osm.pbf")
def test_a_walking_users_route_sets_off_ahead_unless_turning_around_saves_more(tmp_path: Path):
    """andorra_crossing_people: planned from its first fix, 2 m past a crossing with the walker going north-east,
    the route turned back to that crossing while the walker went on to the zebra 30 m ahead, and the guidance led
    it onto the road. Walking north-east, the route now sets off north-east and crosses at the zebra."""
    router = Router(load_graph(build_map(OSM / "andorra.osm.pbf", tmp_path / "andorra.graph.npz").out))
    start, end = (42.534017, 1.580587), (42.5347675, 1.5810802)
    plain, walking = router.route(start, end), router.route(start, end, heading_deg=40.0)
    assert abs(wrap_deg(_sets_off_deg(plain) - 40.0)) > 120  # the trap: without the heading, it turns back
    assert abs(wrap_deg(_sets_off_deg(walking) - 40.0)) < 30
    assert walking.length_m <= plain.length_m + TURN_AROUND_M
    toward = router.route(start, end, heading_deg=220.0)  # walking toward that crossing: the same route
    assert (toward.cost, toward.length_m) == (plain.cost, plain.length_m)


@pytest.mark.unit
def test_a_heading_costs_at_most_a_turn_around(routers):
    """On random Monaco pairs and headings: never cheaper than without a heading, never dearer than turning round."""
    router = routers["monaco"]
    g = router.graph
    per_m = router.costs(load_profile("default"))[0] / np.maximum(g.e_len, 1e-9)
    rng = np.random.default_rng(11)
    big = np.flatnonzero(router.component == np.bincount(router.component).argmax())
    pairs = rng.choice(big, (40, 2))
    points = np.stack([g.v_lat[pairs], g.v_lon[pairs]], axis=-1) + rng.normal(0, 0.0002, (40, 2, 2))
    compared = 0
    for (origin, destination), heading in zip(points, rng.uniform(0, 360, 40), strict=True):
        plain = router.route(tuple(origin), tuple(destination))
        walking = router.route(tuple(origin), tuple(destination), heading_deg=float(heading))
        if not plain.found:
            continue
        turn = per_m[router.index.snap(*origin).edge] * TURN_AROUND_M
        assert plain.cost - 1e-6 <= walking.cost <= plain.cost + turn + 1e-6
        compared += 1
    assert compared >= 30
