from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class FixType(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    FIX_TYPE_NONE: _ClassVar[FixType]
    FIX_TYPE_2D: _ClassVar[FixType]
    FIX_TYPE_3D: _ClassVar[FixType]
    FIX_TYPE_DGPS: _ClassVar[FixType]
    FIX_TYPE_RTK_FLOAT: _ClassVar[FixType]
    FIX_TYPE_RTK_FIXED: _ClassVar[FixType]
    FIX_TYPE_DEAD_RECKONING: _ClassVar[FixType]

class HeadingSource(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    HEADING_SOURCE_UNSPECIFIED: _ClassVar[HeadingSource]
    HEADING_SOURCE_MAGNETOMETER: _ClassVar[HeadingSource]
    HEADING_SOURCE_FUSED: _ClassVar[HeadingSource]
    HEADING_SOURCE_GNSS_COURSE: _ClassVar[HeadingSource]
    HEADING_SOURCE_SIMULATED: _ClassVar[HeadingSource]
FIX_TYPE_NONE: FixType
FIX_TYPE_2D: FixType
FIX_TYPE_3D: FixType
FIX_TYPE_DGPS: FixType
FIX_TYPE_RTK_FLOAT: FixType
FIX_TYPE_RTK_FIXED: FixType
FIX_TYPE_DEAD_RECKONING: FixType
HEADING_SOURCE_UNSPECIFIED: HeadingSource
HEADING_SOURCE_MAGNETOMETER: HeadingSource
HEADING_SOURCE_FUSED: HeadingSource
HEADING_SOURCE_GNSS_COURSE: HeadingSource
HEADING_SOURCE_SIMULATED: HeadingSource

class Vector3(_message.Message):
    __slots__ = ("x", "y", "z")
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    x: float
    y: float
    z: float
    def __init__(self, x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class Quaternion(_message.Message):
    __slots__ = ("w", "x", "y", "z")
    W_FIELD_NUMBER: _ClassVar[int]
    X_FIELD_NUMBER: _ClassVar[int]
    Y_FIELD_NUMBER: _ClassVar[int]
    Z_FIELD_NUMBER: _ClassVar[int]
    w: float
    x: float
    y: float
    z: float
    def __init__(self, w: _Optional[float] = ..., x: _Optional[float] = ..., y: _Optional[float] = ..., z: _Optional[float] = ...) -> None: ...

class SonarReading(_message.Message):
    __slots__ = ("sensor_id", "range_m", "valid", "fov_deg", "azimuth_deg", "min_range_m", "max_range_m")
    SENSOR_ID_FIELD_NUMBER: _ClassVar[int]
    RANGE_M_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    FOV_DEG_FIELD_NUMBER: _ClassVar[int]
    AZIMUTH_DEG_FIELD_NUMBER: _ClassVar[int]
    MIN_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    MAX_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    sensor_id: str
    range_m: float
    valid: bool
    fov_deg: float
    azimuth_deg: float
    min_range_m: float
    max_range_m: float
    def __init__(self, sensor_id: _Optional[str] = ..., range_m: _Optional[float] = ..., valid: _Optional[bool] = ..., fov_deg: _Optional[float] = ..., azimuth_deg: _Optional[float] = ..., min_range_m: _Optional[float] = ..., max_range_m: _Optional[float] = ...) -> None: ...

class SonarRanges(_message.Message):
    __slots__ = ("header", "readings")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    READINGS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    readings: _containers.RepeatedCompositeFieldContainer[SonarReading]
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., readings: _Optional[_Iterable[_Union[SonarReading, _Mapping]]] = ...) -> None: ...

class GnssFix(_message.Message):
    __slots__ = ("header", "latitude_deg", "longitude_deg", "altitude_m", "fix_type", "satellites_used", "hdop", "h_accuracy_m", "v_accuracy_m", "course_deg", "speed_mps", "gnss_time_ns")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    LATITUDE_DEG_FIELD_NUMBER: _ClassVar[int]
    LONGITUDE_DEG_FIELD_NUMBER: _ClassVar[int]
    ALTITUDE_M_FIELD_NUMBER: _ClassVar[int]
    FIX_TYPE_FIELD_NUMBER: _ClassVar[int]
    SATELLITES_USED_FIELD_NUMBER: _ClassVar[int]
    HDOP_FIELD_NUMBER: _ClassVar[int]
    H_ACCURACY_M_FIELD_NUMBER: _ClassVar[int]
    V_ACCURACY_M_FIELD_NUMBER: _ClassVar[int]
    COURSE_DEG_FIELD_NUMBER: _ClassVar[int]
    SPEED_MPS_FIELD_NUMBER: _ClassVar[int]
    GNSS_TIME_NS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    fix_type: FixType
    satellites_used: int
    hdop: float
    h_accuracy_m: float
    v_accuracy_m: float
    course_deg: float
    speed_mps: float
    gnss_time_ns: int
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., latitude_deg: _Optional[float] = ..., longitude_deg: _Optional[float] = ..., altitude_m: _Optional[float] = ..., fix_type: _Optional[_Union[FixType, str]] = ..., satellites_used: _Optional[int] = ..., hdop: _Optional[float] = ..., h_accuracy_m: _Optional[float] = ..., v_accuracy_m: _Optional[float] = ..., course_deg: _Optional[float] = ..., speed_mps: _Optional[float] = ..., gnss_time_ns: _Optional[int] = ...) -> None: ...

class ImuSample(_message.Message):
    __slots__ = ("header", "accel_mps2", "gyro_radps", "mag_ut", "has_orientation", "orientation", "calib_system", "calib_gyro", "calib_accel", "calib_mag", "temperature_c")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    ACCEL_MPS2_FIELD_NUMBER: _ClassVar[int]
    GYRO_RADPS_FIELD_NUMBER: _ClassVar[int]
    MAG_UT_FIELD_NUMBER: _ClassVar[int]
    HAS_ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    ORIENTATION_FIELD_NUMBER: _ClassVar[int]
    CALIB_SYSTEM_FIELD_NUMBER: _ClassVar[int]
    CALIB_GYRO_FIELD_NUMBER: _ClassVar[int]
    CALIB_ACCEL_FIELD_NUMBER: _ClassVar[int]
    CALIB_MAG_FIELD_NUMBER: _ClassVar[int]
    TEMPERATURE_C_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    accel_mps2: Vector3
    gyro_radps: Vector3
    mag_ut: Vector3
    has_orientation: bool
    orientation: Quaternion
    calib_system: int
    calib_gyro: int
    calib_accel: int
    calib_mag: int
    temperature_c: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., accel_mps2: _Optional[_Union[Vector3, _Mapping]] = ..., gyro_radps: _Optional[_Union[Vector3, _Mapping]] = ..., mag_ut: _Optional[_Union[Vector3, _Mapping]] = ..., has_orientation: _Optional[bool] = ..., orientation: _Optional[_Union[Quaternion, _Mapping]] = ..., calib_system: _Optional[int] = ..., calib_gyro: _Optional[int] = ..., calib_accel: _Optional[int] = ..., calib_mag: _Optional[int] = ..., temperature_c: _Optional[float] = ...) -> None: ...

class Heading(_message.Message):
    __slots__ = ("header", "heading_deg", "accuracy_deg", "source", "declination_deg", "pitch_deg", "roll_deg")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    HEADING_DEG_FIELD_NUMBER: _ClassVar[int]
    ACCURACY_DEG_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    DECLINATION_DEG_FIELD_NUMBER: _ClassVar[int]
    PITCH_DEG_FIELD_NUMBER: _ClassVar[int]
    ROLL_DEG_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    heading_deg: float
    accuracy_deg: float
    source: HeadingSource
    declination_deg: float
    pitch_deg: float
    roll_deg: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., heading_deg: _Optional[float] = ..., accuracy_deg: _Optional[float] = ..., source: _Optional[_Union[HeadingSource, str]] = ..., declination_deg: _Optional[float] = ..., pitch_deg: _Optional[float] = ..., roll_deg: _Optional[float] = ...) -> None: ...
