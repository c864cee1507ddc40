"""The routing engine on a hand-made map (tests/data/routing_small.osm, laid out in metres; see its header):
which ways the filter keeps, tags and crossing-node tags in the graph, per-profile costs, routes and their
instructions, name lookup, and clear errors for bad maps and profiles."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from services.routing import osm_tags
from services.routing.mapbuild import MAPS_DIR, build_map, default_output
from services.routing.profile import ProfileError, load_profile
from services.routing.route_result import InstructionKind as K
from services.routing.route_result import to_proto
from services.routing.search import UNREACHABLE, Router
from tests.helpers import TEST_DATA
from wayfinder.domain.place_names import normalize
from wayfinder.domain.walk_graph import MapError, load_graph, save_graph
from wayfinder.msgs import navigation_pb2

pytestmark = pytest.mark.unit

SMALL = TEST_DATA / "routing_small.osm"
LAT0, LON0 = 43.73, 7.42  # the map's origin; x east, y north in metres
M_LAT = math.radians(1) * 6_371_008.8
M_LON = M_LAT * math.cos(math.radians(LAT0))


def at(x_m: float, y_m: float) -> tuple[float, float]:
    return LAT0 + y_m / M_LAT, LON0 + x_m / M_LON


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return build_map(SMALL, tmp_path_factory.mktemp("maps") / "small.graph.npz")


@pytest.fixture(scope="module")
def router(built) -> Router:
    return Router(load_graph(built.out))


def edges_of_way(router: Router, way_id: int) -> np.ndarray:
    return np.flatnonzero(router.graph.edge["way_id"] == way_id)


def test_filter_keeps_pedestrian_ways_and_drops_the_rest(built, router):
    kept = set(router.graph.edge["way_id"].tolist()) - {0}  # 0: crossings made between sidewalks (sidewalks.py)
    assert kept == {*range(100, 111), 115, 117, 118}
    assert built.dropped_ways == 5  # motorway, access=private, foot=no, primary without sidewalk, cycleway
    assert osm_tags.walkable({"highway": "trunk", "sidewalk": "both"}) is False
    assert osm_tags.walkable({"highway": "primary", "sidewalk:both": "yes"}) is True
    assert osm_tags.walkable({"highway": "primary"}) is False
    assert osm_tags.walkable({"highway": "primary"}, keep_primary=True) is True
    assert osm_tags.walkable({"highway": "service", "access": "no", "foot": "designated"}) is True
    assert osm_tags.walkable({"highway": "footway", "foot": "use_sidepath"}) is False
    assert osm_tags.maxspeed_kmh("30 mph") == pytest.approx(48.28, abs=0.01)
    assert osm_tags.maxspeed_kmh("FR:urban") == 50.0


def test_way_tags_reach_the_edges(router):
    g = router.graph
    sidewalk = g.edge[edges_of_way(router, 101)[0]]
    assert (
        g.text(sidewalk["surface"]),
        g.text(sidewalk["smoothness"]),
        sidewalk["lit"],
        sidewalk["width_m"],
        sidewalk["paved"],
        osm_tags.FOOTWAYS[sidewalk["footway"]],
    ) == ("asphalt", "good", 1, 2.5, 1, "sidewalk")
    road = g.edge[edges_of_way(router, 100)[0]]
    assert (road["lanes"], road["maxspeed_kmh"], osm_tags.SIDEWALKS[road["sidewalk"]]) == (3, 50, "separate")
    steps = g.edge[edges_of_way(router, 106)[0]]
    assert (steps["step_count"], steps["handrail"], g.text(steps["incline"])) == (12, 1, "up")
    assert len(edges_of_way(router, 101)) == 4  # split at the three crossings
    assert g.g_osm[g.g_ptr[edges_of_way(router, 103)[0]] + 1] == 31  # the kerb node stays as geometry


def test_crossing_node_tags_reach_crossing_edges_and_vertices(router):
    g = router.graph
    c1 = g.edge[edges_of_way(router, 103)]  # the way has no crossing tags; its nodes do
    assert set(c1["sound"]) == {1} and set(c1["vibration"]) == {1} and set(c1["tactile"]) == {1}
    assert {g.text(s) for s in c1["kerb"]} == {"lowered"}
    assert {g.text(s) for s in c1["crossed_name"]} == {"Rue Grimaldi"}
    assert set(c1["crossed_lanes"]) == {3} and c1["crossing_share"].sum() == pytest.approx(1.0)
    c2, c3 = g.edge[edges_of_way(router, 104)], g.edge[edges_of_way(router, 105)]
    assert set(c2["sound"]) == {0} and set(c2["vibration"]) == {-1}
    assert {osm_tags.CROSSINGS[c] for c in c3["crossing"]} == {"uncontrolled"}
    node3 = int(np.searchsorted(g.v_osm, 3))
    assert g.v_osm[node3] == 3 and g.vertex[node3]["sound"] == 1
    assert osm_tags.CROSSINGS[g.vertex[node3]["crossing"]] == "signals"


@pytest.mark.parametrize(
    ("profile", "c1", "c2", "c3", "steps", "road"),
    [
        ("default", 5 / 2, (5 + 10) / 2, (5 + 10 + 10 + 50) / 2, 2.0, 3.0),
        ("cautious", 10 / 2, (10 + 60 + 20) / 2, (10 + 40 + 60 + 20 + 300) / 2, 10.0, 3.0),
    ],
)
def test_costs_per_profile(router, profile, c1, c2, c3, steps, road):
    g = router.graph
    cost = router.costs(load_profile(profile))[0]
    for way, penalty in ((103, c1), (104, c2), (105, c3)):  # crossings: length + their half of the penalty
        e = edges_of_way(router, way)
        np.testing.assert_allclose(cost[e], g.e_len[e] + penalty, rtol=1e-12)
    for way, per_m in ((106, steps), (100, road), (101, 1.0), (110, 1.2), (115, 1.05), (117, 1.3)):
        e = edges_of_way(router, way)  # road: residential at 50 km/h scores 2.0, x1.5 beside mapped sidewalks
        np.testing.assert_allclose(cost[e], g.e_len[e] * per_m, rtol=1e-12)
    assert (cost >= g.e_len).all()


def test_default_route_crosses_with_sound_and_takes_the_steps(router):
    result = router.route(at(5, -12), at(120, 72), profile=load_profile("default"))
    assert result.found and result.error == ""
    kinds = [i.kind for i in result.instructions]
    assert kinds == [K.DEPART, K.CROSSING, K.STEPS, K.CONTINUE, K.TURN_RIGHT, K.ARRIVE]
    depart, crossing, steps, _, turn, arrive = result.instructions
    assert depart.text == "Head east along the sidewalk"
    assert crossing.text == (
        "Turn left and cross Rue Grimaldi at traffic lights with sound and vibration, tactile paving"
    )
    assert (
        crossing.crossing_type,
        crossing.signal_sound,
        crossing.signal_vibration,
        crossing.tactile_paving,
        crossing.street_name,
    ) == ("traffic_signals", True, True, True, "Rue Grimaldi")
    assert crossing.turn_deg == pytest.approx(-90, abs=1)
    assert steps.text == "Steps up, 12 steps, handrail"
    assert (turn.text, turn.street_name, round(turn.turn_deg)) == (
        "Turn right onto Allée des Pins",
        "Allée des Pins",
        90,
    )
    assert arrive.waypoint_index == len(result.waypoints) - 1
    assert result.waypoints[crossing.waypoint_index].node_id == 13  # the south end of crossing C1
    assert result.waypoints[0].node_id == 0 and result.waypoints[-1].node_id == 0  # snapped onto edges
    assert result.length_m == pytest.approx(80 + 20 + 30 + 30 + 35, abs=0.1)
    assert result.waypoints[-1].distance_m == pytest.approx(result.length_m, abs=1e-6)
    assert result.cost == pytest.approx(80 + 20 + 5 + 2 * 30 + 30 + 35, abs=0.1)
    assert result.shortest_length_m == pytest.approx(result.length_m)
    assert result.origin_snap_m == pytest.approx(2.0, abs=0.01)


def test_cautious_route_avoids_the_steps_and_changes_side(router):
    result = router.route(at(5, -12), at(120, 72), profile=load_profile("cautious"))
    kinds = [i.kind for i in result.instructions]
    assert K.STEPS not in kinds and K.SIDE_OF_STREET_CHANGE in kinds
    assert result.length_m == pytest.approx(80 + 20 + 115 + 60 + 80, abs=0.1)
    assert result.shortest_length_m == pytest.approx(195, abs=0.1)


@pytest.mark.parametrize(("profile", "sound", "length_m"), [("default", False, 130), ("cautious", True, 190)])
def test_signal_with_sound_is_worth_a_detour_to_the_cautious(router, profile, sound, length_m):
    result = router.route(at(0, -12), at(0, 12), profile=load_profile(profile))
    crossings = [i for i in result.instructions if i.kind == K.CROSSING]
    assert len(crossings) == 1 and crossings[0].signal_sound is sound
    assert result.length_m == pytest.approx(length_m, abs=0.1)


def _small_with_road_tags(tmp_path: Path, tags: dict[str, str]) -> Router:
    """The small map with Rue Grimaldi (way 100, drawn west to east) tagged `tags`."""
    text = SMALL.read_text()
    at_road = text.index('<tag k="highway" v="residential"/>', text.index('<way id="100"'))
    extra = "".join(f'<tag k="{k}" v="{v}"/>' for k, v in tags.items())
    osm = tmp_path / "small.osm"
    osm.write_text(text[:at_road] + extra + text[at_road:])
    return Router(load_graph(build_map(osm, tmp_path / "small.graph.npz").out))


@pytest.mark.parametrize(
    ("tags", "heading_deg", "northbound", "southbound"),
    [
        ({"oneway": "yes"}, 90.0, "left", "right"),
        ({"oneway": "-1"}, 270.0, "right", "left"),
        ({}, None, "", ""),  # two-way
        ({"oneway": "yes", "oneway:bicycle": "no"}, None, "", ""),  # cyclists ride against it: from either side
    ],
)
def test_a_crossing_of_a_one_way_road_says_which_side_its_traffic_comes_from(
    tmp_path, tags, heading_deg, northbound, southbound
):
    router = _small_with_road_tags(tmp_path, tags)
    crossed = router.graph.edge[edges_of_way(router, 103)]["crossed_traffic_deg"]
    if heading_deg is None:
        assert np.isnan(crossed).all()
    else:
        assert crossed == pytest.approx(heading_deg, abs=0.5)
    for start, end, side in ((at(85, -12), at(85, 12), northbound), (at(85, 12), at(85, -12), southbound)):
        crossings = [i for i in router.route(start, end).instructions if i.kind == K.CROSSING]
        assert [i.traffic_from for i in crossings] == [side]
        proto = to_proto(router.route(start, end)).instructions
        assert [i.traffic_from for i in proto if i.kind == navigation_pb2.INSTRUCTION_KIND_CROSSING] == [side]


def test_oneway_tags_read_as_a_pedestrian_needs_them():
    assert osm_tags.oneway({"oneway": "yes"}) == osm_tags.oneway({"junction": "roundabout"}) == 1
    assert osm_tags.oneway({"oneway": "-1"}) == -1
    assert osm_tags.oneway({"junction": "roundabout", "oneway": "no"}) == 0
    assert osm_tags.oneway({"oneway": "yes", "cycleway": "opposite_lane"}) == 0
    assert osm_tags.oneway({"oneway": "yes", "oneway:bus": "no"}) == 0


def test_route_along_one_edge_and_to_proto(router):
    result = router.route(at(0, -12), at(40, -11))
    assert [i.kind for i in result.instructions] == [K.DEPART, K.ARRIVE]
    assert result.length_m == pytest.approx(40, abs=0.01)
    msg = to_proto(result, route_id=7)
    assert (msg.found, msg.route_id, len(msg.waypoints), msg.instructions[0].kind) == (True, 7, 2, 1)
    assert msg.waypoints[1].distance_m == pytest.approx(40, abs=0.01)


def test_route_to_where_one_stands(router):
    result = router.route(at(0, -10), at(0, -10))
    assert result.found and result.length_m == 0 and [i.kind for i in result.instructions] == [K.ARRIVE]
    assert len(result.waypoints) == 1 and result.instructions[0].waypoint_index == 0


def test_unreachable_and_far_requests_give_errors_not_exceptions(router):
    assert router.route(at(5, -12), at(520, 501)).error == UNREACHABLE
    far = router.route(at(5, -2000), at(5, -12))
    assert not far.found and far.error.startswith("no route: origin is ") and "walkable way" in far.error
    assert not to_proto(far).found and to_proto(far).error == far.error
    assert "no destination" in router.route(at(5, -12)).error


@pytest.mark.parametrize(
    ("query", "name"),
    [
        ("musee oceanographique", "Musée Océanographique"),
        ("CAFE DE L'OPERA", "Café de l'Opéra"),
        ("chemin des pecheurs", "Chemin des Pêcheurs"),
        ("Chemin des Pecheur", "Chemin des Pêcheurs"),
        ("pins", "Allée des Pins"),
        ("boulevard albert ier", "Boulevard Albert Ier"),
    ],
)
def test_names_forgive_case_accents_and_spelling(router, query, name):
    assert router.names.find(query, near=at(0, 0)).name == name


def test_names_need_every_word(router):
    assert router.names.find("Rue des Pêcheurs") is None  # not Chemin des Pêcheurs, nor Rue Grimaldi
    assert router.names.suggestions("Chemin des Pecheurz") == ["Chemin des Pêcheurs"]


def test_route_by_name(router):
    result = router.route(at(5, -12), destination_name="café de l'opera")
    assert result.found and result.destination_name == "Café de l'Opéra"
    assert result.instructions[-1].text == "Arrive at Café de l'Opéra"
    missing = router.route(at(5, -12), destination_name="Stade Louis II")
    assert not missing.found and "Stade Louis II" in missing.error
    assert normalize("  Allée—des  Pins! ") == "allee des pins"


def test_default_output_is_in_maps():
    assert default_output(Path("/data/monaco.osm.pbf")) == MAPS_DIR / "monaco.graph.npz"
    for name in ("small.osm", "small.osm.pbf", "small.pbf", "small.osm.gz", "small.osm.bz2"):
        assert default_output(Path(name)) == MAPS_DIR / "small.graph.npz", name
    assert MAPS_DIR == Path(__file__).resolve().parents[1] / "maps"


def test_bad_map_files_give_one_line_map_errors(tmp_path):
    garbage = tmp_path / "garbage.osm.pbf"
    garbage.write_bytes(b"\x00\x01not a pbf" * 10)
    empty = tmp_path / "empty.osm"
    empty.write_text('<osm version="0.6"><node id="1" version="1" lat="1" lon="1"/></osm>')
    broken = tmp_path / "broken.graph.npz"
    broken.write_bytes(b"PK\x03\x04 truncated")
    for call, words in (
        (lambda: build_map(tmp_path / "missing.osm.pbf", tmp_path / "x.npz"), "not found"),
        (lambda: build_map(garbage, tmp_path / "x.npz"), "cannot read"),
        (lambda: build_map(empty, tmp_path / "x.npz"), "no walkable ways"),
        (lambda: load_graph(tmp_path / "missing.graph.npz"), "not found"),
        (lambda: load_graph(broken), "cannot read"),
    ):
        with pytest.raises(MapError, match=words) as info:
            call()
        assert "\n" not in str(info.value)


def test_a_graph_that_cannot_be_written_is_a_map_error_and_leaves_no_tmp(built, tmp_path):
    taken = tmp_path / "taken.graph.npz"
    taken.mkdir()
    with pytest.raises(MapError, match=f"cannot write map file {taken}: ") as info:
        save_graph(taken, load_graph(built.out))
    assert "\n" not in str(info.value) and sorted(tmp_path.iterdir()) == [taken]


def test_bad_profiles_give_one_line_profile_errors(tmp_path):
    cases = {
        "typo.yaml": "stepz_factor: 3\n",
        "low.yaml": "steps_factor: 0.5\n",
        "list.yaml": "- 1\n",
        "bad.yaml": "steps_factor: [\n",
    }
    for name, text in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ProfileError) as info:
            load_profile(tmp_path / name)
        assert "\n" not in str(info.value)
    with pytest.raises(ProfileError, match="stepz_factor"):
        load_profile(tmp_path / "typo.yaml")
    with pytest.raises(ProfileError, match=r"profiles in .*cautious"):
        load_profile("nonexistent")
    assert load_profile("").name == "default" and load_profile("cautious").steps_factor == 10.0
