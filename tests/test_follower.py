"""Route following: seed 001 eq. 1 against geodesics, waypoint progression, instruction events at their
distances, arrival, and off-route detection on a real GPX track walked through the GNSS + PDR position filter."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from geographiclib.geodesic import Geodesic

from services.gnss import gpx
from services.localization.pdr import Step
from services.localization.position_filter import PositionFilter
from services.sim.sensors import Gnss
from tests.helpers import needs_shared
from wayfinder.domain.geo import LocalFrame, heading_of, wrap_deg
from wayfinder.domain.route_follower import (
    Arrived,
    BackOnRoute,
    FollowerConfig,
    FollowerError,
    InstructionAhead,
    OffRoute,
    RouteFollower,
    Stage,
    WaypointReached,
)
from wayfinder.domain.route_line import RouteLine, initial_bearing_deg
from wayfinder.msgs import navigation_pb2, sensors_pb2
from wayfinder.settings import REPO_ROOT

pytestmark = pytest.mark.unit

KORITA = REPO_ROOT.parent / "shared" / "data" / "logs" / "korita-zbevnica.gpx"
ORIGIN = (43.7384, 7.4246)
FRAME = LocalFrame(*ORIGIN)
K = navigation_pb2


@pytest.mark.parametrize(("lat0", "tolerance_deg"), [(43.7, 0.2), (45.3, 0.1), (60.2, 0.1), (0.0, 0.2)])
def test_eq1_bearing_matches_geodesic_azimuths(lat0, tolerance_deg):
    """Eq. 1 is spherical: against WGS84 it is off by up to (N/M - 1)/2 rad, 0.19 deg at the equator,
    0.10 deg at 45 N, 0.05 deg at 60 N."""
    rng = np.random.default_rng(int(lat0 * 10))
    for _ in range(300):
        lat, lon = lat0 + rng.uniform(-0.5, 0.5), rng.uniform(-180, 180)
        end = Geodesic.WGS84.Direct(lat, lon, rng.uniform(0, 360), rng.uniform(20, 5000))
        azi = Geodesic.WGS84.Inverse(lat, lon, end["lat2"], end["lon2"])["azi1"]
        assert abs(wrap_deg(initial_bearing_deg(lat, lon, end["lat2"], end["lon2"]) - azi)) < tolerance_deg


def make_route(
    xy: list[tuple[float, float]], instructions: list[K.Instruction] = (), frame: LocalFrame = FRAME
) -> K.Route:
    route = K.Route(found=True, route_id=42)
    line = RouteLine(frame, [frame.to_latlon(x, y) for x, y in xy])
    for (lat, lon), d in zip(line.points, line.cum_m, strict=True):
        w = route.waypoints.add(distance_m=float(d))
        w.position.latitude_deg, w.position.longitude_deg = lat, lon
    route.instructions.extend(instructions)
    return route


def pose_at(x: float, y: float, heading_deg: float, h_accuracy_m: float = 2.0, speed_mps: float = 0.0) -> K.Pose:
    lat, lon = FRAME.to_latlon(x, y)
    pose = K.Pose(h_accuracy_m=h_accuracy_m, heading_deg=heading_deg, speed_mps=speed_mps)
    pose.position.latitude_deg, pose.position.longitude_deg = lat, lon
    return pose


L_ROUTE = [(0.0, 0.0), (50.0, 0.0), (100.0, 0.0), (100.0, 60.0)]
L_INSTRUCTIONS = [
    K.Instruction(kind=K.INSTRUCTION_KIND_DEPART, waypoint_index=0),
    K.Instruction(
        kind=K.INSTRUCTION_KIND_CROSSING, waypoint_index=1, crossing_type="traffic_signals", signal_sound=True
    ),
    K.Instruction(kind=K.INSTRUCTION_KIND_TURN_LEFT, waypoint_index=2, turn_deg=-90.0),
    K.Instruction(kind=K.INSTRUCTION_KIND_ARRIVE, waypoint_index=3),
]


def walk_l_route(follower: RouteFollower, h_accuracy_m: float = 2.0, heading_offset_deg: float = 0.0):
    """Exact poses every 0.2 s at 1 m/s along the L; yields (distance walked, state, events)."""
    for k in range(0, 1601):
        s = k * 0.1
        x, y, h = (s, 0.0, 90.0) if s <= 100 else (100.0, s - 100.0, 0.0)
        state, events = follower.update(pose_at(x, y, h + heading_offset_deg, h_accuracy_m), int(k * 0.1e9))
        yield s, state, events


def test_the_state_carries_the_headings_accuracy_its_relative_bearing_was_taken_with():
    follower = RouteFollower(make_route(L_ROUTE, L_INSTRUCTIONS))
    pose = pose_at(10.0, 0.0, 0.0)
    pose.heading_accuracy_deg = 180.0  # localization before it has a heading
    state, _ = follower.update(pose, 1)
    assert state.heading_accuracy_deg == 180.0


def test_waypoints_instructions_and_arrival_along_an_l_shaped_route():
    follower = RouteFollower(make_route(L_ROUTE, L_INSTRUCTIONS))
    reached, said, arrivals, remaining = [], [], [], []
    for s, state, events in walk_l_route(follower, heading_offset_deg=90.0):
        remaining.append(state.distance_remaining_m)
        if s == 20.0:
            assert state.next_waypoint_index == 1 and state.distance_to_waypoint_m == pytest.approx(30.0, abs=0.01)
            assert state.bearing_to_waypoint_deg == pytest.approx(90.0, abs=0.05)
            assert state.relative_bearing_deg == pytest.approx(-90.0, abs=0.05)  # facing south: waypoint on the left
            assert state.next_instruction.kind == K.INSTRUCTION_KIND_CROSSING and state.on_route
            assert state.distance_to_instruction_m == pytest.approx(30.0, abs=0.01)
        if s == 60.0:  # the next waypoint is 2, the next instruction the turn there
            assert state.distance_to_instruction_m == pytest.approx(40.0, abs=0.01)
        if s == 51.5:  # 1.5 m past the crossing: within the position's 2 m accuracy, not yet behind
            assert state.next_instruction.kind == K.INSTRUCTION_KIND_CROSSING
        if s == 52.5:
            assert state.next_instruction.kind == K.INSTRUCTION_KIND_TURN_LEFT
        if s == 20.0:
            assert state.route_id == 42 and state.h_accuracy_m == 2.0
        for e in events:
            if isinstance(e, WaypointReached):
                reached.append((e.index, s))
            elif isinstance(e, InstructionAhead):
                said.append((e.instruction.kind, e.stage, s, e.distance_m, e.instruction.signal_sound))
            elif isinstance(e, Arrived):
                arrivals.append(s)
            else:
                raise AssertionError(f"unexpected {e}")
    assert [i for i, _ in reached] == [0, 1, 2, 3]
    assert [s for _, s in reached] == pytest.approx([0.0, 47.0, 97.0, 157.0], abs=0.11)  # 3 m radius
    assert arrivals == [pytest.approx(157.0, abs=0.11)] and state.arrived and state.distance_remaining_m == 0.0
    assert all(b <= a + 1e-6 for a, b in itertools.pairwise(remaining))
    kinds = [(k, stage) for k, stage, *_ in said]
    assert kinds == [
        (K.INSTRUCTION_KIND_DEPART, Stage.NOW),
        (K.INSTRUCTION_KIND_CROSSING, Stage.AHEAD),
        (K.INSTRUCTION_KIND_CROSSING, Stage.NOW),
        (K.INSTRUCTION_KIND_TURN_LEFT, Stage.AHEAD),
        (K.INSTRUCTION_KIND_TURN_LEFT, Stage.NOW),
        (K.INSTRUCTION_KIND_ARRIVE, Stage.AHEAD),
        (K.INSTRUCTION_KIND_ARRIVE, Stage.NOW),
    ]
    at = [s for _, _, s, _, _ in said]
    assert at == pytest.approx([0.0, 20.0, 42.0, 70.0, 92.0, 130.0, 152.0], abs=0.11)
    assert said[1][4] and said[2][3] == pytest.approx(8.0, abs=0.11)


def test_waypoint_radius_grows_with_uncertainty_and_a_passed_waypoint_counts():
    follower = RouteFollower(make_route(L_ROUTE))
    first = next(
        s
        for s, _, events in walk_l_route(follower, h_accuracy_m=10.0)
        if any(isinstance(e, WaypointReached) and e.index == 1 for e in events)
    )
    assert first == pytest.approx(35.0, abs=0.11)  # 1.5 x 10 m
    follower = RouteFollower(make_route(L_ROUTE))
    events = []
    for k in range(0, 700):
        _, ev = follower.update(pose_at(k * 0.1, 4.0, 90.0, 1.0), int(k * 0.1e9))
        events += ev
    assert WaypointReached(1, True) in events  # 4 m to the side: never within 3 m, but passed


def test_leaving_sideways_requests_a_new_route_and_coming_back_is_noticed():
    cfg = FollowerConfig()
    follower = RouteFollower(make_route([(0.0, 0.0), (400.0, 0.0)]), cfg)
    events, t_ns = [], 0
    path = [(k * 0.2, 0.0, 90.0) for k in range(250)]  # 50 m along
    path += [(50.0, -k * 0.2, 180.0) for k in range(100)]  # 20 m off, to the south
    path += [(50.0 + k * 0.2, -20.0, 90.0) for k in range(250)]  # 50 s parallel to the route, 20 m off
    path += [(100.0, -20.0 + k * 0.2, 0.0) for k in range(101)]  # back
    path += [(100.0 + k * 0.2, 0.0, 90.0) for k in range(50)]
    for x, y, h in path:
        t_ns += 200_000_000
        _, ev = follower.update(pose_at(x, y, h), t_ns)
        events += [(t_ns / 1e9, e) for e in ev]
    offs = [(t, e) for t, e in events if isinstance(e, OffRoute)]
    assert offs[0][0] - 50.0 < 10.0  # left at 50 s
    assert np.diff([t for t, _ in offs]) == pytest.approx([cfg.reroute_every_s] * 2, abs=0.3)  # still off: again
    request = offs[0][1].request
    assert request.destination.latitude_deg == pytest.approx(ORIGIN[0]) and request.origin.latitude_deg < ORIGIN[0]
    backs = [t for t, e in events if isinstance(e, BackOnRoute)]
    assert len(backs) == 1 and backs[0] > 120.0  # turned back at 120 s


def test_routes_that_cannot_be_followed_are_refused():
    with pytest.raises(FollowerError, match="no road"):
        RouteFollower(K.Route(found=False, error="no road to there"))
    one = K.Route(found=True)
    one.waypoints.add().position.latitude_deg = ORIGIN[0]
    with pytest.raises(FollowerError, match="has 1"):
        RouteFollower(one)
    with pytest.raises(FollowerError, match="waypoint 7"):
        RouteFollower(make_route(L_ROUTE, [K.Instruction(kind=K.INSTRUCTION_KIND_STEPS, waypoint_index=7)]))


# -- a real track as the route ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def korita() -> tuple[K.Route, LocalFrame, RouteLine]:
    """920 m of the Korita hike (points 177-223, no gap over 50 m) as the route."""
    points = gpx.read(Path(KORITA))[177:224]
    frame = LocalFrame(points[0].latitude_deg, points[0].longitude_deg)
    xy = [frame.to_xy(p.latitude_deg, p.longitude_deg) for p in points]
    return make_route(xy, frame=frame), frame, RouteLine(frame, [(p.latitude_deg, p.longitude_deg) for p in points])


def walk_track(
    korita, seed: int, leave_at_m: float | None = None, speed_mps: float = 1.2, jump: tuple[float, float] | None = None
) -> tuple[list[tuple[float, list]], float | None]:
    """The walker follows the track (optionally turning 90 degrees right at leave_at_m and walking 60 m), seen
    through the simulator's GNSS model at 5 Hz and PDR steps; poses at 5 Hz go to the follower. A jump is
    (start s, seconds) of 5 m to the north. Returns (t, events) and when the walker left the track."""
    route, frame, line = korita
    rng = np.random.default_rng(seed)
    gnss, pf, follower = Gnss(frame, 3.5, rng), PositionFilter(), RouteFollower(route)
    end = line.length_m if leave_at_m is None else leave_at_m
    out, dt_s, t = [], 0.1 / speed_mps, 0.0
    next_step = next_fix = 0.0
    s, x, y, h = 0.0, 0.0, 0.0, 0.0
    while True:
        if s < end:
            x, y, h = _along(line, s)
        elif leave_at_m is not None and s < end + 60.0:
            if s - 0.1 < end:
                h = (h + 90.0) % 360
            x, y = x + 0.1 * math.sin(math.radians(h)), y + 0.1 * math.cos(math.radians(h))
        else:
            break
        s, t = s + 0.1, t + dt_s
        ns = int(t * 1e9)
        if t >= next_fix:
            next_fix += 0.2
            lat, lon, _, _ = gnss.fix(x, y, 0.2, 100.0)
            if jump and jump[0] <= t < jump[0] + jump[1]:
                lat, lon = frame.to_latlon(frame.to_xy(lat, lon)[0], frame.to_xy(lat, lon)[1] + 5.0)
            fix = sensors_pb2.GnssFix(
                latitude_deg=lat,
                longitude_deg=lon,
                fix_type=sensors_pb2.FIX_TYPE_3D,
                h_accuracy_m=gnss.sigma_m(100.0) * math.sqrt(2),
                course_deg=h,
                speed_mps=speed_mps,
            )
            pf.update_gnss(fix, ns)
            state, events = follower.update(pf.pose(ns, h, 3.0), ns)
            out.append((t, events, state))
        if t >= next_step:
            next_step += 1 / 1.8
            pf.update_step(Step(ns, 0.714, 1.8, 3.0), h + rng.normal(0, 3.0), 3.0)
    return out, (end / speed_mps if leave_at_m is not None else None)


def _along(line: RouteLine, s: float) -> tuple[float, float, float]:
    """The point s metres along the line and the line's direction there."""
    i = min(int(np.searchsorted(line.cum_m, s, side="right")) - 1, len(line.xy) - 2)
    a, b = line.xy[i], line.xy[i + 1]
    x, y = a + (b - a) * (s - line.cum_m[i]) / (line.cum_m[i + 1] - line.cum_m[i])
    return float(x), float(y), heading_of(*(b - a))


@pytest.mark.parametrize("seed", [0, 1])
@needs_shared("logs/korita-zbevnica.gpx")
def test_walking_the_real_track_progresses_to_arrival_without_false_alarms(korita, seed):
    out, _ = walk_track(korita, seed)
    events = [e for _, ev, _ in out for e in ev]
    assert not [e for e in events if isinstance(e, OffRoute)]
    assert sum(isinstance(e, Arrived) for e in events) == 1 and out[-1][2].arrived
    index = [state.next_waypoint_index for _, _, state in out]
    assert all(b >= a for a, b in itertools.pairwise(index))
    assert {e.index for e in events if isinstance(e, WaypointReached)} == set(range(len(korita[0].waypoints)))


@pytest.mark.parametrize(
    ("seed", "leave_at_m", "speed_mps"),
    [(0, 300.0, 1.2), (1, 550.0, 1.2), (2, 300.0, 1.2), (3, 450.0, 1.0), (4, 550.0, 1.0)],
)
@needs_shared("logs/korita-zbevnica.gpx")
def test_leaving_the_real_track_is_noticed_within_10_s(korita, seed, leave_at_m, speed_mps):
    out, left_s = walk_track(korita, seed, leave_at_m, speed_mps)
    offs = [t for t, ev, _ in out for e in ev if isinstance(e, OffRoute)]
    assert offs, "never noticed"
    assert 0.0 < offs[0] - left_s < 10.0


@pytest.mark.parametrize("seconds", [0.2, 3.0])
@needs_shared("logs/korita-zbevnica.gpx")
def test_a_5_m_gnss_jump_on_the_real_track_is_no_reason_to_reroute(korita, seconds):
    for seed in (5, 6):
        out, _ = walk_track(korita, seed, jump=(300.0, seconds))
        assert not [e for _, ev, _ in out for e in ev if isinstance(e, OffRoute)]


# A route's crossing at waypoint 1, a turn onto the far sidewalk at 2.
ZEBRA_THEN_TURN = [
    K.Instruction(kind=K.INSTRUCTION_KIND_DEPART, waypoint_index=0),
    K.Instruction(kind=K.INSTRUCTION_KIND_CROSSING, waypoint_index=1, crossing_type="zebra"),
    K.Instruction(kind=K.INSTRUCTION_KIND_TURN_RIGHT, waypoint_index=2, turn_deg=90.0),
    K.Instruction(kind=K.INSTRUCTION_KIND_ARRIVE, waypoint_index=3),
]
# From the near kerb over a 10 m street, then 60 m along the far side.
ACROSS_THEN_ALONG = [(0.0, 0.0), (0.0, 10.0), (60.0, 10.0)]
ACROSS_THEN_ALONG_INSTRUCTIONS = [
    K.Instruction(kind=K.INSTRUCTION_KIND_CROSSING, waypoint_index=0, crossing_type="zebra"),
    K.Instruction(kind=K.INSTRUCTION_KIND_ARRIVE, waypoint_index=2),
]


def test_a_crossing_stays_next_until_its_far_kerb_is_behind():
    """Waiting at a zebra's kerb with the estimate wandering 4 and 9 m ahead: the crossing is still the next
    instruction until the user has walked over it and the far kerb (7 m on) is passed by the accuracy too."""
    route = [(0.0, 0.0), (40.0, 0.0), (40.0, 7.0), (80.0, 7.0)]
    follower = RouteFollower(make_route(route, ZEBRA_THEN_TURN))
    walk = [(30.0, 0.0, 90.0, 1.2), (40.0, 4.0, 0.0, 0.0), (40.0, 9.0, 0.0, 0.0)]  # waits at the kerb
    walk += [(40.0, y, 0.0, 1.0) for y in range(1, 8)] + [(47.0, 7.0, 90.0, 1.0)]  # over it at 1 m/s
    for k, (x, y, heading, speed) in enumerate(walk):
        state, _ = follower.update(pose_at(x, y, heading, 4.0, speed), k * 1_000_000_000)
        kind = state.next_instruction.kind
        if k < len(walk) - 1:
            assert kind == K.INSTRUCTION_KIND_CROSSING, (k, state)
    assert kind == K.INSTRUCTION_KIND_ARRIVE  # 7 m past the far kerb, over the 4 m accuracy: the turn is behind too


def test_the_turn_after_a_crossing_is_told_at_its_far_kerb_not_in_the_road():
    """A map's crossing runs about 1 m into each sidewalk: over a 7 m street (y 1..8 of a 9 m crossing), at half of
    it the user was told the turn beyond (andorra_crossing_people: "turn right, 35 metres" 3.3 m short of the far
    kerb; the walker turned along the zebra, in the road)."""
    route = [(0.0, 0.0), (40.0, 0.0), (40.0, 9.0), (80.0, 9.0)]
    follower = RouteFollower(make_route(route, ZEBRA_THEN_TURN))
    next_waypoint = {}
    poses = [(x, 0.0, 90.0) for x in np.arange(30.0, 40.0, 0.5)] + [(40.0, y, 0.0) for y in np.arange(0.0, 9.01, 0.5)]
    for k, (x, y, heading) in enumerate(poses):
        state, _ = follower.update(pose_at(float(x), float(y), heading, 4.0, 1.0), k * 500_000_000)
        next_waypoint[(float(x), float(y))] = state.next_waypoint_index
    assert all(next_waypoint[(40.0, y)] == 2 for y in np.arange(0.0, 6.01, 0.5))  # the far kerb, the turn not told
    assert next_waypoint[(40.0, 8.0)] == 3  # at the far kerb: the turn's waypoint reached, what follows told


@pytest.mark.parametrize("far_kerb_x", [-2.0, 1.6])  # the crossing at 90 and at 70 degrees to the sidewalk
def test_a_crossing_at_the_routes_start_is_told_not_skipped_for_the_far_side_the_estimate_lies_nearer(far_kerb_x):
    """A route planned from a fix 4 m out into a 10 m street: 2 m to a crossing, over it, and on along the far side.
    The user, still on the near side, is nearer the far side's leg than the near one: had the follower taken that
    for a shortcut, the crossing was passed without a word, and the user walked the near sidewalk to the end. Nor
    does walking along the sidewalk, at 70 degrees to the crossing, count as walking over it."""
    route = [(0.0, 0.0), (-2.0, 0.0), (far_kerb_x, 10.0), (60.0, 10.0)]
    follower = RouteFollower(make_route(route, ZEBRA_THEN_TURN))
    told, kinds = [], []
    for k, x in enumerate(np.arange(0.0, 13.0, 1.0)):  # along the near side, the estimate 5.5 m toward the far one
        state, events = follower.update(pose_at(float(x), 5.5, 90.0, 4.0, 1.5), k * 1_000_000_000)
        told += [e.instruction.kind for e in events if isinstance(e, InstructionAhead)]
        kinds.append(state.next_instruction.kind)
    assert K.INSTRUCTION_KIND_CROSSING in told
    assert all(kind == K.INSTRUCTION_KIND_CROSSING for kind in kinds), kinds


def test_without_speed_in_the_poses_a_crossing_is_behind_once_the_estimate_is_15_m_past_its_far_kerb():
    follower = RouteFollower(make_route(ACROSS_THEN_ALONG, ACROSS_THEN_ALONG_INSTRUCTIONS))
    kinds = {}
    for k, x in enumerate(np.arange(0.0, 30.0, 1.0)):
        state, _ = follower.update(pose_at(float(x), 10.0, 90.0, 2.0), k * 1_000_000_000)
        kinds[float(x)] = state.next_instruction.kind
    assert kinds[10.0] == K.INSTRUCTION_KIND_CROSSING and kinds[20.0] == K.INSTRUCTION_KIND_ARRIVE


def test_stepping_toward_a_crossing_and_back_at_its_kerb_is_no_walk_over_it():
    follower = RouteFollower(make_route(ACROSS_THEN_ALONG, ACROSS_THEN_ALONG_INSTRUCTIONS))
    for k in range(60):  # a minute of a step toward the road and a step back, at the kerb
        heading = 0.0 if k % 2 == 0 else 180.0
        state, _ = follower.update(pose_at(0.0, 5.0, heading, 4.0, 0.8), k * 1_000_000_000)  # the fix 5 m out
        assert state.next_instruction.kind == K.INSTRUCTION_KIND_CROSSING, k
        assert state.next_waypoint_index == 1, k
