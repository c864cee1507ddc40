"""Guidance decisions: seed 002's beep choice, seed 004's order and fusion, the beacon, speech rhythm, user
commands, degraded modes and profiles, all on simulated time."""

from __future__ import annotations

import random
import time
from collections.abc import Callable
from itertools import pairwise

import pytest

from services.guidance.beep_table import BEEP_TABLES
from services.guidance.commands import Profile, load_profile
from services.guidance.decide import Guidance
from services.guidance.fusion import DROP_CLASSES, Hazard, Measurement, Tracker, fuse
from services.guidance.priority import beep_targets, rank, speech_order
from tests.test_follower import make_route, pose_at
from wayfinder.clock import Clock
from wayfinder.domain.polar_grid import GRID_6X2, LAYOUTS
from wayfinder.domain.rig import BELT, SONAR_FOV_DEG
from wayfinder.domain.route_follower import RouteFollower
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2, sensors_pb2
from wayfinder.settings import SettingsError

pytestmark = pytest.mark.unit

S, MS = 1_000_000_000, 1_000_000
P = perception_pb2
BEEP, SPEECH, BEACON = audio_pb2.CUE_KIND_BEEP, audio_pb2.CUE_KIND_SPEECH, audio_pb2.CUE_KIND_BEACON
URGENT = audio_pb2.CUE_PRIORITY_URGENT


def obstacle(
    bearing_deg: float, range_m: float, cls: int = P.OBSTACLE_CLASS_OBSTRUCTION, band: int = P.HEIGHT_BAND_BODY
) -> perception_pb2.Obstacle:
    return P.Obstacle(bearing_deg=bearing_deg, range_m=range_m, obstacle_class=cls, height_band=band)


def obstacles(stamp_ns: int, *obs: perception_pb2.Obstacle) -> perception_pb2.ObstacleList:
    msg = P.ObstacleList(obstacles=obs)
    msg.header.stamp_ns, msg.header.valid = stamp_ns, True
    return msg


def sonar(stamp_ns: int, **ranges_m: float) -> sensors_pb2.SonarRanges:
    """The belt's four beams; those named get an echo at that range, the others none."""
    msg = sensors_pb2.SonarRanges()
    msg.header.stamp_ns, msg.header.valid = stamp_ns, True
    for m in BELT:
        msg.readings.add(
            sensor_id=m.sensor_id,
            azimuth_deg=m.azimuth_deg,
            fov_deg=SONAR_FOV_DEG,
            range_m=ranges_m.get(m.sensor_id, 0.0),
            valid=m.sensor_id in ranges_m,
        )
    return msg


def route_state(**fields: object) -> navigation_pb2.GuidanceState:
    values = {
        "route_id": 1,
        "next_waypoint_index": 1,
        "distance_to_waypoint_m": 40.0,
        "relative_bearing_deg": 30.0,
        "distance_remaining_m": 300.0,
        "on_route": True,
        "h_accuracy_m": 3.0,
    } | fields
    msg = navigation_pb2.GuidanceState(**values)  # type: ignore[arg-type]
    msg.header.valid = True
    return msg


def hazard(
    fam: str,
    urgent: bool,
    range_m: float = 3.0,
    bearing_deg: float = 0.0,
    track_id: int = 0,
    band: int = P.HEIGHT_BAND_BODY,
    cls: int | None = None,
) -> Hazard:
    classes = {
        "vehicle": P.OBSTACLE_CLASS_VEHICLE,
        "bicycle": P.OBSTACLE_CLASS_BICYCLE,
        "person": P.OBSTACLE_CLASS_PERSON,
        "obstruction": P.OBSTACLE_CLASS_OBSTRUCTION,
    }
    return Hazard(
        classes[fam] if cls is None else cls,
        fam,
        bearing_deg,
        range_m,
        "vision",
        0,
        band,
        track_id=track_id,
        urgent=urgent,
    )


def command(kind: int, verbosity: int = 0) -> audio_pb2.UserCommand:
    return audio_pb2.UserCommand(kind=kind, verbosity=verbosity)


Feed = Callable[[Guidance, int], None]


class Walk:
    """Ticks a Guidance every 20 ms, with depth obstacles every 3rd tick (16.7 Hz), sonar every 5th (10 Hz),
    routing's state every 10th (5 Hz) and localization's pose every 5th (10 Hz)."""

    def __init__(self, guidance: Guidance | None = None, tick_ms: int = 20) -> None:
        self.g = guidance or Guidance()
        self.t_ns = 0
        self.tick_ns = tick_ms * MS
        self.cues: list[tuple[int, audio_pb2.Cue]] = []

    def run(
        self,
        seconds: float,
        depth: Callable[[int], list[perception_pb2.Obstacle]] | None = None,
        echoes: Callable[[int], dict[str, float]] | None = None,
        route: Callable[[int], object] | None = None,
        camera: bool = True,
        belt: bool = True,
        poses: Callable[[int], navigation_pb2.Pose] | None = None,
    ) -> None:
        end = self.t_ns + int(seconds * S)
        while self.t_ns < end:
            t, k = self.t_ns, self.t_ns // self.tick_ns
            if camera and k % 3 == 0:
                self.g.on_obstacles(obstacles(t, *(depth(t) if depth else [])), t)
            if belt and k % 5 == 0:
                self.g.on_sonar(sonar(t, **(echoes(t) if echoes else {})), t)
            if route and k % 10 == 0:
                state = route(t)
                if state is not None:
                    self.g.on_routing_state(state, t)  # type: ignore[arg-type]
            if poses and k % 5 == 0:
                self.g.on_pose(poses(t), t)
            self.cues += [(t, c) for c in self.g.tick(t)]
            self.t_ns += self.tick_ns

    def of(self, kind: int, since_ns: int = 0) -> list[tuple[int, audio_pb2.Cue]]:
        return [(t, c) for t, c in self.cues if c.kind == kind and t >= since_ns]

    def said(self, since_ns: int = 0) -> list[str]:
        return [c.text for _, c in self.of(SPEECH, since_ns)]


# -- seed 002: which bin beeps -------------------------------------------------------------------------------


def seed_bin(i: int, j: int) -> tuple[int, int]:
    """The seed's b_ij (i = 1 for 2-4 m, 2 for 0-2 m; j = 1..6 from its [-60,-50], on the right in its
    convention) as this code's (sector, band) of seed002_6x2, positive right."""
    return 6 - j, 1 if i == 1 else 0


@pytest.mark.parametrize(
    ("present", "told"),
    [
        ([(1, 5), (2, 2)], [(2, 2)]),  # example 1: the closer one
        ([(1, 5), (1, 1)], [(1, 5)]),  # example 2: the more frontal at the same depth
        ([(2, 2), (2, 5)], [(2, 2), (2, 5)]),  # example 3: symmetric lateral bins, both
    ],
)
def test_seed_002_examples_choose_the_beeped_bins(present, told):
    placed = [(hazard("obstruction", False, track_id=n), seed_bin(*b)) for n, b in enumerate(present)]
    assert sorted((t.sector, t.band) for t in beep_targets(placed, GRID_6X2)) == sorted(seed_bin(*b) for b in told)


def test_symmetric_lateral_bins_beep_once_in_each_ear():
    w = Walk()
    w.run(0.5, depth=lambda t: [obstacle(-35.0, 1.5), obstacle(35.0, 1.5)])
    first = [c for t, c in w.of(BEEP) if t == w.of(BEEP)[0][0]]
    assert sorted(c.channel for c in first) == [audio_pb2.AUDIO_CHANNEL_LEFT, audio_pb2.AUDIO_CHANNEL_RIGHT]
    assert all(c.priority == audio_pb2.CUE_PRIORITY_WARNING and c.distance_m == pytest.approx(1.5) for c in first)


def test_frontal_beep_is_on_both_ears_near_and_on_its_side_far():
    for range_m, channel in ((1.5, audio_pb2.AUDIO_CHANNEL_BOTH), (3.0, audio_pb2.AUDIO_CHANNEL_RIGHT)):
        w = Walk()
        w.run(0.3, depth=lambda t, r=range_m: [obstacle(10.0, r)])
        (_, cue), *_ = w.of(BEEP)
        assert cue.channel == channel and cue.azimuth_deg == pytest.approx(10.0)
    w = Walk()
    w.run(0.3, depth=lambda t: [obstacle(-10.0, 1.6), obstacle(10.0, 1.4)])  # both frontal bins, both ears: one beep
    ((_, cue),) = w.of(BEEP)
    assert cue.channel == audio_pb2.AUDIO_CHANNEL_BOTH and cue.distance_m == pytest.approx(1.4)


@pytest.mark.parametrize(
    ("bearing_deg", "range_m", "sound"),
    [
        (-10.0, 1.5, (2637.0, 4, audio_pb2.AUDIO_CHANNEL_BOTH)),  # Table 5: frontal near, four beeps on both ears
        (10.0, 3.0, (2637.0, 1, audio_pb2.AUDIO_CHANNEL_RIGHT)),  # frontal far: one, on its own side
        (-35.0, 1.5, (261.0, 1, audio_pb2.AUDIO_CHANNEL_LEFT)),  # lateral: one low beep on its side, near or far
        (55.0, 3.5, (261.0, 1, audio_pb2.AUDIO_CHANNEL_RIGHT)),  # the 6x2 grid's outer sector shares Table 5's row
    ],
)
def test_guidance_decides_the_whole_beep_from_table_5(bearing_deg, range_m, sound):
    w = Walk()
    w.run(0.3, depth=lambda t: [obstacle(bearing_deg, range_m)])
    (_, cue), *_ = w.of(BEEP)
    assert (cue.frequency_hz, cue.repetitions, cue.channel) == sound
    assert (cue.duration_s, cue.interval_s) == (0.05, pytest.approx(0.1))


@pytest.mark.parametrize(
    ("bearing_deg", "range_m", "sound"),
    [
        (-10.0, 1.0, (2637.0, 6, audio_pb2.AUDIO_CHANNEL_BOTH)),  # Table 1: frontal, nearest band
        (10.0, 2.2, (2637.0, 2, audio_pb2.AUDIO_CHANNEL_BOTH)),  # frontal, middle band
        (-10.0, 3.5, (2637.0, 1, audio_pb2.AUDIO_CHANNEL_LEFT)),  # frontal, far band: its own side
        (40.0, 1.0, (261.0, 6, audio_pb2.AUDIO_CHANNEL_RIGHT)),  # lateral: repetitions by band too
    ],
)
def test_with_the_4x3_grid_guidance_beeps_by_table_1(bearing_deg, range_m, sound):
    w = Walk()
    w.g.on_grid(perception_pb2.ObstacleGrid(layout="seed002_4x3"), 0)
    w.run(0.3, depth=lambda t: [obstacle(bearing_deg, range_m)])
    (_, cue), *_ = w.of(BEEP)
    assert (cue.frequency_hz, cue.repetitions, cue.channel) == sound


def test_smooth_rate_profile_beeps_faster_the_nearer():
    def burst(range_m: float) -> tuple[int, float]:
        w = Walk(Guidance(Profile(beep_smooth_rate=True)))
        w.run(0.3, depth=lambda t: [obstacle(-10.0, range_m)])
        (_, cue), *_ = w.of(BEEP)
        return cue.repetitions, cue.interval_s

    near, nearer = burst(1.9), burst(0.6)
    assert near[0] <= nearer[0] <= 4 and near[1] > nearer[1] > 0.1 - 1e-9


def test_every_beep_table_covers_its_grid():
    for name, table in BEEP_TABLES.items():
        assert table.layout is LAYOUTS[name]
        assert len(table.cells) == table.layout.sectors
        assert all(len(row) == table.layout.ranges for row in table.cells)
    assert set(BEEP_TABLES) == set(LAYOUTS)


# -- seed 004: order of relevance ------------------------------------------------------------------------------


def test_table_2_full_order():
    order = [
        ("vehicle", True),
        ("bicycle", True),
        ("vehicle", False),
        ("person", True),
        ("obstruction", True),
        ("bicycle", False),
        ("person", False),
        ("obstruction", False),
    ]
    hazards = [hazard(f, u, track_id=i) for i, (f, u) in enumerate(order)]
    shuffled = hazards[:]
    random.Random(4).shuffle(shuffled)
    assert speech_order(shuffled) == hazards
    assert [rank(h) for h in hazards] == list(range(1, 9))


def test_seed_004_normal_vehicle_before_urgent_pedestrian():
    far_car, near_person = hazard("vehicle", False, range_m=4.0), hazard("person", True, range_m=1.5)
    assert speech_order([near_person, far_car]) == [far_car, near_person]


def test_head_level_and_drop_offs_rank_as_urgent_obstructions():
    head = hazard("obstruction", False, band=P.HEIGHT_BAND_HEAD)
    kerb = hazard("obstruction", False, band=P.HEIGHT_BAND_NEGATIVE, cls=P.OBSTACLE_CLASS_KERB)
    assert rank(head) == rank(kerb) == rank(hazard("obstruction", True)) == 5
    assert rank(hazard("person", True)) < rank(head) < rank(hazard("bicycle", False))


def test_equal_rank_goes_to_the_nearer_then_the_more_frontal():
    a, b, c = (
        hazard("person", False, range_m=r, bearing_deg=az, track_id=i)
        for i, (r, az) in enumerate(((2.5, 30.0), (2.5, -5.0), (1.8, 40.0)))
    )
    assert speech_order([a, b, c]) == [c, b, a]


# -- fusion ----------------------------------------------------------------------------------------------------


def test_sonar_only_obstruction_still_warns():
    (m,) = fuse([], sonar(0, centre_left=1.6))
    assert (m.bearing_deg, m.range_m, m.range_source) == (-15.0, 1.6, "sonar")
    w = Walk()
    w.run(0.5, echoes=lambda t: {"centre_left": 1.6})
    (_, cue), *_ = w.of(BEEP)
    assert cue.azimuth_deg == pytest.approx(-15.0) and cue.distance_m == pytest.approx(1.6)
    assert "range from sonar" in cue.reason


def test_overlapping_beams_that_see_one_object_make_one_hazard():
    both = sonar(0, centre_left=1.5, centre_right=1.6)
    (m,) = fuse([], both)
    assert (m.bearing_deg, m.range_m) == (0.0, 1.5)
    (v,) = fuse([obstacles(0, obstacle(0.0, 1.7, P.OBSTACLE_CLASS_PERSON))], both)
    assert (v.obstacle_class, v.range_m, v.range_source) == (P.OBSTACLE_CLASS_PERSON, 1.5, "sonar")
    assert len(fuse([], sonar(0, left=1.0, centre_left=3.0))) == 2  # different echoes: two objects


def test_vision_only_object_without_range_gets_5_m():
    (m,) = fuse([obstacles(0, obstacle(5.0, 0.0, P.OBSTACLE_CLASS_VEHICLE))], None)
    assert (m.range_m, m.range_source) == (5.0, "default")
    w = Walk(Guidance(Profile(verbosity="all")))
    w.run(0.5, depth=lambda t: [obstacle(5.0, 0.0, P.OBSTACLE_CLASS_VEHICLE)])
    assert w.said() == ["vehicle ahead, 5 metres"] and not w.of(BEEP)  # beyond the grid: spoken, not beeped


def test_below_3_m_the_sonar_range_wins_beyond_vision():
    (near,) = fuse([obstacles(0, obstacle(10.0, 2.4))], sonar(5, centre_right=2.1))
    assert (near.range_m, near.range_source, near.stamp_ns) == (2.1, "sonar", 5)
    (far,) = fuse([obstacles(0, obstacle(10.0, 3.8))], sonar(5, centre_right=3.5))
    assert (far.range_m, far.range_source) == (3.8, "vision")  # the echo was that object: not a second one
    (unranged,) = fuse([obstacles(0, obstacle(40.0, 0.0, P.OBSTACLE_CLASS_PERSON))], sonar(5, right=1.2))
    assert (unranged.range_m, unranged.range_source) == (1.2, "sonar")


def test_an_echo_far_from_visions_range_is_another_object():
    ms = sorted(fuse([obstacles(0, obstacle(10.0, 4.0))], sonar(5, centre_right=1.2)), key=lambda m: m.range_m)
    assert [(m.range_m, m.range_source, m.bearing_deg) for m in ms] == [(1.2, "sonar", 15.0), (4.0, "vision", 10.0)]


def test_an_echo_is_the_range_of_the_one_object_it_best_matches():
    """Issue 16: the centre-right beam (-15..45 deg) echoes off a wall at 35 deg, 1.75 m; the obstacle ahead at
    -10 deg, 2.2 m, kept its own range instead of taking the wall's (and being told 0.5 m nearer than it is)."""
    ms = fuse([obstacles(0, obstacle(-10.0, 2.2), obstacle(35.0, 2.0))], sonar(5, centre_right=1.75))
    assert sorted((m.bearing_deg, m.range_m, m.range_source) for m in ms) == [
        (-10.0, 2.2, "vision"),
        (35.0, 1.75, "sonar"),
    ]


def test_an_echo_1_m_from_visions_range_is_another_object_not_its_range():
    ms = fuse([obstacles(0, obstacle(35.0, 2.0))], sonar(5, right=1.2))  # the right beam: 15..75 deg
    assert sorted((m.bearing_deg, m.range_m, m.range_source) for m in ms) == [
        (35.0, 2.0, "vision"),
        (60.0, 1.2, "sonar"),  # in the part of the beam the silent centre-right one (-15..45) does not cover
    ]


def test_an_echo_is_placed_where_only_the_beams_that_heard_it_look():
    """Issue 16: a facade 1.2 m right of the walk echoes in the right beam's outer part while the centre-right beam
    hears nothing at that range; told on the right beam's axis (45 deg), where the facade is 1.7 m off, it was a
    false cue. An echo heard by a beam whose neighbours both cover all of it, or by two beams, stays on the axes."""

    def bearings(**echoes: float) -> list[float]:
        return sorted(m.bearing_deg for m in fuse([], sonar(0, **echoes)))

    assert bearings(right=1.3) == [60.0]
    assert bearings(left=1.3) == [-60.0]
    # A farther echo: the near one is not in its beam, nor is the far one in the silent centre-left's (-45..15).
    assert bearings(right=1.3, centre_right=2.5) == [30.0, 60.0]
    assert bearings(right=1.3, centre_right=0.9) == [15.0, 45.0]  # nearer: it may hide the right one's
    assert bearings(centre_right=1.3) == [15.0]  # both neighbours cover the whole beam between them
    assert bearings(centre_right=1.3, right=1.4) == [30.0]  # one object between them
    assert bearings(centre_left=1.3, left=2.5) == [-45.0, -15.0]


def test_with_fresh_vision_an_unclaimed_echo_beyond_3_m_is_not_a_hazard_of_its_own():
    """Seed 004 trusts vision beyond 3 m: an echo there that no vision object matches was told on the beam's axis,
    30 degrees from what echoed (issue 16: 5 of straight_sidewalk's 24 false cues). Nearer, or with vision stale, it
    still warns."""
    (m,) = fuse([obstacles(0, obstacle(35.0, 3.2))], sonar(5, centre_left=3.9))
    assert (m.bearing_deg, m.range_m) == (35.0, 3.2)
    assert [(m.bearing_deg, m.range_m) for m in fuse([], sonar(5, centre_left=3.9))] == [(-15.0, 3.9)]
    near = fuse([obstacles(0, obstacle(35.0, 3.2))], sonar(5, centre_left=1.4))
    assert sorted((m.bearing_deg, m.range_m) for m in near) == [(-15.0, 1.4), (35.0, 3.2)]


def test_a_drop_off_seen_in_one_frame_only_is_not_told():
    """Issue 16: the depth service's single-frame drops on flat ground became "kerb ahead" beeps and speech; a real
    kerb is seen frame after frame and is told from its second frame."""
    kerb = obstacle(0.0, 1.6, P.OBSTACLE_CLASS_KERB, band=P.HEIGHT_BAND_NEGATIVE)
    w = Walk()
    w.run(0.4, depth=lambda t: [kerb] if t == 0 else [])  # in the first frame only
    assert not [c for _, c in w.of(BEEP) + w.of(SPEECH) if "kerb" in c.reason]
    w = Walk()
    w.run(0.6, depth=lambda t: [kerb])
    assert [c for _, c in w.of(BEEP) if "kerb" in c.reason]


def test_head_level_and_drop_offs_never_take_a_sonar_range():
    ms = fuse(
        [
            obstacles(
                0,
                obstacle(-10.0, 1.8, band=P.HEIGHT_BAND_HEAD),
                obstacle(0.0, 2.2, P.OBSTACLE_CLASS_KERB, band=P.HEIGHT_BAND_NEGATIVE),
            )
        ],
        sonar(5, centre_left=1.5),
    )
    assert sorted((m.range_m, m.range_source) for m in ms) == [(1.5, "sonar"), (1.8, "vision"), (2.2, "vision")]


def test_a_detected_object_takes_the_range_of_its_depth_bin_and_is_not_counted_twice():
    (m,) = fuse([obstacles(0, obstacle(-10.0, 3.4)), obstacles(0, obstacle(-6.0, 0.0, P.OBSTACLE_CLASS_PERSON))], None)
    assert (m.obstacle_class, m.range_m, m.bearing_deg) == (P.OBSTACLE_CLASS_PERSON, 3.4, -6.0)


def track(
    ranges_m: list[float], dt_s: float = 0.1, profile: Profile | None = None, cls: int = P.OBSTACLE_CLASS_PERSON
) -> Hazard:
    tracker = Tracker(profile or Profile())
    hazards: list[Hazard] = []
    for i, r in enumerate(ranges_m):
        t = int(i * dt_s * S)
        hazards = tracker.update([Measurement(cls, "", 0.0, r, "vision", t)], t)
        assert len(hazards) == (0 if i == 0 and cls in DROP_CLASSES else 1)  # a drop-off: from its second frame
    return hazards[0]


def test_approaching_and_departing_with_speed_and_time_to_collision():
    coming = track([4.0 - 0.12 * i for i in range(11)])  # 1.2 m/s
    assert coming.approaching and not coming.departing
    assert coming.closing_mps == pytest.approx(1.2, abs=0.01) and coming.ttc_s == pytest.approx(2.8 / 1.2, abs=0.05)
    going = track([2.0 + 0.1 * i for i in range(11)])
    assert going.departing and not going.approaching and going.ttc_s is None and not going.urgent
    assert track([2.0, 1.9]).closing_mps is None  # too short a history to tell


def test_urgent_below_2_m_approaching_or_below_1_m_whatever():
    assert track([2.6 - 0.1 * i for i in range(10)]).urgent  # 1.7 m, approaching
    assert not track([3.5 - 0.1 * i for i in range(10)]).urgent  # 2.6 m
    assert not track([1.5] * 10).urgent  # a wall beside the path: near, not approaching
    assert track([0.8] * 10).urgent
    # A drop-off 1.5 m ahead, neared slowly (the camera never sees it nearer): urgent however slow the approach.
    assert track([1.6 - 0.01 * i for i in range(10)], cls=P.OBSTACLE_CLASS_DROP_OFF).urgent
    assert not track([2.6 - 0.01 * i for i in range(10)], cls=P.OBSTACLE_CLASS_DROP_OFF).urgent


def test_urgent_beeps_quicken_only_while_the_hazard_closes_in():
    closing = Walk(Guidance(Profile(verbosity="beeps_only")))
    closing.run(2.5, depth=lambda t: [obstacle(-10.0, 1.9 - 0.3 * t / S)])
    fast = [t for t, c in closing.of(BEEP) if c.priority == URGENT]
    stopped = Walk(Guidance(Profile(verbosity="beeps_only")))  # at a kerb being probed: urgent, not closing
    stopped.run(4.0, depth=lambda t: [obstacle(0.0, 1.5, P.OBSTACLE_CLASS_DROP_OFF)])
    slow = [t for t, c in stopped.of(BEEP) if c.priority == URGENT]
    assert len(fast) >= 3 and all(b - a == 500 * MS for a, b in pairwise(fast[1:]))
    assert len(slow) == 4 and all(b - a == 1 * S for a, b in pairwise(slow))


def test_urgent_approach_through_guidance_is_beeped_and_said_at_once():
    w = Walk()
    w.run(3.0, depth=lambda t: [obstacle(-10.0, max(0.5, 4.0 - 1.2 * t / S))])
    urgent_beeps = [(t, c) for t, c in w.of(BEEP) if c.priority == URGENT]
    assert urgent_beeps and "approaching" in urgent_beeps[0][1].reason
    (t_said, cue), *_ = w.of(SPEECH)
    assert cue.text == "urgent obstacle ahead" and cue.priority == URGENT
    assert t_said == urgent_beeps[0][0]  # the same tick
    assert 4.0 - 1.2 * t_said / S < 2.0


# -- rhythm: beacon, speech, repetition, hysteresis ------------------------------------------------------------


def test_beacon_every_500_ms_carrying_only_the_azimuth():
    w = Walk()
    w.run(5.0, route=lambda t: route_state(relative_bearing_deg=-25.0))
    beacons = w.of(BEACON)
    times = [t for t, _ in beacons]
    assert len(beacons) == 10 and all(b - a == 500 * MS for a, b in pairwise(times))
    for _, c in beacons:
        assert c.azimuth_deg == -25.0 and c.channel == audio_pb2.AUDIO_CHANNEL_SPATIAL and c.distance_m == 0
        assert c.duration_s == pytest.approx(0.05) and c.priority == audio_pb2.CUE_PRIORITY_NAVIGATION
        assert 300 <= c.deadline_ms <= 500 and "waypoint 1" in c.reason


def test_beacon_turns_diffuse_then_silent_as_position_error_nears_the_distance_left():
    for accuracy_m, channels in (
        (5.0, {audio_pb2.AUDIO_CHANNEL_SPATIAL}),
        (8.0, {audio_pb2.AUDIO_CHANNEL_BOTH}),
        (25.0, set()),
    ):
        w = Walk()
        w.run(1.0, route=lambda t, a=accuracy_m: route_state(distance_to_waypoint_m=20.0, h_accuracy_m=a))
        assert {c.channel for _, c in w.of(BEACON)} == channels


def test_beacon_is_diffuse_while_the_heading_is_unknown_or_poor():
    """Localization sends poses before it has a heading (no compass accepted, no GNSS course yet), marked 180 deg.
    A beacon placed against that heading pointed anywhere: a walker following it turned in circles."""
    for heading_accuracy_deg, channel in (
        (0.0, audio_pb2.AUDIO_CHANNEL_SPATIAL),  # not stated: as before
        (20.0, audio_pb2.AUDIO_CHANNEL_SPATIAL),
        (60.0, audio_pb2.AUDIO_CHANNEL_BOTH),
        (180.0, audio_pb2.AUDIO_CHANNEL_BOTH),
    ):
        w = Walk()
        w.run(1.0, route=lambda t, a=heading_accuracy_deg: route_state(heading_accuracy_deg=a))
        beacons = [c for _, c in w.of(BEACON)]
        assert beacons and {c.channel for c in beacons} == {channel}
        assert ("heading +-" in beacons[0].reason) == (channel == audio_pb2.AUDIO_CHANNEL_BOTH)


def test_beacon_mute_and_unmute():
    w = Walk()
    w.run(1.0, route=lambda t: route_state())
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_MUTE_BEACON), w.t_ns)
    muted_at = w.t_ns
    w.run(2.0, route=lambda t: route_state())
    assert not w.of(BEACON, since_ns=muted_at) and "beacon off" in w.said(muted_at)
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_UNMUTE_BEACON), w.t_ns)
    back_at = w.t_ns
    w.run(1.0, route=lambda t: route_state())
    assert w.of(BEACON, since_ns=back_at)[0][0] == back_at and len(w.of(BEACON, since_ns=back_at)) == 2


def test_speech_at_most_every_2_s_except_a_new_urgent_hazard():
    def scene(t: int) -> list[perception_pb2.Obstacle]:
        s = t / S
        objs = [obstacle(-40.0, 3.5, P.OBSTACLE_CLASS_PERSON)]
        if s > 0.3:
            objs.append(obstacle(45.0, 4.5, P.OBSTACLE_CLASS_BICYCLE))
        if s > 0.6:
            objs.append(obstacle(5.0, 0.0, P.OBSTACLE_CLASS_VEHICLE))
        if s > 2.5:  # a cyclist coming straight at the user at 3 m/s from 5 m
            objs.append(obstacle(-5.0, max(0.6, 5.0 - 3.0 * (s - 2.5)), P.OBSTACLE_CLASS_BICYCLE))
        return objs

    def route(t: int) -> navigation_pb2.GuidanceState:
        return route_state(next_waypoint_index=1 + int(t / S) // 2)  # a waypoint every 2 s

    w = Walk(Guidance(Profile(verbosity="all")))
    w.run(8.0, depth=scene, route=route)
    spoken = w.of(SPEECH)
    assert len(spoken) >= 4
    urgent_new = [t for t, c in spoken if c.text == "urgent bicycle ahead"]
    assert len(urgent_new) == 1
    gaps = [(b[0] - a[0], b[1].text) for a, b in pairwise(spoken)]
    assert any(gap < 2 * S and text == "urgent bicycle ahead" for gap, text in gaps)  # it did jump the queue
    assert all(gap >= 2 * S for gap, text in gaps if text != "urgent bicycle ahead")


def test_what_stands_beside_the_path_is_told_not_alarmed_about():
    def scene(t: int) -> list[perception_pb2.Obstacle]:
        return [obstacle(-60.0, 0.8), obstacle(45.0, 0.9)]  # 0.69 m and 0.64 m to the side: passed at arm's length

    w = Walk()
    w.run(3.0, depth=scene)
    assert w.cues and not [c for _, c in w.cues if c.priority == audio_pb2.CUE_PRIORITY_URGENT]
    w = Walk()
    w.run(3.0, depth=lambda t: [obstacle(-60.0, 0.8, P.OBSTACLE_CLASS_PERSON)])  # a person beside may step in
    assert [c for _, c in w.cues if c.priority == audio_pb2.CUE_PRIORITY_URGENT]


def test_a_burst_of_urgent_hazards_is_spaced_unless_more_important():
    def scene(t: int) -> list[perception_pb2.Obstacle]:
        objs = []
        if t >= 1 * S:
            objs.append(obstacle(-30.0, 0.8))
        if t >= 1300 * MS:
            objs.append(obstacle(40.0, 0.9, P.OBSTACLE_CLASS_VEHICLE))
        if t >= 1500 * MS:
            objs.append(obstacle(0.0, 0.7, P.OBSTACLE_CLASS_PERSON))
        return objs

    w = Walk()
    w.run(4.0, depth=scene)
    said = {c.text: t for t, c in w.of(SPEECH)}
    assert list(said) == ["urgent obstacle on the left", "urgent vehicle on the right", "urgent person ahead"]
    obstruction, vehicle, person = said.values()
    assert vehicle - obstruction < 400 * MS  # Table 2: a vehicle outranks an obstruction, at once
    assert 1 * S <= person - vehicle < 1100 * MS  # a person does not: after a second, not on top of it


def test_an_unchanged_hazard_is_said_once_and_beeps_at_its_period():
    w = Walk(Guidance(Profile(verbosity="all")))
    w.run(6.0, depth=lambda t: [obstacle(-8.0, 3.0, P.OBSTACLE_CLASS_VEHICLE)])
    assert w.said() == ["vehicle ahead, 3 metres"]
    beeps = [t for t, _ in w.of(BEEP)]
    assert len(beeps) == 6 and all(b - a == 1 * S for a, b in pairwise(beeps))


def test_a_hazard_oscillating_across_a_sector_edge_does_not_flap():
    # Depth reports a bin's centre: an object on the 0-degree edge flips between -10 and +10 frame by frame.
    w = Walk(Guidance(Profile(verbosity="all")))
    w.run(5.0, depth=lambda t: [obstacle(-10.0 if (t // (60 * MS)) % 2 == 0 else 10.0, 3.0, P.OBSTACLE_CLASS_PERSON)])
    beeps = w.of(BEEP)
    assert len(beeps) == 5 and {c.channel for _, c in beeps} == {audio_pb2.AUDIO_CHANNEL_LEFT}
    # The held sector's sound throughout: Table 5's frontal-left far cell, one 2637 Hz beep on the left ear.
    assert {(c.frequency_hz, c.repetitions) for _, c in beeps} == {(2637.0, 1)}
    assert w.said() == ["person ahead, 3 metres"]


def test_a_hazard_oscillating_across_a_band_edge_does_not_flap():
    w = Walk(Guidance(Profile(verbosity="all")))
    w.run(5.0, depth=lambda t: [obstacle(30.0, 2.0 + (0.08 if (t // (60 * MS)) % 2 else -0.08))])
    beeps = w.of(BEEP)
    assert [t for t, _ in beeps] == [0, 4 * S]  # lateral and unchanged: at its (lateral) period, not per flip
    assert len({round(c.distance_m) for _, c in beeps}) == 1


def test_beeps_sound_at_once_for_news_not_for_a_hazard_leaving_or_calming_down():
    def scene(t: int) -> list[perception_pb2.Obstacle]:
        objs = [obstacle(-35.0, 1.5)]  # a wall alongside on the left, all along
        if 2 * S <= t < 3 * S:
            objs.append(obstacle(0.0, 1.6))  # something ahead appears (announced over the wall), then is gone
        return objs

    w = Walk(Guidance(Profile(verbosity="beeps_only")))
    w.run(8.0, depth=scene)
    times = [t for t, _ in w.of(BEEP)]
    assert times[0] == 0 and 2 * S <= times[1] < 2 * S + 100 * MS  # the wall, then at once for the news ahead
    assert times[2] - times[1] == 1 * S  # the frontal one at its period; none when it went, nor for the wall
    assert times[3] - times[2] == 4 * S  # the wall alone again: at its lateral period


def test_a_hazard_back_in_front_is_news_at_once():
    # An echo ahead for 1 s, gone for 1 s, back: each return beeps at once, not at the next period.
    w = Walk(Guidance(Profile(verbosity="beeps_only")))
    w.run(6.0, depth=lambda t: [obstacle(0.0, 1.5)] if (t // S) % 2 == 0 else [])
    times = [t for t, _ in w.of(BEEP)]
    for back_s in (2, 4):
        assert any(back_s * S <= t < back_s * S + 100 * MS for t in times), (back_s, times)


def test_a_hazard_that_really_moves_to_another_sector_follows_after_the_hold():
    w = Walk()
    w.run(4.0, depth=lambda t: [obstacle(-10.0 if t < 2 * S else 30.0, 3.0)])
    beeps = w.of(BEEP)
    moved = [t for t, c in beeps if c.azimuth_deg > 20]
    assert moved and 2 * S + 400 * MS <= moved[0] <= 2 * S + 700 * MS
    assert all(c.azimuth_deg < 0 for t, c in beeps if t < moved[0])


# -- route phrases -----------------------------------------------------------------------------------------------


def test_route_phrases_waypoint_crossing_reroute_arrival():
    crossing = navigation_pb2.Instruction(
        kind=navigation_pb2.INSTRUCTION_KIND_CROSSING,
        waypoint_index=2,
        crossing_type="traffic_signals",
        signal_sound=True,
    )

    def route(t: int) -> navigation_pb2.GuidanceState:
        s = t / S
        if s < 3:
            return route_state(relative_bearing_deg=5.0, distance_to_waypoint_m=42.0)
        if s < 6:
            return route_state(
                next_waypoint_index=2,
                relative_bearing_deg=95.0,
                distance_to_waypoint_m=8.0,
                next_instruction=crossing,
                distance_to_instruction_m=8.0,
            )
        if s < 9:
            return route_state(
                route_id=2,
                next_waypoint_index=1,
                relative_bearing_deg=-170.0,
                distance_to_waypoint_m=30.0,
                distance_remaining_m=120.0,
            )
        return route_state(route_id=2, arrived=True, distance_to_waypoint_m=0.0)

    w = Walk()
    w.run(12.0, route=route)
    assert w.said() == [
        "route ready, 300 metres; straight on, 40 metres",
        "turn right, 8 metres",
        "crossing with lights, signal sounds: stop at the kerb, then look left and right",
        "new route, 120 metres; turn around, 30 metres",
        "you have arrived",
    ]
    assert not w.of(BEACON, since_ns=9 * S + 100 * MS)


# -- commands ----------------------------------------------------------------------------------------------------


def test_repeat_says_the_last_message_again_at_once():
    w = Walk()
    w.run(1.0, route=lambda t: route_state())
    (first,) = w.said()
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_REPEAT_LAST), w.t_ns)
    at = w.t_ns
    w.run(0.1, route=lambda t: route_state())
    assert w.of(SPEECH, at)[0][0] == at and w.said(at) == [first]
    assert w.g.history[-1][1] == first


def test_verbosity_levels():
    def run(verbosity: int) -> list[str]:
        w = Walk()
        w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY, verbosity), 0)
        w.run(
            5.0,
            depth=lambda t: [obstacle(30.0, 3.5, P.OBSTACLE_CLASS_PERSON)],
            route=lambda t: route_state(next_waypoint_index=1 + int(t > 3 * S)),
        )
        assert w.of(BEEP) and w.of(BEACON)  # beeps and beacon in every mode
        return w.said()[1:]  # after the answer

    assert run(audio_pb2.VERBOSITY_BEEPS_ONLY) == []
    assert run(audio_pb2.VERBOSITY_KEY_PHRASES) == [
        "route ready, 300 metres; bear right, 40 metres",
        "bear right, 40 metres",
    ]
    assert run(audio_pb2.VERBOSITY_ALL) == [
        "route ready, 300 metres; bear right, 40 metres",
        "person on the right, 4 metres",
        "bear right, 40 metres",
    ]


def test_a_malformed_command_is_a_one_line_error_and_changes_nothing():
    g = Guidance()
    err = g.on_command(command(audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY), 0)
    assert err and "\n" not in err and g.controls.verbosity == audio_pb2.VERBOSITY_KEY_PHRASES


def test_pause_silences_navigation_but_never_urgent_warnings():
    w = Walk()
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_PAUSE), 0)

    def scene(t: int) -> list[perception_pb2.Obstacle]:
        objs = [obstacle(-40.0, 1.5)]  # a wall beside the path: not urgent, so silent while paused
        if t > 2 * S:
            objs.append(obstacle(10.0, max(0.5, 4.0 - 1.5 * (t / S - 2)), P.OBSTACLE_CLASS_VEHICLE))
        return objs

    w.run(5.0, depth=scene, route=lambda t: route_state(next_waypoint_index=1 + int(t > S)))
    assert w.said()[0] == "paused, hazard warnings stay on" and not w.of(BEACON)
    assert all(c.priority == URGENT for _, c in w.of(BEEP)) and w.of(BEEP)
    assert "urgent vehicle ahead" in w.said()
    assert not any("metres" in s for s in w.said())  # no route phrase
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_RESUME), w.t_ns)
    at = w.t_ns
    w.run(1.0, route=lambda t: route_state(next_waypoint_index=2))
    assert "guidance resumed" in w.said(at) and w.of(BEACON, at)


# -- degraded modes ----------------------------------------------------------------------------------------------


def test_camera_lost_is_said_once_sonar_keeps_warning_and_camera_back_once():
    w = Walk()
    echo = {"centre_right": 1.8}
    w.run(2.0, depth=lambda t: [obstacle(30.0, 3.0)], echoes=lambda t: echo)
    w.run(4.0, echoes=lambda t: echo, camera=False)
    w.run(3.0, depth=lambda t: [obstacle(30.0, 3.0)], echoes=lambda t: echo)
    said = w.said()
    assert said.count("camera lost, sonar only") == 1 and said.count("camera back") == 1
    assert said.index("camera lost, sonar only") < said.index("camera back")
    lost_at = next(t for t, c in w.of(SPEECH) if c.text == "camera lost, sonar only")
    assert 2 * S < lost_at <= 2 * S + 900 * MS
    assert [c for t, c in w.of(BEEP, lost_at + S) if t < 6 * S]  # the sonar's echo still beeps


def test_liveliness_loss_and_all_sensors_lost_bypass_pause_and_verbosity():
    w = Walk(Guidance(Profile(verbosity="beeps_only")))
    w.g.on_command(command(audio_pb2.USER_COMMAND_KIND_PAUSE), 0)
    w.run(1.0)
    w.g.on_input_lost("sonar")
    w.run(1.0, belt=False)
    at = w.t_ns
    w.run(2.0, camera=False, belt=False)
    assert w.said()[1:] == ["sonar lost, camera only", "all obstacle sensors lost, stop and use your cane"]
    ((_, cue),) = w.of(SPEECH, at)
    assert cue.priority == URGENT
    w.g.on_input_back("sonar")
    w.run(3.0)
    assert w.said()[-1] == "camera and sonar back"


def test_a_required_sensor_that_never_starts_is_reported_after_the_grace():
    w = Walk()
    w.run(7.0, camera=False)
    assert w.said() == ["camera lost, sonar only"]
    assert 5 * S <= w.of(SPEECH)[0][0] < 5 * S + 100 * MS


def test_a_simulation_building_its_world_is_no_lost_sensor_and_its_grace_runs_from_its_first_step():
    clock = Clock(follows_sim=True)
    w = Walk(Guidance(start_ns=clock.began_ns))
    w.run(8.0, camera=False, belt=False)  # the simulator still builds its world: its time has not begun
    clock.follow(w.t_ns + 10 * MS)
    w.g.time_began(clock.began_ns)
    began = w.t_ns
    w.run(4.5, camera=False, belt=False)
    w.run(2.0)
    assert w.said() == []
    w.run(6.0, camera=False)
    assert w.said() == ["camera lost, sonar only"]
    clock.follow(w.t_ns)
    assert clock.began_ns == began + 10 * MS  # later steps do not move it


def test_a_clock_on_the_host_begins_at_its_creation():
    before = time.monotonic_ns()
    began = Clock().began_ns
    assert began is not None and before <= began <= time.monotonic_ns()


def test_position_accuracy_worse_than_10_m_is_said_once_and_when_good_again():
    w = Walk()
    w.run(3.0, route=lambda t: route_state(h_accuracy_m=3.0 if t < S else 15.0))
    w.run(3.0, route=lambda t: route_state(h_accuracy_m=5.0))
    said = w.said()
    assert said.count("position uncertain, about 15 metres") == 1 and said.count("position accurate again") == 1


def test_routing_going_quiet_says_position_lost_and_stops_the_beacon():
    w = Walk()
    w.run(2.0, route=lambda t: route_state())
    w.run(4.0)
    assert w.said().count("position lost, no directions") == 1
    assert not w.of(BEACON, since_ns=4 * S + 100 * MS)


def test_routing_out_of_reach_the_last_routes_beacon_goes_on_from_this_hosts_poses():
    """The backpack, where routing runs, cut off: guidance follows the last route itself from the helmet's poses,
    the beacon goes on toward the route ahead and no loss of position is said, until the poses stop too."""
    route = make_route([(0.0, 0.0), (40.0, 0.0), (80.0, 0.0)])
    routing = RouteFollower(route)

    def pose(t: int) -> navigation_pb2.Pose:
        p = pose_at(t / S, 4.0, 90.0)  # walking east at 1 m/s, 4 m north of the route
        p.header.valid = True
        return p

    w = Walk()
    w.g.on_route(route, 0)
    w.run(3.0, route=lambda t: routing.update(pose(t), t)[0], poses=pose)
    w.g.on_input_lost("position")  # routing's liveliness, gone with the link
    w.run(10.0, poses=pose)
    cut_beacons = w.of(BEACON, since_ns=3 * S)
    assert len(cut_beacons) >= 19, len(cut_beacons)  # every 500 ms
    # Toward the route ahead: right of the walker's heading, less so as the waypoint ahead moves on.
    assert all(0 < c.azimuth_deg < 30 for _, c in cut_beacons), [c.azimuth_deg for _, c in cut_beacons]
    assert not [text for text in w.said() if "position" in text], w.said()
    w.run(4.0)
    assert w.said().count("position lost, no directions") == 1
    assert not w.of(BEACON, since_ns=16 * S)


# -- profiles ----------------------------------------------------------------------------------------------------


def test_default_profile_file_is_the_defaults():
    assert load_profile("default") == Profile()


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("beep_volume: 3\n", "beep_volume: Extra inputs are not permitted"),
        ("speech_interval_s: 0.1\n", "speech_interval_s: Input should be greater than or equal to 0.5"),
        ("verbosity: chatty\n", "verbosity: Input should be 'beeps_only', 'key_phrases' or 'all'"),
        ("urgent_range_m: 6\n", "need immediate_range_m < urgent_range_m <= warning_range_m"),
        ("- a\n- b\n", "expected a mapping of settings"),
        ("a: [\n", "not YAML"),
    ],
)
def test_bad_profiles_are_one_line_errors(tmp_path, text, expected):
    path = tmp_path / "user.yaml"
    path.write_text(text)
    with pytest.raises(SettingsError, match=expected) as err:
        load_profile(path)
    assert "\n" not in str(err.value) and str(path) in str(err.value)
    with pytest.raises(SettingsError, match="no guidance profile 'nobody'"):
        load_profile("nobody")
