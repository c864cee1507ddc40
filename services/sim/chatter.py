"""Chatter (issue 16 item 3): warnings the user hears for nothing. A user who hears beeps for nothing stops
trusting them, so each warning cue is judged on its own, when it is given, against the truth around the walker.

- A false cue: a warning (evaluation.is_warning) in the grid whose direction holds nothing true. Tolerance,
  written down: the truth of the last TRUTH_LAG_S (the cue was decided on data that old: frames, sonar,
  processing) is searched in the cue's sector and in a neighbouring one when the cue's bearing lies within
  BEARING_TOL_DEG of their shared edge, for an object no farther than the cue's range + RANGE_TOL_M. Something
  nearer than the cue says is no false alarm (the direction is right, the danger nearer); a cue at 1 m with the
  nearest thing in its direction at 3 m is false. Cues outside the grid (a car 8 m away) are counted unscored;
  warnings with no place (distance 0: "camera lost, sonar only") are left out of every count here. A cue heard
  before the simulator's first truth tick (at 0.0 s) waits for that tick and is judged by it.
- A cue ranged by the sonar ("range from sonar") in a belt beam that reaches past the grid's edge (the outer beams
  cover 15-75 degrees, the grid ends at 60) is also true when one of those beams' true echoes lies no farther than
  its range + RANGE_TOL_M (the simulator probes, the `echo_m` argument of `cue`): a facade 0.7 m right, echoing at
  70 degrees, was "obstacle right 0.8 m" judged false for want of truth beyond 60 degrees. The truth grid judges
  it first; the echo only where the grid finds nothing (`sonar_echo_true` counts those).
- A kerb cue: a warning about a kerb, steps or a drop-off (the reason's first word, or the spoken text). It is
  judged by the ground, not by the grid (a kerb is no object in the truth grid): true when the simulator finds
  the ground level changing by KERB_STEP_M or more along its bearing (+-KERB_SPREAD_DEG) no farther than its
  range + KERB_REACH_M (the simulator probes, the `level_change` argument of `cue`).
- Clear stretches: the truth ticks where nothing (an object, a wall, a change of ground level) lies in the
  walking corridor, CORRIDOR_HALF_WIDTH_M either side of the walker's path and CORRIDOR_LENGTH_M ahead of it
  (the simulator decides, the `clear` argument of `truth`); the warnings given during them, per minute of them.
  And the issue's own measure, open stretches: nothing within OPEN_MARGIN_M of that corridor either (no wall or
  kerbside pole beside it, whose lateral beeps are true), the `open` argument.
- Beside them, what must not drop: the objects that came within the frontal near zone (+-20 deg, within 2 m)
  and the share of them some true cue pointed at.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from services.sim.truth import WALL_ID
from wayfinder.domain.polar_grid import Layout
from wayfinder.msgs import audio_pb2, truth_pb2

BEARING_TOL_DEG = 10.0
RANGE_TOL_M = 0.5
TRUTH_LAG_S = 0.5
KERB_WORDS = ("kerb", "drop-off", "steps")
SONAR_WORDS = "range from sonar"
KERB_STEP_M = 0.05
KERB_SPREAD_DEG = 15.0
KERB_REACH_M = 1.0
CORRIDOR_HALF_WIDTH_M = 0.6
CORRIDOR_LENGTH_M = 2.0
OPEN_MARGIN_M = 2.0
PATH_DEG, PATH_M = 20.0, 2.0  # the frontal near zone whose objects must be warned of


def is_kerb_cue(cue: audio_pb2.Cue) -> bool:
    first = cue.reason.split(" ", 1)[0].rstrip(",") if cue.reason else ""
    return first in KERB_WORDS or any(w in cue.text for w in KERB_WORDS)


def is_sonar_cue(cue: audio_pb2.Cue) -> bool:
    return SONAR_WORDS in cue.reason


@dataclass
class _Tick:
    t_s: float
    nearest: dict[int, float]  # sector -> the nearest true object in it (m)
    ids: dict[int, dict[int, float]]  # sector -> object id -> its nearest range in the sector (m)


@dataclass(frozen=True)
class _FalseCue:
    t_s: float
    said: str  # the cue's whole reason (or its text)
    nearest_true_m: float | None  # the nearest true thing in its sectors; None: nothing in the grid there


@dataclass
class Chatter:
    layout: Layout
    time_s: float = 0.0  # of truth ticks seen
    clear_s: float = 0.0
    open_s: float = 0.0
    warnings: int = 0
    scored: int = 0
    unscored: int = 0
    placeless: int = 0
    kerb: int = 0
    false_kerb: int = 0
    false_kerb_spoken: int = 0
    sonar_echo_true: int = 0
    clear_warnings: int = 0
    open_warnings: int = 0
    false_cues: list[_FalseCue] = field(default_factory=list)
    path_objects: set[int] = field(default_factory=set)
    warned_objects: set[int] = field(default_factory=set)
    _ticks: deque[_Tick] = field(default_factory=deque)
    # Cues heard before the first truth tick (the walk's first instant), judged by that tick.
    _before_truth: list[tuple[audio_pb2.Cue, float, bool | None, float | None]] = field(default_factory=list)
    _clear: bool = False
    _open: bool = False
    _last_t: float | None = None

    # -- inputs -----------------------------------------------------------------------------------
    def truth(self, grid: truth_pb2.TrueGrid, t_s: float, clear: bool, open_: bool = False) -> None:
        """One truth tick: the grid truth (head frame), whether the walking corridor is clear, and whether nothing
        lies within OPEN_MARGIN_M of it either."""
        dt = 0.0 if self._last_t is None else t_s - self._last_t
        self._last_t = t_s
        self.time_s += dt
        if self._clear:
            self.clear_s += dt  # the spell since the last tick was as that tick found it
        if self._open:
            self.open_s += dt
        self._clear, self._open = clear, clear and open_
        nearest: dict[int, float] = {}
        ids: dict[int, dict[int, float]] = {}
        edges, bands = self.layout.sector_edges_deg, self.layout.range_edges_m
        for b in grid.bins:
            s = b.sector_index
            nearest[s] = min(nearest.get(s, np.inf), b.nearest_range_m)
            for obj in b.object_ids:
                ids.setdefault(s, {})[obj] = min(ids.get(s, {}).get(obj, np.inf), b.nearest_range_m)
            if edges[s] >= -PATH_DEG and edges[s + 1] <= PATH_DEG and bands[b.range_index + 1] <= PATH_M:
                self.path_objects.update(b.object_ids)
        self._ticks.append(_Tick(t_s, nearest, ids))
        while self._ticks and t_s - self._ticks[0].t_s > TRUTH_LAG_S:
            self._ticks.popleft()
        waiting, self._before_truth = self._before_truth, []
        for args in waiting:
            self.cue(*args)

    def cue(
        self, cue: audio_pb2.Cue, t_s: float, level_change: bool | None = None, echo_m: float | None = None
    ) -> None:
        """A warning cue as the user heard it; `level_change`: for a kerb cue, whether the ground level changes
        where it points (None: not probed, the cue is not judged as a kerb cue); `echo_m`: for a sonar-ranged cue
        in a beam reaching past the grid, those beams' nearest true echo (None: not probed). A warning with no
        place (distance 0: "camera lost", a degraded-mode notice) is about no place and is not counted here."""
        if cue.distance_m <= 0:
            self.placeless += 1
            return
        if self._last_t is None:
            self._before_truth.append((cue, t_s, level_change, echo_m))
            return
        self.warnings += 1
        if self._clear:
            self.clear_warnings += 1
        if self._open:
            self.open_warnings += 1
        if is_kerb_cue(cue) and level_change is not None:
            self.kerb += 1
            if not level_change:
                self.false_kerb += 1
                self.false_kerb_spoken += cue.kind == audio_pb2.CUE_KIND_SPEECH
                self._false(cue, t_s)
            self.scored += 1
            return
        sector, _ = self.layout.bin_of(np.array([cue.azimuth_deg]), np.array([cue.distance_m]))
        if sector[0] < 0:
            self.unscored += 1
            return
        self.scored += 1
        sectors = self._sectors(cue.azimuth_deg, int(sector[0]))
        hits = {
            obj
            for tick in self._ticks
            for s in sectors
            for obj, r in tick.ids.get(s, {}).items()
            if r <= cue.distance_m + RANGE_TOL_M
        }
        nearest = min((tick.nearest.get(s, np.inf) for tick in self._ticks for s in sectors), default=np.inf)
        if not hits and nearest > cue.distance_m + RANGE_TOL_M:
            if echo_m is not None and echo_m <= cue.distance_m + RANGE_TOL_M:
                self.sonar_echo_true += 1
            else:
                self._false(cue, t_s, None if np.isinf(nearest) else float(nearest))
        self.warned_objects |= hits

    def _sectors(self, azimuth_deg: float, sector: int) -> list[int]:
        edges = self.layout.sector_edges_deg
        out = [sector]
        if sector > 0 and azimuth_deg - edges[sector] <= BEARING_TOL_DEG:
            out.append(sector - 1)
        if sector < self.layout.sectors - 1 and edges[sector + 1] - azimuth_deg <= BEARING_TOL_DEG:
            out.append(sector + 1)
        return out

    def _false(self, cue: audio_pb2.Cue, t_s: float, nearest_m: float | None = None) -> None:
        self.false_cues.append(_FalseCue(t_s, cue.reason or cue.text, nearest_m))

    @property
    def false(self) -> int:
        return len(self.false_cues)

    # -- output -----------------------------------------------------------------------------------
    def report(self) -> dict:
        minutes = max(self.time_s / 60, 1e-9)
        clear_min, open_min = self.clear_s / 60, self.open_s / 60
        words: dict[str, int] = {}
        for f in self.false_cues:
            first = f.said.split(",", 1)[0]  # "obstacle ahead 1.3 m"
            key = " ".join(w for w in first.split(" ") if not w[:1].isdigit() and w != "m")  # "obstacle ahead"
            words[key] = words.get(key, 0) + 1
        return {
            "warnings": self.warnings,
            "scored": self.scored,
            "unscored_outside_grid": self.unscored,
            "placeless_notices": self.placeless,
            "false_cues": self.false,
            "false_cues_per_minute": round(self.false / minutes, 2),
            "false_cue_share": round(self.false / self.scored, 4) if self.scored else None,
            "sonar_cues_true_by_echo_beyond_grid": self.sonar_echo_true,
            "false_cue_kinds": dict(sorted(words.items(), key=lambda kv: -kv[1])),
            "false_cue_times_s": [round(f.t_s, 1) for f in self.false_cues[:200]],
            # Each false cue as said, and the nearest true thing in its direction (None: nothing in the grid there):
            # a phantom, or something real placed too near.
            "false_cue_list": [
                {
                    "t_s": round(f.t_s, 1),
                    "cue": f.said,
                    "nearest_true_m": None if f.nearest_true_m is None else round(f.nearest_true_m, 2),
                }
                for f in self.false_cues[:200]
            ],
            "kerb_cues": self.kerb,
            "false_kerb_cues": self.false_kerb,
            "false_kerb_cues_spoken": self.false_kerb_spoken,
            "clear_corridor_s": round(self.clear_s, 1),
            "clear_corridor_warnings": self.clear_warnings,
            "warnings_per_minute_clear": round(self.clear_warnings / clear_min, 2) if clear_min > 0 else None,
            "open_s": round(self.open_s, 1),
            "open_warnings": self.open_warnings,
            "warnings_per_minute_open": round(self.open_warnings / open_min, 2) if open_min > 0 else None,
            "path_objects": len(self.path_objects),
            "path_objects_warned": len(self.path_objects & self.warned_objects),
            "objects_warned": len(self.warned_objects - {WALL_ID}),  # obstacles, walls aside, any cue was about
            "path_recall": round(len(self.path_objects & self.warned_objects) / len(self.path_objects), 4)
            if self.path_objects
            else None,
            "tolerance": {
                "bearing_deg": BEARING_TOL_DEG,
                "range_m": RANGE_TOL_M,
                "truth_lag_s": TRUTH_LAG_S,
                "corridor_m": [CORRIDOR_HALF_WIDTH_M, CORRIDOR_LENGTH_M],
                "open_margin_m": OPEN_MARGIN_M,
            },
        }


def chatter_line(c: dict) -> str:
    """One line for format_table."""
    per_clear, per_open = c["warnings_per_minute_clear"], c.get("warnings_per_minute_open")
    recall = c["path_recall"]
    return (
        f"false cues {c['false_cues']} of {c['scored']} scored ({c['false_cues_per_minute']:.1f}/min), "
        f"false kerb cues {c['false_kerb_cues']} of {c['kerb_cues']} ({c['false_kerb_cues_spoken']} spoken), "
        f"{'-' if per_clear is None else f'{per_clear:.1f}'} warnings/min over {c['clear_corridor_s']:.0f} s of "
        f"clear corridor ({'-' if per_open is None else f'{per_open:.1f}'} over {c.get('open_s', 0):.0f} s with "
        f"nothing within {OPEN_MARGIN_M:g} m of it), "
        f"path objects warned {c['path_objects_warned']} of {c['path_objects']}"
        + ("" if recall is None else f" ({recall:.0%})")
    )
