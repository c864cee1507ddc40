"""When and where the non-verbal cues sound: the direction beacon, the seed-002 hazard beeps, bin hysteresis.

Beacon (seed 001 §3.3): a 50 ms BEACON cue every `beacon_period_s` carrying only the azimuth of the next
waypoint relative to the user's heading (spatial channel). When the position error is large next to the
distance left (users: near a waypoint a beacon on raw GNSS swings wildly) it turns diffuse (both ears, not
placed in space), then silent. It is diffuse too while the heading is unknown or poorer than
`BEACON_HEADING_MAX_DEG` (no compass accepted and no GNSS course yet): a direction taken against a heading that may
be anything would send the user anywhere.
Beeps (seed 002 Table 1/5): a BEEP cue per announced bin with the table's frequency, repetitions and ear for
the held bin (services/guidance/beep_table.py), and its priority; the audio service only renders it. Ears as the
table has them: lateral sectors on their own side; frontal sectors on both ears except in the farthest band,
where their own side. A beep sounds at once when there is news (a bin newly announced, except a lateral one back within
`lateral_beep_period_s`; or a hazard turned urgent), not when a hazard leaves or calms down. Unchanged, it sounds
again every `urgent_beep_period_s` (an urgent hazard still closing in), `beep_period_s` (urgent or frontal) or
`lateral_beep_period_s` (only lateral bins: a wall alongside is not news every second).
Hysteresis: a hazard moves to a closer band as soon as it crosses the edge; otherwise it keeps its bin while it
stays within `bearing_hysteresis_deg` / `range_hysteresis_m` of it, and moves only after `min_hold_s` beyond.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from services.guidance.beep_table import BeepTable
from services.guidance.commands import Profile
from services.guidance.fusion import NS, Hazard
from services.guidance.priority import BeepTarget, Bin
from wayfinder.domain.polar_grid import Layout, is_frontal
from wayfinder.msgs import audio_pb2, navigation_pb2

BEACON_DURATION_S = 0.05
BEACON_DEADLINE_MS = 300
BEACON_HEADING_MAX_DEG = 45.0  # 1-sigma: beyond it, 2 sigma is a quarter turn
BEEP_DEADLINE_MS = 400


class Clock:
    """A periodic event at a steady phase; `due` is true once per period (catching up never bursts)."""

    def __init__(self) -> None:
        self._next_ns: int | None = None

    def due(self, now_ns: int, period_s: float) -> bool:
        period_ns = int(period_s * NS)
        if self._next_ns is not None and now_ns < self._next_ns:
            return False
        late = self._next_ns is None or now_ns - self._next_ns >= period_ns
        self._next_ns = now_ns + period_ns if late else self._next_ns + period_ns
        return True

    def reset(self) -> None:
        self._next_ns = None


def beacon_cue(state: navigation_pb2.GuidanceState, profile: Profile) -> audio_pb2.Cue | None:
    """The beacon towards the next waypoint; None where the position is too uncertain to point anywhere."""
    distance_m = max(state.distance_to_waypoint_m, 0.1)
    ratio = state.h_accuracy_m / distance_m
    if ratio >= profile.beacon_silent_ratio:
        return None
    heading_unsure = state.heading_accuracy_deg > BEACON_HEADING_MAX_DEG
    diffuse = ratio >= profile.beacon_diffuse_ratio or heading_unsure
    rel = state.relative_bearing_deg
    reason = (
        f"waypoint {state.next_waypoint_index} at {distance_m:.0f} m, {abs(rel):.0f} deg "
        f"{'right' if rel > 0 else 'left'}"
    )
    if heading_unsure:
        reason += f"; diffuse: heading +-{state.heading_accuracy_deg:.0f} deg"
    elif diffuse:
        reason += f"; diffuse: position +-{state.h_accuracy_m:.0f} m"
    return audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_BEACON,
        priority=audio_pb2.CUE_PRIORITY_NAVIGATION,
        azimuth_deg=rel,
        duration_s=BEACON_DURATION_S,
        deadline_ms=BEACON_DEADLINE_MS,
        channel=audio_pb2.AUDIO_CHANNEL_BOTH if diffuse else audio_pb2.AUDIO_CHANNEL_SPATIAL,
        reason=reason,
    )


def _frontal_half_width_deg(layout: Layout) -> float:
    return min(abs(e) for e in layout.sector_edges_deg if e != 0)


@dataclass(frozen=True)
class Placed:
    bin: Bin | None  # None: outside the grid
    side: str  # "left", "ahead" or "right"


@dataclass
class _Hold:
    bin: Bin | None
    side: str
    pending: Bin | None = None
    pending_since_ns: int | None = None


class BinHold:
    """Per-track held bin and side."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self._holds: dict[int, _Hold] = {}

    def place(self, hazards: Sequence[Hazard], layout: Layout, now_ns: int) -> dict[int, Placed]:
        sectors, bands = layout.bin_of(
            np.array([h.bearing_deg for h in hazards]), np.array([h.range_m for h in hazards])
        )
        out: dict[int, Placed] = {}
        for h, s, b in zip(hazards, sectors.tolist(), bands.tolist(), strict=True):
            raw = None if s < 0 else (s, b)
            hold = self._holds.get(h.track_id)
            if hold is None:
                hold = self._holds[h.track_id] = _Hold(raw, self._side(layout, raw, h.bearing_deg, None))
            else:
                self._move(hold, raw, h, layout, now_ns)
                hold.side = self._side(layout, hold.bin, h.bearing_deg, hold.side)
            out[h.track_id] = Placed(hold.bin, hold.side)
        for tid in set(self._holds) - set(out):
            del self._holds[tid]
        return out

    def _move(self, hold: _Hold, raw: Bin | None, h: Hazard, layout: Layout, now_ns: int) -> None:
        closer = raw is not None and (hold.bin is None or raw[1] < hold.bin[1])
        if closer:  # more danger: at once, at the edge itself
            hold.bin, hold.pending_since_ns = raw, None
            return
        if raw == hold.bin or (hold.bin is not None and self._near(layout, hold.bin, h)):
            hold.pending_since_ns = None
            return
        if hold.pending_since_ns is None or hold.pending != raw:
            hold.pending, hold.pending_since_ns = raw, now_ns
        if now_ns - hold.pending_since_ns >= self.profile.min_hold_s * NS:
            hold.bin, hold.pending_since_ns = raw, None

    def _near(self, layout: Layout, b: Bin, h: Hazard) -> bool:
        p = self.profile
        lo, hi = layout.sector_edges_deg[b[0]], layout.sector_edges_deg[b[0] + 1]
        near, far = layout.range_edges_m[b[1]], layout.range_edges_m[b[1] + 1]
        return (
            lo - p.bearing_hysteresis_deg <= h.bearing_deg <= hi + p.bearing_hysteresis_deg
            and near - p.range_hysteresis_m <= h.range_m <= far + p.range_hysteresis_m
        )

    def _side(self, layout: Layout, b: Bin | None, bearing_deg: float, previous: str | None) -> str:
        if b is not None:
            centre = sum(layout.sector_edges_deg[b[0] : b[0] + 2]) / 2
            return "ahead" if is_frontal(layout, b[0]) else "right" if centre > 0 else "left"
        half = _frontal_half_width_deg(layout)
        half += (
            self.profile.bearing_hysteresis_deg
            if previous == "ahead"
            else -self.profile.bearing_hysteresis_deg
            if previous in ("left", "right")
            else 0.0
        )
        return "ahead" if abs(bearing_deg) <= half else "right" if bearing_deg > 0 else "left"


def beep_cues(
    targets: Sequence[BeepTarget],
    placed: dict[int, Placed],
    table: BeepTable,
    smooth_rate: bool,
    describe: Callable[[Hazard, str], str],
) -> list[audio_pb2.Cue]:
    """One BEEP per announced bin, as `table` has it; two that both go to both ears are one beep (the nearer)."""
    cues: list[tuple[float, audio_pb2.Cue]] = []
    for t in targets:
        h = t.hazard
        beep = table.beep(t.sector, t.band, h.range_m, smooth_rate)
        cues.append(
            (
                h.range_m,
                audio_pb2.Cue(
                    kind=audio_pb2.CUE_KIND_BEEP,
                    azimuth_deg=h.bearing_deg,
                    distance_m=h.range_m,
                    frequency_hz=beep.frequency_hz,
                    repetitions=beep.repetitions,
                    channel=beep.channel,
                    duration_s=beep.length_s,
                    interval_s=beep.interval_s,
                    deadline_ms=BEEP_DEADLINE_MS,
                    reason=describe(h, placed[h.track_id].side),
                    priority=audio_pb2.CUE_PRIORITY_URGENT if h.urgent else audio_pb2.CUE_PRIORITY_WARNING,
                ),
            )
        )
    both = sorted((c for c in cues if c[1].channel == audio_pb2.AUDIO_CHANNEL_BOTH), key=lambda c: c[0])
    if len(both) > 1:
        keep = both[0][1]
        keep.priority = max(c.priority for _, c in both)
        cues = [c for c in cues if c[1].channel != audio_pb2.AUDIO_CHANNEL_BOTH] + [both[0]]
    return [c for _, c in cues]


class BeepRhythm:
    """Beeps at once on news, and again at a period that depends on what is announced (see the module)."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self._urgent_by_bin: dict[Bin, bool] = {}
        self._announced_ns: dict[Bin, int] = {}  # when each bin was last among those announced
        self._last_ns = 0

    def due(self, targets: Sequence[BeepTarget], layout: Layout, now_ns: int) -> bool:
        p = self.profile
        before, now = self._urgent_by_bin, {(t.sector, t.band): t.hazard.urgent for t in targets}
        # A lateral bin announced a moment ago (then covered by a nearer or more frontal one) is not news when it
        # returns; anything returning ahead, or urgent, is.
        recent = {
            b
            for b, t in self._announced_ns.items()
            if now_ns - t < p.lateral_beep_period_s * NS and not is_frontal(layout, b[0])
        }
        self._urgent_by_bin = now
        self._announced_ns = {b: t for b, t in self._announced_ns.items() if b in recent} | dict.fromkeys(now, now_ns)
        if not now:
            return False
        news = any(
            (b not in before and b not in recent) or (urgent and not before.get(b, False)) for b, urgent in now.items()
        )
        # The fast rhythm while an urgent hazard closes in; one the user has stopped at (a kerb being probed) is not
        # news twice a second.
        closing = any(t.hazard.urgent and t.hazard.approaching for t in targets)
        period_s = (
            p.urgent_beep_period_s
            if closing
            else p.beep_period_s
            if any(now.values()) or any(is_frontal(layout, s) for s, _ in now)
            else p.lateral_beep_period_s
        )
        if news or now_ns - self._last_ns >= period_s * NS:
            self._last_ns = now_ns
            return True
        return False
