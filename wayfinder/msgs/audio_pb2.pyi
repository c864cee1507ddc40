from wayfinder.msgs import header_pb2 as _header_pb2
from google.protobuf.internal import enum_type_wrapper as _enum_type_wrapper
from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from collections.abc import Mapping as _Mapping
from typing import ClassVar as _ClassVar, Optional as _Optional, Union as _Union

DESCRIPTOR: _descriptor.FileDescriptor

class CueKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CUE_KIND_UNSPECIFIED: _ClassVar[CueKind]
    CUE_KIND_BEEP: _ClassVar[CueKind]
    CUE_KIND_TONE: _ClassVar[CueKind]
    CUE_KIND_BEACON: _ClassVar[CueKind]
    CUE_KIND_SPEECH: _ClassVar[CueKind]
    CUE_KIND_SILENCE: _ClassVar[CueKind]

class CuePriority(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    CUE_PRIORITY_UNSPECIFIED: _ClassVar[CuePriority]
    CUE_PRIORITY_INFO: _ClassVar[CuePriority]
    CUE_PRIORITY_NAVIGATION: _ClassVar[CuePriority]
    CUE_PRIORITY_WARNING: _ClassVar[CuePriority]
    CUE_PRIORITY_URGENT: _ClassVar[CuePriority]

class AudioChannel(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    AUDIO_CHANNEL_UNSPECIFIED: _ClassVar[AudioChannel]
    AUDIO_CHANNEL_LEFT: _ClassVar[AudioChannel]
    AUDIO_CHANNEL_RIGHT: _ClassVar[AudioChannel]
    AUDIO_CHANNEL_BOTH: _ClassVar[AudioChannel]
    AUDIO_CHANNEL_SPATIAL: _ClassVar[AudioChannel]

class UserCommandKind(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    USER_COMMAND_KIND_UNSPECIFIED: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_REPEAT_LAST: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_SET_VERBOSITY: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_MUTE_BEACON: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_UNMUTE_BEACON: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_PAUSE: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_RESUME: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_SET_DESTINATION: _ClassVar[UserCommandKind]
    USER_COMMAND_KIND_SET_ROUTE_PROFILE: _ClassVar[UserCommandKind]

class Verbosity(int, metaclass=_enum_type_wrapper.EnumTypeWrapper):
    __slots__ = ()
    VERBOSITY_UNSPECIFIED: _ClassVar[Verbosity]
    VERBOSITY_BEEPS_ONLY: _ClassVar[Verbosity]
    VERBOSITY_KEY_PHRASES: _ClassVar[Verbosity]
    VERBOSITY_ALL: _ClassVar[Verbosity]
CUE_KIND_UNSPECIFIED: CueKind
CUE_KIND_BEEP: CueKind
CUE_KIND_TONE: CueKind
CUE_KIND_BEACON: CueKind
CUE_KIND_SPEECH: CueKind
CUE_KIND_SILENCE: CueKind
CUE_PRIORITY_UNSPECIFIED: CuePriority
CUE_PRIORITY_INFO: CuePriority
CUE_PRIORITY_NAVIGATION: CuePriority
CUE_PRIORITY_WARNING: CuePriority
CUE_PRIORITY_URGENT: CuePriority
AUDIO_CHANNEL_UNSPECIFIED: AudioChannel
AUDIO_CHANNEL_LEFT: AudioChannel
AUDIO_CHANNEL_RIGHT: AudioChannel
AUDIO_CHANNEL_BOTH: AudioChannel
AUDIO_CHANNEL_SPATIAL: AudioChannel
USER_COMMAND_KIND_UNSPECIFIED: UserCommandKind
USER_COMMAND_KIND_REPEAT_LAST: UserCommandKind
USER_COMMAND_KIND_SET_VERBOSITY: UserCommandKind
USER_COMMAND_KIND_MUTE_BEACON: UserCommandKind
USER_COMMAND_KIND_UNMUTE_BEACON: UserCommandKind
USER_COMMAND_KIND_PAUSE: UserCommandKind
USER_COMMAND_KIND_RESUME: UserCommandKind
USER_COMMAND_KIND_SET_DESTINATION: UserCommandKind
USER_COMMAND_KIND_SET_ROUTE_PROFILE: UserCommandKind
VERBOSITY_UNSPECIFIED: Verbosity
VERBOSITY_BEEPS_ONLY: Verbosity
VERBOSITY_KEY_PHRASES: Verbosity
VERBOSITY_ALL: Verbosity

class Cue(_message.Message):
    __slots__ = ("header", "kind", "priority", "azimuth_deg", "elevation_deg", "distance_m", "text", "repetitions", "channel", "frequency_hz", "duration_s", "deadline_ms", "reason", "interval_s")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    PRIORITY_FIELD_NUMBER: _ClassVar[int]
    AZIMUTH_DEG_FIELD_NUMBER: _ClassVar[int]
    ELEVATION_DEG_FIELD_NUMBER: _ClassVar[int]
    DISTANCE_M_FIELD_NUMBER: _ClassVar[int]
    TEXT_FIELD_NUMBER: _ClassVar[int]
    REPETITIONS_FIELD_NUMBER: _ClassVar[int]
    CHANNEL_FIELD_NUMBER: _ClassVar[int]
    FREQUENCY_HZ_FIELD_NUMBER: _ClassVar[int]
    DURATION_S_FIELD_NUMBER: _ClassVar[int]
    DEADLINE_MS_FIELD_NUMBER: _ClassVar[int]
    REASON_FIELD_NUMBER: _ClassVar[int]
    INTERVAL_S_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    kind: CueKind
    priority: CuePriority
    azimuth_deg: float
    elevation_deg: float
    distance_m: float
    text: str
    repetitions: int
    channel: AudioChannel
    frequency_hz: float
    duration_s: float
    deadline_ms: int
    reason: str
    interval_s: float
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., kind: _Optional[_Union[CueKind, str]] = ..., priority: _Optional[_Union[CuePriority, str]] = ..., azimuth_deg: _Optional[float] = ..., elevation_deg: _Optional[float] = ..., distance_m: _Optional[float] = ..., text: _Optional[str] = ..., repetitions: _Optional[int] = ..., channel: _Optional[_Union[AudioChannel, str]] = ..., frequency_hz: _Optional[float] = ..., duration_s: _Optional[float] = ..., deadline_ms: _Optional[int] = ..., reason: _Optional[str] = ..., interval_s: _Optional[float] = ...) -> None: ...

class UserCommand(_message.Message):
    __slots__ = ("header", "kind", "verbosity", "argument", "route_profile")
    HEADER_FIELD_NUMBER: _ClassVar[int]
    KIND_FIELD_NUMBER: _ClassVar[int]
    VERBOSITY_FIELD_NUMBER: _ClassVar[int]
    ARGUMENT_FIELD_NUMBER: _ClassVar[int]
    ROUTE_PROFILE_FIELD_NUMBER: _ClassVar[int]
    header: _header_pb2.Header
    kind: UserCommandKind
    verbosity: Verbosity
    argument: str
    route_profile: str
    def __init__(self, header: _Optional[_Union[_header_pb2.Header, _Mapping]] = ..., kind: _Optional[_Union[UserCommandKind, str]] = ..., verbosity: _Optional[_Union[Verbosity, str]] = ..., argument: _Optional[str] = ..., route_profile: _Optional[str] = ...) -> None: ...
