"""Where the mixer's blocks go. `WavSink` writes 16-bit stereo WAV, silence included, so a file's sample k is
the k-th frame the mixer produced, and notes the first frame and CLOCK_MONOTONIC time of every cue that
started (a `.cues.json` beside the WAV on close) for latency analysis; `NullSink` keeps only that log;
`run_output_loop` feeds either in real time. `SoundDeviceSink` plays through PortAudio (ALSA) from its
callback and fails with AudioDeviceError, one line, where there is no PortAudio library or no device.
"""

from __future__ import annotations

import json
import threading
import time
import wave
from collections.abc import Callable, Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from types import TracebackType

import numpy as np

from services.audio.mixer import Mixer, PlaybackEvent
from wayfinder.msgs import audio_pb2


class AudioDeviceError(RuntimeError):
    """No usable audio output; the message is one line."""


@dataclass(frozen=True)
class CueStart:
    kind: str
    priority: int
    reason: str
    stamp_ns: int
    frame: int  # first sample in the file
    first_sample_ns: int
    latency_ms: float


class NullSink:
    """Discards the audio but keeps the cue log: the headless stand-in where there is no sound card."""

    def __init__(self, sample_rate_hz: int) -> None:
        self.sample_rate_hz = sample_rate_hz
        self.frames_written = 0
        self.cue_starts: list[CueStart] = []
        self.dropped: list[PlaybackEvent] = []

    def write(self, block: np.ndarray, events: Iterable[PlaybackEvent] = ()) -> None:
        """Take a (n, 2) float block in [-1, 1] and note the cues that started in it."""
        self.frames_written += len(block)
        for e in events:
            if e.what == "started":
                self.cue_starts.append(
                    CueStart(
                        audio_pb2.CueKind.Name(e.kind),
                        e.priority,
                        e.reason,
                        e.stamp_ns,
                        e.frame,
                        e.at_ns,
                        round(e.latency_ms, 3),
                    )
                )
            elif e.what == "dropped_stale":
                self.dropped.append(e)

    def close(self) -> None:
        pass


class WavSink(NullSink):
    def __init__(self, path: Path, sample_rate_hz: int) -> None:
        super().__init__(sample_rate_hz)
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._wav = wave.open(str(self.path), "wb")
        self._wav.setnchannels(2)
        self._wav.setsampwidth(2)
        self._wav.setframerate(sample_rate_hz)

    def write(self, block: np.ndarray, events: Iterable[PlaybackEvent] = ()) -> None:
        pcm = np.clip(np.rint(np.asarray(block, dtype=np.float32) * 32767.0), -32768, 32767).astype("<i2")
        self._wav.writeframes(pcm.tobytes())
        super().write(block, events)

    def close(self) -> None:
        """Finish the WAV and write the cue log beside it (`.cues.json`)."""
        self._wav.close()
        doc = {
            "sample_rate_hz": self.sample_rate_hz,
            "frames": self.frames_written,
            "cue_starts": [asdict(c) for c in self.cue_starts],
            "dropped_stale": len(self.dropped),
        }
        self.path.with_suffix(".cues.json").write_text(json.dumps(doc, indent=1) + "\n")

    def __enter__(self) -> WavSink:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def run_output_loop(
    mixer: Mixer,
    sink: NullSink,
    block_frames: int,
    stop: threading.Event,
    clock_ns: Callable[[], int] = time.monotonic_ns,
    max_blocks: int | None = None,
    on_events: Callable[[list[PlaybackEvent]], None] | None = None,
) -> int:
    """Pull and write one block per block period until `stop` is set (or `max_blocks`); returns blocks written.

    Block k is due at start + k periods: a late loop writes back to back until it catches up, so the file's
    time stays the clock's time.
    """
    period_ns = block_frames * 1_000_000_000 // sink.sample_rate_hz
    start_ns = clock_ns()
    blocks = 0
    while not stop.is_set() and (max_blocks is None or blocks < max_blocks):
        wait_ns = start_ns + blocks * period_ns - clock_ns()
        if wait_ns > 0 and stop.wait(wait_ns / 1e9):
            break
        block = mixer.pull(block_frames)
        events = mixer.drain_events()
        sink.write(block, events)
        if on_events is not None and events:
            on_events(events)
        blocks += 1
    return blocks


class SoundDeviceSink:
    def __init__(self, mixer: Mixer, sample_rate_hz: int, block_frames: int, device: str | int | None = None) -> None:
        """Opens (does not start) an output stream whose callback pulls from `mixer`."""
        try:
            import sounddevice as sd  # imported here: it needs the PortAudio library at import
        except OSError as exc:
            raise AudioDeviceError(f"PortAudio not available ({exc}); apt-get install libportaudio2") from None
        try:
            sd.query_devices(device, "output")
            self.stream = sd.OutputStream(
                samplerate=sample_rate_hz,
                blocksize=block_frames,
                channels=2,
                dtype="float32",
                device=device,
                latency="low",
                callback=self._callback,
            )
        except (ValueError, sd.PortAudioError) as exc:
            message = " ".join(str(exc).split())
            raise AudioDeviceError(f"no audio output device {device or '(default)'}: {message}") from None
        self.mixer = mixer
        self.underflows = 0

    def _callback(self, outdata: np.ndarray, frames: int, _time: object, status: object) -> None:
        if getattr(status, "output_underflow", False):
            self.underflows += 1
        outdata[:] = self.mixer.pull(frames)

    @property
    def latency_s(self) -> float:
        """PortAudio's output latency: add it to a cue's first-sample time for when it is heard."""
        return float(self.stream.latency)

    def start(self) -> None:
        self.stream.start()

    def close(self) -> None:
        self.stream.stop()
        self.stream.close()
