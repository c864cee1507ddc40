"""Turn-by-turn on the street being walked and at the start (issue 16, item 8): no "Bear left onto X" while on
X (X split into several ways, or walked on its unnamed sidewalk), no instruction a few metres after the start,
the depart names the street walked first, not a way touched only where the start snapped; no turn where the
path leads on with no other way out (a corner or hairpin inside one way), and a turn a few metres before a
crossing joins it. Hand-made scenarios (laid out in metres, each cluster 1 km from the next), and the same
faults looked for on seeded random routes over the shared maps (../shared/data/osm)."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np
import pytest

from services.routing.instruction_text import BEAR_MAX_DEG, street
from services.routing.mapbuild import build_map
from services.routing.route_result import InstructionKind as K
from services.routing.route_result import RouteResult
from services.routing.search import Router
from services.routing.sidewalks import LANE_WIDTH_M, SIDEWALK_WIDTH_M
from services.routing.streets import followed_streets
from tests.helpers import needs_shared
from wayfinder.domain.walk_graph import load_graph

LAT0, LON0 = 47.0, 15.0
M_LAT = math.radians(1) * 6_371_008.8
M_LON = M_LAT * math.cos(math.radians(LAT0))
CLUSTER_M = 1000.0
KERBSIDE_M = LANE_WIDTH_M + SIDEWALK_WIDTH_M / 2  # a two-lane road's sidewalks are walked this far off its centre
UNTERE, FASAN, SIDE, BERG, HAUPT = (
    "Untere Landstraße",
    "Fasanerieallee",
    "Seitengasse",
    "Bergstraße",
    "Hauptstraße",
)
ROAD = {"highway": "residential"}
FOOTPATH = {"highway": "footway"}
SIDEWALK = {"highway": "footway", "footway": "sidewalk"}
# cluster: nodes {id: (x, y)}, ways [(nodes, tags)]
CLUSTERS: dict[str, tuple[dict[int, tuple[float, float]], list[tuple[list[int], dict[str, str]]]]] = {
    # one street in two OSM ways bending 30 deg left where a side street goes straight on
    "fork": (
        {1: (0, 0), 2: (100, 0), 3: (186.6, 50), 4: (200, 0)},
        [([1, 2], {**ROAD, "name": UNTERE}), ([2, 3], {**ROAD, "name": UNTERE}), ([2, 4], {**ROAD, "name": SIDE})],
    ),
    # the same bend where the side street leaves at a right angle: no choice to make
    "bend": (
        {1: (0, 0), 2: (100, 0), 3: (186.6, 50), 4: (100, -100)},
        [([1, 2], {**ROAD, "name": UNTERE}), ([2, 3], {**ROAD, "name": UNTERE}), ([2, 4], {**ROAD, "name": SIDE})],
    ),
    # a corner inside one way, named and not
    "corner": (
        {1: (0, 0), 2: (100, 0), 3: (100, 100), 4: (0, 50), 5: (50, 50), 6: (50, 150)},
        [([1, 2, 3], {**ROAD, "name": FASAN}), ([4, 5, 6], {"highway": "footway"})],
    ),
    # a start snapped next to a junction: Fasanerieallee east-west, Untere Landstraße north from it
    "junction": (
        {1: (-100, 0), 2: (0, 0), 3: (100, 0), 4: (0, 100)},
        [([1, 2, 3], {**ROAD, "name": FASAN}), ([2, 4], {**ROAD, "name": UNTERE})],
    ),
    # Untere Landstraße with its sidewalk mapped 8 m south: unnamed for 100 m, then named
    "sidewalk": (
        {1: (0, 0), 2: (200, 0), 3: (0, -8), 4: (100, -8), 5: (200, -8)},
        [
            ([1, 2], {**ROAD, "name": UNTERE, "sidewalk": "separate"}),
            ([3, 4], {"highway": "footway", "footway": "sidewalk"}),
            ([4, 5], {"highway": "footway", "footway": "sidewalk", "name": UNTERE}),
        ],
    ),
    # a hairpin inside one way (a mountain road), and the same hairpin where a side street goes on straight
    "hairpin": ({1: (0, 0), 2: (100, 0), 3: (0, 30)}, [([1, 2, 3], {**ROAD, "name": BERG})]),
    "hairpin_junction": (
        {1: (0, 0), 2: (100, 0), 3: (0, 30), 4: (200, 0)},
        [([1, 2, 3], {**ROAD, "name": BERG}), ([2, 4], {**ROAD, "name": SIDE})],
    ),
    # a corner where one way ends and the next begins, nothing else there: named, then unnamed footpaths
    "renamed": (
        {1: (0, 0), 2: (100, 0), 3: (100, 100), 4: (0, 150), 5: (100, 150), 6: (100, 250)},
        [
            ([1, 2], {**ROAD, "name": UNTERE}),
            ([2, 3], {**ROAD, "name": FASAN}),
            ([4, 5], FOOTPATH),
            ([5, 6], FOOTPATH),
        ],
    ),
    # Hauptstraße along y=10 with sidewalks at y=0 and y=20, joined at x=100 by footpaths 3 m long to a zebra
    # crossing: the turn off the south sidewalk is 3 m before the crossing
    "kerb": (
        {1: (0, 0), 2: (100, 0), 3: (200, 0), 4: (100, 3), 5: (100, 10), 6: (100, 17), 7: (100, 20)}
        | {8: (0, 20), 9: (200, 20), 10: (0, 10), 11: (200, 10)},
        [
            ([1, 2, 3], SIDEWALK),
            ([8, 7, 9], SIDEWALK),
            ([10, 5, 11], {**ROAD, "name": HAUPT, "sidewalk": "separate"}),
            ([2, 4], FOOTPATH),
            ([4, 5, 6], {"highway": "footway", "footway": "crossing", "crossing": "zebra"}),
            ([6, 7], FOOTPATH),
        ],
    ),
    # Hauptstraße along y=10 and Seitengasse north from it at x=110 (main roads: not walkable, named): a footpath
    # north to a zebra crossing over Hauptstraße, then at the corner 16 m on, a right turn and a zebra crossing
    # over Seitengasse
    "corner_crossings": (
        {1: (100, -50), 2: (100, 4), 3: (100, 10), 4: (100, 16), 5: (100, 20), 6: (110, 20), 7: (120, 20)}
        | {8: (200, 20), 9: (0, 20), 10: (0, 10), 11: (110, 10), 12: (200, 10), 13: (110, 200)},
        [
            ([1, 2], FOOTPATH),
            ([2, 3, 4], {"highway": "footway", "footway": "crossing", "crossing": "zebra"}),
            ([4, 5], FOOTPATH),
            ([9, 5], SIDEWALK),
            ([5, 6, 7], {"highway": "footway", "footway": "crossing", "crossing": "zebra"}),
            ([7, 8], SIDEWALK),
            ([10, 3, 11, 12], {"highway": "primary", "name": HAUPT}),
            ([11, 6, 13], {"highway": "primary", "name": SIDE}),
        ],
    ),
}


def at(cluster: str, x_m: float, y_m: float) -> tuple[float, float]:
    x_m += CLUSTER_M * list(CLUSTERS).index(cluster)
    return LAT0 + y_m / M_LAT, LON0 + x_m / M_LON


def osm_xml() -> str:
    lines = ['<osm version="0.6" generator="wayfinder tests">']
    ways = []
    for c, (cluster, (nodes, cluster_ways)) in enumerate(CLUSTERS.items()):
        lines += [
            f'  <node id="{100 * c + n}" version="1" lat="{lat:.8f}" lon="{lon:.8f}"/>'
            for n, (lat, lon) in ((n, at(cluster, *xy)) for n, xy in nodes.items())
        ]
        for w, (refs, tags) in enumerate(cluster_ways):
            body = [f'    <nd ref="{100 * c + r}"/>' for r in refs]
            body += [f"    <tag k={quoteattr(k)} v={quoteattr(v)}/>" for k, v in tags.items()]
            ways += [f'  <way id="{100 * c + w + 1}" version="1">', *body, "  </way>"]
    return "\n".join([*lines, *ways, "</osm>"])


@pytest.fixture(scope="module")
def router(tmp_path_factory) -> Router:
    out = tmp_path_factory.mktemp("turns")
    (out / "turns.osm").write_text(osm_xml(), encoding="utf-8")
    return Router(load_graph(build_map(out / "turns.osm", out / "turns.graph.npz").out))


def texts(result: RouteResult) -> list[str]:
    assert result.found
    return [i.text for i in result.instructions]


@pytest.mark.unit
def test_a_street_split_into_two_ways_is_one_street_at_a_fork(router):
    result = router.route(at("fork", 10, 2), at("fork", 180, 47))
    assert texts(result) == [
        f"Head east on {UNTERE}",
        f"Bear left, staying on {UNTERE}",
        "Arrive at the destination",
    ]
    assert result.instructions[1].kind == K.BEAR_LEFT and result.instructions[1].street_name == UNTERE


@pytest.mark.unit
def test_a_gentle_bend_with_no_way_straighter_is_no_instruction(router):
    assert texts(router.route(at("bend", 10, 2), at("bend", 180, 47))) == [
        f"Head east on {UNTERE}",
        "Arrive at the destination",
    ]


@pytest.mark.parametrize(
    ("cluster", "origin", "destination", "depart"),
    [
        ("corner", (10, 2), (98, 90), f"Head east on {FASAN}"),
        ("corner", (5, 52), (52, 140), "Head east along the footpath"),
        ("hairpin", (10, 2), (10, 23), f"Head east on {BERG}"),  # the inner sidewalk
    ],
)
@pytest.mark.unit
def test_a_corner_or_hairpin_inside_one_way_is_no_instruction(router, cluster, origin, destination, depart):
    """The path leads round it and no other way leaves: an instruction there is chatter, whatever the angle."""
    assert texts(router.route(at(cluster, *origin), at(cluster, *destination))) == [
        depart,
        "Arrive at the destination",
    ]


@pytest.mark.unit
def test_a_hairpin_where_another_way_goes_on_is_a_turn(router):
    result = router.route(at("hairpin_junction", 10, 2), at("hairpin_junction", 10, 23))  # the inner sidewalk
    assert texts(result) == [f"Head east on {BERG}", f"Turn left, staying on {BERG}", "Arrive at the destination"]
    assert result.instructions[1].turn_deg < -150


@pytest.mark.parametrize(
    ("origin", "destination", "expected"),
    [
        ((10, 2), (98, 90), [f"Head east on {UNTERE}", f"Continue onto {FASAN}"]),
        ((10, 152), (98, 240), ["Head east along the footpath"]),
    ],
)
@pytest.mark.unit
def test_a_corner_from_one_way_into_the_next_with_no_other_way_is_no_turn(router, origin, destination, expected):
    """Only a new name is said there, as a name, not as a turn to look for."""
    assert texts(router.route(at("renamed", *origin), at("renamed", *destination))) == [
        *expected,
        "Arrive at the destination",
    ]


@pytest.mark.unit
def test_a_turn_just_before_a_crossing_joins_it(router):
    result = router.route(at("kerb", 10, -2), at("kerb", 190, 22))
    crossing = next(i for i in result.instructions if i.kind == K.CROSSING)
    assert texts(result)[:2] == ["Head east along the sidewalk", f"Turn left and cross {HAUPT} at a zebra crossing"]
    assert crossing.turn_deg == pytest.approx(-90, abs=1) and crossing.street_name == HAUPT
    assert result.waypoints[crossing.waypoint_index].distance_m == pytest.approx(93, abs=0.5)  # where it begins


@pytest.mark.parametrize("origin_x", [-0.5, -3.0])
@pytest.mark.unit
def test_no_instruction_a_few_metres_after_the_start(router, origin_x):
    origin = at("junction", origin_x - KERBSIDE_M, KERBSIDE_M)  # on the sidewalk, short of the corner
    result = router.route(origin, at("junction", -KERBSIDE_M, 90))
    assert [i.kind for i in result.instructions] == [K.DEPART, K.ARRIVE], texts(result)


@pytest.mark.parametrize("origin_x", [-0.5, -3.0])
@pytest.mark.unit
def test_the_depart_names_the_street_walked_first(router, origin_x):
    result = router.route(at("junction", origin_x - KERBSIDE_M, KERBSIDE_M), at("junction", -KERBSIDE_M, 90))
    assert texts(result)[0] == f"Head north on {UNTERE}"
    assert result.instructions[0].street_name == UNTERE


@pytest.mark.unit
def test_an_unnamed_sidewalk_is_the_street_it_runs_beside(router):
    assert texts(router.route(at("sidewalk", 10, -10), at("sidewalk", 190, -10))) == [
        "Head east along the sidewalk",
        "Arrive at the destination",
    ]


@pytest.mark.unit
def test_a_turn_between_two_crossings_stays_its_own_instruction(router):
    """Joined to the second crossing, it would vanish into the stages of the first."""
    assert texts(router.route(at("corner_crossings", 102, -40), at("corner_crossings", 190, 22))) == [
        "Head north along the footpath",
        f"Cross {HAUPT} at a zebra crossing",
        "Turn right onto the footpath",
        f"Cross {SIDE} at a zebra crossing",
        "Arrive at the destination",
    ]


# The same faults looked for on random routes over real maps.
OSM = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "osm"
CITIES = ("monaco", "andorra", "helsinki")
ROUTES_PER_CITY = 100
START_FREE_M = 5.0  # no instruction this close after the depart, but a crossing, steps or the arrival
FIRST_STREET_M = 5.0  # the depart's street is followed this far, or as far as any begun before the next instruction
ONTO = (K.CONTINUE, K.TURN_LEFT, K.TURN_RIGHT, K.BEAR_LEFT, K.BEAR_RIGHT)
TURNS = (K.TURN_LEFT, K.TURN_RIGHT, K.BEAR_LEFT, K.BEAR_RIGHT)
TURN_CROSS_M = 5.0  # a turn this close before a crossing that has none of its own joins it
STAGE_GAP_M = 20.0  # crossings this close are one crossing in stages


def street_key(router: Router, streets: np.ndarray, edge: int) -> tuple[int, int]:
    """One street: one name (an unnamed sidewalk takes its road's), or one OSM way when unnamed."""
    return (int(streets[edge]), 0) if streets[edge] else (0, int(router.graph.edge["way_id"][edge]))


def leg_spans(result: RouteResult) -> list[tuple[int, int, int]]:
    """(first waypoint, last waypoint, edge) of each leg."""
    spans, first = [], 0
    for leg in result.legs:
        spans.append((first, first + len(leg.lat) - 1, leg.edge))
        first += len(leg.lat) - 1
    return spans


def onto_the_street_walked(router: Router, streets: np.ndarray, result: RouteResult) -> list[str]:
    """Instructions onto a street the leg leading to them is already on."""
    faults = []
    spans = leg_spans(result)
    for ins in result.instructions:
        if ins.kind not in ONTO or " onto " not in ins.text:
            continue
        i = ins.waypoint_index
        before = next(e for a, b, e in spans if a < i <= b)
        after = next(e for a, b, e in spans if a <= i < b)
        if street_key(router, streets, before) == street_key(router, streets, after):
            faults.append(f"{ins.text} at {result.waypoints[i].distance_m:.1f} m")
    return faults


def turn_points(router: Router, result: RouteResult) -> set[int]:
    """Waypoints where a turn may be said: where legs meet at a vertex that some other way leaves (more than the
    two arcs walked), and on or at the end of a crossing (open road, no edge to follow)."""
    g, points, spans = router.graph, set(), leg_spans(result)
    for (first, last, edge), leg in zip(spans, result.legs, strict=True):
        if g.edge["crossing"][edge] > 0:
            points.update(range(first, last + 1))
        vertex = g.e_v[edge] if leg.forward else g.e_u[edge]
        if last < spans[-1][1] and g.indptr[vertex + 1] - g.indptr[vertex] > 2:
            points.add(last)
    return points


def turn_where_the_path_leads_on(router: Router, streets: np.ndarray, result: RouteResult) -> list[str]:
    """A turn or bear where no other way leaves: inside a way (a corner, a hairpin) or where one way runs on into
    the next and nothing else (not a crossing). There only crossings, steps, the other side of a street after a
    crossing, a new street's name ("Continue onto X") and the arrival are said."""
    allowed = turn_points(router, result)
    return [
        f"{ins.text} at {result.waypoints[ins.waypoint_index].distance_m:.1f} m"
        for ins in result.instructions
        if ins.kind in TURNS and ins.waypoint_index not in allowed
    ]


def turn_just_before_a_plain_crossing(router: Router, streets: np.ndarray, result: RouteResult) -> list[str]:
    """A turn a few metres before a crossing with none of its own ("Turn left onto the footpath", then "Cross X"):
    one instruction, "Turn left and cross X" (not a turn STAGE_GAP_M or less after another crossing: joined, it
    would vanish into that crossing's stages)."""
    faults, crossed_m = [], -np.inf
    at_m = [result.waypoints[i.waypoint_index].distance_m for i in result.instructions]
    for (ins, ins_m), (then, then_m) in itertools.pairwise(zip(result.instructions, at_m, strict=True)):
        plain = then.kind == K.CROSSING and abs(then.turn_deg) <= BEAR_MAX_DEG
        crossed_m = ins_m if ins.kind == K.CROSSING else crossed_m
        alone = then_m - crossed_m > STAGE_GAP_M
        if ins.kind in (K.TURN_LEFT, K.TURN_RIGHT) and plain and alone and then_m - ins_m <= TURN_CROSS_M:
            faults.append(f"{ins.text}, {then_m - ins_m:.1f} m, {then.text}")
    return faults


def instruction_right_after_the_start(router: Router, streets: np.ndarray, result: RouteResult) -> list[str]:
    after = result.instructions[1]
    next_m = result.waypoints[after.waypoint_index].distance_m
    if next_m < START_FREE_M and after.kind not in (K.CROSSING, K.STEPS, K.ARRIVE):
        return [f"{after.text} {next_m:.1f} m after the start"]
    return []


def depart_on_a_street_hardly_followed(router: Router, streets: np.ndarray, result: RouteResult) -> list[str]:
    """The depart names a street followed less than FIRST_STREET_M when another begun before the next
    instruction is followed farther."""
    depart, after = result.instructions[0], result.instructions[1]
    at_m = [w.distance_m for w in result.waypoints]
    runs: list[list] = []  # [street key, words, metres] of each stretch on one street
    for a, b, edge in leg_spans(result):
        key = street_key(router, streets, edge)
        if runs and runs[-1][0] == key:
            runs[-1][2] += at_m[b] - at_m[a]
        elif runs and at_m[a] >= at_m[after.waypoint_index]:
            break
        else:
            runs.append([key, street(router.graph, edge)[1], at_m[b] - at_m[a]])
    named = max(metres for _, words, metres in runs if depart.text.endswith(f" {words}"))  # unnamed: alike
    farthest = max(metres for *_, metres in runs)
    if named < min(FIRST_STREET_M, farthest) - 1e-6:
        return [f"{depart.text}: followed {named:.1f} m, another street {farthest:.1f} m"]
    return []


@pytest.fixture(scope="module")
def city_routers(tmp_path_factory) -> dict[str, Router]:
    out = tmp_path_factory.mktemp("cities")
    return {c: Router(load_graph(build_map(OSM / f"{c}.osm.pbf", out / f"{c}.graph.npz").out)) for c in CITIES}


@needs_shared(*(f"osm/{c}.osm.pbf" for c in CITIES))
@pytest.mark.parametrize("city", CITIES)
@pytest.mark.unit
def test_random_routes_have_none_of_the_turn_by_turn_faults(city_routers, city):
    router = city_routers[city]
    g, streets = router.graph, followed_streets(router.graph)
    rng = np.random.default_rng(16)
    big = np.flatnonzero(router.component == np.bincount(router.component).argmax())
    pairs = rng.choice(big, (ROUTES_PER_CITY, 2))
    points = np.stack([g.v_lat[pairs], g.v_lon[pairs]], axis=-1) + rng.normal(0, 0.0001, (ROUTES_PER_CITY, 2, 2))
    checks = (
        onto_the_street_walked,
        instruction_right_after_the_start,
        depart_on_a_street_hardly_followed,
        turn_where_the_path_leads_on,
        turn_just_before_a_plain_crossing,
    )
    faults: dict[str, list[str]] = {check.__name__: [] for check in checks}
    routed = 0
    for origin, destination in points:
        result = router.route(tuple(origin), tuple(destination))
        if not result.found or not result.legs:
            continue
        routed += 1
        for check in checks:
            faults[check.__name__] += check(router, streets, result)
    assert routed >= 0.9 * ROUTES_PER_CITY
    found = {name: (len(f), f[:3]) for name, f in faults.items() if f}
    assert not found, f"faults (count, first) on {routed} routes: {found}"
