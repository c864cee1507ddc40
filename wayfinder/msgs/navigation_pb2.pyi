from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class InstructionKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    INSTRUCTION_KIND_UNSPECIFIED: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_DEPART: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_CONTINUE: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_TURN_LEFT: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_TURN_RIGHT: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_BEAR_LEFT: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_BEAR_RIGHT: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_CROSSING: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_SIDE_OF_STREET_CHANGE: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_STEPS: _ClassVar[InstructionKind]
    INSTRUCTION_KIND_ARRIVE: _ClassVar[InstructionKind]
INSTRUCTION_KIND_UNSPECIFIED: InstructionKind
INSTRUCTION_KIND_DEPART: InstructionKind
INSTRUCTION_KIND_CONTINUE: InstructionKind
INSTRUCTION_KIND_TURN_LEFT: InstructionKind
INSTRUCTION_KIND_TURN_RIGHT: InstructionKind
INSTRUCTION_KIND_BEAR_LEFT: InstructionKind
INSTRUCTION_KIND_BEAR_RIGHT: InstructionKind
INSTRUCTION_KIND_CROSSING: InstructionKind
INSTRUCTION_KIND_SIDE_OF_STREET_CHANGE: InstructionKind
INSTRUCTION_KIND_STEPS: InstructionKind
INSTRUCTION_KIND_ARRIVE: InstructionKind

class LatLon(_message.Message):
    __slots__ = ("latitude_deg", "longitude_deg")
    LATITUDE_DEG_FIELD_NUMBER: _ClassVar[int]
    LONGITUDE_DEG_FIELD_NUMBER: _ClassVar[int]
    latitude_deg: float
    longitude_deg: float
    def __init__(self, latitude_deg: _Optional[float] = ..., longitude_deg: _Optional[float] = ...) -> None: ...

class Pose(_message.Message):
    __slots__ = ("header", "position", "h_accuracy_m", "heading_deg", "heading_accuracy_deg", "speed_mps", "map_matched", "matched_position")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    H_ACCURACY_M_FIELD_NUMBER: _ClassVar[int]
    HEADING_DEG_FIELD_NUMBER: _ClassVar[int]
    HEADING_ACCURACY_DEG_FIELD_NUMBER: _ClassVar[int]
    SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    MAP_MATCHED_FIELD_NUMBER: _ClassVar[int]
    MATCHED_POSITION_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    position: LatLon
    h_accuracy_m: float
    heading_deg: float
    heading_accuracy_deg: float
    speed_mps: float
    map_matched: bool
    matched_position: LatLon
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., position: _Optional[_Union[LatLon, _Mapping]] = ..., h_accuracy_m: _Optional[float] = ..., heading_deg: _Optional[float] = ..., heading_accuracy_deg: _Optional[float] = ..., speed_mps: _Optional[float] = ..., map_matched: _Optional[bool] = ..., matched_position: _Optional[_Union[LatLon, _Mapping]] = ...) -> None: ...

class RouteRequest(_message.Message):
    __slots__ = ("header", "origin", "destination", "destination_name", "profile", "origin_heading_deg")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_FIELD_NUMBER: _ClassVar[int]
    DESTINATION_FIELD_NUMBER: _ClassVar[int]
    DESTINATION_NAME_FIELD_NUMBER: _ClassVar[int]
    PROFILE_FIELD_NUMBER: _ClassVar[int]
    ORIGIN_HEADING_DEG_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    origin: LatLon
    destination: LatLon
    destination_name: str
    profile: str
    origin_heading_deg: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., origin: _Optional[_Union[LatLon, _Mapping]] = ..., destination: _Optional[_Union[LatLon, _Mapping]] = ..., destination_name: _Optional[str] = ..., profile: _Optional[str] = ..., origin_heading_deg: _Optional[float] = ...) -> None: ...

class Waypoint(_message.Message):
    __slots__ = ("position", "node_id", "distance_m")
    POSITION_FIELD_NUMBER: _ClassVar[int]
    NODE_ID_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    position: LatLon
    node_id: int
    distance_m: float
    def __init__(self, position: _Optional[_Union[LatLon, _Mapping]] = ..., node_id: _Optional[int] = ..., distance_m: _Optional[float] = ...) -> None: ...

class Instruction(_message.Message):
    __slots__ = ("kind", "waypoint_index", "text", "turn_deg", "crossing_type", "signal_sound", "signal_vibration", "tactile_paving", "street_name", "traffic_from")
    KIND_FIELD_NUMBER: _ClassVar[int]
    WAYPOINT_INDEX_FIELD_NUMBER: _ClassVar[int]
    TEXT_FIELD_NUMBER: _ClassVar[int]
    TURN_DEG_FIELD_NUMBER: _ClassVar[int]
    CROSSING_TYPE_FIELD_NUMBER: _ClassVar[int]
    SIGNAL_SOUND_FIELD_NUMBER: _ClassVar[int]
    SIGNAL_VIBRATION_FIELD_NUMBER: _ClassVar[int]
    TACTILE_PAVING_FIELD_NUMBER: _ClassVar[int]
    STREET_NAME_FIELD_NUMBER: _ClassVar[int]
    TRAFFIC_FROM_FIELD_NUMBER: _ClassVar[int]
    kind: InstructionKind
    waypoint_index: int
    text: str
    turn_deg: float
    crossing_type: str
    signal_sound: bool
    signal_vibration: bool
    tactile_paving: bool
    street_name: str
    traffic_from: str
    def __init__(self, kind: _Optional[_Union[InstructionKind, str]] = ..., waypoint_index: _Optional[int] = ..., text: _Optional[str] = ..., turn_deg: _Optional[float] = ..., crossing_type: _Optional[str] = ..., signal_sound: _Optional[bool] = ..., signal_vibration: _Optional[bool] = ..., tactile_paving: _Optional[bool] = ..., street_name: _Optional[str] = ..., traffic_from: _Optional[str] = ...) -> None: ...

class Route(_message.Message):
    __slots__ = ("header", "found", "error", "waypoints", "instructions", "length_m", "shortest_length_m", "cost", "route_id", "profile")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    FOUND_FIELD_NUMBER: _ClassVar[int]
    ERROR_FIELD_NUMBER: _ClassVar[int]
    WAYPOINTS_FIELD_NUMBER: _ClassVar[int]
    INSTRUCTIONS_FIELD_NUMBER: _ClassVar[int]
    LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    SHORTEST_LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    COST_FIELD_NUMBER: _ClassVar[int]
    ROUTE_ID_FIELD_NUMBER: _ClassVar[int]
    PROFILE_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    found: bool
    error: str
    waypoints: _containers.RepeatedCompositeFieldContainer[Waypoint]
    instructions: _containers.RepeatedCompositeFieldContainer[Instruction]
    length_m: float
    shortest_length_m: float
    cost: float
    route_id: int
    profile: str
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., found: _Optional[bool] = ..., error: _Optional[str] = ..., waypoints: _Optional[_Iterable[_Union[Waypoint, _Mapping]]] = ..., instructions: _Optional[_Iterable[_Union[Instruction, _Mapping]]] = ..., length_m: _Optional[float] = ..., shortest_length_m: _Optional[float] = ..., cost: _Optional[float] = ..., route_id: _Optional[int] = ..., profile: _Optional[str] = ...) -> None: ...

class GuidanceState(_message.Message):
    __slots__ = ("header", "route_id", "next_waypoint_index", "distance_to_waypoint_m", "bearing_to_waypoint_deg", "relative_bearing_deg", "distance_remaining_m", "on_route", "off_route_distance_m", "arrived", "h_accuracy_m", "next_instruction", "distance_to_instruction_m", "heading_accuracy_deg")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ROUTE_ID_FIELD_NUMBER: _ClassVar[int]
    NEXT_WAYPOINT_INDEX_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_TO_WAYPOINT_M_FIELD_NUMBER: _ClassVar[int]
    BEARING_TO_WAYPOINT_DEG_FIELD_NUMBER: _ClassVar[int]
    RELATIVE_BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_REMAINING_M_FIELD_NUMBER: _ClassVar[int]
    ON_ROUTE_FIELD_NUMBER: _ClassVar[int]
    OFF_ROUTE_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    ARRIVED_FIELD_NUMBER: _ClassVar[int]
    H_ACCURACY_M_FIELD_NUMBER: _ClassVar[int]
    NEXT_INSTRUCTION_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_TO_INSTRUCTION_M_FIELD_NUMBER: _ClassVar[int]
    HEADING_ACCURACY_DEG_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    route_id: int
    next_waypoint_index: int
    distance_to_waypoint_m: float
    bearing_to_waypoint_deg: float
    relative_bearing_deg: float
    distance_remaining_m: float
    on_route: bool
    off_route_distance_m: float
    arrived: bool
    h_accuracy_m: float
    next_instruction: Instruction
    distance_to_instruction_m: float
    heading_accuracy_deg: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., route_id: _Optional[int] = ..., next_waypoint_index: _Optional[int] = ..., distance_to_waypoint_m: _Optional[float] = ..., bearing_to_waypoint_deg: _Optional[float] = ..., relative_bearing_deg: _Optional[float] = ..., distance_remaining_m: _Optional[float] = ..., on_route: _Optional[bool] = ..., off_route_distance_m: _Optional[float] = ..., arrived: _Optional[bool] = ..., h_accuracy_m: _Optional[float] = ..., next_instruction: _Optional[_Union[Instruction, _Mapping]] = ..., distance_to_instruction_m: _Optional[float] = ..., heading_accuracy_deg: _Optional[float] = ...) -> None: ...
