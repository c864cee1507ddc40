"""Route following (issue 6 item 6): from successive poses, the next waypoint, the great-circle bearing to it
(seed 001 eq. 1) and its direction relative to the user's heading, distances to it and to the end; waypoints
count as reached within a radius that grows with the position's uncertainty, or when passed along the route; a
crossing's far kerb only once the user has walked over the crossing (wayfinder/domain/crossing_progress.py).
Events for what the user should hear: an instruction ahead (turn, crossing with its type and signal, side of
street change, steps) once far and once near, arrival, and leaving the route. Off-route needs the distance
from the route to exceed a hard limit, or a soft one while the user walks away from the route (the signed offset
grew by metres, facing well off the route's direction), for a couple of seconds: the GNSS's slowly wandering
error hardly changes the offset over seconds, so a side street is noticed within ~10 s even when the estimate
started on the far side of the route, while one GNSS jump, damped by the position filter, is not."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from enum import Enum

from wayfinder.domain.crossing_progress import CrossingLeg, CrossingProgress
from wayfinder.domain.geo import LocalFrame, heading_of, wrap_deg
from wayfinder.domain.route_line import RouteLine, initial_bearing_deg
from wayfinder.msgs import navigation_pb2

CROSSING_SPAN_MAX_M = 30.0  # a crossing's waypoint and the next one this near: its near and far kerbs


class FollowerError(ValueError):
    """A route that cannot be followed (not found, too short, bad instruction index)."""


class Stage(Enum):
    AHEAD = "ahead"
    NOW = "now"


@dataclass(frozen=True)
class WaypointReached:
    index: int
    passed: bool  # reached by passing it along the route rather than by coming within the radius


@dataclass(frozen=True)
class InstructionAhead:
    instruction: navigation_pb2.Instruction  # kind, turn_deg, crossing_type, signal_sound, street_name ...
    distance_m: float  # along the route
    stage: Stage


@dataclass(frozen=True)
class Arrived:
    distance_m: float  # from the final waypoint


@dataclass(frozen=True)
class OffRoute:
    distance_m: float
    request: navigation_pb2.RouteRequest  # from here to the route's destination


@dataclass(frozen=True)
class BackOnRoute:
    distance_m: float


Event = WaypointReached | InstructionAhead | Arrived | OffRoute | BackOnRoute


@dataclass(frozen=True)
class FollowerConfig:
    reach_min_m: float = 3.0
    reach_sigmas: float = 1.5
    ahead_m: float = 30.0
    now_m: float = 8.0
    off_hard_m: float = 15.0
    off_hard_sigmas: float = 2.5
    off_soft_m: float = 3.0  # or beyond this and 0.7 h_accuracy ...
    off_soft_sigmas: float = 0.7
    away_m: float = 3.0  # ... after moving this far away from the route over away_window_s
    away_window_s: float = 4.0
    away_turn_deg: float = 35.0  # ... and the user faces this far from the route's direction (smoothed)
    heading_tau_s: float = 2.0
    off_hold_s: float = 2.0
    back_hold_s: float = 3.0
    reroute_every_s: float = 30.0  # repeat the request while still off the route
    lookahead_m: float = 50.0


@dataclass
class _OffRouteTracker:
    history: deque[tuple[int, float]] = field(default_factory=deque)
    facing: tuple[float, float] | None = None  # smoothed (sin, cos) of the user's heading
    since_ns: int | None = None
    back_since_ns: int | None = None
    requested_ns: int | None = None
    off: bool = False


class RouteFollower:
    def __init__(self, route: navigation_pb2.Route, config: FollowerConfig | None = None) -> None:
        if not route.found:
            raise FollowerError(f"no route to follow: {route.error or 'not found'}")
        if len(route.waypoints) < 2:
            raise FollowerError(f"a route needs at least two waypoints, this one has {len(route.waypoints)}")
        n = len(route.waypoints)
        bad = [i.waypoint_index for i in route.instructions if i.waypoint_index >= n]
        if bad:
            raise FollowerError(f"instruction at waypoint {bad[0]} of a route with {n} waypoints")
        self.cfg = config or FollowerConfig()
        self.route = route
        points = [(w.position.latitude_deg, w.position.longitude_deg) for w in route.waypoints]
        self.frame = LocalFrame(*points[0])
        self.line = RouteLine(self.frame, points)
        self.instructions = sorted(route.instructions, key=lambda i: i.waypoint_index)
        self._stage = [0] * len(self.instructions)  # 0 none, 1 ahead announced, 2 now announced or passed
        self._crossings = CrossingProgress(
            [
                CrossingLeg(i.waypoint_index, self._at_m(i.waypoint_index), self._end_m(i), heading)
                for i in self.instructions
                if self._end_m(i) > self._at_m(i.waypoint_index)
                and (heading := self.leg_heading_deg(i.waypoint_index)) is not None
            ]
        )
        self.next_index = 0
        self.along_m = 0.0
        self.arrived = False
        self._off = _OffRouteTracker()

    def update(self, pose: navigation_pb2.Pose, stamp_ns: int) -> tuple[navigation_pb2.GuidanceState, list[Event]]:
        """One pose (the filtered position, not the map-matched one): the guidance state and what happened."""
        cfg, line = self.cfg, self.line
        lat, lon = pose.position.latitude_deg, pose.position.longitude_deg
        x, y = self.frame.to_xy(lat, lon)
        h_acc = max(pose.h_accuracy_m, 0.0)
        soft = max(cfg.off_soft_m, cfg.off_soft_sigmas * h_acc)
        hard = max(cfg.off_hard_m, cfg.off_hard_sigmas * h_acc)
        events: list[Event] = []
        anywhere = line.project(x, y)
        if not self.arrived:
            last = int(line.cum_m.searchsorted(line.cum_m[self.next_index] + cfg.lookahead_m))
            progress = line.project(x, y, self.next_index - 2, last)
            if progress.cross_m > soft >= anywhere.cross_m and anywhere.along_m > progress.along_m:
                progress = anywhere  # a shortcut onto a later part of the route
            # Past a crossing only once walked across: a fix as uncertain as half the street lies near either side.
            self._crossings.walk(progress.along_m, self._reach_m(h_acc), pose.speed_mps, pose.heading_deg, stamp_ns)
            self.along_m = self._crossings.limit(progress.along_m)
            events += self._instructions()
            events += self._waypoints(x, y, h_acc, anywhere.cross_m <= hard and not self._off.off)
            seg = self.line.xy[anywhere.segment + 1] - self.line.xy[anywhere.segment]
            turned = abs(wrap_deg(self._facing(pose.heading_deg, stamp_ns) - heading_of(*seg)))
            events += self._off_route(anywhere.offset_m, turned, soft, hard, stamp_ns, lat, lon)
        return self._state(pose, stamp_ns, x, y, anywhere.cross_m), events

    def _waypoints(self, x: float, y: float, h_acc: float, on_route: bool) -> list[Event]:
        events: list[Event] = []
        radius = self._reach_m(h_acc)
        last = len(self.line.points) - 1
        while not self.arrived and not self._crossings.holds(self.next_index):
            wx, wy = self.line.xy[self.next_index]
            distance = math.hypot(wx - x, wy - y)
            passed = on_route and self.along_m >= self.line.cum_m[self.next_index] and distance > radius
            if distance > radius and not passed:
                break
            events.append(WaypointReached(self.next_index, passed))
            if self.next_index == last:
                self.arrived = True
                events.append(Arrived(distance))
            else:
                self.next_index += 1
        return events

    def _instructions(self) -> list[Event]:
        events: list[Event] = []
        for k, ins in enumerate(self.instructions):
            ahead = self._at_m(ins.waypoint_index) - self.along_m
            if self._stage[k] == 2:
                continue
            if self._end_m(ins) - self.along_m < -self.cfg.now_m:
                self._stage[k] = 2  # well behind: passed without a word (joined the route past it)
            elif ahead <= self.cfg.now_m:
                self._stage[k] = 2
                events.append(InstructionAhead(ins, max(ahead, 0.0), Stage.NOW))
            elif ahead <= self.cfg.ahead_m and self._stage[k] == 0:
                self._stage[k] = 1
                events.append(InstructionAhead(ins, ahead, Stage.AHEAD))
        return events

    def _facing(self, heading_deg: float, stamp_ns: int) -> float:
        off, h = self._off, math.radians(heading_deg)
        last_ns = off.history[-1][0] if off.history else stamp_ns
        k = min(1.0, (stamp_ns - last_ns) / 1e9 / self.cfg.heading_tau_s)
        s, c = off.facing or (math.sin(h), math.cos(h))
        off.facing = (s + k * (math.sin(h) - s), c + k * (math.cos(h) - c))
        return heading_of(*off.facing)

    def _off_route(
        self, offset_m: float, turned_deg: float, soft: float, hard: float, stamp_ns: int, lat: float, lon: float
    ) -> list[Event]:
        cfg, off = self.cfg, self._off
        off.history.append((stamp_ns, offset_m))
        while stamp_ns - off.history[0][0] > cfg.away_window_s * 1e9:
            off.history.popleft()
        span_s = (stamp_ns - off.history[0][0]) / 1e9
        cross_m = abs(offset_m)
        # Growth of the distance, whatever the side: past the end of a segment (a missed turn, walking straight on
        # where the route bends) the side flickers while the distance grows.
        away = cross_m - abs(off.history[0][1]) if span_s >= 0.75 * cfg.away_window_s else 0.0
        if cross_m > hard or (cross_m > soft and away >= cfg.away_m and turned_deg >= cfg.away_turn_deg):
            off.since_ns = stamp_ns if off.since_ns is None else off.since_ns
        else:
            off.since_ns = None
        if off.off:
            back = cross_m < 0.8 * soft
            off.back_since_ns = None if not back else stamp_ns if off.back_since_ns is None else off.back_since_ns
            if off.back_since_ns is not None and stamp_ns - off.back_since_ns >= cfg.back_hold_s * 1e9:
                off.off, off.since_ns, off.requested_ns = False, None, None
                return [BackOnRoute(cross_m)]
        due = off.requested_ns is None or stamp_ns - off.requested_ns >= cfg.reroute_every_s * 1e9
        if off.since_ns is not None and stamp_ns - off.since_ns >= cfg.off_hold_s * 1e9 and due:
            off.off, off.requested_ns, off.back_since_ns = True, stamp_ns, None
            return [OffRoute(cross_m, self._request(lat, lon))]
        return []

    def _request(self, lat: float, lon: float) -> navigation_pb2.RouteRequest:
        req = navigation_pb2.RouteRequest()
        req.origin.latitude_deg, req.origin.longitude_deg = lat, lon
        req.destination.CopyFrom(self.route.waypoints[-1].position)
        return req

    def upcoming_instruction(self, h_accuracy_m: float = 0.0) -> navigation_pb2.Instruction | None:
        """The first instruction not yet behind the user: passed by more than the position's accuracy (1 m at
        least), as a user waiting at a crossing's kerb is while the estimate wanders. A crossing is behind only
        past its far end (the next waypoint, when within CROSSING_SPAN_MAX_M)."""
        for ins in self.instructions:
            if self._end_m(ins) >= self.along_m - max(1.0, h_accuracy_m):
                return ins
        return None

    def leg_heading_deg(self, waypoint_index: int) -> float | None:
        """The route's heading from a waypoint to the next: at a crossing's waypoint, across the road."""
        xy = self.line.xy
        if not 0 <= waypoint_index < len(xy) - 1:
            return None
        (x0, y0), (x1, y1) = xy[waypoint_index], xy[waypoint_index + 1]
        return heading_of(float(x1 - x0), float(y1 - y0))

    def _reach_m(self, h_accuracy_m: float) -> float:
        return max(self.cfg.reach_min_m, self.cfg.reach_sigmas * h_accuracy_m)

    def _at_m(self, waypoint_index: int) -> float:
        return float(self.line.cum_m[waypoint_index])

    def _end_m(self, ins: navigation_pb2.Instruction) -> float:
        at = self._at_m(ins.waypoint_index)
        if ins.kind != navigation_pb2.INSTRUCTION_KIND_CROSSING or ins.waypoint_index + 1 >= len(self.line.cum_m):
            return at
        far = float(self.line.cum_m[ins.waypoint_index + 1])
        return far if far - at <= CROSSING_SPAN_MAX_M else at

    def _state(
        self, pose: navigation_pb2.Pose, stamp_ns: int, x: float, y: float, cross_m: float
    ) -> navigation_pb2.GuidanceState:
        wp = self.route.waypoints[self.next_index].position
        wx, wy = self.line.xy[self.next_index]
        distance = math.hypot(wx - x, wy - y)
        bearing = initial_bearing_deg(
            pose.position.latitude_deg, pose.position.longitude_deg, wp.latitude_deg, wp.longitude_deg
        )
        remaining = 0.0 if self.arrived else distance + self.line.length_m - float(self.line.cum_m[self.next_index])
        msg = navigation_pb2.GuidanceState(
            route_id=self.route.route_id,
            next_waypoint_index=self.next_index,
            distance_to_waypoint_m=distance,
            bearing_to_waypoint_deg=bearing,
            relative_bearing_deg=wrap_deg(bearing - pose.heading_deg),
            distance_remaining_m=remaining,
            on_route=not self._off.off,
            off_route_distance_m=cross_m,
            arrived=self.arrived,
            h_accuracy_m=pose.h_accuracy_m,
            heading_accuracy_deg=pose.heading_accuracy_deg,
        )
        msg.header.stamp_ns, msg.header.frame_id, msg.header.valid = stamp_ns, "wgs84", True
        upcoming = None if self.arrived else self.upcoming_instruction(pose.h_accuracy_m)
        if upcoming is not None:
            msg.next_instruction.CopyFrom(upcoming)
            ix, iy = self.line.xy[upcoming.waypoint_index]
            msg.distance_to_instruction_m = math.hypot(ix - x, iy - y)
        return msg
