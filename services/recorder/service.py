"""Records everything on wf/<rig>/** into an MCAP file until stopped (`wayfinder record` runs this)."""

from __future__ import annotations

import logging
import queue
import time
from pathlib import Path

import zenoh
from pydantic import field_validator

from wayfinder import registry
from wayfinder.bus import subscribe_raw
from wayfinder.mcap_log import McapLog
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)


class Settings(StrictModel):
    # {rig} and {time} are filled in at start.
    output: Path = Path("recordings/{rig}-{time}.mcap")
    # Registry topic names to keep (empty keeps every topic), and to leave out.
    topics: list[str] = []
    exclude: list[str] = []
    queue_depth: int = 4096

    @field_validator("topics", "exclude")
    @classmethod
    def _known_topics(cls, names: list[str]) -> list[str]:
        unknown = [n for n in names if n not in {t.name for t in registry.TOPICS}]
        if unknown:
            raise ValueError(f"no topic named {', '.join(unknown)} in the registry")
        return names


def main(service: Service, settings: Settings) -> None:
    rig = service.runtime.rig
    path = Path(str(settings.output).format(rig=rig, time=time.strftime("%Y%m%d-%H%M%S")))
    path.parent.mkdir(parents=True, exist_ok=True)
    wanted = set(settings.topics)
    unwanted = set(settings.exclude)
    pending: queue.Queue[tuple[str, registry.Topic, bytes, int]] = queue.Queue(settings.queue_depth)

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        topic = registry.topic_for_key(key)
        if topic is None:
            service.errors.add("unknown_key")
            return
        if (wanted and topic.name not in wanted) or topic.name in unwanted:
            return
        try:
            pending.put_nowait((key, topic, sample.payload.to_bytes(), time.time_ns()))
        except queue.Full:
            service.errors.add("queue_full")

    with path.open("wb") as stream:
        mcap = McapLog(stream)
        subscriber = subscribe_raw(service.bus.session, registry.all_pattern(rig), on_sample)
        service.ready()
        log.info("recording %s to %s", registry.all_pattern(rig), path)
        while not service.stop.is_set():
            try:
                mcap.write(*pending.get(timeout=0.1))
            except queue.Empty:
                pass
        subscriber.undeclare()
        while not pending.empty():
            mcap.write(*pending.get_nowait())
        mcap.close()
    log.info("wrote %d messages to %s", mcap.written, path)
