"""The audio service, on the helmet beside the headphones: renders guidance cues (seed 002 beeps, seed 001 spatial
tones and beacon, espeak-ng speech) into a mixer that pre-empts, ducks and drops stale cues, and plays it on the
sound card or into a WAV file (demo, tests)."""

from __future__ import annotations

import logging
import queue
import threading
import time

from services.audio.mixer import PlaybackEvent
from services.audio.render import AudioSettings, CueError, Renderer, build_mixer
from services.audio.sinks import AudioDeviceError, NullSink, SoundDeviceSink, WavSink, run_output_loop
from services.audio.stamps import stamp_problem
from wayfinder import registry
from wayfinder.msgs import audio_pb2
from wayfinder.service import Service, wait_stopped

log = logging.getLogger(__name__)
EVENT_POLL_S = 0.1
SPEECH_POLL_S = 0.2  # how often the speech thread looks at the stop signal


class Settings(AudioSettings):
    pass


def main(service: Service, settings: Settings) -> None:
    renderer = Renderer(settings)
    if renderer.speech_error:
        log.error("speech unavailable, beeps and tones only: %s", renderer.speech_error)
        service.condition("speech", renderer.speech_error)
    mixer = build_mixer(settings)
    mixer.clock_ns = service.clock.now_ns  # cue deadlines are on the stamps' clock (the simulator's, in a simulation)
    first_sample = service.latency("cue_to_first_sample_ms")
    # The warnings' own: a beep is never queued behind a sentence (speech waits for the one playing to end). On the
    # wall clock from guidance's sending (the stamps' clock may be a slowed simulator's), and once per warning: the
    # second beep of a left-right pair (same stamp) follows the first by design (seed 002: no overlap).
    beep_first_sample = service.latency("beep_to_first_sample_ms")
    render_ms = service.latency("render_ms")
    last_warning_stamp_ns = 0

    def on_events(events: list[PlaybackEvent]) -> None:
        nonlocal last_warning_stamp_ns
        for ev in events:
            if ev.what == "started":
                first_sample.observe_ms(ev.latency_ms + 1e3 * device_latency_s)
                if ev.kind == audio_pb2.CUE_KIND_BEEP and ev.stamp_ns != last_warning_stamp_ns:
                    last_warning_stamp_ns = ev.stamp_ns
                    since_sent_ms = ev.since_sent_ms
                    heard_ms = ev.latency_ms if since_sent_ms is None else since_sent_ms
                    beep_first_sample.observe_ms(heard_ms + 1e3 * device_latency_s)
            elif ev.what in ("dropped_stale", "overflowed"):
                service.errors.add(f"cue_{ev.what}")
                log.info("%s cue %s (%s)", ev.what.replace("_", " "), audio_pb2.CueKind.Name(ev.kind), ev.reason)

    def on_cue(cue: audio_pb2.Cue) -> None:
        problem = stamp_problem(cue.header.stamp_ns, service.clock.now_ns(), settings.max_future_ms)
        if problem is not None:
            service.errors.add(f"cue_refused_{problem}")
            log.info("refused cue %s: %s", audio_pb2.CueKind.Name(cue.kind), problem.replace("_", " "))
            return
        if cue.kind == audio_pb2.CUE_KIND_SPEECH:
            to_speak.put(cue)
        else:
            play(cue)

    # Speech is rendered on a thread of its own: espeak-ng takes 20-100 ms for a phrase it has not said before, and
    # a beep that came in behind it on the cues' thread waited that long.
    to_speak: queue.SimpleQueue[audio_pb2.Cue] = queue.SimpleQueue()

    def speak() -> None:
        while not service.stop.is_set():
            try:
                play(to_speak.get(timeout=SPEECH_POLL_S))
            except queue.Empty:
                continue

    def play(cue: audio_pb2.Cue) -> None:
        started = time.perf_counter()
        try:
            rendered = renderer.render(cue)
        except CueError as exc:
            service.errors.add("bad_cue")
            log.warning("bad cue: %s", exc)
            return
        render_ms.observe_ms((time.perf_counter() - started) * 1e3)
        if not mixer.submit(rendered):
            service.errors.add("cue_dropped_stale")

    def on_command(cmd: audio_pb2.UserCommand) -> None:
        if cmd.kind in (audio_pb2.USER_COMMAND_KIND_MUTE_BEACON, audio_pb2.USER_COMMAND_KIND_UNMUTE_BEACON):
            mixer.set_beacon_muted(cmd.kind == audio_pb2.USER_COMMAND_KIND_MUTE_BEACON)

    device_latency_s = 0.0
    sink = device = None
    if settings.wav_path is None:
        try:
            device = SoundDeviceSink(mixer, settings.sample_rate_hz, settings.block_frames, settings.output_device)
            device_latency_s = device.latency_s
        except AudioDeviceError as exc:
            log.error("%s", exc)
            service.condition("output", str(exc))
    if device is None:  # a file, or no sound card: the loop still keeps the clock, deadlines and counters
        sink = (
            WavSink(settings.wav_path, settings.sample_rate_hz)
            if settings.wav_path
            else NullSink(settings.sample_rate_hz)
        )
        loop = threading.Thread(
            target=run_output_loop,
            name="audio-out",
            daemon=True,
            args=(mixer, sink, settings.block_frames, service.stop),
            kwargs={"on_events": on_events},
        )
        loop.start()
    else:
        device.start()
    threading.Thread(target=speak, name="speech", daemon=True).start()
    service.subscribe(registry.topic("guidance.cue"), on_cue, required=False)
    service.subscribe(registry.topic("user.command"), on_command, required=False)
    service.ready()
    if device is not None:
        while not service.stop.wait(EVENT_POLL_S):  # the sound card's callback only pulls: collect here
            on_events(mixer.drain_events())
        device.close()
    else:
        wait_stopped(service.stop)
        loop.join(timeout=2.0)
        if sink is not None:  # always: the loop ran on a file or null sink
            sink.close()
