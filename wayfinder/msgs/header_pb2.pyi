from google.protobuf import descriptor as _descriptor
from google.protobuf import message as _message
from typing import ClassVar as _ClassVar, Optional as _Optional

DESCRIPTOR: _descriptor.FileDescriptor

class Header(_message.Message):
    __slots__ = ("stamp_ns", "wall_ns", "seq", "frame_id", "source", "valid")
    STAMP_NS_FIELD_NUMBER: _ClassVar[int]
    WALL_NS_FIELD_NUMBER: _ClassVar[int]
    SEQ_FIELD_NUMBER: _ClassVar[int]
    FRAME_ID_FIELD_NUMBER: _ClassVar[int]
    SOURCE_FIELD_NUMBER: _ClassVar[int]
    VALID_FIELD_NUMBER: _ClassVar[int]
    stamp_ns: int
    wall_ns: int
    seq: int
    frame_id: str
    source: str
    valid: bool
    def __init__(self, stamp_ns: _Optional[int] = ..., wall_ns: _Optional[int] = ..., seq: _Optional[int] = ..., frame_id: _Optional[str] = ..., source: _Optional[str] = ..., valid: _Optional[bool] = ...) -> None: ...
