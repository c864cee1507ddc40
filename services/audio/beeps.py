"""Seed 002's obstacle beeps (§5, Tables 1 and 5): a 50 ms pure tone, 261 Hz for a lateral and 2637 Hz for
a frontal sector, repeated more often the nearer the range band, on the left, right or both channels.

Azimuths are degrees positive to the right (the seed's tables put negative angles on the right; the rows are
mirrored here, as in wayfinder/domain/polar_grid.py). The seed does not give the gap between repetitions: a burst
uses 50 ms on / 50 ms off (onsets every 100 ms). Every beep has 5 ms raised-cosine on and off ramps, inside
its 50 ms, so it starts and stops without a click. Option (§6.3, what the users asked for): the repetition
rate rises smoothly with nearness instead of stepping at the band edges; see `BeepTable.lookup`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from wayfinder.domain.polar_grid import SEED002_4X3, Layout
from wayfinder.msgs import audio_pb2

LATERAL_HZ = 261.0
FRONTAL_HZ = 2637.0
BEEP_S = 0.05
BEEP_INTERVAL_S = 0.10  # onset to onset within a burst (the seed gives none)
RAMP_S = 0.005
LEFT = audio_pb2.AUDIO_CHANNEL_LEFT
RIGHT = audio_pb2.AUDIO_CHANNEL_RIGHT
BOTH = audio_pb2.AUDIO_CHANNEL_BOTH


@dataclass(frozen=True)
class Cell:
    frequency_hz: float
    repetitions: int
    channel: int  # audio_pb2.AudioChannel: LEFT, RIGHT or BOTH


@dataclass(frozen=True)
class BeepSpec:
    frequency_hz: float
    length_s: float
    repetitions: int
    channel: int
    interval_s: float  # onset to onset


@dataclass(frozen=True)
class BeepTable:
    name: str
    layout: Layout
    cells: tuple[tuple[Cell, ...], ...]  # [sector][band], bands from near to far as in the layout

    def lookup(self, azimuth_deg: float, range_m: float, smooth_rate: bool = False) -> BeepSpec | None:
        """The beep for an obstacle, or None outside the grid (the seed warns of nothing there).

        With `smooth_rate`, a sector whose repetitions grow with nearness beeps at a rate rising linearly
        from one beep per burst window at the far edge to one every 100 ms at 0 m; the window is the nearest
        band's burst (its repetitions x 100 ms) and the burst holds as many beeps as the window fits at that
        rate (rounded), so both ends match the table. Sectors with constant
        repetitions (Table 5's lateral walls) are left as they are.
        """
        sector, band = self.layout.bin_of(np.array([azimuth_deg]), np.array([range_m]))
        if sector[0] < 0:
            return None
        row = self.cells[int(sector[0])]
        cell = row[int(band[0])]
        if not smooth_rate or len({c.repetitions for c in row}) == 1:
            return BeepSpec(cell.frequency_hz, BEEP_S, cell.repetitions, cell.channel, BEEP_INTERVAL_S)
        max_reps = max(c.repetitions for c in row)
        window_s = max_reps * BEEP_INTERVAL_S
        nearness = 1.0 - min(max(range_m / self.layout.range_edges_m[-1], 0.0), 1.0)
        rate_hz = 1.0 / window_s + nearness * (1.0 / BEEP_INTERVAL_S - 1.0 / window_s)
        repetitions = max(1, min(max_reps, round(window_s * rate_hz)))
        return BeepSpec(cell.frequency_hz, BEEP_S, repetitions, cell.channel, 1.0 / rate_hz)


def _row(frequency_hz: float, *cells: tuple[int, int]) -> tuple[Cell, ...]:
    return tuple(Cell(frequency_hz, reps, channel) for reps, channel in cells)


# Table 1 on the 4x3 grid; sectors left to right, bands 0-1.5, 1.5-3, 3-4.5 m.
TABLE_1 = BeepTable("seed002_table1", SEED002_4X3, (
    _row(LATERAL_HZ, (6, LEFT), (2, LEFT), (1, LEFT)),      # seed [30, 60]
    _row(FRONTAL_HZ, (6, BOTH), (2, BOTH), (1, LEFT)),      # seed [0, 30]
    _row(FRONTAL_HZ, (6, BOTH), (2, BOTH), (1, RIGHT)),     # seed [-30, 0]
    _row(LATERAL_HZ, (6, RIGHT), (2, RIGHT), (1, RIGHT)),   # seed [-60, -30]
))
# Table 5's four rows (Fig. 11's 6x2 grid with its two outer sectors on each side merged); bands 0-2, 2-4 m.
TABLE_5 = BeepTable("seed002_table5", Layout("seed002_table5", (-60.0, -20.0, 0.0, 20.0, 60.0), (0.0, 2.0, 4.0)), (
    _row(LATERAL_HZ, (1, LEFT), (1, LEFT)),       # seed [20, 60]
    _row(FRONTAL_HZ, (4, BOTH), (1, LEFT)),       # seed [0, 20]
    _row(FRONTAL_HZ, (4, BOTH), (1, RIGHT)),      # seed [-20, 0]
    _row(LATERAL_HZ, (1, RIGHT), (1, RIGHT)),     # seed [-60, -20]
))
TABLES = {t.name: t for t in (TABLE_1, TABLE_5)}


def tone(frequency_hz: float, duration_s: float, sample_rate_hz: int, ramp_s: float = RAMP_S) -> np.ndarray:
    """A unit-amplitude mono sine with raised-cosine on/off ramps (shortened for very short tones)."""
    n = max(1, round(duration_s * sample_rate_hz))
    t = np.arange(n, dtype=np.float64) / sample_rate_hz
    out = np.sin(2.0 * np.pi * frequency_hz * t)
    ramp = min(round(ramp_s * sample_rate_hz), n // 2)
    if ramp > 0:
        rise = 0.5 - 0.5 * np.cos(np.pi * np.arange(ramp) / ramp)
        out[:ramp] *= rise
        out[n - ramp:] *= rise[::-1]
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
        mono[i * hop:i * hop + len(beep)] = beep
    stereo = route(mono, spec.channel)
    stereo.flags.writeable = False
    return stereo
