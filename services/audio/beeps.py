"""Beep bursts as guidance decides them (seed 002's table is guidance's, services/guidance/beep_table.py): a pure
tone of the cue's frequency and length, repeated at its interval, on the left, right or both channels. Every beep
has 5 ms raised-cosine on and off ramps, inside its length, so it starts and stops without a click.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from wayfinder.msgs import audio_pb2

RAMP_S = 0.005
LEFT = audio_pb2.AUDIO_CHANNEL_LEFT
RIGHT = audio_pb2.AUDIO_CHANNEL_RIGHT
BOTH = audio_pb2.AUDIO_CHANNEL_BOTH


@dataclass(frozen=True)
class BeepSpec:
    frequency_hz: float
    length_s: float
    repetitions: int
    channel: int  # audio_pb2.AudioChannel: LEFT, RIGHT or BOTH
    interval_s: float  # onset to onset


def tone(frequency_hz: float, duration_s: float, sample_rate_hz: int, ramp_s: float = RAMP_S) -> np.ndarray:
    """A unit-amplitude mono sine with raised-cosine on/off ramps (shortened for very short tones)."""
    n = max(1, round(duration_s * sample_rate_hz))
    t = np.arange(n, dtype=np.float64) / sample_rate_hz
    out = np.sin(2.0 * np.pi * frequency_hz * t)
    ramp = min(round(ramp_s * sample_rate_hz), n // 2)
    if ramp > 0:
        rise = 0.5 - 0.5 * np.cos(np.pi * np.arange(ramp) / ramp)
        out[:ramp] *= rise
        out[n - ramp :] *= rise[::-1]
    return out.astype(np.float32)


def route(mono: np.ndarray, channel: int) -> np.ndarray:
    """Stereo (n, 2) float32 with `mono` on the left, right or both channels."""
    stereo = np.zeros((len(mono), 2), dtype=np.float32)
    if channel in (LEFT, BOTH):
        stereo[:, 0] = mono
    if channel in (RIGHT, BOTH):
        stereo[:, 1] = mono
    return stereo


@lru_cache(maxsize=256)
def render_beeps(spec: BeepSpec, sample_rate_hz: int, level: float) -> np.ndarray:
    """The burst as stereo (n, 2) float32 at peak `level`; cached, so treat the array as read-only."""
    beep = tone(spec.frequency_hz, spec.length_s, sample_rate_hz) * np.float32(level)
    hop = round(spec.interval_s * sample_rate_hz)
    mono = np.zeros(hop * (spec.repetitions - 1) + len(beep), dtype=np.float32)
    for i in range(spec.repetitions):
        mono[i * hop : i * hop + len(beep)] = beep
    stereo = route(mono, spec.channel)
    stereo.flags.writeable = False
    return stereo
