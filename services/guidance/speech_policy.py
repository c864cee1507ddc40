"""What is said and when: the phrases, and the rule that speech comes no more often than every
`speech_interval_s` (seed 004) except a new urgent hazard, the urgent "all obstacle sensors lost", and answers
to the user's commands (asked for, so they neither wait nor make others wait).

Only changes are spoken: a hazard is said again only when its side or urgency changes (or, for a non-urgent
one, whose phrase gives the distance, its held bin). A new urgent hazard is one whose track was not urgent when
last spoken (not the same phrase as the last urgent one within the interval, and, under a second after another
urgent one, only if it ranks higher in seed 004's order). Navigation phrases wait in a
queue (a newer one of the same key replaces the older, and they expire: a late "turn right" misleads);
degraded-mode messages wait without expiring. When several are ready: urgent hazards, degraded-mode messages,
answers, navigation, then non-urgent hazards (which also beep); by cue priority, then oldest, within each.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

from services.guidance.commands import Category, Controls, Profile
from services.guidance.fusion import NS, Hazard
from services.guidance.priority import rank
from services.guidance.rhythm import Placed
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2

URGENT_SPEECH_DEADLINE_MS = 2000
SPEECH_DEADLINE_MS = 3000
NAVIGATION_PHRASE_TTL_S = 6.0
URGENT_GAP_S = 1.0  # about as long as "urgent vehicle ahead" takes to say
HISTORY_LENGTH = 20
HEAD_ON_M = 0.3  # a mover this near the user's line comes straight at them: passed on the profile's side
# A head-on mover whose closest approach is at least this far passes clear (two bodies and a cane's sweep): the user
# is told it comes, not to step. A step has its own risks the camera cannot see: on crowded_walkway a cyclist
# overtaking from behind, 1.2 m to the right, hit the walker who had stepped right for someone passing at 1.7 m.
STEP_NEEDED_M = 1.0
# What stands this near, this far round to a side, leaves no room to step to there (a drop-off: a little farther).
BESIDE_DEG, BESIDE_M, BESIDE_DROP_M = (20.0, 120.0), 1.2, 2.0

_WORDS = {
    perception_pb2.OBSTACLE_CLASS_VEHICLE: "vehicle",
    perception_pb2.OBSTACLE_CLASS_BICYCLE: "bicycle",
    perception_pb2.OBSTACLE_CLASS_PERSON: "person",
    perception_pb2.OBSTACLE_CLASS_ANIMAL: "animal",
    perception_pb2.OBSTACLE_CLASS_POLE: "pole",
    perception_pb2.OBSTACLE_CLASS_WALL: "wall",
    perception_pb2.OBSTACLE_CLASS_DROP_OFF: "drop-off",
    perception_pb2.OBSTACLE_CLASS_KERB: "kerb",
    perception_pb2.OBSTACLE_CLASS_STEPS: "steps",
}
_SIDE_CHANNEL = {
    "left": audio_pb2.AUDIO_CHANNEL_LEFT,
    "right": audio_pb2.AUDIO_CHANNEL_RIGHT,
    "ahead": audio_pb2.AUDIO_CHANNEL_BOTH,
}
_RANGE_FROM = {"sonar": "range from sonar", "vision": "range from camera", "default": "no range, taken as 5 m"}
# Which utterance goes first: a sentence about a non-urgent hazard (it also beeps) waits for navigation's.
_SELECTION = {
    Category.URGENT_HAZARD: 4,
    Category.DEGRADED: 3,
    Category.ANSWER: 2,
    Category.NAVIGATION: 1,
    Category.HAZARD: 0,
}
_CROSSINGS = {
    "traffic_signals": "crossing with lights",
    "uncontrolled": "uncontrolled crossing, take care",
    "zebra": "zebra crossing",
    "marked": "marked crossing",
    "unmarked": "unmarked crossing, take care",
}


def hazard_word(h: Hazard) -> str:
    if h.head_level:
        return "head-level obstacle"
    if h.height_band == perception_pb2.HEIGHT_BAND_NEGATIVE and h.obstacle_class not in _WORDS:
        return "drop-off"
    return _WORDS.get(h.obstacle_class, h.seen_as or "obstacle")


def describe(h: Hazard, side: str) -> str:
    """The reason a cue carries ("explain why"), e.g. "person ahead 1.4 m, approaching 1.1 m/s, ..."."""
    parts = [f"{hazard_word(h)} {side} {h.range_m:.1f} m"]
    if h.approaching:
        speed = h.closing_mps is not None and h.closing_mps > 0
        parts.append("approaching" + (f" {h.closing_mps:.1f} m/s" if speed else ""))
    elif h.departing:
        parts.append("departing")
    if h.ttc_s is not None:
        parts.append(f"collision in {h.ttc_s:.1f} s")
    if h.urgent:
        parts.append("urgent")
    parts.append(_RANGE_FROM[h.range_source])
    return ", ".join(parts)


def metres(d_m: float) -> str:
    if d_m >= 1000:
        return f"{d_m / 1000:.1f} kilometres"
    n = round(d_m) if d_m < 20 else 5 * round(d_m / 5)
    return "1 metre" if n == 1 else f"{n:.0f} metres"


def turn_words(relative_deg: float) -> str:
    a, side = abs(relative_deg), "right" if relative_deg > 0 else "left"
    return "straight on" if a < 20 else f"bear {side}" if a < 60 else f"turn {side}" if a < 150 else "turn around"


def hazard_text(h: Hazard, side: str, step_to: str | None = None) -> str:
    """`step_to`: the side to step to from a mover coming head-on (None at a crossing's kerb: there one waits)."""
    if h.urgent and h.ttc_s is not None and h.closest_s is not None:
        # A mover on a collision course: where it comes from and what to do; never "safe" when it has gone.
        if side == "ahead" and step_to is not None:
            # Coming along the user's own way, as a person looking at their phone: waiting is being walked into.
            if h.closest_m is not None and h.closest_m >= STEP_NEEDED_M:
                return f"{hazard_word(h)} approaching ahead"
            return f"{hazard_word(h)} approaching ahead, step {step_to}"
        return f"{hazard_word(h)} approaching {'ahead' if side == 'ahead' else f'from the {side}'}, wait"
    where = "ahead" if side == "ahead" else f"on the {side}"
    return f"urgent {hazard_word(h)} {where}" if h.urgent else f"{hazard_word(h)} {where}, {metres(h.range_m)}"


def step_side(h: Hazard, pass_side: str, others: Sequence[Hazard]) -> str:
    """Away from the side a head-on mover comes on, `pass_side` when it comes straight at the user; the other side
    when something stands within reach on that one (a wall, a bin, the kerb's drop) and not on the other."""
    lateral_m = h.range_m * math.sin(math.radians(h.bearing_deg))
    first = pass_side if abs(lateral_m) < HEAD_ON_M else "left" if lateral_m > 0 else "right"
    other = "left" if first == "right" else "right"
    blocked = {side for side in ("left", "right") for o in others if o.track_id != h.track_id and _beside(o, side)}
    return other if first in blocked and other not in blocked else first


def _beside(h: Hazard, side: str) -> bool:
    sign = 1.0 if side == "right" else -1.0
    return BESIDE_DEG[0] <= sign * h.bearing_deg <= BESIDE_DEG[1] and h.range_m <= (
        BESIDE_DROP_M if h.drop else BESIDE_M
    )


def waypoint_text(state: navigation_pb2.GuidanceState) -> str:
    street = state.next_instruction.street_name
    return f"{turn_words(state.relative_bearing_deg)}, {metres(state.distance_to_waypoint_m)}" + (
        f", {street}" if street else ""
    )


def crossing_text(instruction: navigation_pb2.Instruction) -> str:
    kind = instruction.crossing_type
    text = _CROSSINGS.get(kind, f"{kind.replace('_', ' ')} crossing" if kind else "crossing")
    signals = [s for s, on in (("sounds", instruction.signal_sound), ("vibrates", instruction.signal_vibration)) if on]
    if signals:
        text += ", signal " + " and ".join(signals)
    elif kind == "traffic_signals":
        text += ", signal silent"
    return text + (", tactile paving" if instruction.tactile_paving else "")


@dataclass(frozen=True)
class Utterance:
    text: str
    reason: str
    priority: int  # audio_pb2.CuePriority
    category: Category
    immediate: bool = False  # may come sooner than the speech interval
    azimuth_deg: float = 0.0
    distance_m: float = 0.0
    channel: int = audio_pb2.AUDIO_CHANNEL_BOTH
    key: str = ""  # a queued phrase with the same key replaces this one
    expires_ns: int | None = None
    track: tuple[int, tuple[object, ...]] | None = None  # hazards: (track id, place when said)
    rank: int = 0  # hazards: seed 004 Table 2 order

    def cue(self) -> audio_pb2.Cue:
        urgent = self.priority == audio_pb2.CUE_PRIORITY_URGENT
        return audio_pb2.Cue(
            kind=audio_pb2.CUE_KIND_SPEECH,
            priority=self.priority,
            text=self.text,
            reason=self.reason,
            azimuth_deg=self.azimuth_deg,
            distance_m=self.distance_m,
            channel=self.channel,
            deadline_ms=URGENT_SPEECH_DEADLINE_MS if urgent else SPEECH_DEADLINE_MS,
        )


def hazard_place(h: Hazard, where: Placed) -> tuple[object, ...]:
    """What must change for a hazard to be said again: its side or urgency, and for a non-urgent one (whose
    phrase gives the distance) its held bin; urgency last."""
    return (None if h.urgent else where.bin, where.side, h.urgent)


def hazard_utterance(h: Hazard, where: Placed, text: str, immediate: bool) -> Utterance:
    """Seed 004's phrase (`text`, from hazard_text), stereo-encoded by side (left ear, right ear, both for
    ahead)."""
    return Utterance(
        text,
        describe(h, where.side),
        audio_pb2.CUE_PRIORITY_URGENT if h.urgent else audio_pb2.CUE_PRIORITY_WARNING,
        Category.URGENT_HAZARD if h.urgent else Category.HAZARD,
        immediate=immediate,
        azimuth_deg=h.bearing_deg,
        distance_m=h.range_m,
        channel=_SIDE_CHANNEL[where.side],
        track=(h.track_id, hazard_place(h, where)),
        rank=rank(h),
    )


def navigation(text: str, reason: str, key: str, now_ns: int) -> Utterance:
    return Utterance(
        text,
        reason,
        audio_pb2.CUE_PRIORITY_NAVIGATION,
        Category.NAVIGATION,
        key=key,
        expires_ns=now_ns + int(NAVIGATION_PHRASE_TTL_S * NS),
    )


class SpeechPolicy:
    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self._queue: list[Utterance] = []
        self._last_ns: int | None = None
        self._spoken: dict[int, tuple[object, ...]] = {}  # track id -> place (…, urgent) when last said
        self._last_urgent: tuple[str, int, int] | None = None  # text, rank, when
        self.last: Utterance | None = None  # what "repeat" says again (answers are not repeated)
        self.history: deque[tuple[int, str]] = deque(maxlen=HISTORY_LENGTH)

    def enqueue(self, u: Utterance) -> None:
        self._queue = [q for q in self._queue if not (u.key and q.key == u.key)] + [u]

    def changed(self, track_id: int, place: tuple[object, ...]) -> bool:
        return self._spoken.get(track_id) != place

    def new_urgent(self, h: Hazard, text: str, now_ns: int) -> bool:
        """Urgent now and not when last said; not the phrase of the last urgent utterance within the interval,
        and not less important than one said under URGENT_GAP_S ago (a burst would be unintelligible)."""
        before = self._spoken.get(h.track_id)
        if not h.urgent or (before is not None and before[-1]):
            return False
        if self._last_urgent is None:
            return True
        last_text, last_rank, last_ns = self._last_urgent
        if last_text == text and now_ns - last_ns < self.profile.speech_interval_s * NS:
            return False
        return not (rank(h) >= last_rank and now_ns - last_ns < URGENT_GAP_S * NS)

    def forget_except(self, track_ids: set[int]) -> None:
        for tid in set(self._spoken) - track_ids:
            del self._spoken[tid]

    def next(self, hazard: Utterance | None, controls: Controls, now_ns: int) -> Utterance | None:
        """At most one utterance for this tick."""
        self._queue = [
            u
            for u in self._queue
            if (u.expires_ns is None or now_ns <= u.expires_ns) and controls.may_speak(u.category)
        ]
        pool = self._queue + ([hazard] if hazard is not None and controls.may_speak(hazard.category) else [])
        spacing = self._last_ns is not None and now_ns - self._last_ns < self.profile.speech_interval_s * NS
        ready = [u for u in pool if u.immediate] if spacing else pool
        if not ready:
            return None
        best = max(ready, key=lambda u: (_SELECTION[u.category], u.priority, -pool.index(u)))
        if best in self._queue:
            self._queue.remove(best)
        self.history.append((now_ns, best.text))
        if best.category is not Category.ANSWER:  # answers are asked for: they neither wait nor make others wait
            self._last_ns = now_ns
            self.last = best
        if best.track is not None:
            self._spoken[best.track[0]] = best.track[1]
            if best.priority == audio_pb2.CUE_PRIORITY_URGENT:
                self._last_urgent = (best.text, best.rank, now_ns)
        return best
