from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class PixelFormat(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    PIXEL_FORMAT_UNSPECIFIED: _ClassVar[PixelFormat]
    PIXEL_FORMAT_BGR8: _ClassVar[PixelFormat]
    PIXEL_FORMAT_RGB8: _ClassVar[PixelFormat]
    PIXEL_FORMAT_GRAY8: _ClassVar[PixelFormat]
    PIXEL_FORMAT_DEPTH16: _ClassVar[PixelFormat]
    PIXEL_FORMAT_DISPARITY16: _ClassVar[PixelFormat]
    PIXEL_FORMAT_LABEL8: _ClassVar[PixelFormat]
PIXEL_FORMAT_UNSPECIFIED: PixelFormat
PIXEL_FORMAT_BGR8: PixelFormat
PIXEL_FORMAT_RGB8: PixelFormat
PIXEL_FORMAT_GRAY8: PixelFormat
PIXEL_FORMAT_DEPTH16: PixelFormat
PIXEL_FORMAT_DISPARITY16: PixelFormat
PIXEL_FORMAT_LABEL8: PixelFormat

class CameraIntrinsics(_message.Message):
    __slots__ = ("width_px", "height_px", "fx_px", "fy_px", "cx_px", "cy_px", "baseline_m", "distortion")
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    FX_PX_FIELD_NUMBER: _ClassVar[int]
    FY_PX_FIELD_NUMBER: _ClassVar[int]
    CX_PX_FIELD_NUMBER: _ClassVar[int]
    CY_PX_FIELD_NUMBER: _ClassVar[int]
    BASELINE_M_FIELD_NUMBER: _ClassVar[int]
    DISTORTION_FIELD_NUMBER: _ClassVar[int]
    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    baseline_m: float
    distortion: _containers.RepeatedScalarFieldContainer[float]
    def __init__(self, width_px: _Optional[int] = ..., height_px: _Optional[int] = ..., fx_px: _Optional[float] = ..., fy_px: _Optional[float] = ..., cx_px: _Optional[float] = ..., cy_px: _Optional[float] = ..., baseline_m: _Optional[float] = ..., distortion: _Optional[_Iterable[float]] = ...) -> None: ...

class Image(_message.Message):
    __slots__ = ("header", "width_px", "height_px", "format", "step_bytes", "data", "intrinsics")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    STEP_BYTES_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    INTRINSICS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    width_px: int
    height_px: int
    format: PixelFormat
    step_bytes: int
    data: bytes
    intrinsics: CameraIntrinsics
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., width_px: _Optional[int] = ..., height_px: _Optional[int] = ..., format: _Optional[_Union[PixelFormat, str]] = ..., step_bytes: _Optional[int] = ..., data: _Optional[bytes] = ..., intrinsics: _Optional[_Union[CameraIntrinsics, _Mapping]] = ...) -> None: ...

class CompressedImage(_message.Message):
    __slots__ = ("header", "format", "data", "width_px", "height_px")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    FORMAT_FIELD_NUMBER: _ClassVar[int]
    DATA_FIELD_NUMBER: _ClassVar[int]
    WIDTH_PX_FIELD_NUMBER: _ClassVar[int]
    HEIGHT_PX_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    format: str
    data: bytes
    width_px: int
    height_px: int
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., format: _Optional[str] = ..., data: _Optional[bytes] = ..., width_px: _Optional[int] = ..., height_px: _Optional[int] = ...) -> None: ...

class StereoPair(_message.Message):
    __slots__ = ("header", "left", "right", "intrinsics")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    LEFT_FIELD_NUMBER: _ClassVar[int]
    RIGHT_FIELD_NUMBER: _ClassVar[int]
    INTRINSICS_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    left: Image
    right: Image
    intrinsics: CameraIntrinsics
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., left: _Optional[_Union[Image, _Mapping]] = ..., right: _Optional[_Union[Image, _Mapping]] = ..., intrinsics: _Optional[_Union[CameraIntrinsics, _Mapping]] = ...) -> None: ...

class DepthFrame(_message.Message):
    __slots__ = ("header", "depth", "color", "intrinsics", "depth_scale_m", "min_range_m", "max_range_m")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    DEPTH_FIELD_NUMBER: _ClassVar[int]
    COLOR_FIELD_NUMBER: _ClassVar[int]
    INTRINSICS_FIELD_NUMBER: _ClassVar[int]
    DEPTH_SCALE_M_FIELD_NUMBER: _ClassVar[int]
    MIN_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    MAX_RANGE_M_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    depth: Image
    color: Image
    intrinsics: CameraIntrinsics
    depth_scale_m: float
    min_range_m: float
    max_range_m: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., depth: _Optional[_Union[Image, _Mapping]] = ..., color: _Optional[_Union[Image, _Mapping]] = ..., intrinsics: _Optional[_Union[CameraIntrinsics, _Mapping]] = ..., depth_scale_m: _Optional[float] = ..., min_range_m: _Optional[float] = ..., max_range_m: _Optional[float] = ...) -> None: ...
