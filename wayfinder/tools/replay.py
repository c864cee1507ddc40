"""Put a recording back on the bus with its original timing (or as fast as the bus takes it)."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Sequence
from pathlib import Path

import zenoh

from wayfinder import registry
from wayfinder.bus import Bus, Publisher
from wayfinder.mcap_log import Recorded, RecordingError, read
from wayfinder.progress import Progress

log = logging.getLogger(__name__)
HEALTH = registry.topic("health")


def retarget(key: str, rig: str) -> str:
    """The same key on another rig, so a walk recorded on one rig replays on any."""
    _, path = registry.split_key(key)
    return f"{registry.ROOT}/{rig}/{path}"


def recorded(path: Path, topics: Sequence[str] = ()) -> list[Recorded]:
    """The recorded messages of `topics` (default: all but health), all read before any is put on the bus;
    RecordingError for a file that cannot be read, or that holds nothing to replay."""
    messages = list(read(path, topics))
    if not topics:  # health of the recorded services would make them look alive now
        messages = [m for m in messages if m.topic is not HEALTH]
    if not messages:
        raise RecordingError(f"nothing to replay in {path}" + (f" on {', '.join(topics)}" if topics else ""))
    return messages


def replay(
    bus: Bus,
    messages: list[Recorded],
    rate: float | None,
    wait_subscribers_s: float = 0.0,
    stop: threading.Event | None = None,
    progress: Progress | None = None,
) -> int:
    """Publish `messages` at `rate` times real time (None: as fast as possible), counted on `progress`. Returns how
    many were published."""
    stop = stop or threading.Event()
    publishers: dict[str, Publisher] = {}
    for rec in messages:
        if rec.key not in publishers:
            # A replay must reproduce the recording: frames wait for a full queue instead of being dropped.
            publishers[rec.key] = Publisher(
                bus, rec.topic, retarget(rec.key, bus.runtime.rig), zenoh.CongestionControl.BLOCK
            )
    _wait_matched(list(publishers.values()), wait_subscribers_s)
    start = time.monotonic()
    first_ns = messages[0].log_time_ns if messages else 0
    for count, rec in enumerate(messages):
        if rate is not None:
            due = start + (rec.log_time_ns - first_ns) / 1e9 / rate
            if stop.wait(max(0.0, due - time.monotonic())):
                return count
        elif stop.is_set():
            return count
        publishers[rec.key].put_bytes(rec.payload)
        if progress is not None:
            progress.update(count + 1)
    log.info("replayed %d messages", len(messages))
    return len(messages)


def _wait_matched(publishers: list[Publisher], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while timeout_s > 0 and not all(p.matched for p in publishers):
        if time.monotonic() > deadline:
            missing = [p.key for p in publishers if not p.matched]
            log.warning("replaying without subscribers for %s", ", ".join(missing))
            return
        time.sleep(0.01)
