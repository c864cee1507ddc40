from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ObstacleClass(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    OBSTACLE_CLASS_UNSPECIFIED: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_OBSTRUCTION: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_PERSON: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_BICYCLE: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_VEHICLE: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_ANIMAL: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_POLE: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_WALL: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_DROP_OFF: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_KERB: _ClassVar[ObstacleClass]
    OBSTACLE_CLASS_STEPS: _ClassVar[ObstacleClass]

class HazardLevel(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    HAZARD_LEVEL_NONE: _ClassVar[HazardLevel]
    HAZARD_LEVEL_LOW: _ClassVar[HazardLevel]
    HAZARD_LEVEL_MEDIUM: _ClassVar[HazardLevel]
    HAZARD_LEVEL_HIGH: _ClassVar[HazardLevel]

class HeightBand(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    HEIGHT_BAND_UNSPECIFIED: _ClassVar[HeightBand]
    HEIGHT_BAND_NEGATIVE: _ClassVar[HeightBand]
    HEIGHT_BAND_BODY: _ClassVar[HeightBand]
    HEIGHT_BAND_HEAD: _ClassVar[HeightBand]
    HEIGHT_BAND_FULL: _ClassVar[HeightBand]

class SensorKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SENSOR_KIND_UNSPECIFIED: _ClassVar[SensorKind]
    SENSOR_KIND_STEREO: _ClassVar[SensorKind]
    SENSOR_KIND_RGBD: _ClassVar[SensorKind]
    SENSOR_KIND_SONAR: _ClassVar[SensorKind]
    SENSOR_KIND_DETECTOR: _ClassVar[SensorKind]

class AvoidDirection(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    AVOID_DIRECTION_UNSPECIFIED: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_LEFT: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_LEFT_DIAGONAL: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_STRAIGHT: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_RIGHT_DIAGONAL: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_RIGHT: _ClassVar[AvoidDirection]
    AVOID_DIRECTION_NONE: _ClassVar[AvoidDirection]
OBSTACLE_CLASS_UNSPECIFIED: ObstacleClass
OBSTACLE_CLASS_OBSTRUCTION: ObstacleClass
OBSTACLE_CLASS_PERSON: ObstacleClass
OBSTACLE_CLASS_BICYCLE: ObstacleClass
OBSTACLE_CLASS_VEHICLE: ObstacleClass
OBSTACLE_CLASS_ANIMAL: ObstacleClass
OBSTACLE_CLASS_POLE: ObstacleClass
OBSTACLE_CLASS_WALL: ObstacleClass
OBSTACLE_CLASS_DROP_OFF: ObstacleClass
OBSTACLE_CLASS_KERB: ObstacleClass
OBSTACLE_CLASS_STEPS: ObstacleClass
HAZARD_LEVEL_NONE: HazardLevel
HAZARD_LEVEL_LOW: HazardLevel
HAZARD_LEVEL_MEDIUM: HazardLevel
HAZARD_LEVEL_HIGH: HazardLevel
HEIGHT_BAND_UNSPECIFIED: HeightBand
HEIGHT_BAND_NEGATIVE: HeightBand
HEIGHT_BAND_BODY: HeightBand
HEIGHT_BAND_HEAD: HeightBand
HEIGHT_BAND_FULL: HeightBand
SENSOR_KIND_UNSPECIFIED: SensorKind
SENSOR_KIND_STEREO: SensorKind
SENSOR_KIND_RGBD: SensorKind
SENSOR_KIND_SONAR: SensorKind
SENSOR_KIND_DETECTOR: SensorKind
AVOID_DIRECTION_UNSPECIFIED: AvoidDirection
AVOID_DIRECTION_LEFT: AvoidDirection
AVOID_DIRECTION_LEFT_DIAGONAL: AvoidDirection
AVOID_DIRECTION_STRAIGHT: AvoidDirection
AVOID_DIRECTION_RIGHT_DIAGONAL: AvoidDirection
AVOID_DIRECTION_RIGHT: AvoidDirection
AVOID_DIRECTION_NONE: AvoidDirection

class GroundPlane(_message.Message):
    __slots__ = ("normal_x", "normal_y", "normal_z", "offset_m", "camera_height_m", "pitch_deg", "roll_deg", "confidence", "inliers", "valid")
    NORMAL_X_FIELD_NUMBER: _ClassVar[int]
    NORMAL_Y_FIELD_NUMBER: _ClassVar[int]
    NORMAL_Z_FIELD_NUMBER: _ClassVar[int]
    OFFSET_M_FIELD_NUMBER: _ClassVar[int]
    CAMERA_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    PITCH_DEG_FIELD_NUMBER: _ClassVar[int]
    ROLL_DEG_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    INLIERS_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    normal_x: float
    normal_y: float
    normal_z: float
    offset_m: float
    camera_height_m: float
    pitch_deg: float
    roll_deg: float
    confidence: float
    inliers: int
    valid: bool
    def __init__(self, normal_x: _Optional[float] = ..., normal_y: _Optional[float] = ..., normal_z: _Optional[float] = ..., offset_m: _Optional[float] = ..., camera_height_m: _Optional[float] = ..., pitch_deg: _Optional[float] = ..., roll_deg: _Optional[float] = ..., confidence: _Optional[float] = ..., inliers: _Optional[int] = ..., valid: _Optional[bool] = ...) -> None: ...

class PolarBin(_message.Message):
    __slots__ = ("azimuth_min_deg", "azimuth_max_deg", "range_min_m", "range_max_m", "point_count", "occupied", "nearest_range_m", "sector_index", "range_index")
    AZIMUTH_MIN_DEG_FIELD_NUMBER: _ClassVar[int]
    AZIMUTH_MAX_DEG_FIELD_NUMBER: _ClassVar[int]
    RANGE_MIN_M_FIELD_NUMBER: _ClassVar[int]
    RANGE_MAX_M_FIELD_NUMBER: _ClassVar[int]
    POINT_COUNT_FIELD_NUMBER: _ClassVar[int]
    OCCUPIED_FIELD_NUMBER: _ClassVar[int]
    NEAREST_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    SECTOR_INDEX_FIELD_NUMBER: _ClassVar[int]
    RANGE_INDEX_FIELD_NUMBER: _ClassVar[int]
    azimuth_min_deg: float
    azimuth_max_deg: float
    range_min_m: float
    range_max_m: float
    point_count: int
    occupied: bool
    nearest_range_m: float
    sector_index: int
    range_index: int
    def __init__(self, azimuth_min_deg: _Optional[float] = ..., azimuth_max_deg: _Optional[float] = ..., range_min_m: _Optional[float] = ..., range_max_m: _Optional[float] = ..., point_count: _Optional[int] = ..., occupied: _Optional[bool] = ..., nearest_range_m: _Optional[float] = ..., sector_index: _Optional[int] = ..., range_index: _Optional[int] = ...) -> None: ...

class ObstacleGrid(_message.Message):
    __slots__ = ("header", "bins", "ground", "camera_height_m", "height_limit_m", "point_threshold", "layout")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    BINS_FIELD_NUMBER: _ClassVar[int]
    GROUND_FIELD_NUMBER: _ClassVar[int]
    CAMERA_HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_LIMIT_M_FIELD_NUMBER: _ClassVar[int]
    POINT_THRESHOLD_FIELD_NUMBER: _ClassVar[int]
    LAYOUT_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    bins: _containers.RepeatedCompositeFieldContainer[PolarBin]
    ground: GroundPlane
    camera_height_m: float
    height_limit_m: float
    point_threshold: int
    layout: str
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., bins: _Optional[_Iterable[_Union[PolarBin, _Mapping]]] = ..., ground: _Optional[_Union[GroundPlane, _Mapping]] = ..., camera_height_m: _Optional[float] = ..., height_limit_m: _Optional[float] = ..., point_threshold: _Optional[int] = ..., layout: _Optional[str] = ...) -> None: ...

class Obstacle(_message.Message):
    __slots__ = ("id", "obstacle_class", "label", "hazard_level", "bearing_deg", "range_m", "height_band", "width_m", "height_m", "velocity_x_mps", "velocity_z_mps", "approaching", "urgent", "ttc_s", "seen_by", "confidence", "closest_approach_s", "closest_distance_m", "moving", "ground_velocity_x_mps", "ground_velocity_z_mps")
    ID_FIELD_NUMBER: _ClassVar[int]
    OBSTACLE_CLASS_FIELD_NUMBER: _ClassVar[int]
    LABEL_FIELD_NUMBER: _ClassVar[int]
    HAZARD_LEVEL_FIELD_NUMBER: _ClassVar[int]
    BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    RANGE_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_BAND_FIELD_NUMBER: _ClassVar[int]
    WIDTH_M_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_M_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_X_MPS_FIELD_NUMBER: _ClassVar[int]
    VELOCITY_Z_MPS_FIELD_NUMBER: _ClassVar[int]
    APPROACHING_FIELD_NUMBER: _ClassVar[int]
    URGENT_FIELD_NUMBER: _ClassVar[int]
    TTC_S_FIELD_NUMBER: _ClassVar[int]
    SEEN_BY_FIELD_NUMBER: _ClassVar[int]
    CONFIDENCE_FIELD_NUMBER: _ClassVar[int]
    CLOSEST_APPROACH_S_FIELD_NUMBER: _ClassVar[int]
    CLOSEST_DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    MOVING_FIELD_NUMBER: _ClassVar[int]
    GROUND_VELOCITY_X_MPS_FIELD_NUMBER: _ClassVar[int]
    GROUND_VELOCITY_Z_MPS_FIELD_NUMBER: _ClassVar[int]
    id: int
    obstacle_class: ObstacleClass
    label: str
    hazard_level: HazardLevel
    bearing_deg: float
    range_m: float
    height_band: HeightBand
    width_m: float
    height_m: float
    velocity_x_mps: float
    velocity_z_mps: float
    approaching: bool
    urgent: bool
    ttc_s: float
    seen_by: _containers.RepeatedScalarFieldContainer[SensorKind]
    confidence: float
    closest_approach_s: float
    closest_distance_m: float
    moving: bool
    ground_velocity_x_mps: float
    ground_velocity_z_mps: float
    def __init__(self, id: _Optional[int] = ..., obstacle_class: _Optional[_Union[ObstacleClass, str]] = ..., label: _Optional[str] = ..., hazard_level: _Optional[_Union[HazardLevel, str]] = ..., bearing_deg: _Optional[float] = ..., range_m: _Optional[float] = ..., height_band: _Optional[_Union[HeightBand, str]] = ..., width_m: _Optional[float] = ..., height_m: _Optional[float] = ..., velocity_x_mps: _Optional[float] = ..., velocity_z_mps: _Optional[float] = ..., approaching: _Optional[bool] = ..., urgent: _Optional[bool] = ..., ttc_s: _Optional[float] = ..., seen_by: _Optional[_Iterable[_Union[SensorKind, str]]] = ..., confidence: _Optional[float] = ..., closest_approach_s: _Optional[float] = ..., closest_distance_m: _Optional[float] = ..., moving: _Optional[bool] = ..., ground_velocity_x_mps: _Optional[float] = ..., ground_velocity_z_mps: _Optional[float] = ...) -> None: ...

class ObstacleList(_message.Message):
    __slots__ = ("header", "obstacles")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    OBSTACLES_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    obstacles: _containers.RepeatedCompositeFieldContainer[Obstacle]
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., obstacles: _Optional[_Iterable[_Union[Obstacle, _Mapping]]] = ...) -> None: ...

class FreeDirection(_message.Message):
    __slots__ = ("header", "direction", "bearing_deg", "free_range_m")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    DIRECTION_FIELD_NUMBER: _ClassVar[int]
    BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    FREE_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    direction: AvoidDirection
    bearing_deg: float
    free_range_m: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., direction: _Optional[_Union[AvoidDirection, str]] = ..., bearing_deg: _Optional[float] = ..., free_range_m: _Optional[float] = ...) -> None: ...

class WalkableArea(_message.Message):
    __slots__ = ("header", "walkable_fraction", "on_pedestrian_surface", "correction_bearing_deg", "walkable_range_m", "road_edge_range_m", "road_edge_bearing_deg", "rays", "rectified_bearing_deg", "route_bearing_deg", "crossing_in_view", "crossing_range_m", "road_ahead_range_m", "plane_from_depth", "mask_width_px", "mask_height_px", "walkable_mask")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    WALKABLE_FRACTION_FIELD_NUMBER: _ClassVar[int]
    ON_PEDESTRIAN_SURFACE_FIELD_NUMBER: _ClassVar[int]
    CORRECTION_BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    WALKABLE_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    ROAD_EDGE_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    ROAD_EDGE_BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    RAYS_FIELD_NUMBER: _ClassVar[int]
    RECTIFIED_BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    ROUTE_BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    CROSSING_IN_VIEW_FIELD_NUMBER: _ClassVar[int]
    CROSSING_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    ROAD_AHEAD_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    PLANE_FROM_DEPTH_FIELD_NUMBER: _ClassVar[int]
    MASK_WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    MASK_HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    WALKABLE_MASK_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    walkable_fraction: float
    on_pedestrian_surface: bool
    correction_bearing_deg: float
    walkable_range_m: float
    road_edge_range_m: float
    road_edge_bearing_deg: float
    rays: _containers.RepeatedCompositeFieldContainer[WalkableRay]
    rectified_bearing_deg: float
    route_bearing_deg: float
    crossing_in_view: bool
    crossing_range_m: float
    road_ahead_range_m: float
    plane_from_depth: bool
    mask_width_px: int
    mask_height_px: int
    walkable_mask: bytes
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., walkable_fraction: _Optional[float] = ..., on_pedestrian_surface: _Optional[bool] = ..., correction_bearing_deg: _Optional[float] = ..., walkable_range_m: _Optional[float] = ..., road_edge_range_m: _Optional[float] = ..., road_edge_bearing_deg: _Optional[float] = ..., rays: _Optional[_Iterable[_Union[WalkableRay, _Mapping]]] = ..., rectified_bearing_deg: _Optional[float] = ..., route_bearing_deg: _Optional[float] = ..., crossing_in_view: _Optional[bool] = ..., crossing_range_m: _Optional[float] = ..., road_ahead_range_m: _Optional[float] = ..., plane_from_depth: _Optional[bool] = ..., mask_width_px: _Optional[int] = ..., mask_height_px: _Optional[int] = ..., walkable_mask: _Optional[bytes] = ...) -> None: ...

class WalkableRay(_message.Message):
    __slots__ = ("bearing_deg", "walkable_range_m", "end_class")
    BEARING_DEG_FIELD_NUMBER: _ClassVar[int]
    WALKABLE_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    END_CLASS_FIELD_NUMBER: _ClassVar[int]
    bearing_deg: float
    walkable_range_m: float
    end_class: str
    def __init__(self, bearing_deg: _Optional[float] = ..., walkable_range_m: _Optional[float] = ..., end_class: _Optional[str] = ...) -> None: ...
