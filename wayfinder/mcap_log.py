"""MCAP files of bus traffic with protobuf schemas (they open in Foxglove), written and read back."""

from __future__ import annotations

import logging
import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import build_file_descriptor_set
from zstandard import ZstdError

from wayfinder import registry

log = logging.getLogger(__name__)
PROFILE = "wayfinder"
# mcap's reader raises its own errors for some damage only: a cut or corrupted file also surfaces as the zstd
# decoder's, struct's or plain Python errors (seen fuzzing a recording: OverflowError, KeyError, UnicodeDecodeError).
UNREADABLE = (McapError, ZstdError, struct.error, OSError, ValueError, OverflowError, KeyError)


class RecordingError(Exception):
    """A recording that is missing or cannot be read as MCAP; the message is one line naming the file."""


@dataclass(frozen=True)
class Recorded:
    key: str
    topic: registry.Topic
    payload: bytes
    log_time_ns: int


class McapLog:
    """Appends bus samples to an MCAP file, one channel per key, one schema per message type."""

    def __init__(self, stream: BinaryIO) -> None:
        self._writer = Writer(stream, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library="wayfinder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence = 0
        self.written = 0

    def _channel(self, key: str, topic: registry.Topic) -> int:
        channel = self._channels.get(key)
        if channel is None:
            schema = self._schemas.get(topic.msg_name)
            if schema is None:
                schema = self._writer.register_schema(
                    name=topic.msg_name,
                    encoding="protobuf",
                    data=build_file_descriptor_set(topic.msg).SerializeToString(),
                )
                self._schemas[topic.msg_name] = schema
            channel = self._writer.register_channel(
                topic=key,
                message_encoding="protobuf",
                schema_id=schema,
                metadata={"registry_topic": topic.name},
            )
            self._channels[key] = channel
        return channel

    def write(self, key: str, topic: registry.Topic, payload: bytes, log_time_ns: int) -> None:
        self._writer.add_message(
            channel_id=self._channel(key, topic),
            log_time=log_time_ns,
            data=payload,
            publish_time=log_time_ns,
            sequence=self._sequence,
        )
        self._sequence += 1
        self.written += 1

    def close(self) -> None:
        self._writer.finish()


def read(path: Path, topics: Iterable[str] = ()) -> Iterator[Recorded]:
    """Messages of a recording in log-time order, limited to registry topic names in `topics`; RecordingError
    when the file is missing, empty or not MCAP (raised as far as it could be read)."""
    if not path.is_file():
        raise RecordingError(f"no recording at {path}")
    if path.stat().st_size == 0:
        raise RecordingError(f"recording {path} is empty")
    wanted = set(topics)
    skipped: set[str] = set()
    try:
        with path.open("rb") as stream:
            for _schema, channel, message in make_reader(stream).iter_messages(log_time_order=True):
                topic = registry.topic_for_key(channel.topic)
                if topic is None:
                    if channel.topic not in skipped:
                        skipped.add(channel.topic)
                        log.warning("skipping channel %s: not in the registry", channel.topic)
                    continue
                if wanted and topic.name not in wanted:
                    continue
                yield Recorded(channel.topic, topic, message.data, message.log_time)
    except UNREADABLE as exc:
        raise RecordingError(f"cannot read {path} as MCAP: {_why(exc)}") from None


def _why(exc: Exception) -> str:
    if isinstance(exc, EndOfFile):
        return "it ends early (cut short?)"
    first = str(exc).splitlines()[0] if str(exc) else ""
    return f"{type(exc).__name__}: {first}" if first else type(exc).__name__
