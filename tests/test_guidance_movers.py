"""Guidance with detection's ground tracks: movers on a collision course are urgent at any range, named, and the
crossing's kerb ends in "no vehicle seen" only after a quiet scan."""

from __future__ import annotations

import math

import pytest

from services.guidance.decide import Guidance
from tests.test_follower import make_route
from tests.test_guidance_rules import obstacles, route_state, sonar
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2

pytestmark = pytest.mark.unit

S, MS = 1_000_000_000, 1_000_000
P = perception_pb2
CROSSING = navigation_pb2.Instruction(
    kind=navigation_pb2.INSTRUCTION_KIND_CROSSING, waypoint_index=7, crossing_type="zebra"
)


def moving_object(
    track_id: int, right_m: float, z_m: float, closing: bool, closest_s: float, closest_m: float, **velocity: float
) -> P.Obstacle:
    """Detection's class-agnostic mover at (right, forward) metres, with its closest approach and velocities."""
    return P.Obstacle(
        id=track_id,
        obstacle_class=P.OBSTACLE_CLASS_OBSTRUCTION,
        label="moving object",
        bearing_deg=math.degrees(math.atan2(right_m, z_m)),
        range_m=math.hypot(right_m, z_m),
        height_band=P.HEIGHT_BAND_BODY,
        moving=True,
        approaching=closing,
        closest_approach_s=closest_s,
        closest_distance_m=closest_m,
        **velocity,
    )


def mover(t_ns: int, x0_m: float, speed_mps: float, z_m: float, start_ns: int = 0) -> P.Obstacle:
    """Something crossing in front of a standing user from the left at `speed_mps`, `z_m` ahead."""
    x = x0_m + speed_mps * (t_ns - start_ns) / S
    closing = -x * speed_mps > 0
    return moving_object(
        1_000_001,
        x,
        z_m,
        closing,
        -x / speed_mps if closing else 0.0,
        z_m if closing else math.hypot(x, z_m),
        ground_velocity_x_mps=speed_mps,
        velocity_x_mps=speed_mps,
    )


def standing(t_ns: int) -> float:
    return 0.0


def walk(
    seconds: float, g: Guidance, movers, route=None, start_ns: int = 0, speed_mps=standing
) -> list[tuple[int, audio_pb2.Cue]]:
    """`seconds` of ticks: obstacles from `movers` at 17 Hz, sonar at 10 Hz, and with a `route` its states and the
    walker's poses (speed from `speed_mps`, standing still by default) at 5 Hz."""
    cues = []
    for k in range(int(seconds * 50)):
        t = start_ns + k * 20 * MS
        if k % 3 == 0:
            g.on_obstacles(obstacles(t), t, "depth")
            g.on_obstacles(obstacles(t, *movers(t)), t, "detection")
        if k % 5 == 0:
            g.on_sonar(sonar(t), t)
        if route is not None and k % 10 == 0:
            g.on_routing_state(route(t), t)
            g.on_pose(pose(speed_mps(t), t), t)
        cues += [(t, c) for c in g.tick(t)]
    return cues


def pose(speed_mps: float, t_ns: int) -> navigation_pb2.Pose:
    p = navigation_pb2.Pose(speed_mps=speed_mps, h_accuracy_m=1.0)
    p.header.stamp_ns, p.header.valid = t_ns, True
    return p


def spoken(cues) -> list[tuple[float, str]]:
    return [(t / S, c.text) for t, c in cues if c.kind == audio_pb2.CUE_KIND_SPEECH]


def test_a_car_from_the_left_is_told_urgent_with_its_side_at_least_3_s_before_it_arrives():
    # 10 m/s, 40 m to the left, passing 1 m ahead of the user: it arrives at 4 s.
    cues = walk(5.0, Guidance(), lambda t: [mover(t, -40.0, 10.0, 1.0)])
    said = spoken(cues)
    warned = [(t, text) for t, text in said if text == "vehicle approaching from the left, wait"]
    assert warned, said
    first_s = warned[0][0]
    assert 4.0 - first_s >= 3.0
    urgent = [c for _, c in cues if c.kind == audio_pb2.CUE_KIND_SPEECH and "approaching" in c.text]
    assert all(c.priority == audio_pb2.CUE_PRIORITY_URGENT for c in urgent)


def test_a_car_passing_far_in_front_or_going_away_is_no_alarm():
    passing = spoken(walk(4.0, Guidance(), lambda t: [mover(t, -30.0, 10.0, 6.0)]))  # 6 m ahead: passes by
    assert not [text for _, text in passing if "wait" in text or "urgent" in text], passing
    going = spoken(walk(3.0, Guidance(), lambda t: [mover(t, 2.0, 10.0, 1.0)]))  # already past, going away
    assert not [text for _, text in going if "wait" in text], going


def kerb(t_ns: int, scan_deg: float = 70.0) -> navigation_pb2.GuidanceState:
    """Standing at the kerb, the head turning left and right (a 5 s cycle). The crossing's waypoint counts as
    reached there: the next one is across the road, due north."""
    head_deg = scan_deg * math.sin(2 * math.pi * t_ns / (5 * S))
    return route_state(
        next_waypoint_index=8,
        distance_to_waypoint_m=7.0,
        bearing_to_waypoint_deg=0.0,
        relative_bearing_deg=-head_deg,
        next_instruction=CROSSING,
        distance_to_instruction_m=1.0,
    )


def test_a_one_way_road_is_announced_with_its_traffic_side_to_look_at_first():
    for side, other in (("right", "left"), ("left", "right")):
        one_way = navigation_pb2.Instruction()
        one_way.CopyFrom(CROSSING)
        one_way.traffic_from = side

        def at_kerb(t_ns: int, crossing: navigation_pb2.Instruction = one_way) -> navigation_pb2.GuidanceState:
            s = kerb(t_ns)
            s.next_instruction.CopyFrom(crossing)
            return s

        texts = [text for _, text in spoken(walk(3.0, Guidance(), lambda t: [], route=at_kerb))]
        assert f"zebra crossing, one-way traffic from the {side}: stop at the kerb, then look {side} and {other}" in (
            texts
        )


def test_no_vehicle_seen_is_never_said_to_a_user_who_does_not_look_both_ways():
    for scan_deg in (0.0, 30.0):
        said = spoken(walk(20.0, Guidance(), lambda t, d=scan_deg: [], route=lambda t, d=scan_deg: kerb(t, d)))
        assert "no vehicle seen" not in [text for _, text in said], scan_deg


def test_a_crossing_beyond_several_waypoints_is_announced_once_and_scanned_at_its_kerb():
    def approach(t_ns: int) -> navigation_pb2.GuidanceState:
        # Waypoints 4..7 every 3 s, 12 m to the crossing at waypoint 7 at first, then standing at its kerb.
        s = t_ns / S
        if s >= 9.0:
            return kerb(t_ns)
        return route_state(
            next_waypoint_index=4 + int(s // 3),
            distance_to_waypoint_m=3.0,
            next_instruction=CROSSING,
            distance_to_instruction_m=12.0 - s,
            h_accuracy_m=1.0,
        )

    cues = walk(18.0, Guidance(), lambda t: [], route=approach, speed_mps=lambda t: 1.0 if t < 9 * S else 0.0)
    said = spoken(cues)
    crossings = [c.reason for _, c in cues if "look left and right" in c.text]
    assert crossings == ["crossing at waypoint 7, 11 m"], said  # 10 m plus the position's 1 m accuracy
    (seen_s,) = [t for t, text in said if text == "no vehicle seen"]
    assert seen_s >= 9.0 + 6.0 - 0.1


def test_at_the_kerb_no_vehicle_seen_comes_after_a_quiet_scan_and_never_while_one_approaches():
    g = Guidance()
    quiet = spoken(walk(8.0, g, lambda t: [], route=kerb))
    texts = [text for _, text in quiet]
    assert "zebra crossing: stop at the kerb, then look left and right" in texts
    (seen_s,) = [t for t, text in quiet if text == "no vehicle seen"]
    assert seen_s >= 6.0
    assert not any("safe" in text for text in texts)

    g = Guidance()
    # A car approaching from the left during the whole scan: no "no vehicle seen" until it has passed + 6 s.
    busy = spoken(walk(14.0, g, lambda t: [mover(t, -50.0, 10.0, 1.0)] if t < 5 * S else [], route=kerb))
    texts = [text for _, text in busy]
    assert "vehicle approaching from the left, wait" in texts
    (seen_s,) = [t for t, text in busy if text == "no vehicle seen"]
    assert seen_s >= 5.0 + 6.0 - 0.1


def test_a_fast_mover_keeps_one_guidance_track_by_the_producers_id_though_its_range_jumps():
    g = Guidance()
    track_ids = set()
    for k in range(60):
        t = k * 60 * MS
        o = mover(t, -30.0, 10.0, 1.0)
        o.range_m += 1.5 if k % 2 else -1.5  # stereo range noise at 25 m: beyond guidance's own gate
        g.on_obstacles(obstacles(t, o), t, "detection")
        g.on_sonar(sonar(t), t)
        g.tick(t)
        track_ids |= {h.track_id for h in g.hazards if h.family == "vehicle"}
    assert len(track_ids) == 1


def test_at_the_kerb_the_kerb_is_said_once_though_the_scan_takes_it_out_of_view_and_back():
    def kerb_ahead(t_ns: int) -> list[P.Obstacle]:
        in_view = (t_ns // (S // 2)) % 5 < 3  # the head scans: seen 1.5 s in each 2.5 s
        return [P.Obstacle(bearing_deg=0.0, range_m=1.7, obstacle_class=P.OBSTACLE_CLASS_KERB)] if in_view else []

    at_crossing = walk(20.0, Guidance(), kerb_ahead, route=kerb)
    said = [text for _, text in spoken(at_crossing)]
    assert said.count("urgent kerb ahead") == 1, said
    told_s = next(t for t, text in spoken(at_crossing) if text == "urgent kerb ahead")
    kerb_beeps = [t / S for t, c in at_crossing if c.kind == audio_pb2.CUE_KIND_BEEP and "kerb" in c.reason]
    assert kerb_beeps and max(kerb_beeps) <= told_s + 0.5, kerb_beeps  # then quiet: the user listens for traffic
    away = walk(20.0, Guidance(), kerb_ahead)  # no crossing: each return is news, and beeped
    assert [text for _, text in spoken(away)].count("urgent kerb ahead") > 1
    assert max(t / S for t, c in away if c.kind == audio_pb2.CUE_KIND_BEEP and "kerb" in c.reason) > 15.0


def test_a_kerb_seen_ahead_near_the_crossing_is_its_kerb_when_the_position_lags():
    """The estimate 9 m from the crossing (4 m accuracy) while the user stands at its kerb, which depth sees."""

    def lagging(t_ns: int) -> navigation_pb2.GuidanceState:
        s = kerb(t_ns)
        s.distance_to_instruction_m, s.h_accuracy_m = 9.0, 4.0
        return s

    def kerb_ahead(t_ns: int) -> list[P.Obstacle]:
        return [P.Obstacle(bearing_deg=0.0, range_m=1.7, obstacle_class=P.OBSTACLE_CLASS_KERB)]

    said = [text for _, text in spoken(walk(14.0, Guidance(), kerb_ahead, route=lagging))]
    assert "no vehicle seen" in said, said
    nothing_seen = [text for _, text in spoken(walk(14.0, Guidance(), lambda t: [], route=lagging))]
    assert "no vehicle seen" not in nothing_seen  # 9 m off and no kerb in sight: not at it


def test_at_the_kerb_a_far_car_approaching_is_told_wait_whatever_distance_it_would_pass_at():
    """A car 40 m off, closing at 8 m/s, predicted to pass 3 m ahead of the kerb (its far track is a few metres
    off): at the kerb the user is about to step into its lane, so it is "approaching, wait"; walking along the
    sidewalk the same car passing 3 m off is no alarm."""
    car = lambda t: [mover(t, -40.0, 8.0, 3.0)]  # noqa: E731
    at_kerb = [text for _, text in spoken(walk(4.0, Guidance(), car, route=kerb))]
    assert "vehicle approaching from the left, wait" in at_kerb, at_kerb
    assert at_kerb.count("vehicle approaching from the left, wait") == 1
    walking = [text for _, text in spoken(walk(4.0, Guidance(), car))]
    assert not [text for text in walking if "wait" in text], walking


def from_the_right_as_seen(t_ns: int, look_right_deg: float, start_ns: int) -> list[P.Obstacle]:
    """A car from the right (10 m/s, from 40 m, passing 1 m ahead) as a head turned `look_right_deg` right sees it."""
    if t_ns < start_ns:
        return []
    car = mover(t_ns, -40.0, 10.0, 1.0, start_ns=start_ns)  # from the left, mirrored: from the right
    car.bearing_deg = -car.bearing_deg - look_right_deg
    car.ground_velocity_x_mps = car.velocity_x_mps = -car.velocity_x_mps
    return [car]


def test_at_the_kerb_traffic_is_told_from_the_side_it_comes_as_the_user_stands_not_as_the_head_turned_sees_it():
    """Arrived facing across the road (due north), the user turns the head 70 deg right to look along it: a car
    from the right is then ahead of the head, or on its left once nearer. It is told from the right."""
    look_right_deg = 70.0

    def looking_right(t_ns: int) -> navigation_pb2.GuidanceState:
        s = kerb(t_ns, scan_deg=0.0)
        s.relative_bearing_deg = -look_right_deg if t_ns >= S else 0.0
        return s

    car = lambda t: from_the_right_as_seen(t, look_right_deg, 2 * S)  # noqa: E731
    said = [text for _, text in spoken(walk(6.0, Guidance(), car, route=looking_right))]
    told = [text for text in said if "approaching" in text]
    assert told and set(told) == {"vehicle approaching from the right, wait"}, said


ROUTE_CROSSING = navigation_pb2.Instruction(
    kind=navigation_pb2.INSTRUCTION_KIND_CROSSING, waypoint_index=1, crossing_type="zebra"
)


def at_crossing(head_deg: float, across_deg: float, distance_m: float = 1.0) -> navigation_pb2.GuidanceState:
    """Routing's state near ROUTE_CROSSING of `make_route`'s route 42, the head at `head_deg`, the next waypoint
    across the road at `across_deg`."""
    return route_state(
        route_id=42,
        next_waypoint_index=2,
        distance_to_waypoint_m=8.0,
        bearing_to_waypoint_deg=across_deg,
        relative_bearing_deg=across_deg - head_deg,
        next_instruction=ROUTE_CROSSING,
        distance_to_instruction_m=distance_m,
        h_accuracy_m=4.0,
    )


def test_the_side_of_traffic_is_from_the_route_across_the_road_whatever_the_head_faced_on_arrival():
    """The route crosses due north from its waypoint 1. The user comes to the kerb with the head already turned
    70 deg right along the road, and keeps it there: a car from the right is told from the right. Without the
    route, the head's heading on arrival is all there is to take as across, and the same car is "ahead"."""
    route = make_route([(0.0, -20.0), (0.0, 0.0), (0.0, 8.0), (0.0, 30.0)], [ROUTE_CROSSING])
    car = lambda t: from_the_right_as_seen(t, 70.0, 1 * S)  # noqa: E731
    g = Guidance()
    g.on_route(route, 0)
    told = {text for _, text in spoken(walk(5.0, g, car, route=lambda t: at_crossing(70.0, 0.0))) if "wait" in text}
    assert told == {"vehicle approaching from the right, wait"}
    unrouted = spoken(walk(5.0, Guidance(), car, route=lambda t: at_crossing(70.0, 0.0)))
    assert {text for _, text in unrouted if "wait" in text} == {"vehicle approaching ahead, wait"}


def test_turning_the_corner_to_the_kerb_is_no_look_both_ways():
    """Walking west to the crossing (within its kerb's radius all along: the position's accuracy is 4 m), the user
    turns the corner south to face across the road, the body sweeping the heading 90 deg, and stands there: no "no
    vehicle seen" until the head, standing, has looked both ways, and 6 s after the user stood still. Before, the
    turn counted as the look and it was said 6 s after arriving, the user still walking."""
    route = make_route([(20.0, 0.0), (0.0, 0.0), (0.0, -8.0), (0.0, -30.0)], [ROUTE_CROSSING])

    def head(t_ns: int) -> float:
        s = t_ns / S
        if s < 5.0:
            return 270.0 - 30.0 * min(max(s - 2.0, 0.0), 3.0)  # the corner, 2-5 s
        return 180.0 + (70.0 * math.sin(2 * math.pi * (s - 8.0) / 5.0) if s >= 8.0 else 0.0)

    def walking(t_ns: int) -> float:
        return 1.0 if t_ns < 5 * S else 0.0

    g = Guidance()
    g.on_route(route, 0)
    said = spoken(walk(16.0, g, lambda t: [], route=lambda t: at_crossing(head(t), 180.0), speed_mps=walking))
    (seen_s,) = [t for t, text in said if text == "no vehicle seen"]
    assert seen_s >= 11.0, said  # stood still at 5 s; looked 45 deg right at 8.6 s, 45 deg left at 11.06 s


def head_on(t_ns: int, right_m: float, z0_m: float = 9.0, closing_mps: float = 2.4) -> P.Obstacle:
    """Someone coming straight along the user's way, `right_m` right of their line, closing at `closing_mps`."""
    z = z0_m - closing_mps * t_ns / S
    return moving_object(
        4_000_001,
        right_m,
        z,
        True,
        z / closing_mps,
        abs(right_m),
        ground_velocity_z_mps=-(closing_mps - 1.0),
        velocity_z_mps=-closing_mps,
    )


@pytest.mark.parametrize(("right_m", "step"), [(0.0, "right"), (0.5, "left"), (-0.5, "right")])
def test_someone_coming_head_on_along_the_way_is_told_with_which_way_to_step_not_to_wait(right_m, step):
    """A person looking at their phone walks at the user: waiting is being walked into. Before, "obstacle
    approaching ahead, wait", and the user stopped in their way. Straight on, the user passes on the profile's side
    (right); a little to one side, on the other."""
    told = {text for _, text in spoken(walk(2.0, Guidance(), lambda t: [head_on(t, right_m)])) if "approaching" in text}
    assert told == {f"obstacle approaching ahead, step {step}"}


def test_someone_coming_head_on_who_passes_clear_is_told_without_a_step():
    """Passing 1.2 m to the left: told it comes, not to step into what the camera cannot see behind (a cyclist
    overtaking on the right hit the walker who stepped right for someone passing 1.7 m off)."""
    told = {text for _, text in spoken(walk(2.0, Guidance(), lambda t: [head_on(t, -1.2)])) if "approaching" in text}
    assert told == {"obstacle approaching ahead"}


def test_with_a_wall_within_reach_on_the_side_to_step_to_the_user_is_told_the_other():
    """Straight on, the profile's side is right; a wall 0.9 m off to the right leaves no room there."""
    wall = P.Obstacle(
        id=7,
        obstacle_class=P.OBSTACLE_CLASS_OBSTRUCTION,
        bearing_deg=60.0,
        range_m=0.9,
        height_band=P.HEIGHT_BAND_BODY,
    )
    cues = walk(2.0, Guidance(), lambda t: [head_on(t, 0.0), wall])
    told = {text for _, text in spoken(cues) if "approaching" in text}
    assert told == {"obstacle approaching ahead, step left"}
