"""The guidance decision: inputs in (each with the monotonic time it arrived), cues out on every tick.

`Guidance` keeps the latest message of each input; `tick(now_ns)` fuses what is fresh into hazards, picks the
seed-002 beeps and at most one utterance (seed 004's order, the speech interval, only changes), adds the
direction beacon when due, and returns the cues, urgent first, stamped `now_ns`. Nothing here reads a clock,
so a walk replays identically. Call `tick` every 20-50 ms: the beacon is late by at most one tick period.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

from services.guidance import commands
from services.guidance.beep_table import BEEP_TABLES
from services.guidance.commands import Category, Controls, Profile
from services.guidance.degraded import DEFAULT_INPUTS, InputHealth, InputSpec, Notice
from services.guidance.fusion import Hazard, Tracker, fuse
from services.guidance.priority import BeepTarget, beep_targets, speech_order
from services.guidance.rhythm import BeepRhythm, BinHold, Clock, Placed, beacon_cue, beep_cues
from services.guidance.speech_policy import (
    SpeechPolicy,
    Utterance,
    crossing_text,
    describe,
    hazard_place,
    hazard_text,
    hazard_utterance,
    metres,
    navigation,
    waypoint_text,
)
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.polar_grid import GRID_6X2, LAYOUTS
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2, sensors_pb2

NS = 1_000_000_000
CROSSING_ADVICE = "stop at the kerb, then look left and right"
# The head swept twice this far within the scan's window: it looked both ways along the road, the camera (75 deg
# wide) seeing along it each way when the sweep is centred across the road.
LOOKED_ASIDE_DEG = 45.0
KERB_SEEN_M, KERB_SEEN_DEG = 2.5, 30.0  # a kerb or step down this near ahead: the user stands at it
AT_KERB_M = 3.0  # the crossing's waypoint this near, or within the position's uncertainty: the user is at its kerb


class Guidance:
    def __init__(
        self, profile: Profile | None = None, inputs: Sequence[InputSpec] = DEFAULT_INPUTS, start_ns: int = 0
    ) -> None:
        self.profile = profile or Profile()
        self.controls = Controls.of(self.profile)
        self.layout = GRID_6X2
        self.hazards: list[Hazard] = []  # as of the last tick
        self._health = InputHealth(inputs, start_ns)
        self._tracker = Tracker(self.profile)
        self._holds = BinHold(self.profile)
        self._beeps = BeepRhythm(self.profile)
        self._beacon = Clock()
        self._speech = SpeechPolicy(self.profile)
        self._obstacles: dict[str, perception_pb2.ObstacleList] = {}
        self._sonar: sensors_pb2.SonarRanges | None = None
        self._state: navigation_pb2.GuidanceState | None = None
        self._crossings_said: set[tuple[int, int]] = set()
        self._scan: CrossingScan | None = None

    # -- inputs (messages with header.valid false carry nothing to trust and do not count as fresh) --------
    def on_obstacles(self, msg: perception_pb2.ObstacleList, now_ns: int, input_name: str = "depth") -> None:
        """depth.obstacles as input "depth"; detection.obstacles as input "detection"."""
        if msg.header.valid:
            self._obstacles[input_name] = msg
            self._health.message(input_name, now_ns)

    def on_grid(self, msg: perception_pb2.ObstacleGrid, now_ns: int) -> None:
        """Only the layout is taken: the depth obstacles already carry the grid's bins."""
        if msg.layout in LAYOUTS:
            self.layout = LAYOUTS[msg.layout]

    def on_sonar(self, msg: sensors_pb2.SonarRanges, now_ns: int) -> None:
        if msg.header.valid:
            self._sonar = msg
            self._health.message("sonar", now_ns)

    def on_route_state(self, msg: navigation_pb2.GuidanceState, now_ns: int) -> None:
        if not msg.header.valid:
            return
        self._health.message("position", now_ns)
        previous, self._state = self._state, msg
        notice = self._health.position_accuracy(msg.h_accuracy_m, self.profile.position_warn_m)
        if notice is not None:
            self._speech.enqueue(_degraded(notice))
        for u in self._route_phrases(previous, msg, now_ns):
            self._speech.enqueue(u)
        if msg.arrived:
            self._health.expect("position", False)

    def on_command(self, msg: audio_pb2.UserCommand, now_ns: int) -> str | None:
        """Applies a user command; returns a one-line error for a malformed one (nothing changes then)."""
        result = commands.apply(self.controls, msg)
        self.controls = result.controls
        if result.repeat:
            last = self._speech.last
            self._speech.enqueue(
                _answer("nothing said yet", "repeat: history empty")
                if last is None
                else _answer(last.text, f"repeat: {last.reason}")
            )
        if result.answer:
            self._speech.enqueue(_answer(result.answer, f"command {audio_pb2.UserCommandKind.Name(msg.kind)}"))
        return result.error

    def on_input_lost(self, name: str) -> None:
        """The input's producer lost its liveliness token."""
        self._health.lost(name)

    def on_input_back(self, name: str) -> None:
        self._health.back(name)

    @property
    def history(self) -> list[tuple[int, str]]:
        """The last utterances, (stamp_ns, text), oldest first."""
        return list(self._speech.history)

    # -- decision --------------------------------------------------------------------------------------
    def tick(self, now_ns: int) -> list[audio_pb2.Cue]:
        for notice in self._health.update(now_ns):
            self._speech.enqueue(_degraded(notice))
        vision = [m for name, m in self._obstacles.items() if self._health.fresh(name, now_ns)]
        sonar = self._sonar if self._health.fresh("sonar", now_ns) else None
        tracked = self._tracker.update(fuse(vision, sonar), now_ns)
        hazards = self.hazards = [h for h in tracked if h.range_m <= self.profile.warning_range_m or h.urgent]
        self._crossing_scan(hazards, now_ns)
        placed = self._holds.place(hazards, self.layout, now_ns)

        cues: list[audio_pb2.Cue] = []
        targets = beep_targets(
            [(h, placed[h.track_id].bin) for h in hazards if self.controls.may_beep(h.urgent)], self.layout
        )
        if self._beeps.due(targets, self.layout, now_ns):
            cues += beep_cues(targets, placed, BEEP_TABLES[self.layout.name], self.profile.beep_smooth_rate, describe)
        said = self._speech.next(self._hazard_utterance(hazards, placed, targets, now_ns), self.controls, now_ns)
        if said is not None:
            cues.append(said.cue())
            kerb = self._kerb_scan()
            if kerb is not None and said.track is not None:
                kerb.kerb_said |= any(h.drop and h.track_id == said.track[0] for h in hazards)
        self._speech.forget_except({h.track_id for h in hazards})
        beacon = self._beacon_cue(now_ns)
        if beacon is not None:
            cues.append(beacon)
        for c in cues:
            c.header.stamp_ns = now_ns
        return sorted(cues, key=lambda c: -c.priority)

    def _hazard_utterance(
        self, hazards: list[Hazard], placed: dict[int, Placed], targets: list[BeepTarget], now_ns: int
    ) -> Utterance | None:
        """The first hazard in seed 004's order that may be spoken and has changed since it was last said.
        Candidates: urgent ones, the beeped ones, classified objects, head-level obstacles and drop-offs
        (a plain lateral obstruction is a beep, never a sentence)."""
        told = {t.hazard.track_id for t in targets}
        pool = [
            h for h in hazards if h.urgent or h.track_id in told or h.family != "obstruction" or h.head_level or h.drop
        ]
        kerb = self._kerb_scan()
        for h in speech_order(pool):
            if not self.controls.may_speak(Category.URGENT_HAZARD if h.urgent else Category.HAZARD):
                continue
            if h.drop and kerb is not None and kerb.kerb_said:
                continue  # standing at the kerb the user was told to stop at: said once, then only beeped
            where = placed[h.track_id]
            if not self._speech.changed(h.track_id, hazard_place(h, where)):
                continue
            return hazard_utterance(h, where, self._speech.new_urgent(h, hazard_text(h, where.side), now_ns))
        return None

    def _beacon_cue(self, now_ns: int) -> audio_pb2.Cue | None:
        s = self._state
        if s is None or s.arrived or not self._health.fresh("position", now_ns) or not self.controls.beacon_on:
            self._beacon.reset()
            return None
        return beacon_cue(s, self.profile) if self._beacon.due(now_ns, self.profile.beacon_period_s) else None

    def _route_phrases(
        self, prev: navigation_pb2.GuidanceState | None, s: navigation_pb2.GuidanceState, now_ns: int
    ) -> list[Utterance]:
        """Seed 001's verbal phrases: a route, each waypoint (turn and distance to the next), crossings
        (type, whether the signal sounds), arrival; and leaving or rejoining the route."""
        out: list[Utterance] = []
        new_route = prev is None or s.route_id != prev.route_id
        where = (
            f"next waypoint {s.next_waypoint_index} at {s.distance_to_waypoint_m:.0f} m, "
            f"{s.relative_bearing_deg:+.0f} deg"
        )
        if s.arrived:
            if prev is None or new_route or not prev.arrived:
                out.append(navigation("you have arrived", f"route {s.route_id} arrived", "arrival", now_ns))
            return out
        if prev is None or new_route:
            start = "new route" if prev is not None and prev.route_id else "route ready"
            out.append(
                navigation(
                    f"{start}, {metres(s.distance_remaining_m)}; {waypoint_text(s)}",
                    f"route {s.route_id}: {s.distance_remaining_m:.0f} m; {where}",
                    "route",
                    now_ns,
                )
            )
        else:
            if s.next_waypoint_index > prev.next_waypoint_index:
                out.append(
                    navigation(
                        waypoint_text(s), f"waypoint {prev.next_waypoint_index} reached; {where}", "waypoint", now_ns
                    )
                )
            if prev.on_route != s.on_route:
                text = "back on route" if s.on_route else f"off route by {metres(s.off_route_distance_m)}"
                out.append(navigation(text, f"off route {s.off_route_distance_m:.1f} m", "route status", now_ns))
        crossing = (s.route_id, s.next_instruction.waypoint_index)
        if (
            s.next_instruction.kind == navigation_pb2.INSTRUCTION_KIND_CROSSING
            and crossing not in self._crossings_said
            # Within the announcement distance, or possibly so: a position 8 m behind would tell it at the kerb.
            and s.distance_to_instruction_m <= self.profile.crossing_announce_m + s.h_accuracy_m
        ):
            self._crossings_said.add(crossing)
            self._scan = CrossingScan(crossing)
            out.append(
                navigation(
                    f"{crossing_text(s.next_instruction)}: {CROSSING_ADVICE}",
                    f"crossing at waypoint {crossing[1]}, {s.distance_to_instruction_m:.0f} m",
                    "crossing",
                    now_ns,
                )
            )
        return out

    def _reached_kerb(self, s: navigation_pb2.GuidanceState, hazards: list[Hazard]) -> bool:
        """At the announced crossing's kerb: its waypoint within AT_KERB_M or the position's accuracy, or a kerb
        seen just ahead while the crossing may be near (a position 10 m behind the truth, its accuracy saying 4 m,
        was seen at a zebra's kerb)."""
        if s.distance_to_instruction_m <= max(AT_KERB_M, s.h_accuracy_m):
            return True
        near = s.distance_to_instruction_m <= self.profile.crossing_announce_m + s.h_accuracy_m
        return near and any(
            h.drop and h.range_m <= KERB_SEEN_M and abs(h.bearing_deg) <= KERB_SEEN_DEG for h in hazards
        )

    def _kerb_scan(self) -> CrossingScan | None:
        """The scan of the crossing at whose kerb the user stands, if any."""
        scan = self._scan
        return scan if scan is not None and scan.at_kerb_ns is not None else None

    def _crossing_scan(self, hazards: list[Hazard], now_ns: int) -> None:
        """At the kerb of an announced crossing: once the head has swept both ways within `crossing_scan_s` and
        nothing (vehicle or cyclist) has approached for that long, "no vehicle seen" (what the system saw, never
        that it is safe). A user who does not turn their head is never told it."""
        scan, s = self._scan, self._state
        if scan is None or s is None:
            return
        if (s.route_id, s.next_instruction.waypoint_index) != scan.crossing:
            self._scan = None  # crossed or re-routed
            return
        if scan.at_kerb_ns is None:
            if not self._reached_kerb(s, hazards):
                return
            scan.at_kerb_ns = now_ns  # from here until the crossing is behind: the scan takes the kerb out of view
        heading = s.bearing_to_waypoint_deg - s.relative_bearing_deg  # the head's, as localization gives it
        window_ns = self.profile.crossing_scan_s * NS
        if scan.headings:
            heading = scan.headings[-1][1] + wrap_deg(heading - scan.headings[-1][1])
        scan.headings.append((now_ns, heading))
        while now_ns - scan.headings[0][0] > window_ns:
            scan.headings.popleft()
        if any(h.approaching and h.family in ("vehicle", "bicycle") for h in hazards):
            scan.vehicle_ns, scan.cleared = now_ns, False  # a clear said before this one no longer holds
        quiet = now_ns - max(scan.at_kerb_ns, scan.vehicle_ns) >= window_ns
        turns = [h for _, h in scan.headings]
        looked = max(turns) - min(turns) >= 2 * LOOKED_ASIDE_DEG
        if quiet and looked and not scan.cleared:
            self._speech.enqueue(
                Utterance(
                    "no vehicle seen",
                    f"crossing {scan.crossing[1]}: looked both ways, none approaching in {window_ns / NS:g} s",
                    audio_pb2.CUE_PRIORITY_NAVIGATION,
                    Category.NAVIGATION,
                    immediate=True,
                )
            )
            scan.cleared = True  # once; the scan stays until the crossing is behind (the kerb said once)


@dataclass
class CrossingScan:
    crossing: tuple[int, int]  # route id, waypoint index
    at_kerb_ns: int | None = None
    headings: deque[tuple[int, float]] = field(default_factory=deque)  # the head's (unwrapped) in the window
    vehicle_ns: int = 0
    cleared: bool = False  # "no vehicle seen" said, and no vehicle approaching since
    kerb_said: bool = False  # a kerb or drop ahead was said while standing here
    # (the head's scan takes it out of view and back: a new track each time, not news)


def _degraded(n: Notice) -> Utterance:
    # A lost (or recovered) sensor is said at once, not after the speech interval: the user must know now what
    # the warnings can still be trusted for.
    return Utterance(n.text, n.reason, n.priority, Category.DEGRADED, immediate=True)


def _answer(text: str, reason: str) -> Utterance:
    return Utterance(text, reason, audio_pb2.CUE_PRIORITY_INFO, Category.ANSWER, immediate=True)
