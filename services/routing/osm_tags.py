"""Which OpenStreetMap ways a blind pedestrian may walk, and the tags that matter to them as small integer codes.

The filter follows seed 001 §3.1 (the Osmosis filter: highway secondary, tertiary, pedestrian, service,
residential, footway, steps, bridleway, path; footway sidewalk or crossing; sidewalk left, right or both) and adds
living_street, unclassified, track, platform, corridor and the secondary/tertiary links. Primary roads (which the
seed excludes) stay only when they have a sidewalk tag or explicit foot access; motorways and trunk roads never do.
access=no/private drops a way unless foot=yes/designated/permissive; foot=no/private/use_sidepath always drops it.
Cycleways stay only with explicit foot access. Tri-state tags are int8: 1 yes, 0 no, -1 unknown."""

from __future__ import annotations

import math
import re
from collections.abc import Mapping

# Index = code stored in the map file; 0 is anything else.
HIGHWAYS = (
    "other",
    "footway",
    "pedestrian",
    "path",
    "steps",
    "living_street",
    "residential",
    "service",
    "unclassified",
    "tertiary",
    "secondary",
    "primary",
    "track",
    "bridleway",
    "cycleway",
    "corridor",
    "platform",
    "tertiary_link",
    "secondary_link",
    "primary_link",
)
SIDEWALKS = ("unknown", "no", "left", "right", "both", "separate")
FOOTWAYS = ("none", "sidewalk", "crossing", "other")
# Crossing control: what the cost and the announcements need from crossing=* and crossing:signals=*.
CROSSINGS = ("none", "signals", "uncontrolled", "unmarked", "unknown")

SEED_HIGHWAYS = frozenset(
    {"secondary", "tertiary", "pedestrian", "service", "residential", "footway", "steps", "bridleway", "path"}
)
EXTRA_HIGHWAYS = frozenset(
    {"living_street", "unclassified", "track", "platform", "corridor", "secondary_link", "tertiary_link"}
)
NEVER_HIGHWAYS = frozenset({"motorway", "motorway_link", "trunk", "trunk_link"})
# Ways cars drive on: their lanes, speed and name describe what a crossing crosses.
ROAD_HIGHWAYS = frozenset(
    {
        "residential",
        "service",
        "unclassified",
        "tertiary",
        "secondary",
        "primary",
        "living_street",
        "tertiary_link",
        "secondary_link",
        "primary_link",
        "trunk",
        "trunk_link",
        "motorway",
        "motorway_link",
        "road",
        "busway",
    }
)
FOOT_ALLOWED = frozenset({"yes", "designated", "permissive"})
FOOT_FORBIDDEN = frozenset({"no", "private", "use_sidepath"})
UNPAVED = frozenset(
    {
        "unpaved",
        "gravel",
        "fine_gravel",
        "compacted",
        "dirt",
        "earth",
        "ground",
        "grass",
        "sand",
        "mud",
        "pebblestone",
        "rock",
        "woodchips",
        "grass_paver",
        "stone",
        "snow",
        "ice",
    }
)
PAVED = frozenset(
    {
        "paved",
        "asphalt",
        "concrete",
        "concrete:plates",
        "concrete:lanes",
        "paving_stones",
        "sett",
        "cobblestone",
        "unhewn_cobblestone",
        "bricks",
        "metal",
        "wood",
        "tartan",
        "rubber",
        "granite",
    }
)
SIGNALISED = frozenset({"traffic_signals", "pelican", "toucan", "puffin", "pegasus"})
UNCONTROLLED = frozenset({"uncontrolled", "marked", "zebra"})
UNMARKED = frozenset({"unmarked", "informal"})
YES = frozenset({"yes", "true", "1", "walk", "contrasted", "primitive", "24/7", "automatic", "limited", "interval"})
NO = frozenset({"no", "false", "0", "none", "incorrect", "disused", "locate"})

# Way tags copied to every edge (as strings in the map file's table; numbers parsed below).
EDGE_TEXT_TAGS = ("name", "surface", "smoothness", "incline", "kerb")
# Node tags a crossing (or kerb) node passes on to the crossing way that goes through it.
NODE_TAGS = (
    "highway",
    "crossing",
    "crossing:signals",
    "crossing_ref",
    "crossing:markings",
    "traffic_signals:sound",
    "traffic_signals:vibration",
    "tactile_paving",
    "kerb",
    "name",
)

_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?")
_ZONE_SPEEDS_KMH = {"urban": 50.0, "rural": 80.0, "living_street": 20.0, "walk": 7.0, "motorway": 130.0}


def code(table: tuple[str, ...], value: str | None) -> int:
    return table.index(value) if value in table else 0


def tri(value: str | None) -> int:
    if value is None:
        return -1
    v = value.strip().lower()
    return 1 if v in YES else 0 if v in NO else -1


def number(value: str | None) -> float:
    """First number in a tag value ("2", "2;3", "2.5 m"), NaN when there is none."""
    match = _NUMBER.search(value or "")
    return float(match.group()) if match else math.nan


def oneway(tags: Mapping[str, str]) -> int:
    """1 when all of a road's traffic goes the way's direction, -1 against it, 0 both ways or unknown. A oneway
    street that cyclists or buses may ride against (`oneway:bicycle=no`, a contraflow lane) is two-way to a
    pedestrian crossing it: something may come from either side."""
    value = tags.get("oneway", "")
    direction = {"yes": 1, "true": 1, "1": 1, "-1": -1, "reverse": -1}.get(value, 0)
    if not value and tags.get("junction") in ("roundabout", "circular"):
        direction = 1
    contraflow = any(tags.get(f"oneway:{mode}") == "no" for mode in ("bicycle", "psv", "bus")) or any(
        tags.get(key, "").startswith("opposite") for key in ("cycleway", "cycleway:left", "cycleway:right", "busway")
    )
    return 0 if contraflow else direction


def maxspeed_kmh(value: str | None) -> float:
    if not value:
        return math.nan
    v = value.strip().lower()
    if v == "none":
        return 130.0
    if v == "walk":
        return 7.0
    zone = v.split(":", 1)[-1].removeprefix("zone")
    if zone in _ZONE_SPEEDS_KMH:
        return _ZONE_SPEEDS_KMH[zone]
    speed = number(zone)
    return speed * 1.609344 if "mph" in v else speed


def sidewalk(tags: Mapping[str, str]) -> str:
    """The SIDEWALKS value of a way, from sidewalk=* or the sidewalk:left/right/both=* form."""
    value = tags.get("sidewalk")
    if value in ("yes", "both"):
        return "both"
    if value in ("left", "right", "separate"):
        return value
    if value in ("no", "none"):
        return "no"
    both, left, right = (tags.get(f"sidewalk:{side}") for side in ("both", "left", "right"))
    if both == "yes" or (left == "yes" and right == "yes"):
        return "both"
    if left == "yes" or right == "yes":
        return "left" if left == "yes" else "right"
    if "separate" in (both, left, right):
        return "separate"
    if both == "no" or (left == "no" and right == "no"):
        return "no"
    return "unknown"


def walkable(tags: Mapping[str, str], keep_primary: bool = False) -> bool:
    """Seed 001's filter plus the additions above; keep_primary also keeps primary roads without sidewalk tags
    (the seed drops them as unsafe; in Monaco that leaves a fifth of the walkway graph cut off)."""
    highway = tags.get("highway")
    if highway is None or highway in NEVER_HIGHWAYS:
        return False
    foot = tags.get("foot")
    if foot in FOOT_FORBIDDEN or tags.get("crossing") == "no":
        return False
    if tags.get("access") in ("no", "private") and foot not in FOOT_ALLOWED:
        return False
    if keep_primary and highway in ("primary", "primary_link"):
        return True
    return (
        highway in SEED_HIGHWAYS
        or highway in EXTRA_HIGHWAYS
        or tags.get("footway") in ("sidewalk", "crossing")
        or sidewalk(tags) in ("left", "right", "both")
        or foot in FOOT_ALLOWED
    )


def underground(tags: Mapping[str, str]) -> bool:
    """A way in a tunnel: no GNSS fix there, so no walk located by GNSS starts or ends on it."""
    return tags.get("tunnel") in ("yes", "culvert")


def footway(tags: Mapping[str, str]) -> str:
    value = tags.get("footway")
    return value if value in ("sidewalk", "crossing") else "none" if value is None else "other"


def is_crossing_way(tags: Mapping[str, str]) -> bool:
    return (
        tags.get("footway") == "crossing"
        or tags.get("highway") == "crossing"
        or ("crossing" in tags and tags.get("highway") in ("footway", "path", "cycleway"))
    )


def is_crossing_node(tags: Mapping[str, str]) -> bool:
    return tags.get("crossing") != "no" and (tags.get("highway") == "crossing" or "crossing" in tags)


def crossing_type(tags: Mapping[str, str]) -> str:
    """The OSM crossing type as announced: crossing=*, else a zebra reference, else the signals."""
    value = tags.get("crossing")
    if value and value not in ("yes", "island"):
        return value
    if tags.get("crossing_ref") == "zebra" or tags.get("crossing:markings") == "zebra":
        return "zebra"
    if tags.get("highway") == "traffic_signals" or tags.get("crossing:signals") == "yes":
        return "traffic_signals"
    return ""


def crossing_control(kind: str, signals: int) -> str:
    """The CROSSINGS value from the announced type and crossing:signals (1, 0, -1)."""
    if kind in SIGNALISED or signals == 1:
        return "signals"
    if kind in UNCONTROLLED:
        return "uncontrolled"
    if kind in UNMARKED:
        return "unmarked"
    return "unknown"


def paved(surface: str | None) -> int:
    return 1 if surface in PAVED else 0 if surface in UNPAVED else -1


def handrail(tags: Mapping[str, str]) -> int:
    values = [tri(tags.get(k)) for k in ("handrail", "handrail:left", "handrail:right", "handrail:center")]
    return max(values)
