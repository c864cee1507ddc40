"""The guidance service: everything the user should know in, what to tell them out. It ticks at 50 Hz and at
once on every obstacle or sonar message (the warning path stays a few milliseconds), and follows the
producers' liveliness so a dead service is said out loud at once, before its data even goes stale."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Annotated, Protocol, TypeVar

import zenoh
from pydantic import Field

from services.guidance.commands import load_profile
from services.guidance.decide import Guidance
from wayfinder import registry
from wayfinder.msgs import audio_pb2, header_pb2
from wayfinder.service import Service
from wayfinder.settings import SettingsError, StrictModel, loads_with

log = logging.getLogger(__name__)


class _Stamped(Protocol):
    @property
    def header(self) -> header_pb2.Header: ...


H = TypeVar("H", bound=_Stamped)  # an input message: its header's stamp drives the decision tick

# Which guidance input each producing service feeds (the names guidance speaks about).
INPUT_OF_SERVICE = {
    "depth": "depth",
    "sonar": "sonar",
    "detection": "detection",
    "routing": "position",
    "segmentation": "segmentation",
}


class Settings(StrictModel):
    # A name under services/guidance/profiles/ or a YAML path.
    profile: Annotated[str, loads_with(load_profile, SettingsError)] = "default"
    tick_hz: float = Field(50.0, ge=5, le=200)


def main(service: Service, settings: Settings) -> None:
    guidance = Guidance(load_profile(settings.profile), start_ns=service.clock.began_ns)
    lock = threading.Lock()
    cues = service.publisher(registry.topic("guidance.cue"))
    decide_ms = service.latency("tick_ms")
    input_to_cue = service.latency("input_to_cue_ms")
    # A sweep's sending to the beep it brings, on the wall clock (the sonar and guidance share the helmet's): the
    # first half of the belt-to-ear warning delay, whose other half is audio's beep_to_first_sample_ms.
    sonar_to_beep = service.latency("sonar_to_beep_ms")

    def tick(cause: header_pb2.Header | None = None, sonar: bool = False) -> None:
        started = time.perf_counter()
        with lock:
            now = service.clock.now_ns()
            guidance.time_began(service.clock.began_ns)
            out = guidance.tick(now)
        decide_ms.observe_ms((time.perf_counter() - started) * 1e3)
        for cue in out:
            cues.put(cue)
        if out and cause is not None:
            input_to_cue.observe_ms((service.clock.now_ns() - cause.stamp_ns) / 1e6)
            if sonar and cause.wall_ns and any(c.kind == audio_pb2.CUE_KIND_BEEP for c in out):
                sonar_to_beep.observe_ms((time.time_ns() - cause.wall_ns) / 1e6)

    def feed(topic: str, handler: Callable[[H, int], object], warn_now: bool) -> Callable[[H], None]:
        def on_msg(msg: H) -> None:
            with lock:
                handler(msg, service.clock.now_ns())
            if warn_now:
                tick(msg.header, sonar=topic == "sonar.ranges")

        return on_msg

    def on_command(cmd: audio_pb2.UserCommand) -> None:
        with lock:
            error = guidance.on_command(cmd, service.clock.now_ns())
        if error:
            service.errors.add("bad_command")
            log.warning("bad command: %s", error)

    for name, (handler, warn_now) in guidance.inputs().items():
        service.subscribe(registry.topic(name), feed(name, handler, warn_now), required=False)
    service.subscribe(registry.topic("user.command"), on_command, required=False)

    def on_alive(sample: zenoh.Sample) -> None:
        name = INPUT_OF_SERVICE.get(registry.service_of_alive_key(str(sample.key_expr)))
        if name is None:
            return
        with lock:
            if sample.kind == zenoh.SampleKind.DELETE:
                log.warning("%s lost (its service's liveliness is gone)", name)
                guidance.on_input_lost(name)
            else:
                guidance.on_input_back(name)

    alive = service.bus.session.liveliness().declare_subscriber(
        registry.alive_pattern(service.runtime.rig), on_alive, history=True
    )
    service.ready()
    period_s = 1.0 / settings.tick_hz
    while not service.stop.wait(period_s):
        tick()
    alive.undeclare()
    log.info("last said: %s", "; ".join(text for _, text in guidance.history[-5:]) or "nothing")
