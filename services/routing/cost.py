"""Edge costs: seed 001's empirical accessibility score times length, then a profile's preferences, computed
for all edges at once from the map's tag arrays (one map file serves every profile).

Seed 001 §3.1 (Fig. 2) weights each edge by "the distance between two vertices and the complexity of the road
using an empirical accessibility score ... mainly determined by the presence of pavement. Without information on
pavements, the type of road and the speed limit are considered." The paper publishes no numbers; the tables below
are ours, ordered as it says: pedestrian ways, then roads with a sidewalk, then roads without one by type and
speed (the worse of the two). Every score and factor is >= 1 and every penalty >= 0, so cost >= length: with
edge lengths summed from great-circle segments, the straight-line heuristic in astar.py stays admissible."""

from __future__ import annotations

import numpy as np

from services.routing import osm_tags as t
from services.routing.profile import Profile
from wayfinder.domain.walk_graph import WalkGraph

PEDESTRIAN_SCORE = {
    "footway": 1.0,
    "pedestrian": 1.0,
    "steps": 1.0,
    "corridor": 1.0,
    "platform": 1.0,
    "living_street": 1.1,
    "path": 1.2,
    "track": 1.2,
    "bridleway": 1.2,
    "cycleway": 1.3,
}
SIDEWALK_SCORE = {"both": 1.05, "left": 1.15, "right": 1.15}  # one side only: the route may have to cross
ROAD_SCORE = {
    "service": 1.4,
    "residential": 1.5,
    "unclassified": 1.6,
    "tertiary": 2.0,
    "tertiary_link": 2.0,
    "secondary": 2.5,
    "secondary_link": 2.5,
    "primary": 3.0,
    "primary_link": 3.0,
}
OTHER_ROAD_SCORE = 2.0
SPEED_SCORE = ((20.0, 1.2), (30.0, 1.5), (50.0, 2.0), (70.0, 3.0), (np.inf, 4.0))  # (up to km/h, score)
SEPARATE_SIDEWALK_FACTOR = 1.5  # walking the carriageway of a road whose sidewalks are mapped beside it


def _lookup(table: tuple[str, ...], scores: dict[str, float], default: float, codes: np.ndarray) -> np.ndarray:
    return np.array([scores.get(name, default) for name in table])[codes]


def accessibility_score(graph: WalkGraph) -> np.ndarray:
    """Seed 001 §3.1's score per edge, >= 1 (lower is more accessible)."""
    edge = graph.edge
    highway, sidewalk = edge["highway"], edge["sidewalk"]
    pedestrian = np.isin(highway, [t.HIGHWAYS.index(h) for h in PEDESTRIAN_SCORE]) | np.isin(
        edge["footway"], [t.FOOTWAYS.index("sidewalk"), t.FOOTWAYS.index("crossing")]
    )
    speed = edge["maxspeed_kmh"]
    speed_score = np.select([speed <= limit for limit, _ in SPEED_SCORE], [s for _, s in SPEED_SCORE], 1.0)
    road = np.maximum(_lookup(t.HIGHWAYS, ROAD_SCORE, OTHER_ROAD_SCORE, highway), speed_score)  # NaN speed: 1.0
    road = np.where(sidewalk == t.SIDEWALKS.index("separate"), road * SEPARATE_SIDEWALK_FACTOR, road)
    with_sidewalk = _lookup(t.SIDEWALKS, SIDEWALK_SCORE, np.nan, sidewalk)
    return np.where(
        pedestrian,
        _lookup(t.HIGHWAYS, PEDESTRIAN_SCORE, 1.0, highway),
        np.where(np.isnan(with_sidewalk), road, with_sidewalk),
    )


def crossing_penalty_m(graph: WalkGraph, profile: Profile) -> np.ndarray:
    """Metres added per crossing, shared among a crossing way's edges by length (crossing_share)."""
    edge = graph.edge
    control = edge["crossing"]
    signals = control == t.CROSSINGS.index("signals")
    uncontrolled = np.isin(control, [t.CROSSINGS.index("uncontrolled"), t.CROSSINGS.index("unmarked")])
    large = (edge["crossed_lanes"] >= profile.large_crossing_lanes) | (
        edge["crossed_maxspeed_kmh"] > profile.large_crossing_maxspeed_kmh
    )
    penalty = (
        profile.crossing_penalty_m
        + profile.crossing_without_signals_penalty_m * ~signals
        + profile.crossing_without_sound_penalty_m * ~(signals & (edge["sound"] == 1))
        + profile.crossing_without_tactile_penalty_m * (edge["tactile"] != 1)
        + profile.large_uncontrolled_crossing_penalty_m * (uncontrolled & large)
    )
    return np.where(control > 0, penalty * edge["crossing_share"], 0.0)


def edge_costs(graph: WalkGraph, profile: Profile) -> np.ndarray:
    """Cost per edge (float64, >= its length): length x score x the profile's factors + crossing penalties."""
    edge = graph.edge
    steps = edge["highway"] == t.HIGHWAYS.index("steps")
    factor = (
        np.where(steps, profile.steps_factor, 1.0)
        * np.where(steps & (edge["handrail"] == 0), profile.steps_without_handrail_factor, 1.0)
        * np.where(edge["lit"] == 0, profile.unlit_factor, 1.0)
        * np.where(edge["paved"] == 0, profile.unpaved_factor, 1.0)
    )
    return graph.e_len * accessibility_score(graph) * factor + crossing_penalty_m(graph, profile)
