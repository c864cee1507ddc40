"""The guidance decision: inputs in (each with the monotonic time it arrived), cues out on every tick.

`Guidance` keeps the latest message of each input; `tick(now_ns)` fuses what is fresh into hazards, picks the
seed-002 beeps and at most one utterance (seed 004's order, the speech interval, only changes), adds the
direction beacon when due, and returns the cues, urgent first, stamped `now_ns`. Nothing here reads a clock,
so a walk replays identically. Call `tick` every 20-50 ms: the beacon is late by at most one tick period.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from services.guidance import commands
from services.guidance.beep_table import BEEP_TABLES
from services.guidance.commands import Category, Controls, Profile
from services.guidance.crossing import STANDING_MPS, CrossingDrill, crossing_announcement, kerb_traffic
from services.guidance.degraded import DEFAULT_INPUTS, InputHealth, InputSpec, Notice
from services.guidance.fusion import NS, Hazard, Tracker, fuse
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
    step_side,
    waypoint_text,
)
from services.guidance.walkable import WalkableGuide, beacon_correction_deg, named_by_segmentation
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.polar_grid import GRID_6X2, LAYOUTS
from wayfinder.domain.route_follower import FollowerError, RouteFollower
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2, sensors_pb2

# Routing's states (5 Hz) missed this long: the last route's own follower speaks for them.
ROUTING_SILENT_S = 1.0
POSE_FRESH_S = 1.0  # localization's poses (10 Hz) are this old at most when they say the walker stands


class Guidance:
    def __init__(
        self,
        profile: Profile | None = None,
        inputs: Sequence[InputSpec] = DEFAULT_INPUTS,
        start_ns: int | None = 0,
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
        self._crossing = CrossingDrill(self.profile)
        self._walkable = WalkableGuide()
        self._walkable_area: perception_pb2.WalkableArea | None = None
        # The route's follower, as routing runs it, on this host's poses: while routing's states stop (the backpack
        # out of reach), its states go on in their place, so the beacon and the turns go on along the last route.
        self._follower: RouteFollower | None = None
        self._routing_said_ns = 0  # when routing last sent a state or a route
        self._speed: tuple[int, float] | None = None  # (arrival, the walker's speed) of the last pose

    # -- inputs (messages with header.valid false carry nothing to trust and do not count as fresh) --------
    def inputs(self) -> dict[str, tuple[Callable[[Any, int], object], bool]]:
        """Each input topic (registry name), what takes it, and whether a warning may follow at once (obstacles
        and sonar) rather than at the next tick: as the service subscribes them and as replays feed them."""
        return {
            "depth.obstacles": (self.on_obstacles, True),
            "depth.grid": (self.on_grid, False),
            "detection.obstacles": (lambda msg, now_ns: self.on_obstacles(msg, now_ns, "detection"), True),
            "sonar.ranges": (self.on_sonar, True),
            "routing.guidance": (self.on_routing_state, False),
            "routing.route": (self.on_route, False),
            "localization.pose": (self.on_pose, False),
            "segmentation.walkable": (self.on_walkable, False),
        }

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

    def on_walkable(self, msg: perception_pb2.WalkableArea, now_ns: int) -> None:
        if msg.header.valid:
            self._walkable_area = msg
            self._health.message("segmentation", now_ns)

    def on_routing_state(self, msg: navigation_pb2.GuidanceState, now_ns: int) -> None:
        if msg.header.valid:
            self._routing_said_ns = now_ns
            self.on_route_state(msg, now_ns)

    def on_route(self, msg: navigation_pb2.Route, now_ns: int) -> None:
        try:
            self._follower = RouteFollower(msg)
        except FollowerError:
            self._follower = None  # no route (yet, or none found): routing says so
        self._routing_said_ns = now_ns  # its first state about this route is due: not to be stood in for yet

    def on_pose(self, msg: navigation_pb2.Pose, now_ns: int) -> None:
        if not msg.header.valid:
            return
        self._speed = (now_ns, msg.speed_mps)
        if self._follower is None:
            return
        state, _ = self._follower.update(msg, now_ns)
        routing_stopped = now_ns - self._routing_said_ns > ROUTING_SILENT_S * NS
        if routing_stopped:
            state.header.valid = True
            self.on_route_state(state, now_ns)

    def on_route_state(self, msg: navigation_pb2.GuidanceState, now_ns: int) -> None:
        """Where the walker is on the route: routing's state, or in its absence the last route's follower's."""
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
        """The input's producer lost its liveliness token. Not the position while the last route's follower goes on
        from this host's poses: without them it goes stale by itself."""
        if name == "position" and self._follower is not None:
            return
        self._health.lost(name)

    def on_input_back(self, name: str) -> None:
        self._health.back(name)

    def time_began(self, start_ns: int | None) -> None:
        """The startup grace runs from here (None: not yet): a simulation's first step, not the service's start."""
        self._health.time_began(start_ns)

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
        if self._crossing.at_kerb is not None:
            tracked = [kerb_traffic(h) for h in tracked]
        near = [h for h in tracked if h.range_m <= self.profile.warning_range_m or h.urgent]
        hazards = self.hazards = named_by_segmentation(near, self._fresh_walkable(now_ns))
        clear = self._crossing.update(self._state, hazards, now_ns, self._standing(now_ns))
        if clear is not None:
            self._speech.enqueue(
                Utterance(
                    "no vehicle seen", clear, audio_pb2.CUE_PRIORITY_NAVIGATION, Category.NAVIGATION, immediate=True
                )
            )
        road = self._walkable.road_warning(self._fresh_walkable(now_ns), now_ns, self._crossing.ahead)
        if road is not None:
            self._speech.enqueue(road)
        placed = self._holds.place(hazards, self.layout, now_ns)

        cues: list[audio_pb2.Cue] = []
        # At the crossing's kerb, once it has been said, the kerb is not beeped either: the user stands there on
        # purpose and listens for traffic, which a beep every second for as long as they wait would mask.
        kerb_known = self._crossing.kerb_known()
        targets = beep_targets(
            [
                (h, placed[h.track_id].bin)
                for h in hazards
                if self.controls.may_beep(h.urgent) and not (h.drop and kerb_known)
            ],
            self.layout,
        )
        if self._beeps.due(targets, self.layout, now_ns):
            cues += beep_cues(targets, placed, BEEP_TABLES[self.layout.name], self.profile.beep_smooth_rate, describe)
        said = self._speech.next(
            self._hazard_utterance(hazards, placed, targets, kerb_known, now_ns), self.controls, now_ns
        )
        if said is not None:
            cues.append(said.cue())
            if said.track is not None:
                self._crossing.said([h for h in hazards if h.track_id == said.track[0]])
        self._speech.forget_except({h.track_id for h in hazards})
        beacon = self._beacon_cue(now_ns)
        if beacon is not None:
            cues.append(beacon)
        for c in cues:
            c.header.stamp_ns = now_ns
        return sorted(cues, key=lambda c: -c.priority)

    def _hazard_utterance(
        self,
        hazards: list[Hazard],
        placed: dict[int, Placed],
        targets: list[BeepTarget],
        kerb_known: bool,
        now_ns: int,
    ) -> Utterance | None:
        """The first hazard in seed 004's order that may be spoken and has changed since it was last said.
        Candidates: urgent ones, the beeped ones, classified objects, head-level obstacles and drop-offs
        (a plain lateral obstruction is a beep, never a sentence)."""
        told = {t.hazard.track_id for t in targets}
        pool = [
            h for h in hazards if h.urgent or h.track_id in told or h.family != "obstruction" or h.head_level or h.drop
        ]
        for h in speech_order(pool):
            if not self.controls.may_speak(Category.URGENT_HAZARD if h.urgent else Category.HAZARD):
                continue
            if h.drop and kerb_known:
                continue  # standing at the kerb the user was told to stop at: said once, then only beeped
            where = placed[h.track_id]
            side = self._crossing.traffic_side(h, self._state)
            if side is not None:
                where = Placed(where.bin, side)
            if not self._speech.changed(h.track_id, hazard_place(h, where)):
                continue
            step_to = None if side is not None else step_side(h, self.profile.pass_side, hazards)
            text = hazard_text(h, where.side, step_to)
            return hazard_utterance(h, where, text, self._speech.new_urgent(h, text, now_ns))
        return None

    def _fresh_walkable(self, now_ns: int) -> perception_pb2.WalkableArea | None:
        return self._walkable_area if self._health.fresh("segmentation", now_ns) else None

    def _standing(self, now_ns: int) -> bool:
        """The last pose, fresh, says the walker stands still."""
        if self._speed is None or now_ns - self._speed[0] > POSE_FRESH_S * NS:
            return False
        return self._speed[1] < STANDING_MPS

    def _beacon_cue(self, now_ns: int) -> audio_pb2.Cue | None:
        s = self._state
        if s is None or s.arrived or not self._health.fresh("position", now_ns) or not self.controls.beacon_on:
            self._beacon.reset()
            return None
        if not self._beacon.due(now_ns, self.profile.beacon_period_s):
            return None
        cue = beacon_cue(s, self.profile)
        bend = beacon_correction_deg(self._fresh_walkable(now_ns), self._crossing.ahead)
        if cue is not None and bend:
            cue.azimuth_deg = wrap_deg(cue.azimuth_deg + bend)
            cue.reason += f"; bent {bend:+.0f} deg onto the walkable surface"
        return cue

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
        if self._crossing.announce_due(s, self._across_deg(s)):
            out.append(
                navigation(
                    crossing_announcement(crossing_text(s.next_instruction), s.next_instruction.traffic_from),
                    f"crossing at waypoint {s.next_instruction.waypoint_index}, {s.distance_to_instruction_m:.0f} m",
                    "crossing",
                    now_ns,
                )
            )
        return out

    def _across_deg(self, s: navigation_pb2.GuidanceState) -> float | None:
        """The route's heading over the crossing next in `s`, from the route routing sent."""
        f = self._follower
        if f is None or f.route.route_id != s.route_id:
            return None
        return f.leg_heading_deg(s.next_instruction.waypoint_index)


def _degraded(n: Notice) -> Utterance:
    # A lost (or recovered) sensor is said at once, not after the speech interval: the user must know now what
    # the warnings can still be trusted for.
    return Utterance(n.text, n.reason, n.priority, Category.DEGRADED, immediate=True)


def _answer(text: str, reason: str) -> Utterance:
    return Utterance(text, reason, audio_pb2.CUE_PRIORITY_INFO, Category.ANSWER, immediate=True)
