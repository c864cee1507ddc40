"""A route as plain dataclasses mirroring proto wayfinder.msgs Route / Waypoint / Instruction, the legs a
search walks (an edge, or part of one, in the direction travelled), and the conversion to the protobuf."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntEnum

import numpy as np

from wayfinder.msgs import navigation_pb2


class InstructionKind(IntEnum):
    """Same numbers as proto InstructionKind."""

    DEPART = 1
    CONTINUE = 2
    TURN_LEFT = 3
    TURN_RIGHT = 4
    BEAR_LEFT = 5
    BEAR_RIGHT = 6
    CROSSING = 7
    SIDE_OF_STREET_CHANGE = 8
    STEPS = 9
    ARRIVE = 10


@dataclass(frozen=True)
class Waypoint:
    lat_deg: float
    lon_deg: float
    node_id: int  # OSM node id, 0 for a point snapped onto an edge
    distance_m: float  # along the route from its start


@dataclass(frozen=True)
class Instruction:
    kind: InstructionKind
    waypoint_index: int
    text: str
    turn_deg: float = 0.0  # positive to the right
    crossing_type: str = ""
    signal_sound: bool = False
    signal_vibration: bool = False
    tactile_paving: bool = False
    street_name: str = ""
    traffic_from: str = ""  # crossings of a one-way road: "left" or "right" as the user faces across


@dataclass(frozen=True)
class Leg:
    """An edge, or the part of it a route uses, in the direction walked; snapped ends have node id 0."""

    edge: int
    forward: bool  # walked from the edge's u end towards v (the OSM way's direction)
    lat: np.ndarray
    lon: np.ndarray
    osm: np.ndarray
    length_m: float


@dataclass
class RouteResult:
    found: bool
    error: str = ""
    waypoints: list[Waypoint] = field(default_factory=list)
    instructions: list[Instruction] = field(default_factory=list)
    length_m: float = 0.0
    shortest_length_m: float = 0.0
    cost: float = 0.0
    origin_snap_m: float = 0.0  # from the requested origin to where the route starts on the walkway graph
    destination_snap_m: float = 0.0
    destination_name: str = ""  # the place a destination name matched
    profile: str = ""
    legs: list[Leg] = field(default_factory=list, repr=False)


def to_proto(result: RouteResult, route_id: int = 0) -> navigation_pb2.Route:
    """The protobuf Route (header left for the caller to stamp)."""
    msg = navigation_pb2.Route(
        found=result.found,
        error=result.error,
        length_m=result.length_m,
        shortest_length_m=result.shortest_length_m,
        cost=result.cost,
        route_id=route_id,
    )
    for w in result.waypoints:
        msg.waypoints.add(
            position=navigation_pb2.LatLon(latitude_deg=w.lat_deg, longitude_deg=w.lon_deg),
            node_id=w.node_id,
            distance_m=w.distance_m,
        )
    for i in result.instructions:
        msg.instructions.add(
            kind=int(i.kind),
            waypoint_index=i.waypoint_index,
            text=i.text,
            turn_deg=i.turn_deg,
            crossing_type=i.crossing_type,
            signal_sound=i.signal_sound,
            signal_vibration=i.signal_vibration,
            tactile_paving=i.tactile_paving,
            street_name=i.street_name,
            traffic_from=i.traffic_from,
        )
    return msg
