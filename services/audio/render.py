"""Cue protos to sound: BEEP as guidance decided it (frequency, repetitions, channel, length), TONE and BEACON
placed by HRTF (seed 001), SPEECH through the phrase cache (routed left, right or both as seed 004 does),
SILENCE as an empty sound that tells the mixer what to stop. No cue alone goes over the limiter's ceiling (beeps
and speech play at most at it, a tone or beacon whose HRIR filtering peaks over it is turned down to it), so the
limiter only ever acts where cues overlap.
Also the service's settings and the factories that build the renderer and the mixer from them. A cue that cannot
be rendered raises CueError (one line).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, FilePath

from services.audio.beeps import BeepSpec, render_beeps, route
from services.audio.limiter import ceiling_gain
from services.audio.mixer import Mixer, MixerConfig, RenderedCue
from services.audio.spatial import BEACON_S, MIT_KEMAR_SOFA, HrirSet, HrtfError, SpatialRenderer
from services.audio.speech import EspeakNg, Speech, SpeechEngine, SpeechError
from wayfinder.msgs import audio_pb2
from wayfinder.settings import StrictModel

LEFT, RIGHT, BOTH = audio_pb2.AUDIO_CHANNEL_LEFT, audio_pb2.AUDIO_CHANNEL_RIGHT, audio_pb2.AUDIO_CHANNEL_BOTH
SPATIAL = audio_pb2.AUDIO_CHANNEL_SPATIAL
MAX_BEEPS = 20
MAX_BEEP_S = 1.0
MAX_SOUND_S = 5.0  # a tone or beacon sound


class CueError(ValueError):
    """A cue that cannot be rendered; the message is one line."""


class AudioSettings(StrictModel):
    sample_rate_hz: Literal[44100, 48000] = 44100
    block_frames: int = Field(256, ge=32, le=8192)
    beep_level: float = Field(0.5, gt=0, le=1)
    tone_level: float = Field(0.5, gt=0, le=1)
    tone_duration_s: float = Field(0.2, gt=0, le=5)
    tone_min_elevation_deg: float = -30.0
    tone_max_elevation_deg: float = 30.0
    reference_distance_m: float = Field(1.0, gt=0)
    distance_floor_db: float = Field(-30.0, le=0)
    beacon_period_s: float = Field(0.5, gt=0.05, le=10)
    beacon_timeout_s: float = Field(2.0, gt=0)
    beacon_frequency_hz: float = Field(0.0, ge=0)  # 0: the tone of elevation 0
    duck_db: float = Field(-12.0, le=0)
    ceiling_db: float = Field(-1.0, ge=-20, le=0)  # the limiter's, on the mix; no single cue goes over it
    default_deadline_ms: int = Field(1000, ge=0)  # for cues with deadline_ms 0; 0 here: no deadline
    # A cue stamped later than now by more than this is refused (the producer's clock may run a step ahead).
    max_future_ms: int = Field(250, ge=0, le=10_000)
    max_queue: int = Field(8, ge=1)
    hrtf_sofa: FilePath = MIT_KEMAR_SOFA
    speech_voice: str = "en-us"
    speech_words_per_minute: int = Field(175, ge=80, le=450)
    speech_pitch: int = Field(50, ge=0, le=99)
    speech_level: float = Field(0.7, gt=0, le=1)
    speech_cache_dir: Path | None = None
    speech_front_half_width_deg: float = Field(30.0, ge=0, le=180)  # SPATIAL speech inside: both ears
    wav_path: Path | None = None  # write the output here instead of (or when there is no) sound card
    output_device: str | None = None  # PortAudio device name or index; None: the default output


def _finite(cue: audio_pb2.Cue, *names: str) -> None:
    for name in names:
        if not math.isfinite(getattr(cue, name)):
            raise CueError(f"cue {name} is {getattr(cue, name)}")


def _sound_limits(duration_s: float, frequency_hz: float, sample_rate_hz: int) -> None:
    if duration_s > MAX_SOUND_S:
        raise CueError(f"cue duration_s {duration_s:g} is over {MAX_SOUND_S:g} s")
    if frequency_hz >= sample_rate_hz / 2:
        raise CueError(f"cue frequency_hz {frequency_hz:g} is not below half the {sample_rate_hz} Hz output rate")


class Renderer:
    def __init__(
        self, settings: AudioSettings, hrirs: HrirSet | None = None, speech_engine: SpeechEngine | None = None
    ) -> None:
        """Loads the HRIRs (HrtfError if they cannot be read). A missing speech engine is not fatal:
        `speech_error` says why, and SPEECH cues raise CueError with that reason."""
        s = settings
        self.settings = s
        self._ceiling = ceiling_gain(s.ceiling_db)
        self._beep_level = min(s.beep_level, self._ceiling)
        self.spatial = SpatialRenderer(
            hrirs or HrirSet.load(s.hrtf_sofa, s.sample_rate_hz),
            s.tone_level,
            s.tone_min_elevation_deg,
            s.tone_max_elevation_deg,
            s.reference_distance_m,
            s.distance_floor_db,
        )
        if self.spatial.hrirs.sample_rate_hz != s.sample_rate_hz:
            raise HrtfError(f"HRIRs at {self.spatial.hrirs.sample_rate_hz} Hz for output at {s.sample_rate_hz} Hz")
        self.speech: Speech | None = None
        self.speech_error: str | None = None
        try:
            engine = speech_engine or EspeakNg(s.speech_voice, s.speech_words_per_minute, s.speech_pitch)
            self.speech = Speech(engine, s.sample_rate_hz, min(s.speech_level, self._ceiling), s.speech_cache_dir)
        except SpeechError as exc:
            self.speech_error = str(exc)

    def render(self, cue: audio_pb2.Cue) -> RenderedCue:
        kind = cue.kind
        if kind == audio_pb2.CUE_KIND_BEEP:
            samples, channel = self._beep(cue)
        elif kind == audio_pb2.CUE_KIND_TONE:
            _finite(cue, "azimuth_deg", "elevation_deg", "distance_m", "duration_s", "frequency_hz")
            duration_s = cue.duration_s if cue.duration_s > 0 else self.settings.tone_duration_s
            _sound_limits(duration_s, cue.frequency_hz, self.settings.sample_rate_hz)
            samples = self.spatial.tone(
                cue.azimuth_deg, cue.elevation_deg, cue.distance_m, duration_s, max(cue.frequency_hz, 0.0)
            )
            samples = self._under_ceiling(samples)
            channel = SPATIAL
        elif kind == audio_pb2.CUE_KIND_BEACON:
            _finite(cue, "azimuth_deg", "duration_s", "frequency_hz")
            duration_s = cue.duration_s if cue.duration_s > 0 else BEACON_S
            frequency_hz = cue.frequency_hz if cue.frequency_hz > 0 else self.settings.beacon_frequency_hz
            _sound_limits(duration_s, frequency_hz, self.settings.sample_rate_hz)
            diffuse = cue.channel == audio_pb2.AUDIO_CHANNEL_BOTH  # guidance: position too uncertain to point
            samples = self._under_ceiling(self.spatial.beacon(cue.azimuth_deg, duration_s, frequency_hz, diffuse))
            channel = SPATIAL
        elif kind == audio_pb2.CUE_KIND_SPEECH:
            samples, channel = self._speech(cue)
        elif kind == audio_pb2.CUE_KIND_SILENCE:
            samples, channel = np.zeros((0, 2), dtype=np.float32), cue.channel
        else:
            name = audio_pb2.CueKind.Name(kind) if kind in audio_pb2.CueKind.values() else str(kind)
            raise CueError(f"cue kind {name} cannot be rendered")
        samples.flags.writeable = False
        deadline_ms = cue.deadline_ms or self.settings.default_deadline_ms
        return RenderedCue(
            kind,
            cue.priority,
            channel,
            samples,
            cue.header.stamp_ns,
            deadline_ms,
            cue.reason,
            cue.text,
            cue.header.wall_ns,
        )

    def _under_ceiling(self, samples: np.ndarray) -> np.ndarray:
        """A tone or beacon at most at the ceiling: through the HRIRs it can peak over its level (2% over in the
        pitch range of elevation, 11% at 100 Hz, a third at 60 Hz)."""
        peak = float(max(samples.max(initial=0.0), -samples.min(initial=0.0)))
        if peak <= self._ceiling:
            return samples
        return (samples.astype(np.float64) * (self._ceiling / peak)).astype(np.float32)

    def _beep(self, cue: audio_pb2.Cue) -> tuple[np.ndarray, int]:
        _finite(cue, "duration_s", "frequency_hz", "interval_s")
        complete = cue.frequency_hz > 0 and cue.repetitions > 0 and cue.duration_s > 0
        if not complete or cue.channel not in (LEFT, RIGHT, BOTH):
            raise CueError(
                f"beep needs frequency_hz, repetitions, duration_s and a LEFT, RIGHT or BOTH channel "
                f"(got {cue.frequency_hz:g} Hz, {cue.repetitions} x {cue.duration_s:g} s, channel "
                f"{cue.channel})"
            )
        spec = BeepSpec(
            cue.frequency_hz,
            cue.duration_s,
            cue.repetitions,
            cue.channel,
            max(cue.interval_s, 2 * cue.duration_s),
        )
        if spec.repetitions > MAX_BEEPS or spec.length_s > MAX_BEEP_S:
            raise CueError(
                f"beep of {spec.repetitions} x {spec.length_s:.2f} s is too long (at most {MAX_BEEPS} x {MAX_BEEP_S} s)"
            )
        _sound_limits(spec.length_s, spec.frequency_hz, self.settings.sample_rate_hz)
        return render_beeps(spec, self.settings.sample_rate_hz, self._beep_level), spec.channel

    def _speech(self, cue: audio_pb2.Cue) -> tuple[np.ndarray, int]:
        if self.speech is None:
            raise CueError(f"speech unavailable: {self.speech_error}")
        try:
            mono = self.speech.render(cue.text)
        except SpeechError as exc:
            raise CueError(str(exc)) from None
        channel = cue.channel
        if channel == SPATIAL:  # seed 004: to the obstacle's side, both ears when it is ahead
            _finite(cue, "azimuth_deg")
            if abs(cue.azimuth_deg) <= self.settings.speech_front_half_width_deg:
                channel = BOTH
            else:
                channel = RIGHT if cue.azimuth_deg > 0 else LEFT
        elif channel not in (LEFT, RIGHT):
            channel = BOTH
        return route(mono, channel), channel


def build_mixer(settings: AudioSettings) -> Mixer:
    """The mixer for these settings, on CLOCK_MONOTONIC."""
    return Mixer(
        MixerConfig(
            settings.sample_rate_hz,
            settings.duck_db,
            settings.beacon_period_s,
            settings.beacon_timeout_s,
            settings.max_queue,
            ceiling_db=settings.ceiling_db,
        )
    )
