"""The words of the instructions: short and factual ("Turn left onto Rue Grimaldi", "Cross Rue Grimaldi at
traffic lights with sound, tactile paving", "Steps up, 12 steps, handrail"), with the crossing's type and
accessible signals, and a way's name or, unnamed, what it is ("the sidewalk", "the footpath")."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from services.routing import osm_tags as t
from services.routing.route_result import Instruction, InstructionKind, Leg
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.walk_graph import WalkGraph

BEAR_MAX_DEG = 55.0  # below: bear, above: turn
ALONG_TRAFFIC_DEG = 30.0  # a crossing within this of the traffic's line says nothing of its side
COMPASS = ("north", "north-east", "east", "south-east", "south", "south-west", "west", "north-west")
CROSSING_WORDS = {
    "traffic_signals": "traffic lights",
    "uncontrolled": "a marked crossing",
    "marked": "a marked crossing",
    "zebra": "a zebra crossing",
    "unmarked": "an unmarked crossing",
    "informal": "an unmarked crossing",
    "": "a crossing",
}
WAY_WORDS = {
    "footway": "the footpath",
    "pedestrian": "the pedestrian street",
    "path": "the path",
    "steps": "the steps",
    "cycleway": "the cycle path",
    "track": "the track",
    "service": "the service road",
}


def street(graph: WalkGraph, edge: int) -> tuple[str, str]:
    """(name, words for the text): the mapped name, else what the way is."""
    name = graph.text(graph.edge["name"][edge])
    highway = t.HIGHWAYS[graph.edge["highway"][edge]]
    if graph.edge["footway"][edge] == t.FOOTWAYS.index("sidewalk"):
        return name, name or "the sidewalk"
    return name, name or WAY_WORDS.get(highway, "the road")


def side(angle: float) -> str:
    return "right" if angle > 0 else "left"


def crossing_text(ins: Instruction, stages: int, no_sound: bool) -> str:
    signal = " and ".join(w for w, on in (("sound", ins.signal_sound), ("vibration", ins.signal_vibration)) if on)
    signal = f" with {signal}" if signal else " without sound" if no_sound else ""
    lead = f"Turn {side(ins.turn_deg)} and cross" if abs(ins.turn_deg) > BEAR_MAX_DEG else "Cross"
    kind = CROSSING_WORDS.get(ins.crossing_type, f"a crossing ({ins.crossing_type})")
    tactile = ", tactile paving" if ins.tactile_paving else ""
    return f"{lead} {ins.street_name or 'the road'} at {kind}{signal}{tactile}{f', in {stages} stages' * (stages > 1)}"


def traffic_side(traffic_deg: float, across_deg: float | None) -> str:
    """The side one-way traffic heading `traffic_deg` comes from for someone crossing on `across_deg`: "left",
    "right", or "" where either is unknown or the two run within ALONG_TRAFFIC_DEG of parallel."""
    if across_deg is None or math.isnan(traffic_deg):
        return ""
    source = wrap_deg(traffic_deg + 180.0 - across_deg)  # where it comes from, from the way the user faces
    if abs(source) < ALONG_TRAFFIC_DEG or abs(source) > 180.0 - ALONG_TRAFFIC_DEG:
        return ""
    return "left" if source < 0 else "right"


def crossing(graph: WalkGraph, index: int, angle: float, attrs: np.void, across_deg: float | None) -> Instruction:
    kind = graph.text(attrs["crossing_type"])
    if not kind and attrs["crossing"] == t.CROSSINGS.index("signals"):
        kind = "traffic_signals"
    ins = Instruction(
        InstructionKind.CROSSING,
        index,
        "",
        angle,
        kind,
        bool(attrs["sound"] == 1),
        bool(attrs["vibration"] == 1),
        bool(attrs["tactile"] == 1),
        graph.text(attrs["crossed_name"]),
        traffic_side(float(attrs["crossed_traffic_deg"]), across_deg),
    )
    return replace(ins, text=crossing_text(ins, 1, kind == "traffic_signals" and attrs["sound"] == 0))


def steps(graph: WalkGraph, index: int, angle: float, leg: Leg) -> Instruction:
    incline = graph.text(graph.edge["incline"][leg.edge])
    if incline in ("up", "down") and not leg.forward:
        incline = "down" if incline == "up" else "up"
    count, rail = graph.edge["step_count"][leg.edge], graph.edge["handrail"][leg.edge]
    details = [f"Steps {incline}" if incline in ("up", "down") else "Steps"]
    details += [f"{int(count)} steps"] if np.isfinite(count) else []
    details += ["handrail"] if rail == 1 else ["no handrail"] if rail == 0 else []
    text = ", ".join(details)
    if abs(angle) > BEAR_MAX_DEG:
        text = f"Turn {side(angle)}, {text[0].lower()}{text[1:]}"
    return Instruction(InstructionKind.STEPS, index, text, angle)


def turn(index: int, angle: float, street_words: tuple[str, str], staying: bool = False) -> Instruction:
    """Onto a street, or (staying) following the street being walked round a bend or through a junction."""
    bear = abs(angle) <= BEAR_MAX_DEG
    kind = {
        (True, True): InstructionKind.BEAR_RIGHT,
        (True, False): InstructionKind.BEAR_LEFT,
        (False, True): InstructionKind.TURN_RIGHT,
        (False, False): InstructionKind.TURN_LEFT,
    }[(bear, angle > 0)]
    return Instruction(
        kind,
        index,
        f"{'Bear' if bear else 'Turn'} {side(angle)}{', staying on' if staying else ' onto'} {street_words[1]}",
        angle,
        street_name=street_words[0],
    )


def depart(heading_deg: float, street_words: tuple[str, str]) -> Instruction:
    compass = COMPASS[round(heading_deg / 45) % 8]
    return Instruction(
        InstructionKind.DEPART,
        0,
        f"Head {compass} {'on' if street_words[0] else 'along'} {street_words[1]}",
        street_name=street_words[0],
    )


def arrive(index: int, destination_name: str) -> Instruction:
    return Instruction(InstructionKind.ARRIVE, index, f"Arrive at {destination_name or 'the destination'}")


def side_change(index: int, crossed_name: str, street_words: tuple[str, str]) -> Instruction:
    return Instruction(
        InstructionKind.SIDE_OF_STREET_CHANGE,
        index,
        f"Continue on the other side of {crossed_name or 'the street'}",
        street_name=street_words[0],
    )


def continue_onto(index: int, angle: float, street_words: tuple[str, str]) -> Instruction:
    return Instruction(
        InstructionKind.CONTINUE, index, f"Continue onto {street_words[1]}", angle, street_name=street_words[0]
    )
