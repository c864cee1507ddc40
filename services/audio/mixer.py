"""The real-time mixer: rendered cues in, blocks of stereo frames out (pulled by an audio callback or a WAV
writer loop), with the rules that keep the output timely and readable.

- Beeps and speech play one at a time, in priority order (seed 002 §5: two beeps never overlap), except that a
  beep arriving during a phrase sounds over it at once (a warning never waits for words); tones mix
  freely with everything (seed 001 merges its auditory streams); the beacon repeats its latest 50 ms sound
  every beacon period until a newer one replaces it, it is silenced, or it expires.
- An URGENT cue pre-empts: every lower-priority sound stops at once (5 ms fade) and the urgent cue starts in
  the next block; the beacon is muted while it plays. Urgent speech also cuts older urgent speech.
- Speech ducks the beacon (-12 dB by default), with the gain ramped across a block so it never clicks.
- Nothing plays late: a cue whose stamp + deadline has passed when it would start is dropped and counted.
  A newer beep replaces a queued one on the same channel and cuts a playing burst, a phrase already queued is
  not queued twice,
  and at most `max_queue` cues wait (the lowest priority goes first), even when nothing pulls.
- SILENCE stops (and unqueues) what plays on its channel at or below its priority; UNSPECIFIED means all.
- The mix goes through a look-ahead limiter (limiter.py, -1 dBFS): overlapping cues are turned down together,
  never clipped. Its look-ahead (2 ms by default) delays the output, so event frames and times, and the
  deadlines, are when a frame leaves the limiter.
Times are CLOCK_MONOTONIC nanoseconds from an injectable clock, read once per block.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Literal

import numpy as np

from services.audio.limiter import Limiter
from wayfinder.msgs import audio_pb2

SPEECH = audio_pb2.CUE_KIND_SPEECH
BEEP = audio_pb2.CUE_KIND_BEEP
TONE = audio_pb2.CUE_KIND_TONE
BEACON = audio_pb2.CUE_KIND_BEACON
SILENCE = audio_pb2.CUE_KIND_SILENCE
URGENT = audio_pb2.CUE_PRIORITY_URGENT
UNSPECIFIED_CHANNEL = audio_pb2.AUDIO_CHANNEL_UNSPECIFIED
SPATIAL = audio_pb2.AUDIO_CHANNEL_SPATIAL


@dataclass(frozen=True)
class RenderedCue:
    kind: int  # audio_pb2.CueKind
    priority: int  # audio_pb2.CuePriority
    channel: int  # audio_pb2.AudioChannel the sound is routed to (what SILENCE matches)
    samples: np.ndarray  # (n, 2) float32, read-only; empty for SILENCE
    stamp_ns: int = 0  # CLOCK_MONOTONIC of the cue's header; 0: when submitted
    deadline_ms: int = 0  # start it by stamp + deadline or drop it; 0: no deadline
    reason: str = ""
    text: str = ""
    wall_ns: int = 0  # wall-clock (UNIX) time the cue was sent; 0: unknown

    @property
    def deadline_ns(self) -> int | None:
        return self.stamp_ns + self.deadline_ms * 1_000_000 if self.deadline_ms else None


@dataclass(frozen=True)
class MixerConfig:
    sample_rate_hz: int = 44100
    duck_db: float = -12.0
    beacon_period_s: float = 0.5
    beacon_timeout_s: float = 2.0  # a beacon not refreshed for this long after its stamp stops
    max_queue: int = 8
    fade_s: float = 0.005
    ceiling_db: float = -1.0
    lookahead_s: float = 0.002
    release_s: float = 0.06


EventKind = Literal["started", "dropped_stale", "preempted", "superseded", "silenced", "overflowed"]


@dataclass(frozen=True)
class PlaybackEvent:
    what: EventKind
    kind: int
    priority: int
    reason: str
    stamp_ns: int
    frame: int  # output frame it happened at (the first sample, for "started"), after the limiter's delay
    at_ns: int  # CLOCK_MONOTONIC of that frame as the mixer saw it
    wall_ns: int = 0  # the wall-clock time of that frame
    sent_wall_ns: int = 0  # the cue's, when it was sent (RenderedCue.wall_ns)

    @property
    def latency_ms(self) -> float:
        return (self.at_ns - self.stamp_ns) / 1e6

    @property
    def since_sent_ms(self) -> float | None:
        """From the cue's sending to this frame on the wall clock: the audio's own share of a warning's delay, in
        real time even when the stamps' clock is a simulator's that runs slower (None: sending time unknown)."""
        return (self.wall_ns - self.sent_wall_ns) / 1e6 if self.sent_wall_ns else None


@dataclass
class MixerStats:
    submitted: int = 0
    started: int = 0
    dropped_stale: int = 0
    preempted: int = 0
    superseded: int = 0
    silenced: int = 0
    overflowed: int = 0
    limited_blocks: int = 0  # blocks the limiter turned down (or was still bringing back up)


@dataclass
class _Voice:
    cue: RenderedCue
    delay: int = 0  # frames of silence before it, in the next block only
    pos: int = 0
    end: int = -1
    fade_from: int | None = None
    fade_frames: int = 1

    def __post_init__(self) -> None:
        if self.end < 0:
            self.end = len(self.cue.samples)

    @property
    def done(self) -> bool:
        return self.pos >= self.end

    def stop(self, fade_frames: int) -> None:
        if self.fade_from is None:
            self.fade_from, self.fade_frames = self.pos, max(fade_frames, 1)
            self.end = min(self.end, self.pos + self.fade_frames)

    def take(self, n: int) -> np.ndarray:
        k = max(0, min(n, self.end - self.pos))
        chunk = self.cue.samples[self.pos : self.pos + k]
        if self.fade_from is not None:
            gain = 1.0 - (np.arange(self.pos, self.pos + k) - self.fade_from + 1) / self.fade_frames
            chunk = chunk * np.clip(gain, 0.0, 1.0).astype(np.float32)[:, None]
        self.pos += k
        return chunk

    def mix_into(self, out: np.ndarray) -> None:
        chunk = self.take(len(out) - self.delay)
        out[self.delay : self.delay + len(chunk)] += chunk
        self.delay = 0


@dataclass
class _Beacon:
    cue: RenderedCue
    next_frame: int
    expires_ns: int
    announced: bool = False  # its first emission has been reported as "started"


@dataclass
class Mixer:
    config: MixerConfig = field(default_factory=MixerConfig)
    clock_ns: Callable[[], int] = time.monotonic_ns
    stats: MixerStats = field(default_factory=MixerStats)
    frame: int = 0  # frames pulled so far

    def __post_init__(self) -> None:
        c = self.config
        self._lock = threading.Lock()
        self._ns_per_frame = 1e9 / c.sample_rate_hz
        self._fade_frames = max(1, round(c.fade_s * c.sample_rate_hz))
        self._period_frames = round(c.beacon_period_s * c.sample_rate_hz)
        self._duck_gain = 10.0 ** (c.duck_db / 20.0)
        self._queue: list[tuple[int, int, RenderedCue]] = []  # (-priority, seq, cue), kept sorted
        self._seq = 0
        self._current: _Voice | None = None  # the beep or phrase playing
        self._free: list[_Voice] = []  # tones and fading tails, mixed freely
        self._pending_tones: list[RenderedCue] = []
        self._beacon: _Beacon | None = None
        self._beacon_voices: list[_Voice] = []
        self._beacon_muted = False
        self._beacon_gain = 1.0
        self._events: deque[PlaybackEvent] = deque(maxlen=4096)
        self._limiter = Limiter(c.sample_rate_hz, c.ceiling_db, c.lookahead_s, c.release_s)
        self._latency_ns = int(self._limiter.latency_frames * self._ns_per_frame)
        self._wall_minus_clock_ns = 0  # at the last reading of the clock: turns an event's time into wall-clock

    @property
    def latency_frames(self) -> int:
        """How much later than it is mixed a frame comes out (the limiter's look-ahead)."""
        return self._limiter.latency_frames

    # -- control (any thread) -------------------------------------------------------------------------
    def submit(self, cue: RenderedCue) -> bool:
        """Take a rendered cue; False when it was dropped at once (stale)."""
        with self._lock:
            now = self._read_clock()
            if cue.stamp_ns == 0:
                cue = replace(cue, stamp_ns=now)
            self.stats.submitted += 1
            if cue.kind == SILENCE:
                self._silence(cue)
                return True
            deadline = cue.deadline_ns
            if deadline is not None and now > deadline:
                self._event("dropped_stale", cue, self.frame, now)
                return False
            if cue.priority >= URGENT:
                self._preempt(cue)
            if cue.kind == BEACON:
                self._set_beacon(cue)
            elif cue.kind == TONE or (cue.kind == BEEP and self._speaking()):
                if cue.kind == BEEP:  # a warning never waits for a phrase to end: it sounds over it
                    self._supersede_free_beeps()
                self._pending_tones.append(cue)
                if len(self._pending_tones) > self.config.max_queue:  # nobody pulling: keep the newest
                    self._event("overflowed", self._pending_tones.pop(0), self.frame, now)
            else:
                self._enqueue(cue)
            return True

    def set_beacon_muted(self, muted: bool) -> None:
        with self._lock:
            self._beacon_muted = muted
            if muted:
                for voice in self._beacon_voices:
                    voice.stop(self._fade_frames)

    def drain_events(self) -> list[PlaybackEvent]:
        with self._lock:
            events = list(self._events)
            self._events.clear()
            return events

    # -- output (the audio thread) ---------------------------------------------------------------------
    def pull(self, n_frames: int) -> np.ndarray:
        """The next `n_frames` of output, (n, 2) float32, peaks at most the limiter's ceiling."""
        out = np.zeros((n_frames, 2), dtype=np.float32)
        with self._lock:
            now = self._read_clock() + self._latency_ns  # when this block's first mixed frame leaves the limiter
            speech, urgent = self._mix_foreground(out, now)
            for cue in self._pending_tones:
                if cue.deadline_ns is not None and now > cue.deadline_ns:
                    self._event("dropped_stale", cue, self.frame, now)
                else:
                    self._event("started", cue, self.frame, now)
                    self._free.append(_Voice(cue))
            self._pending_tones.clear()
            urgent = urgent or any(v.cue.priority >= URGENT and v.fade_from is None for v in self._free)
            self._mix_beacon(out, now, speech, urgent)
            for v in self._free:
                v.mix_into(out)
            self._free = [v for v in self._free if not v.done]
            self.frame += n_frames
            out = self._limiter.process(out)
            self.stats.limited_blocks += self._limiter.limiting
        return out

    # -- internals (under the lock) --------------------------------------------------------------------
    def _read_clock(self) -> int:
        now = self.clock_ns()
        self._wall_minus_clock_ns = time.time_ns() - now
        return now

    def _event(self, what: EventKind, cue: RenderedCue, frame: int, at_ns: int) -> None:
        frame += self.latency_frames
        wall_ns = at_ns + self._wall_minus_clock_ns
        self._events.append(
            PlaybackEvent(what, cue.kind, cue.priority, cue.reason, cue.stamp_ns, frame, at_ns, wall_ns, cue.wall_ns)
        )
        setattr(self.stats, what, getattr(self.stats, what) + 1)

    def _stop(self, voice: _Voice, what: EventKind) -> None:
        """Fade a playing voice out (as a free voice, so the next sound need not wait for the fade)."""
        voice.stop(self._fade_frames)
        if voice is self._current:
            self._current = None
            self._free.append(voice)
        self._event(what, voice.cue, self.frame, self.clock_ns())

    def _speaking(self) -> bool:
        c = self._current
        return c is not None and c.fade_from is None and c.cue.kind == SPEECH

    def _supersede_free_beeps(self) -> None:
        """Two beeps never overlap (seed 002): the newer one, about the grid as it is now, wins."""
        for voice in self._free:
            if voice.cue.kind == BEEP and voice.fade_from is None:
                voice.stop(self._fade_frames)
                self._event("superseded", voice.cue, self.frame, self.clock_ns())
        for cue in [c for c in self._pending_tones if c.kind == BEEP]:
            self._event("superseded", cue, self.frame, self.clock_ns())
        self._pending_tones = [c for c in self._pending_tones if c.kind != BEEP]

    def _preempt(self, urgent: RenderedCue) -> None:
        # A newer urgent phrase also cuts an older one: guidance only sends it when it matters more (seed 004's
        # order) or is news the user must have now (a sensor lost); the older one is about a world that changed.
        cut_speech = urgent.kind == SPEECH
        for voice in [self._current, *self._free, *self._beacon_voices]:
            if voice is None or voice.fade_from is not None:
                continue
            if voice.cue.priority < URGENT or (cut_speech and voice.cue.kind == SPEECH):
                self._stop(voice, "preempted")
        for cue in self._pending_tones:
            if cue.priority < URGENT:
                self._event("preempted", cue, self.frame, self.clock_ns())
        self._pending_tones = [c for c in self._pending_tones if c.priority >= URGENT]

    def _silence(self, silence: RenderedCue) -> None:
        def hit(cue: RenderedCue) -> bool:
            on_channel = silence.channel == UNSPECIFIED_CHANNEL or cue.channel == silence.channel
            return on_channel and (silence.priority == 0 or cue.priority <= silence.priority)

        for voice in [self._current, *self._free, *self._beacon_voices]:
            if voice is not None and voice.fade_from is None and hit(voice.cue):
                self._stop(voice, "silenced")
        now = self.clock_ns()
        for cue in [c for _, _, c in self._queue if hit(c)] + [c for c in self._pending_tones if hit(c)]:
            self._event("silenced", cue, self.frame, now)
        self._queue = [item for item in self._queue if not hit(item[2])]
        self._pending_tones = [c for c in self._pending_tones if not hit(c)]
        if self._beacon is not None and hit(self._beacon.cue):
            self._event("silenced", self._beacon.cue, self.frame, now)
            self._beacon = None

    def _enqueue(self, cue: RenderedCue) -> None:
        def replaced(old: RenderedCue) -> bool:
            if old.kind != cue.kind or old.priority > cue.priority:
                return False
            return old.channel == cue.channel if cue.kind == BEEP else old.text == cue.text

        now = self.clock_ns()
        if cue.kind == BEEP:
            self._supersede_free_beeps()
        playing = self._current
        if (
            cue.kind == BEEP
            and playing is not None
            and playing.fade_from is None
            and playing.cue.kind == BEEP
            and playing.cue.priority <= cue.priority
        ):
            # The burst playing tells of the grid as it was: the newer beep carries it as it is now (seed 002
            # beeps the current closest obstacle), so it does not wait for the old burst to finish.
            self._stop(playing, "superseded")
        for _, _, old in self._queue:
            if replaced(old):
                self._event("superseded", old, self.frame, now)
        self._queue = [item for item in self._queue if not replaced(item[2])]
        self._seq += 1
        self._queue.append((-cue.priority, self._seq, cue))
        self._queue.sort(key=lambda item: item[:2])
        if len(self._queue) > self.config.max_queue:
            _, _, dropped = self._queue.pop()  # the lowest priority, newest among equals
            self._event("overflowed", dropped, self.frame, now)

    def _mix_foreground(self, out: np.ndarray, now: int) -> tuple[bool, bool]:
        """Beeps and phrases back to back; whether speech / an urgent cue sounded in this block."""
        speech = urgent = False
        pos = 0
        while pos < len(out):
            if self._current is None:
                self._current = self._start_next(pos, now)
                if self._current is None:
                    break
            voice = self._current
            chunk = voice.take(len(out) - pos)
            out[pos : pos + len(chunk)] += chunk
            speech = speech or voice.cue.kind == SPEECH
            urgent = urgent or voice.cue.priority >= URGENT
            pos += len(chunk)
            if voice.done:
                self._current = None
        return speech, urgent

    def _start_next(self, offset: int, now: int) -> _Voice | None:
        at_ns = now + int(offset * self._ns_per_frame)
        while self._queue:
            _, _, cue = self._queue.pop(0)
            deadline = cue.deadline_ns
            if deadline is not None and at_ns > deadline:
                self._event("dropped_stale", cue, self.frame + offset, at_ns)
                continue
            self._event("started", cue, self.frame + offset, at_ns)
            return _Voice(cue)
        return None

    def _set_beacon(self, cue: RenderedCue) -> None:
        expires = cue.stamp_ns + int(self.config.beacon_timeout_s * 1e9)
        if self._beacon is None:
            self._beacon = _Beacon(cue, self.frame, expires)
        else:  # keep the rhythm; the next emission carries the new azimuth
            self._beacon = _Beacon(cue, self._beacon.next_frame, expires)

    def _mix_beacon(self, out: np.ndarray, now: int, speech: bool, urgent: bool) -> None:
        """Emit the beacon on its rhythm (not while muted or while an urgent cue plays), ducked under speech."""
        n = len(out)
        b = self._beacon
        while b is not None and b.next_frame < self.frame + n:
            offset = max(0, b.next_frame - self.frame)
            at_ns = now + int(offset * self._ns_per_frame)
            if at_ns > b.expires_ns:
                self._beacon = b = None
                break
            if not (self._beacon_muted or urgent):
                if not b.announced:
                    self._event("started", b.cue, self.frame + offset, at_ns)
                    b.announced = True
                self._beacon_voices.append(_Voice(b.cue, delay=offset))
            b.next_frame += self._period_frames
        target = self._duck_gain if speech else 1.0
        if self._beacon_voices:
            mixed = np.zeros_like(out)
            for v in self._beacon_voices:
                v.mix_into(mixed)
            ramp = np.linspace(self._beacon_gain, target, n, dtype=np.float32)
            out += mixed * ramp[:, None]
            self._beacon_voices = [v for v in self._beacon_voices if not v.done]
        self._beacon_gain = target
