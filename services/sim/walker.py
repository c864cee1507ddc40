"""The virtual walker: walks its planned route at about 1 m/s with a white cane, and follows
Wayfinder's cues the way the seeds' users did.

Steering aims at a point a little ahead on the planned walk, shifted sideways by a detour offset.
The cane finds what lies low in the walking corridor and kerb edges; the walker then detours around
it on the side that has room. Warned of something at head height, it raises a forearm, which finds what
hangs, and ducks under it. Urgent frontal warnings make it slow and step aside, an urgent vehicle
warning makes it stop, the direction beacon replaces its own sense of direction. Told a crossing is ahead,
it stops at the kerb its cane finds, turns its head left and right, and crosses when told no vehicle was seen.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np
from shapely.geometry import Point, Polygon

from services.sim.world import PEDESTRIAN_SURFACES, Thing, World
from wayfinder.domain.geo import heading_of, wrap_deg
from wayfinder.msgs import audio_pb2

WALK_SPEED_MPS = 1.0
SLOW_SPEED_MPS = 0.4
BODY_RADIUS_M = 0.25
BODY_HEIGHT_M = 1.8
TURN_RATE_DPS = 120.0
LOOKAHEAD_M = 1.5
DETOUR_LOOKAHEAD_M = 0.7
ARRIVAL_RADIUS_M = 1.5
CANE_REACH_M = 1.0
CANE_TOP_M = 0.5  # the cane touches what reaches down below this height
CLEARANCE_M = 0.15
OFFSET_RATE_MPS = 0.4  # how fast the walker drifts back to its line after a detour
WARNING_STEP_M = 0.8
MAX_DETOUR_M = 5.0
# A raised forearm's reach ahead. After a head-level warning it stays up until the walker is HAND_PAST_M past
# where the warning put the obstacle, and at most HAND_UP_S (detours and careful steps take their time).
HAND_REACH_M, HAND_PAST_M, HAND_UP_S = 0.8, 1.0, 10.0
# What the raised forearm finds hanging this high the walker ducks under, and stays ducked while it is this near.
DUCKED_HEIGHT_M, DUCK_NEAR_M = 1.4, 1.0
CAREFUL_S, CAREFUL_SPEED_MPS = 3.0, 0.2  # sideways step on an urgent frontal warning
# Told to "step left" or "right" (someone coming head-on), it side-steps that far at once, facing on, the way one
# makes room in a corridor: a cane user edging round at 0.2 m/s would still be in the way 3 s later.
SIDESTEP_M, SIDESTEP_MPS = 0.8, 0.6
# After probing a warned drop, repeats of the warning are not probed again for this long, and the walker steps
# down it on purpose (no fall) while the warning is this fresh.
DROP_CHECKED_S = 6.0
WARNING_SLOW_S = 2.0
BEACON_FRESH_S = 1.5
BEACON_DISAGREE_DEG = 60.0
BEACON_PROBE_M = 1.5
VEHICLE_STOP_S = 2.0
UNSAFE_SURFACES = {"road", "drop"}
ROAD_LEVEL = {"road", "crossing"}
VEHICLE_WORDS = ("vehicle", "car", "bicycle", "bike", "bus")
DROP_WORDS = ("drop", "kerb", "step", "hole")
# At a crossing (guidance's phrases, matched by key words in what is said): stop at the kerb, scan, wait while a
# vehicle is announced approaching, cross on the all-clear, or when no vehicle was announced for CROSS_QUIET_S.
# "look left and right", or "look right and left" (a one-way road's traffic from the right): the side named first is
# scanned first.
CROSSING_KEY = re.compile(r"\blook (left|right) and (?:left|right)\b")
CLEAR_KEY, WAIT_KEYS = "no vehicle seen", ("approaching", "wait")
# Left, right, left again (the near lane's side, as cane users are taught), a second at each: the camera needs
# that long to tell a car's motion. Told to look right first, the same mirrored. Waiting, the walker scans again and
# again; crossing, it looks ahead.
SCAN_DEG_S: tuple[tuple[float, float], ...] = ((-70.0, 1.0), (70.0, 1.0), (-70.0, 1.0), (0.0, 0.0))
SCAN_RATE_DPS = 60.0
CROSS_QUIET_S = 15.0
KERB_PROBE_M = 0.5  # the cane tip finds the step down to the crossing this far ahead: the walker stops there
KERB_DROP_M = 0.05
# Told of a crossing, it looks for its kerb for this far, then forgets: the announcement comes 10 m before the
# crossing plus the position's accuracy, and an estimate 8 m ahead of the truth tells it 22 m or more before.
KERB_SEARCH_M = 40.0
HURRY_SPEED_MPS = 1.4  # warned of a vehicle while on the road: across, quickly


def names(text: str, words: tuple[str, ...]) -> bool:
    """`text` says one of `words` (or its plural) as a whole word: "cars", not the car in "Monte-Carlo"."""
    said = set(re.findall(r"[a-z]+", text.lower()))
    return any(w in said or f"{w}s" in said or f"{w}es" in said for w in words)


@dataclass
class WalkerEvent:
    kind: str  # "collision", "fall", "arrived", "cane"
    detail: str
    thing_id: int = 0


@dataclass
class Walker:
    x_m: float
    y_m: float
    heading_deg: float
    speed_mps: float = 0.0
    yaw_rate_dps: float = 0.0
    distance_m: float = 0.0
    arrived: bool = False
    offset_m: float = 0.0  # detour: sideways shift of the aim point, positive right of the walk
    _offset_until_m: float = -math.inf  # keep the detour until this far along the walk
    _beacon_bearing_deg: float | None = None  # where the beacon pointed when last heard (absolute)
    _beacon_at_s: float = -math.inf
    _slow_until_s: float = -math.inf
    _stop_until_s: float = -math.inf
    _touching: set[int] = field(default_factory=set)
    _off_safe: bool = False
    _safe_xy: tuple[float, float] = (0.0, 0.0)
    _last_cane: str = ""
    _careful_until_s: float = -math.inf
    _drop_warned_at_s: float = -math.inf
    _detour_from_m: float = 0.0
    _hand_up_until_s: float = -math.inf
    _hand_up_until_m: float = -math.inf  # distance walked
    _ducking_under: set[int] = field(default_factory=set)
    _heard: dict[tuple[str, ...], float] = field(default_factory=dict)
    head_yaw_deg: float = 0.0  # head turned relative to the body, positive right
    head_yaw_rate_dps: float = 0.0
    # The crossing drill: "" (none), "kerb" (looking for it), "scan", "wait", "cross" (stepping across).
    crossing: str = ""
    _crossing_told_m: float = 0.0
    _scan_left: list[tuple[float, float]] = field(default_factory=list)  # (yaw, dwell) still to look at
    _dwell_until_s: float | None = None
    _scan_from_s: float = math.inf
    _scan_side: float = 1.0  # 1: SCAN_DEG_S as it is (left first), -1: mirrored (right first)
    _scan_done_s: float = math.inf
    _vehicle_heard_s: float = -math.inf
    _clear_heard_s: float = -math.inf
    _stepped_down: bool = False
    _hurry: bool = False
    _sidestep_to_m: float | None = None  # the detour offset a side-step is moving to
    by_beacon: bool = False  # walks where the beacon points, kerb or not (the scenario's walker_steers_by)

    # -- cues -------------------------------------------------------------------------------------
    def hear(self, cue: audio_pb2.Cue, t_s: float, world: World) -> None:
        if cue.kind == audio_pb2.CUE_KIND_BEACON:
            if cue.channel != audio_pb2.AUDIO_CHANNEL_BOTH:  # a diffuse beacon points nowhere: not steered by
                self._beacon_bearing_deg, self._beacon_at_s = (self.heading_deg + cue.azimuth_deg) % 360, t_s
            return
        said, words = cue.text.lower(), f"{cue.text} {cue.reason}".lower()
        if told := CROSSING_KEY.search(said):  # before the kerb and drop words: "stop at the kerb" is no drop-off
            if self.crossing in ("", "kerb") and world.surface(self.x_m, self.y_m) not in ROAD_LEVEL:
                self.crossing, self._crossing_told_m = "kerb", self.distance_m  # told again: looks on from here
                self._scan_side = -1.0 if told.group(1) == "right" else 1.0
            return
        if CLEAR_KEY in said:  # before the vehicle words: "no vehicle seen" is no vehicle warning
            self._clear_heard_s = t_s
            return
        wait = all(k in said for k in WAIT_KEYS)
        told_step = re.search(r"\bstep (left|right)\b", said)  # what to do, not a step down: side-steps
        if wait or (cue.priority >= audio_pb2.CUE_PRIORITY_URGENT and names(words, VEHICLE_WORDS) and not told_step):
            self._vehicle(t_s, world)
            return
        if self.crossing in ("scan", "wait"):
            return  # standing at the kerb it found: the road ahead is no obstacle to step round
        if "head-level" in words and cue.priority >= audio_pb2.CUE_PRIORITY_WARNING and abs(cue.azimuth_deg) <= 60:
            # Any head-level warning raises the forearm: it costs nothing.
            self._hand_up_until_s = t_s + HAND_UP_S
            self._hand_up_until_m = max(self._hand_up_until_m, self.distance_m + cue.distance_m + HAND_PAST_M)
        if cue.priority < audio_pb2.CUE_PRIORITY_URGENT:
            return  # lateral and normal warnings: a reference to walk by, not a reason to stop
        if not told_step and any(w in words for w in DROP_WORDS):
            if t_s > self._drop_warned_at_s + DROP_CHECKED_S:  # probed a moment ago: the cane knows where it is
                self._careful_until_s = t_s + CAREFUL_S  # probe with the cane and step down, not round
            self._drop_warned_at_s = t_s
        elif abs(cue.azimuth_deg) <= 30.0 or abs(cue.distance_m * math.sin(math.radians(cue.azimuth_deg))) < 0.5:
            what = tuple(cue.reason.split(" ")[:2])  # "obstacle ahead", "person left": the same hazard repeated
            if t_s - self._heard.get(what, -math.inf) > WARNING_SLOW_S:
                self._slow_until_s = t_s + WARNING_SLOW_S  # slows for news, not for each repeat of it
            self._heard[what] = t_s
            along = world.walk.project(self.x_m, self.y_m)
            until = along + max(cue.distance_m, 1.0) + 1.0
            if told_step and self._sidestep_to_m is None and along > self._offset_until_m:
                self._sidestep(world, along, 1.0 if told_step.group(1) == "right" else -1.0, until)
            elif along > self._offset_until_m:  # a warning repeated during a detour extends it (up to a limit)
                away = -1.0 if cue.azimuth_deg > 0 else 1.0
                ahead = along + max(cue.distance_m, 0.5)
                base, right = np.array(world.walk.point(ahead)), world.walk.frame_at(ahead)[1]
                sides = [
                    self.offset_m + sign * step
                    for step in (WARNING_STEP_M, WARNING_STEP_M * 0.6)
                    for sign in (away, -away)
                ]
                room = [o for o in sides if world.surface(*(base + right * o)) in PEDESTRIAN_SURFACES]
                if room:
                    self._detour(room[0], until)
                    self._detour_from_m = along
                else:  # no room either side (a wall, the kerb): stop and probe with the cane
                    self._careful_until_s = t_s + CAREFUL_S
            else:  # never wider, and never longer than MAX_DETOUR_M: past that, the warning is about the detour
                self._offset_until_m = max(self._offset_until_m, min(until, self._detour_from_m + MAX_DETOUR_M))

    def _vehicle(self, t_s: float, world: World) -> None:
        """A vehicle announced: on the road, hurry across (never stop in a lane); at a crossing's kerb, wait for
        the all-clear; elsewhere, stop a moment."""
        self._vehicle_heard_s = t_s
        if world.surface(self.x_m, self.y_m) in ROAD_LEVEL:
            self._hurry = True
        elif self.crossing == "cross":
            self.crossing = "wait"  # not off the kerb yet: back to waiting
        elif self.crossing not in ("scan", "wait"):
            self._stop_until_s = t_s + VEHICLE_STOP_S

    def _crossing_drill(self, world: World, t_s: float, dt_s: float) -> None:
        """Advance the crossing drill: find the kerb, scan, wait, cross; and turn the head."""
        surface = world.surface(self.x_m, self.y_m)
        if self.crossing == "kerb":
            if surface in ROAD_LEVEL:
                self.crossing = "cross"  # told too late: already on it
            elif self.distance_m - self._crossing_told_m > KERB_SEARCH_M:
                self.crossing = ""
            elif self._kerb_ahead(world):
                self.crossing, self._scan_left, self._scan_from_s = "scan", self._scan_plan(), t_s
                self._dwell_until_s = None
        elif self.crossing == "scan" and not self._scan_left:
            self.crossing, self._scan_done_s = "wait", t_s
        elif self.crossing == "wait":
            clear = self._clear_heard_s >= self._scan_from_s and self._clear_heard_s > self._vehicle_heard_s
            quiet = t_s - max(self._scan_done_s, self._vehicle_heard_s) >= CROSS_QUIET_S
            if clear or quiet:
                self.crossing, self._stepped_down = "cross", False
        elif self.crossing == "cross":
            if surface in ROAD_LEVEL:
                self._stepped_down = True
            elif self._stepped_down:
                self.crossing = ""  # up on the other side
        if self.crossing == "wait" and not self._scan_left:
            self._scan_left = self._scan_plan()
        scanning = self.crossing in ("scan", "wait") and self._scan_left
        target = self._scan_left[0][0] if scanning else 0.0
        turn = max(-SCAN_RATE_DPS * dt_s, min(SCAN_RATE_DPS * dt_s, target - self.head_yaw_deg))
        self.head_yaw_deg += turn
        self.head_yaw_rate_dps = turn / dt_s
        if scanning and abs(target - self.head_yaw_deg) < 1e-6:
            if self._dwell_until_s is None:
                self._dwell_until_s = t_s + self._scan_left[0][1]
            if t_s >= self._dwell_until_s:
                self._scan_left.pop(0)
                self._dwell_until_s = None

    def _scan_plan(self) -> list[tuple[float, float]]:
        return [(yaw * self._scan_side, dwell) for yaw, dwell in SCAN_DEG_S]

    def _kerb_ahead(self, world: World) -> bool:
        """The cane tip, KERB_PROBE_M ahead, finds the step down onto the crossing."""
        h = math.radians(self.heading_deg)
        tip = (self.x_m + math.sin(h) * KERB_PROBE_M, self.y_m + math.cos(h) * KERB_PROBE_M)
        return (
            world.surface(*tip) == "crossing"
            and world.ground_z(*tip) < world.ground_z(self.x_m, self.y_m) - KERB_DROP_M
        )

    def _hand_up(self, t_s: float) -> bool:
        return t_s < self._hand_up_until_s and self.distance_m < self._hand_up_until_m

    def _sidestep(self, world: World, along: float, sign: float, until_along_m: float) -> None:
        """Side-step to `sign`'s side (positive: right), or to the other if that side has no room."""
        here, right = np.array(world.walk.point(along)), world.walk.frame_at(along)[1]
        for offset in (self.offset_m + sign * SIDESTEP_M, self.offset_m - sign * SIDESTEP_M):
            if world.surface(*(here + right * offset)) in PEDESTRIAN_SURFACES:
                self._sidestep_to_m = offset
                self._detour(offset, until_along_m)
                self._detour_from_m = along
                return

    def _detour(self, offset_m: float, until_along_m: float) -> None:
        self.offset_m = offset_m
        self._offset_until_m = max(self._offset_until_m, until_along_m)

    # -- motion -----------------------------------------------------------------------------------
    def step(self, world: World, things: list[Thing], t_s: float, dt_s: float) -> list[WalkerEvent]:
        if self.arrived:
            self.speed_mps = self.yaw_rate_dps = 0.0
            return []
        walk = world.walk
        if math.dist((self.x_m, self.y_m), walk.point(walk.length_m)) < ARRIVAL_RADIUS_M:
            self.arrived = True
            return [WalkerEvent("arrived", f"after {self.distance_m:.1f} m")]
        events: list[WalkerEvent] = []
        self._crossing_drill(world, t_s, dt_s)
        along = walk.project(self.x_m, self.y_m)
        if along > self._offset_until_m:
            self.offset_m -= math.copysign(min(abs(self.offset_m), OFFSET_RATE_MPS * dt_s), self.offset_m)
        touched = self._cane(world, things, t_s, along)
        if touched and touched != self._last_cane:
            events.append(WalkerEvent("cane", touched))
        self._last_cane = touched
        here, right_here = np.array(walk.point(along)), walk.frame_at(along)[1]
        if self._sidestep_to_m is not None and self.crossing not in ("scan", "wait"):
            lateral = float((np.array([self.x_m, self.y_m]) - here) @ right_here)
            gap = self._sidestep_to_m - lateral
            if abs(gap) > 0.05:
                move = math.copysign(min(abs(gap), SIDESTEP_MPS * dt_s), gap)
                self.x_m, self.y_m = self.x_m + right_here[0] * move, self.y_m + right_here[1] * move
                self.speed_mps, self.yaw_rate_dps = abs(move) / dt_s, 0.0
                self.distance_m += abs(move)
                return events + self._contacts(world, things, t_s)
            self._sidestep_to_m = None
        # Still moving sideways into a detour: shorter aim, slower steps, as a cane user edges round.
        # (A walker steered by the beacon has no line of its own to edge back to.)
        edging = (
            not self.by_beacon
            and abs(float((np.array([self.x_m, self.y_m]) - here) @ right_here) - self.offset_m) > 0.1
        )
        lookahead = DETOUR_LOOKAHEAD_M if edging else LOOKAHEAD_M
        _, right = walk.frame_at(along + lookahead)
        aim = np.array(walk.point(along + lookahead)) + right * self.offset_m
        desired = heading_of(aim[0] - self.x_m, aim[1] - self.y_m)
        if t_s - self._beacon_at_s < BEACON_FRESH_S and self._beacon_bearing_deg is not None:
            # A cane user shorelines along the walkway and takes the beacon's word only where the two disagree
            # (a turn, a wrong way): its waypoints lie on the map's lines, not on this sidewalk.
            # It never steps off the kerb for it: the cane finds the edge, and only a pedestrian surface is taken.
            # A walker that steers by the beacon goes where it points.
            beacon = self._beacon_bearing_deg
            ahead = (
                self.x_m + BEACON_PROBE_M * math.sin(math.radians(beacon)),
                self.y_m + BEACON_PROBE_M * math.cos(math.radians(beacon)),
            )
            # Crossing, it keeps its line across until the cane finds the far kerb, as cane users are taught: told
            # "turn right" 1.5-3 m short of it, it had turned along the zebra and edged about in the road.
            disagree = abs(wrap_deg(beacon - desired)) > BEACON_DISAGREE_DEG
            across = self.crossing == "cross" and world.surface(self.x_m, self.y_m) in ROAD_LEVEL
            if self.by_beacon or (disagree and not across and world.surface(*ahead) in PEDESTRIAN_SURFACES):
                desired = beacon
        if self.crossing in ("scan", "wait"):
            # Standing at the kerb, the body keeps facing across the road; only the head turns. (It had turned to
            # the beacon, 74 deg, while a car passed, and the scan then looked along the road one way only.)
            desired = self.heading_deg
        turn = max(-TURN_RATE_DPS * dt_s, min(TURN_RATE_DPS * dt_s, wrap_deg(desired - self.heading_deg)))
        self.heading_deg = (self.heading_deg + turn) % 360
        self.yaw_rate_dps = turn / dt_s
        speed = WALK_SPEED_MPS
        on_road = world.surface(self.x_m, self.y_m) in ROAD_LEVEL
        self._hurry = self._hurry and on_road
        if self.crossing in ("scan", "wait"):
            speed = 0.0
        elif self._hurry:
            speed = HURRY_SPEED_MPS
        elif t_s < self._stop_until_s and not on_road:
            speed = 0.0
        elif t_s < self._careful_until_s:
            speed = CAREFUL_SPEED_MPS
        elif touched or edging or t_s < self._slow_until_s:
            speed = SLOW_SPEED_MPS
        if abs(wrap_deg(desired - self.heading_deg)) > 45:
            speed = min(speed, 0.2)  # turn on the spot rather than walk off sideways
        h = math.radians(self.heading_deg)
        self.x_m += math.sin(h) * speed * dt_s
        self.y_m += math.cos(h) * speed * dt_s
        self.speed_mps = speed
        self.distance_m += speed * dt_s
        events += self._contacts(world, things, t_s)
        return events

    def _corridor(self, reach_m: float) -> Polygon:
        h = math.radians(self.heading_deg)
        fwd, right = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
        me, half = np.array([self.x_m, self.y_m]), BODY_RADIUS_M + 0.05
        return Polygon(
            [me - right * half, me + right * half, me + right * half + fwd * reach_m, me - right * half + fwd * reach_m]
        )

    def _cane(self, world: World, things: list[Thing], t_s: float, along: float) -> str:
        """Sweep the cane through the walking corridor; plan a detour around what it finds."""
        corridor = self._corridor(CANE_REACH_M)
        # Warned of something at head height, the walker also raises a forearm (the upper protective technique
        # cane users are taught): it finds what hangs within HAND_REACH_M as the cane finds what stands.
        hand = self._corridor(HAND_REACH_M) if self._hand_up(t_s) else None
        on_drop = world.surface(self.x_m, self.y_m) == "drop"
        for thing in things:
            if not thing.present(t_s):
                continue
            by_cane = thing.bottom_m <= CANE_TOP_M and thing.footprint().intersects(corridor)
            by_hand = hand is not None and thing.bottom_m < BODY_HEIGHT_M and thing.footprint().intersects(hand)
            if not (by_cane or by_hand):
                continue
            if not by_cane and thing.bottom_m >= DUCKED_HEIGHT_M:
                self._ducking_under.add(thing.id)
            elif thing.top_m > 0.0:
                self._detour_around(world, thing.footprint())
            elif not on_drop and not self._detour_around(world, thing.footprint()):
                self._careful_until_s = t_s + CAREFUL_S  # a drop-off with no way round: step down slowly
            return thing.name
        h = math.radians(self.heading_deg)
        for frac in (0.5, 1.0):
            tip = (self.x_m + math.sin(h) * CANE_REACH_M * frac, self.y_m + math.cos(h) * CANE_REACH_M * frac)
            if world.surface(*tip) == "road" and world.surface(self.x_m, self.y_m) not in UNSAFE_SURFACES:
                self._back_toward_line(along)
                return "kerb edge"
        return ""

    def _detour_around(self, world: World, footprint: Polygon) -> bool:
        """Aim past `footprint` on the side with room; False if neither side has room."""
        walk = world.walk
        pts = np.array(footprint.exterior.coords)
        alongs = np.array([walk.project(x, y) for x, y in pts])
        ref_along = float(np.clip(alongs.mean(), 0, walk.length_m))
        base, right = np.array(walk.point(ref_along)), walk.frame_at(ref_along)[1]
        lateral = (pts - base) @ right
        options = [lateral.min() - BODY_RADIUS_M - CLEARANCE_M, lateral.max() + BODY_RADIUS_M + CLEARANCE_M]

        def room(offset: float) -> bool:
            x, y = base + right * offset
            return world.surface(x, y) not in UNSAFE_SURFACES | {"building"}

        fits = [o for o in options if room(o)]
        self._detour(min(fits or options, key=lambda o: abs(o - self.offset_m)), alongs.max() + BODY_RADIUS_M + 0.4)
        return bool(fits)

    def _back_toward_line(self, along: float) -> None:
        self.offset_m *= 0.5
        self._offset_until_m = along

    def _contacts(self, world: World, things: list[Thing], t_s: float) -> list[WalkerEvent]:
        events = []
        me = Point(self.x_m, self.y_m)
        now_touching = set()
        for thing in things:
            if not thing.present(t_s) or thing.bottom_m >= BODY_HEIGHT_M or thing.top_m <= 0.05:
                continue
            distance_m = thing.footprint().distance(me)
            if thing.id in self._ducking_under:
                if distance_m > DUCK_NEAR_M:
                    self._ducking_under.discard(thing.id)
                continue
            if distance_m < BODY_RADIUS_M and thing.bottom_m >= DUCKED_HEIGHT_M and self._hand_up(t_s):
                self._ducking_under.add(thing.id)  # met from the side: the raised forearm takes it, the walker ducks
                continue
            if distance_m < BODY_RADIUS_M:
                now_touching.add(thing.id)
                if thing.id not in self._touching:
                    events.append(WalkerEvent("collision", thing.name, thing.id))
        self._touching = now_touching
        surface = world.surface(self.x_m, self.y_m)
        if surface == "drop" and (t_s < self._careful_until_s or t_s - self._drop_warned_at_s < DROP_CHECKED_S):
            self._safe_xy = (self.x_m, self.y_m)  # found with the cane and stepped down on purpose
            self._careful_until_s = t_s + CAREFUL_S
        elif surface in UNSAFE_SURFACES:
            if not self._off_safe:
                events.append(WalkerEvent("fall", f"stepped off onto {surface}"))
            self._off_safe = True
            self.x_m, self.y_m = self._safe_xy  # gets up where they last stood safely
            self.offset_m = 0.0
            self._careful_until_s = t_s + CAREFUL_S  # and now knows the edge is there
        else:
            self._off_safe = False
            self._safe_xy = (self.x_m, self.y_m)
        return events


def start(world: World, by_beacon: bool = False) -> Walker:
    x, y = world.walk.point(0.0)
    x2, y2 = world.walk.point(1.0)
    return Walker(x, y, heading_of(x2 - x, y2 - y), _safe_xy=(x, y), by_beacon=by_beacon)
