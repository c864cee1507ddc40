from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import containers as _containers
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Iterable as _Iterable, Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class ServiceState(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    SERVICE_STATE_UNSPECIFIED: _ClassVar[ServiceState]
    SERVICE_STATE_STARTING: _ClassVar[ServiceState]
    SERVICE_STATE_OK: _ClassVar[ServiceState]
    SERVICE_STATE_DEGRADED: _ClassVar[ServiceState]
    SERVICE_STATE_ERROR: _ClassVar[ServiceState]
    SERVICE_STATE_STOPPING: _ClassVar[ServiceState]
SERVICE_STATE_UNSPECIFIED: ServiceState
SERVICE_STATE_STARTING: ServiceState
SERVICE_STATE_OK: ServiceState
SERVICE_STATE_DEGRADED: ServiceState
SERVICE_STATE_ERROR: ServiceState
SERVICE_STATE_STOPPING: ServiceState

class InputHealth(_message.Message):
    __slots__ = ("topic", "rate_hz", "nominal_rate_hz", "age_s", "fresh", "received", "dropped")
    TOPIC_FIELD_NUMBER: _ClassVar[int]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    NOMINAL_RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    AGE_S_FIELD_NUMBER: _ClassVar[int]
    FRESH_FIELD_NUMBER: _ClassVar[int]
    RECEIVED_FIELD_NUMBER: _ClassVar[int]
    DROPPED_FIELD_NUMBER: _ClassVar[int]
    topic: str
    rate_hz: float
    nominal_rate_hz: float
    age_s: float
    fresh: bool
    received: int
    dropped: int
    def __init__(self, topic: _Optional[str] = ..., rate_hz: _Optional[float] = ..., nominal_rate_hz: _Optional[float] = ..., age_s: _Optional[float] = ..., fresh: _Optional[bool] = ..., received: _Optional[int] = ..., dropped: _Optional[int] = ...) -> None: ...

class OutputHealth(_message.Message):
    __slots__ = ("topic", "rate_hz", "published")
    TOPIC_FIELD_NUMBER: _ClassVar[int]
    RATE_HZ_FIELD_NUMBER: _ClassVar[int]
    PUBLISHED_FIELD_NUMBER: _ClassVar[int]
    topic: str
    rate_hz: float
    published: int
    def __init__(self, topic: _Optional[str] = ..., rate_hz: _Optional[float] = ..., published: _Optional[int] = ...) -> None: ...

class LatencyStats(_message.Message):
    __slots__ = ("name", "p50_ms", "p95_ms", "p99_ms", "max_ms", "count")
    NAME_FIELD_NUMBER: _ClassVar[int]
    P50_MS_FIELD_NUMBER: _ClassVar[int]
    P95_MS_FIELD_NUMBER: _ClassVar[int]
    P99_MS_FIELD_NUMBER: _ClassVar[int]
    MAX_MS_FIELD_NUMBER: _ClassVar[int]
    COUNT_FIELD_NUMBER: _ClassVar[int]
    name: str
    p50_ms: float
    p95_ms: float
    p99_ms: float
    max_ms: float
    count: int
    def __init__(self, name: _Optional[str] = ..., p50_ms: _Optional[float] = ..., p95_ms: _Optional[float] = ..., p99_ms: _Optional[float] = ..., max_ms: _Optional[float] = ..., count: _Optional[int] = ...) -> None: ...

class ServiceHealth(_message.Message):
    __slots__ = ("header", "service", "state", "detail", "inputs", "outputs", "latencies", "errors", "uptime_s", "cpu_percent", "rss_mb", "pid", "host")
    class ErrorsEntry(_message.Message):
        __slots__ = ("key", "value")
        KEY_FIELD_NUMBER: _ClassVar[int]
        VALUE_FIELD_NUMBER: _ClassVar[int]
        key: str
        value: int
        def __init__(self, key: _Optional[str] = ..., value: _Optional[int] = ...) -> None: ...
    HEADER_FIELD_NUMBER: _ClassVar[int]
    SERVICE_FIELD_NUMBER: _ClassVar[int]
    STATE_FIELD_NUMBER: _ClassVar[int]
    DETAIL_FIELD_NUMBER: _ClassVar[int]
    INPUTS_FIELD_NUMBER: _ClassVar[int]
    OUTPUTS_FIELD_NUMBER: _ClassVar[int]
    LATENCIES_FIELD_NUMBER: _ClassVar[int]
    ERRORS_FIELD_NUMBER: _ClassVar[int]
    UPTIME_S_FIELD_NUMBER: _ClassVar[int]
    CPU_PERCENT_FIELD_NUMBER: _ClassVar[int]
    RSS_MB_FIELD_NUMBER: _ClassVar[int]
    PID_FIELD_NUMBER: _ClassVar[int]
    HOST_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    service: str
    state: ServiceState
    detail: str
    inputs: _containers.RepeatedCompositeFieldContainer[InputHealth]
    outputs: _containers.RepeatedCompositeFieldContainer[OutputHealth]
    latencies: _containers.RepeatedCompositeFieldContainer[LatencyStats]
    errors: _containers.ScalarMap[str, int]
    uptime_s: float
    cpu_percent: float
    rss_mb: float
    pid: int
    host: str
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., service: _Optional[str] = ..., state: _Optional[_Union[ServiceState, str]] = ..., detail: _Optional[str] = ..., inputs: _Optional[_Iterable[_Union[InputHealth, _Mapping]]] = ..., outputs: _Optional[_Iterable[_Union[OutputHealth, _Mapping]]] = ..., latencies: _Optional[_Iterable[_Union[LatencyStats, _Mapping]]] = ..., errors: _Optional[_Mapping[str, int]] = ..., uptime_s: _Optional[float] = ..., cpu_percent: _Optional[float] = ..., rss_mb: _Optional[float] = ..., pid: _Optional[int] = ..., host: _Optional[str] = ...) -> None: ...
