"""Roads mapped as a centre line are walked along either side (services/routing/sidewalks.py): a walk from one
sidewalk to a door on the other crosses where the map has a crossing and is told so; a walk along one side
crosses the side streets it meets and nothing else; sidewalks lie half the carriageway plus half a sidewalk off
the centre line; roads whose sidewalks are mapped beside them stay one line; and a walk starts on neither a
crossing nor a tunnel. Hand-made maps in metres."""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np
import pytest

from services.routing.mapbuild import build_map
from services.routing.route_result import InstructionKind as K
from services.routing.route_result import RouteResult
from services.routing.search import Router
from services.routing.sidewalks import LANE_WIDTH_M, SIDEWALK_WIDTH_M
from wayfinder.domain.walk_graph import WalkGraph, load_graph

LAT0, LON0 = 43.7, 7.4
M_LAT = math.radians(1) * 6_371_008.8
M_LON = M_LAT * math.cos(math.radians(LAT0))
KERBSIDE_M = LANE_WIDTH_M + SIDEWALK_WIDTH_M / 2  # two lanes
ROAD = {"highway": "residential", "name": "Avenue"}

# name: nodes {id: (x, y, tags)}, ways [(refs, tags)]; each map 1 km east of the one before
MAPS = {
    "midblock": (
        {1: (0, 0, {}), 2: (50, 0, {"highway": "crossing", "crossing": "zebra"}), 3: (100, 0, {})},
        [([1, 2, 3], ROAD)],
    ),
    "t_junction": (
        {1: (-100, 0, {}), 2: (0, 0, {}), 3: (100, 0, {}), 4: (0, 100, {})},
        [([1, 2, 3], ROAD), ([2, 4], {"highway": "residential", "name": "Side Street"})],
    ),
    "crossing_way": (
        {1: (0, 0, {}), 2: (50, 0, {}), 3: (100, 0, {}), 4: (50, -8, {}), 5: (50, 8, {})},
        [([1, 2, 3], ROAD), ([4, 2, 5], {"highway": "footway", "footway": "crossing", "crossing": "traffic_signals"})],
    ),
    "three_lanes": ({1: (0, 0, {}), 2: (100, 0, {})}, [([1, 2], {**ROAD, "lanes": "3", "oneway": "yes"})]),
    "tunnel": (
        {1: (0, 0, {}), 2: (100, 0, {}), 3: (0, -12, {}), 4: (100, -12, {})},
        [([1, 2], ROAD), ([3, 4], {"highway": "residential", "name": "Tunnel", "tunnel": "yes", "layer": "-1"})],
    ),
    "separate": (
        {1: (0, 0, {}), 2: (100, 0, {}), 3: (0, -6, {}), 4: (100, -6, {})},
        [([1, 2], {**ROAD, "sidewalk": "separate"}), ([3, 4], {"highway": "footway", "footway": "sidewalk"})],
    ),
}


def at(name: str, x_m: float, y_m: float) -> tuple[float, float]:
    x_m += 1000.0 * list(MAPS).index(name)
    return LAT0 + y_m / M_LAT, LON0 + x_m / M_LON


def osm_xml() -> str:
    nodes, ways = [], []
    for c, (name, (points, map_ways)) in enumerate(MAPS.items()):
        for n, (x, y, tags) in points.items():
            lat, lon = at(name, x, y)
            body = [f"    <tag k={quoteattr(k)} v={quoteattr(v)}/>" for k, v in tags.items()]
            nodes += [f'  <node id="{100 * c + n}" version="1" lat="{lat:.8f}" lon="{lon:.8f}">', *body, "  </node>"]
        for w, (refs, tags) in enumerate(map_ways):
            body = [f'    <nd ref="{100 * c + r}"/>' for r in refs]
            body += [f"    <tag k={quoteattr(k)} v={quoteattr(v)}/>" for k, v in tags.items()]
            ways += [f'  <way id="{100 * c + w + 1}" version="1">', *body, "  </way>"]
    return "\n".join(['<osm version="0.6" generator="wayfinder tests">', *nodes, *ways, "</osm>"])


@pytest.fixture(scope="module")
def graph(tmp_path_factory) -> WalkGraph:
    out = tmp_path_factory.mktemp("sidewalks")
    (out / "sidewalks.osm").write_text(osm_xml(), encoding="utf-8")
    return load_graph(build_map(out / "sidewalks.osm", out / "sidewalks.graph.npz").out)


@pytest.fixture(scope="module")
def router(graph) -> Router:
    return Router(graph)


def crossings(result: RouteResult) -> list:
    assert result.found, result.error
    return [i for i in result.instructions if i.kind == K.CROSSING]


def offsets_m(name: str, result: RouteResult) -> np.ndarray:
    """Each waypoint's distance north of the map's centre line (y = 0)."""
    lat0 = at(name, 0, 0)[0]
    return np.array([(w.lat_deg - lat0) * M_LAT for w in result.waypoints])


@pytest.mark.unit
def test_to_a_door_across_the_street_the_route_crosses_at_the_crossing_and_says_so(router):
    result = router.route(at("midblock", 20, -KERBSIDE_M), at("midblock", 80, KERBSIDE_M))
    (crossing,) = crossings(result)
    assert crossing.street_name == "Avenue" and crossing.crossing_type == "zebra"
    assert result.waypoints[crossing.waypoint_index].distance_m == pytest.approx(30, abs=0.5)
    assert result.length_m == pytest.approx(60 + 2 * KERBSIDE_M, abs=0.5)


@pytest.mark.unit
def test_along_one_side_of_a_street_nothing_is_crossed_and_the_walk_is_on_the_sidewalk(router):
    result = router.route(at("midblock", 20, -KERBSIDE_M - 0.8), at("midblock", 80, -KERBSIDE_M + 0.8))
    assert crossings(result) == []
    assert result.length_m == pytest.approx(60, abs=0.5)
    assert offsets_m("midblock", result) == pytest.approx(-KERBSIDE_M, abs=0.05)


@pytest.mark.unit
def test_the_side_is_the_one_nearer_the_point_even_near_the_centre_line(router):
    result = router.route(at("midblock", 20, -1.0), at("midblock", 80, -1.0))
    assert crossings(result) == [] and offsets_m("midblock", result) == pytest.approx(-KERBSIDE_M, abs=0.05)


@pytest.mark.parametrize(("side", "crossed"), [(-1, []), (1, ["Side Street"])])
@pytest.mark.unit
def test_walking_past_a_side_street_crosses_it_only_on_its_side(router, side, crossed):
    result = router.route(at("t_junction", -50, side * KERBSIDE_M), at("t_junction", 50, side * KERBSIDE_M))
    assert [i.street_name for i in crossings(result)] == crossed
    if crossed:
        assert result.length_m == pytest.approx(100, abs=0.5)  # the corners lie on the sidewalks' lines


@pytest.mark.unit
def test_a_crossing_way_is_the_one_crossing_of_its_road_and_keeps_its_signals(router):
    result = router.route(at("crossing_way", 20, -KERBSIDE_M), at("crossing_way", 80, KERBSIDE_M))
    (crossing,) = crossings(result)
    assert crossing.street_name == "Avenue" and crossing.crossing_type == "traffic_signals"


@pytest.mark.unit
def test_sidewalks_lie_half_the_carriageway_and_half_a_sidewalk_off_the_centre_line(router):
    result = router.route(at("three_lanes", 20, 3.0), at("three_lanes", 80, 3.0))
    assert offsets_m("three_lanes", result) == pytest.approx(3 * LANE_WIDTH_M / 2 + SIDEWALK_WIDTH_M / 2, abs=0.05)


@pytest.mark.unit
def test_a_road_whose_sidewalks_are_mapped_beside_it_stays_one_line(graph):
    way = 100 * list(MAPS).index("separate") + 1
    assert (graph.edge["way_id"] == way).sum() == 1
    assert not (graph.edge["crossing"][graph.edge["way_id"] == way] > 0).any()


@pytest.mark.unit
def test_a_walk_located_by_gnss_starts_on_the_street_not_in_the_tunnel_beneath_it(router):
    result = router.route(at("tunnel", 20, -8.5), at("tunnel", 80, -KERBSIDE_M))  # nearer the tunnel's sidewalk
    assert result.found and result.origin_snap_m == pytest.approx(8.5 - KERBSIDE_M, abs=0.05)
    assert "Tunnel" not in " ".join(i.text for i in result.instructions)
