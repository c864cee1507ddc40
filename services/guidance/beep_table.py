"""Seed 002's obstacle beeps (§5, Tables 1 and 5): which sound a polar-grid bin gets. A 50 ms pure tone, 261 Hz for
a lateral and 2637 Hz for a frontal sector, repeated more often the nearer the range band, on the left, right or
both channels. Guidance decides all of it here; the audio service only renders the cue.

Each table goes with the grid it was written for: Table 1 with the 4x3 grid, Table 5 with the 6x2 grid (Table 5
has four rows: the 6x2 grid's two outer sectors on each side share one). Azimuths are positive to the right
(the seed's tables put negative angles on the right; the rows are mirrored, as in wayfinder/domain/polar_grid.py).
The seed does not give the gap between repetitions: a burst uses 50 ms on / 50 ms off (onsets every 100 ms).
Option (§6.3, what the users asked for): the repetition rate rises smoothly with nearness instead of stepping at
the band edges; see `BeepTable.beep`.
"""

from __future__ import annotations

from dataclasses import dataclass

from wayfinder.domain.polar_grid import GRID_4X3, GRID_6X2, Layout
from wayfinder.msgs import audio_pb2

LATERAL_HZ = 261.0
FRONTAL_HZ = 2637.0
BEEP_S = 0.05
BEEP_INTERVAL_S = 0.10  # onset to onset within a burst (the seed gives none)
LEFT = audio_pb2.AUDIO_CHANNEL_LEFT
RIGHT = audio_pb2.AUDIO_CHANNEL_RIGHT
BOTH = audio_pb2.AUDIO_CHANNEL_BOTH


@dataclass(frozen=True)
class Cell:
    frequency_hz: float
    repetitions: int
    channel: int  # audio_pb2.AudioChannel: LEFT, RIGHT or BOTH


@dataclass(frozen=True)
class Beep:
    frequency_hz: float
    repetitions: int
    channel: int
    interval_s: float  # onset to onset
    length_s: float = BEEP_S


@dataclass(frozen=True)
class BeepTable:
    layout: Layout
    cells: tuple[tuple[Cell, ...], ...]  # [sector][band] of the layout, bands from near to far

    def beep(self, sector: int, band: int, range_m: float, smooth_rate: bool = False) -> Beep:
        """The beep for a hazard held in bin (sector, band) at `range_m`.

        With `smooth_rate`, a sector whose repetitions grow with nearness beeps at a rate rising linearly
        from one beep per burst window at the far edge to one every 100 ms at 0 m; the window is the nearest
        band's burst (its repetitions x 100 ms) and the burst holds as many beeps as the window fits at that
        rate (rounded), so both ends match the table. Sectors with constant repetitions (Table 5's lateral
        walls) are left as they are.
        """
        row = self.cells[sector]
        cell = row[band]
        if not smooth_rate or len({c.repetitions for c in row}) == 1:
            return Beep(cell.frequency_hz, cell.repetitions, cell.channel, BEEP_INTERVAL_S)
        max_reps = max(c.repetitions for c in row)
        window_s = max_reps * BEEP_INTERVAL_S
        nearness = 1.0 - min(max(range_m / self.layout.range_edges_m[-1], 0.0), 1.0)
        rate_hz = 1.0 / window_s + nearness * (1.0 / BEEP_INTERVAL_S - 1.0 / window_s)
        repetitions = max(1, min(max_reps, round(window_s * rate_hz)))
        return Beep(cell.frequency_hz, repetitions, cell.channel, 1.0 / rate_hz)


def _row(frequency_hz: float, *cells: tuple[int, int]) -> tuple[Cell, ...]:
    return tuple(Cell(frequency_hz, reps, channel) for reps, channel in cells)


_TABLE_5_LEFT = _row(LATERAL_HZ, (1, LEFT), (1, LEFT))  # seed [20, 60]
_TABLE_5_RIGHT = _row(LATERAL_HZ, (1, RIGHT), (1, RIGHT))  # seed [-60, -20]
BEEP_TABLES = {
    t.layout.name: t
    for t in (
        # Table 1 on the 4x3 grid; sectors left to right, bands 0-1.5, 1.5-3, 3-4.5 m.
        BeepTable(
            GRID_4X3,
            (
                _row(LATERAL_HZ, (6, LEFT), (2, LEFT), (1, LEFT)),  # seed [30, 60]
                _row(FRONTAL_HZ, (6, BOTH), (2, BOTH), (1, LEFT)),  # seed [0, 30]
                _row(FRONTAL_HZ, (6, BOTH), (2, BOTH), (1, RIGHT)),  # seed [-30, 0]
                _row(LATERAL_HZ, (6, RIGHT), (2, RIGHT), (1, RIGHT)),  # seed [-60, -30]
            ),
        ),
        # Table 5 on the 6x2 grid; sectors left to right, bands 0-2, 2-4 m.
        BeepTable(
            GRID_6X2,
            (
                _TABLE_5_LEFT,
                _TABLE_5_LEFT,
                _row(FRONTAL_HZ, (4, BOTH), (1, LEFT)),  # seed [0, 20]
                _row(FRONTAL_HZ, (4, BOTH), (1, RIGHT)),  # seed [-20, 0]
                _TABLE_5_RIGHT,
                _TABLE_5_RIGHT,
            ),
        ),
    )
}
