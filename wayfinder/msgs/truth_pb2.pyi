from wayfinder.msgs import header_pb2 as _header_pb2
from wayfinder.msgs import navigation_pb2 as _navigation_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class TrueClass(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    TRUE_CLASS_UNSPECIFIED: _ClassVar[TrueClass]
    TRUE_CLASS_POLE: _ClassVar[TrueClass]
    TRUE_CLASS_BOLLARD: _ClassVar[TrueClass]
    TRUE_CLASS_TREE: _ClassVar[TrueClass]
    TRUE_CLASS_BENCH: _ClassVar[TrueClass]
    TRUE_CLASS_BIN: _ClassVar[TrueClass]
    TRUE_CLASS_PARKED_CAR: _ClassVar[TrueClass]
    TRUE_CLASS_SIGN_BOARD: _ClassVar[TrueClass]
    TRUE_CLASS_BRANCH: _ClassVar[TrueClass]
    TRUE_CLASS_DROP_OFF: _ClassVar[TrueClass]
    TRUE_CLASS_PEDESTRIAN: _ClassVar[TrueClass]
    TRUE_CLASS_CAR: _ClassVar[TrueClass]
    TRUE_CLASS_BICYCLE: _ClassVar[TrueClass]
    TRUE_CLASS_WALL: _ClassVar[TrueClass]
    TRUE_CLASS_KERB: _ClassVar[TrueClass]
TRUE_CLASS_UNSPECIFIED: TrueClass
TRUE_CLASS_POLE: TrueClass
TRUE_CLASS_BOLLARD: TrueClass
TRUE_CLASS_TREE: TrueClass
TRUE_CLASS_BENCH: TrueClass
TRUE_CLASS_BIN: TrueClass
TRUE_CLASS_PARKED_CAR: TrueClass
TRUE_CLASS_SIGN_BOARD: TrueClass
TRUE_CLASS_BRANCH: TrueClass
TRUE_CLASS_DROP_OFF: TrueClass
TRUE_CLASS_PEDESTRIAN: TrueClass
TRUE_CLASS_CAR: TrueClass
TRUE_CLASS_BICYCLE: TrueClass
TRUE_CLASS_WALL: TrueClass
TRUE_CLASS_KERB: TrueClass

class TruePose(_message.Message):
    __slots__ = ("header", "x_m", "y_m", "z_m", "position", "heading_deg", "head_yaw_deg", "speed_mps", "surface", "distance_walked_m")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    Z_M_FIELD_NUMBER: _ClassVar[int]
    POSITION_FIELD_NUMBER: _ClassVar[int]
    HEADING_DEG_FIELD_NUMBER: _ClassVar[int]
    HEAD_YAW_DEG_FIELD_NUMBER: _ClassVar[int]
    SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    SURFACE_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_WALKED_M_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    x_m: float
    y_m: float
    z_m: float
    position: _navigation_pb2.LatLon
    heading_deg: float
    head_yaw_deg: float
    speed_mps: float
    surface: str
    distance_walked_m: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., z_m: _Optional[float] = ..., position: _Optional[_Union[_navigation_pb2.LatLon, _Mapping]] = ..., heading_deg: _Optional[float] = ..., head_yaw_deg: _Optional[float] = ..., speed_mps: _Optional[float] = ..., surface: _Optional[str] = ..., distance_walked_m: _Optional[float] = ...) -> None: ...

class TrueObject(_message.Message):
    __slots__ = ("id", "true_class", "name", "x_m", "y_m", "bottom_m", "top_m", "length_m", "width_m", "yaw_deg", "velocity_x_mps", "velocity_y_mps", "bearing_deg", "range_m", "head_level")
    ID_FIELD_NUMBER: _ClassVar[int]
    TRUE_CLASS_FIELD_NUMBER: _ClassVar[int]
    NAME_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    BOTTOM_M_FIELD_NUMBER: _ClassVar[int]
    TOP_M_FIELD_NUMBER: _ClassVar[int]
    LENGTH_M_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    YAW_DEG_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_X_MPS_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_Y_MPS_FIELD_NUMBER: _ClassVar[int]
    BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    RANGE_M_FIELD_NUMBER: _ClassVar[int]
    HEAD_LEVEL_FIELD_NUMBER: _ClassVar[int]
    id: int
    true_class: TrueClass
    name: str
    x_m: float
    y_m: float
    bottom_m: float
    top_m: float
    length_m: float
    width_m: float
    yaw_deg: float
    velocity_x_mps: float
    velocity_y_mps: float
    bearing_deg: float
    range_m: float
    head_level: bool
    def __init__(self, id: _Optional[int] = ..., true_class: _Optional[_Union[TrueClass, str]] = ..., name: _Optional[str] = ..., x_m: _Optional[float] = ..., y_m: _Optional[float] = ..., bottom_m: _Optional[float] = ..., top_m: _Optional[float] = ..., length_m: _Optional[float] = ..., width_m: _Optional[float] = ..., yaw_deg: _Optional[float] = ..., velocity_x_mps: _Optional[float] = ..., velocity_y_mps: _Optional[float] = ..., bearing_deg: _Optional[float] = ..., range_m: _Optional[float] = ..., head_level: _Optional[bool] = ...) -> None: ...

class TrueObjects(_message.Message):
    __slots__ = ("header", "objects")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    OBJECTS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    objects: _containers.RepeatedCompositeFieldContainer[TrueObject]
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., objects: _Optional[_Iterable[_Union[TrueObject, _Mapping]]] = ...) -> None: ...

class TrueGridBin(_message.Message):
    __slots__ = ("sector_index", "range_index", "object_ids", "nearest_range_m")
    SECTOR_INDEX_FIELD_NUMBER: _ClassVar[int]
    RANGE_INDEX_FIELD_NUMBER: _ClassVar[int]
    OBJECT_IDS_FIELD_NUMBER: _ClassVar[int]
    NEAREST_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    sector_index: int
    range_index: int
    object_ids: _containers.RepeatedScalarFieldContainer[int]
    nearest_range_m: float
    def __init__(self, sector_index: _Optional[int] = ..., range_index: _Optional[int] = ..., object_ids: _Optional[_Iterable[int]] = ..., nearest_range_m: _Optional[float] = ...) -> None: ...

class TrueGrid(_message.Message):
    __slots__ = ("header", "layout", "bins")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    LAYOUT_FIELD_NUMBER: _ClassVar[int]
    BINS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    layout: str
    bins: _containers.RepeatedCompositeFieldContainer[TrueGridBin]
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., layout: _Optional[str] = ..., bins: _Optional[_Iterable[_Union[TrueGridBin, _Mapping]]] = ...) -> None: ...

class SimEvent(_message.Message):
    __slots__ = ("header", "kind", "detail", "object_id", "x_m", "y_m")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    OBJECT_ID_FIELD_NUMBER: _ClassVar[int]
    X_M_FIELD_NUMBER: _ClassVar[int]
    Y_M_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    kind: str
    detail: str
    object_id: int
    x_m: float
    y_m: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., kind: _Optional[str] = ..., detail: _Optional[str] = ..., object_id: _Optional[int] = ..., x_m: _Optional[float] = ..., y_m: _Optional[float] = ...) -> None: ...

class SimClock(_message.Message):
    __slots__ = ("header", "sim_time_s")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    SIM_TIME_S_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    sim_time_s: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., sim_time_s: _Optional[float] = ...) -> None: ...
