"""The simulator at crossings and around moving things: the walker's kerb, scan and wait drill, the head turning the
helmet camera and IMU, the true ids and velocities of agents, seeded start jitter, and the per-object scoring."""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
import pytest
from shapely.geometry import Point

from services.sim import movers, walker
from services.sim import scenario as scenarios
from services.sim import truth as sim_truth
from services.sim.evaluation import Evaluation, format_table
from services.sim.simulation import RigConfig, Simulation
from services.sim.world import Thing, World, build
from tests.helpers import needs_shared
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.polar_grid import GRID_6X2
from wayfinder.msgs import audio_pb2, truth_pb2

pytestmark = pytest.mark.unit

CROSSING_PHRASE = "Crossing ahead: stop at the kerb, then look left and right"
NEW_SCENARIOS = ("crossing_car_left", "crossing_car_right", "cyclist_overtaking", "person_crossing_path")


def speech(text: str, priority: int = audio_pb2.CUE_PRIORITY_WARNING, azimuth_deg: float = 0.0) -> audio_pb2.Cue:
    return audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, priority=priority, text=text, azimuth_deg=azimuth_deg)


@pytest.fixture(scope="module")
def crossing_world() -> World:
    """The crossing_car walk without its car: 47 m of south sidewalk, then the marked crossing."""
    return build(scenarios.load("crossing_car").model_copy(update={"agents": []}))


@dataclass
class Sample:
    t_s: float
    drill: str
    surface: str
    speed_mps: float
    head_yaw_deg: float
    along_m: float
    heading_deg: float


def walk_through(world: World, cues: dict[float, audio_pb2.Cue], seconds: float, from_m: float = 38.0) -> list[Sample]:
    """The walker from `from_m` along the walk, hearing `cues` at their times; one sample per 10 ms step."""
    w = walker.start(world)
    w.x_m, w.y_m = world.walk.point(from_m)
    w._safe_xy = (w.x_m, w.y_m)
    due = {round(t * 100): cue for t, cue in cues.items()}
    out = []
    for i in range(1, round(seconds * 100) + 1):
        t = i / 100
        if i in due:
            w.hear(due[i], t, world)
        w.step(world, world.things, t, 0.01)
        out.append(
            Sample(
                t,
                w.crossing,
                world.surface(w.x_m, w.y_m),
                w.speed_mps,
                w.head_yaw_deg,
                world.walk.project(w.x_m, w.y_m),
                w.heading_deg,
            )
        )
    return out


def first(samples: list[Sample], test) -> Sample:
    return next(s for s in samples if test(s))


@needs_shared("osm/monaco.osm.pbf")
def test_told_of_the_crossing_it_stops_at_the_kerb_scans_and_waits_while_a_car_is_announced(crossing_world):
    # The crossing phrase as urgent and straight ahead: it still is no drop-off or obstacle warning.
    cues = {1.0: speech(CROSSING_PHRASE, audio_pb2.CUE_PRIORITY_URGENT)}
    cues.update({t: speech("car approaching from the left, wait") for t in np.arange(12.0, 42.0, 3.0)})
    cues[44.0] = speech("No vehicle seen")
    # A beacon 80 deg off while it waits (a position estimate beside the kerb): the body keeps facing across.
    beacon = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=80.0, channel=audio_pb2.AUDIO_CHANNEL_SPATIAL)
    cues.update({t: beacon for t in np.arange(20.25, 42.0, 0.5)})
    samples = walk_through(crossing_world, cues, seconds=52.0)
    two_s_after = first(samples, lambda s: s.t_s >= 3.0)
    assert two_s_after.along_m - 38.0 > 2.6  # walked on at full speed: no careful step down, no sidestep
    stop = first(samples, lambda s: s.drill == "scan")
    assert stop.surface == "sidewalk"
    crossing_starts_m = min(
        a for a in np.arange(38.0, 50.0, 0.05) if crossing_world.surface(*crossing_world.walk.point(a)) == "crossing"
    )
    assert 0.2 < crossing_starts_m - stop.along_m < 0.8  # stopped with the cane's tip at the kerb edge
    before_clear = [s for s in samples if s.t_s < 44.0]
    assert all(s.surface == "sidewalk" for s in before_clear)
    at_kerb = [s for s in before_clear if s.t_s >= stop.t_s]
    assert all(s.speed_mps == 0.0 for s in at_kerb)
    assert all(abs(wrap_deg(s.heading_deg - at_kerb[0].heading_deg)) < 1.0 for s in at_kerb)
    yaws = [s.head_yaw_deg for s in at_kerb]
    assert min(yaws) == pytest.approx(-70.0) and max(yaws) == pytest.approx(70.0)
    scan_s = first(at_kerb, lambda s: s.drill == "wait").t_s - stop.t_s
    legs = [0.0, *(yaw for yaw, _ in walker.SCAN_DEG_S)]
    turning_s = sum(abs(b - a) for a, b in itertools.pairwise(legs)) / walker.SCAN_RATE_DPS
    assert scan_s == pytest.approx(turning_s + sum(dwell for _, dwell in walker.SCAN_DEG_S), abs=0.1)
    waiting = [s for s in at_kerb if s.t_s > stop.t_s + scan_s + 0.1]
    assert all(s.drill == "wait" for s in waiting)  # the repeats hold it ...
    assert min(s.head_yaw_deg for s in waiting) == pytest.approx(-70.0)  # ... and it scans on
    on_road = first(samples, lambda s: s.surface == "crossing")
    assert 44.0 < on_road.t_s < 46.0  # the all-clear: across
    assert all(s.head_yaw_deg == 0.0 for s in samples if s.t_s > on_road.t_s + 2.5)  # looking ahead
    assert samples[-1].surface == "sidewalk" and samples[-1].along_m > crossing_starts_m + 6


@needs_shared("osm/monaco.osm.pbf")
def test_told_of_one_way_traffic_from_the_right_it_looks_right_first(crossing_world):
    for phrase, first_side in (
        ("zebra crossing, one-way traffic from the right: stop at the kerb, then look right and left", 1.0),
        (CROSSING_PHRASE, -1.0),
    ):
        samples = walk_through(crossing_world, {1.0: speech(phrase)}, seconds=40.0)
        stop = first(samples, lambda s: s.drill == "scan")
        looked = first(samples, lambda s, t0=stop.t_s: s.t_s > t0 and abs(s.head_yaw_deg) >= 69.0)
        assert looked.head_yaw_deg * first_side > 0, phrase


@needs_shared("osm/monaco.osm.pbf")
def test_with_no_vehicle_announced_it_crosses_15_s_after_its_scan(crossing_world):
    # An all-clear heard before the scan does not count.
    cues = {0.5: speech("no vehicle seen"), 1.0: speech(CROSSING_PHRASE)}
    samples = walk_through(crossing_world, cues, seconds=40.0)
    scanned = first(samples, lambda s: s.drill == "wait")
    on_road = first(samples, lambda s: s.surface == "crossing")
    assert on_road.t_s - scanned.t_s == pytest.approx(walker.CROSS_QUIET_S, abs=1.0)


@needs_shared("osm/monaco.osm.pbf")
def test_crossing_it_keeps_its_line_across_until_the_far_kerb_whatever_the_beacon_says(crossing_world):
    """Told "turn right" 1.5-3 m short of the far kerb (andorra_crossing_people), the walker turned along the zebra
    and edged about in the road; cane users are taught to keep the line across until the cane finds the kerb."""
    cues = {0.5: speech("no vehicle seen"), 1.0: speech(CROSSING_PHRASE)}
    right = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=85.0, channel=audio_pb2.AUDIO_CHANNEL_SPATIAL)
    samples = walk_through(crossing_world, cues, seconds=40.0)
    on_road = first(samples, lambda s: s.surface == "crossing")
    cues.update({t: right for t in np.arange(on_road.t_s + 1.0, on_road.t_s + 5.0, 0.5)})  # 6.5 s across
    samples = walk_through(crossing_world, cues, seconds=on_road.t_s + 12.0)
    up = first(samples, lambda s: s.t_s > on_road.t_s and s.surface == "sidewalk")
    across = [s for s in samples if on_road.t_s <= s.t_s < up.t_s]
    assert all(abs(wrap_deg(s.heading_deg - on_road.heading_deg)) < 20.0 for s in across)
    assert up.t_s - on_road.t_s < 8.0  # straight over, not edging about


@needs_shared("osm/monaco.osm.pbf")
def test_a_vehicle_warning_on_the_crossing_hurries_it_across_and_one_before_the_kerb_stops_it(crossing_world):
    warning = speech("stop, car", audio_pb2.CUE_PRIORITY_URGENT, azimuth_deg=-40)
    on_crossing = walk_through(crossing_world, {1.0: warning}, seconds=6.0, from_m=47.5)
    assert on_crossing[0].surface == "crossing"
    crossing = [s for s in on_crossing if s.t_s > 1.0 and s.surface == "crossing"]
    assert crossing and all(s.speed_mps == walker.HURRY_SPEED_MPS for s in crossing)
    on_sidewalk = walk_through(crossing_world, {1.0: warning}, seconds=3.0, from_m=38.0)
    assert all(s.speed_mps == 0.0 for s in on_sidewalk if 1.05 < s.t_s < 1.0 + walker.VEHICLE_STOP_S)


@needs_shared("osm/monaco.osm.pbf")
def test_the_helmet_camera_and_imu_turn_with_the_head():
    sim = Simulation(scenarios.load("crossing_car").model_copy(update={"agents": []}), RigConfig(camera_pitch_deg=5))
    try:
        ahead = sim.render_eye(0.0, with_labels=False).depth_m
        for yaw in (-80.0, 80.0):
            sim.walker.head_yaw_deg = yaw
            head = sim.head()
            assert abs(wrap(head.heading_deg - sim.walker.heading_deg - yaw)) <= 2.0  # the sway
            imu = sim._imu()
            compass = math.degrees(math.atan2(imu.mag_ut.y, imu.mag_ut.x)) + sim.scenario.declination_deg
            assert abs(wrap(compass - head.heading_deg)) < 3.0
            pose = sim._truth()[0][1]
            assert abs(pose.head_yaw_deg - yaw) <= 2.0
            turned = sim.render_eye(0.0, with_labels=False).depth_m
            assert np.mean(np.abs(far_as(turned) - far_as(ahead))) > 1.0  # another view
    finally:
        sim.close()


def far_as(depth_m: np.ndarray, far_m: float = 50.0) -> np.ndarray:
    return np.nan_to_num(np.minimum(depth_m, far_m), nan=far_m, posinf=far_m)


def wrap(deg: float) -> float:
    return (deg + 180) % 360 - 180


@needs_shared("osm/monaco.osm.pbf")
def test_truth_gives_every_agent_a_stable_id_and_its_velocity_over_ground():
    world = build(scenarios.load("crowded_walkway"))
    agents = [t for t in world.things if t.moving]
    w = walker.start(world)
    seen: dict[int, str] = {}
    for t_s in np.arange(0.0, 60.0, 0.1):
        for a in agents:
            a.advance(t_s)
        before = {a.id: (a.x_m, a.y_m) for a in agents}
        for a in agents:
            a.advance(t_s + 0.01, (w.x_m, w.y_m), 0.01)
        msg = sim_truth.objects(world, world.things, t_s + 0.01, w.x_m, w.y_m, w.heading_deg)
        for o in msg.objects:
            assert seen.setdefault(o.id, o.name) == o.name  # one id, one thing, all run
            mover = next((a for a in agents if a.id == o.id), None)
            if mover is not None and t_s + 0.01 - mover.start_s > 0.02:
                x0, y0 = before[o.id]
                assert o.velocity_x_mps == pytest.approx((o.x_m - x0) / 0.01, abs=0.05)
                assert o.velocity_y_mps == pytest.approx((o.y_m - y0) / 0.01, abs=0.05)
        w.x_m, w.y_m = world.walk.point(t_s)  # the walker walks the line, so people step aside for it
    assert {a.id for a in agents} <= set(seen) and len(seen) == len({t.id for t in world.things})
    assert any(a.shift != (0.0, 0.0) for a in agents)  # a step aside, its speed part of the velocity above


@needs_shared("osm/monaco.osm.pbf")
def test_new_scenarios_load_and_their_agents_keep_to_road_or_sidewalk():
    for name in NEW_SCENARIOS:
        scenario = scenarios.load(name)
        assert scenario.agent_start_jitter_s == 2.0 and scenario.agents, name
        world = build(scenario)
        agent = next(t for t in world.things if t.moving)
        course = agent.course
        surfaces = {world.surface(*course.interpolate(d).coords[0]) for d in np.arange(0, agent.travel_m, 1.0)}
        expected = {"road", "crossing"} if agent.name == "car" else {"sidewalk", "footway"}
        assert surfaces <= expected, (name, surfaces)


@needs_shared("osm/monaco.osm.pbf")
@pytest.mark.parametrize(("name", "side"), [("crossing_car_left", -1), ("crossing_car_right", 1), ("crossing_car", -1)])
def test_the_crossing_car_comes_from_its_side_in_the_lane_nearest_the_walker(name, side):
    world = build(scenarios.load(name))
    car = next(t for t in world.things if t.name == "car")
    walk = world.walk
    on = [a for a in np.arange(0, walk.length_m, 0.1) if world.surface(*walk.point(a)) == "crossing"]
    kerb = Point(walk.point(on[0] - 0.5))  # where the walker waits
    assert car.course.distance(kerb) < 0.5 + 3.2  # the near lane: the far one starts 3.2 m out
    assert car.course.intersects(world.crossing_area)
    _, right = walk.frame_at(on[0] + 1.0)  # facing across
    start = np.array(car.course.coords[0]) - np.array(kerb.coords[0])
    assert np.sign(start @ right) == side
    assert (np.array(car.course.coords[1]) - np.array(car.course.coords[0])) @ right * side < 0  # toward the crossing


def test_start_jitter_is_drawn_from_the_seed():
    base = scenarios.Scenario.model_validate(
        {
            "name": "j",
            "start": {"lat": 43.7, "lon": 7.4},
            "destination": {"lat": 43.71, "lon": 7.41},
            "agent_start_jitter_s": 2.0,
            "agents": [
                {"kind": "car", "along_m": 0, "velocity_mps": [10, 0], "start_s": 40.0},
                {"kind": "pedestrian", "along_m": 5, "velocity_mps": [1, 0], "start_s": 0.5},
            ],
        }
    )
    runs = {seed: [a.start_s for a in scenarios.for_seed(base, seed).agents] for seed in range(1, 11)}
    assert runs == {seed: [a.start_s for a in scenarios.for_seed(base, seed).agents] for seed in range(1, 11)}
    assert all(scenarios.for_seed(base, s).seed == s for s in runs)
    shifts = [starts[0] - 40.0 for starts in runs.values()]
    assert all(-2.0 <= d <= 2.0 for d in shifts) and len(set(shifts)) == 10 and max(shifts) - min(shifts) > 1.0
    assert all(starts[1] >= 0.0 for starts in runs.values())  # never before the walk starts
    still = base.model_copy(update={"agent_start_jitter_s": 0.0})
    assert [a.start_s for a in scenarios.for_seed(still, 7).agents] == [40.0, 0.5]


def thing(thing_id: int, true_class: int, name: str, x: float, y: float, velocity: tuple[float, float]) -> Thing:
    t = Thing(thing_id, true_class, name, x, y, 4.4, 1.8, 0.0, 1.5, moving=True, speed_mps=math.hypot(*velocity))
    t.velocity = velocity
    return t


def test_announcement_time_to_closest_approach_and_hits_from_a_hand_built_run():
    # The walker stands at the origin facing north; a car 30 m to its left drives east at 10 m/s, 5 m ahead of it
    # (closest approach in 3 s); a person walks toward it from 8 m ahead.
    car = thing(1, truth_pb2.TRUE_CLASS_CAR, "car", -30.0, 5.0, (10.0, 0.0))
    person = thing(2, truth_pb2.TRUE_CLASS_PEDESTRIAN, "pedestrian", 0.0, 8.0, (0.0, -1.0))
    person.length_m, person.width_m = 0.35, 0.55
    evaluation = Evaluation(100.0, GRID_6X2)

    def observe(t_s: float) -> list[movers.MoverState]:
        car.x_m, person.y_m = -30.0 + 10.0 * t_s, 8.0 - t_s
        now, _ = movers.states([car, person], t_s, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0)
        evaluation.movers.observe(int(t_s * 1e9), t_s, now)
        return now

    def heard(cue: audio_pb2.Cue, captured_s: float, t_s: float) -> None:
        cue.header.stamp_ns = int(captured_s * 1e9)
        evaluation.cue(cue, t_s, None)

    observe(0.0)
    start = observe(0.1)
    car_now = next(s for s in start if s.name == "car")
    assert car_now.ttca_s == pytest.approx(2.9, abs=0.01) and car_now.bearing_deg < -70
    beep = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEEP, priority=audio_pb2.CUE_PRIORITY_WARNING)
    wrong_side = audio_pb2.Cue()
    wrong_side.CopyFrom(beep)
    wrong_side.azimuth_deg, wrong_side.distance_m = -car_now.bearing_deg, car_now.range_m
    heard(wrong_side, 0.1, 0.2)
    heard(speech("car approaching from the right, wait"), 0.1, 0.2)
    heard(speech("no vehicle seen"), 0.1, 0.2)
    heard(speech("bear left, 13 metres, Avenue de Monte-Carlo"), 0.1, 0.2)  # no car in Monte-Carlo
    observe(0.2)
    report = {m["kind"]: m for m in evaluation.report()["moving_objects"]}
    assert report["car"]["first_announced_s"] is None and report["pedestrian"]["first_announced_s"] is None
    # A beep 15 degrees and 25 % off, captured at 0.1 s and heard at 0.3 s: 2.7 s left when heard.
    near = audio_pb2.Cue()
    near.CopyFrom(beep)
    near.azimuth_deg, near.distance_m = car_now.bearing_deg + 15, car_now.range_m * 1.25
    observe(0.3)
    heard(near, 0.1, 0.3)
    heard(speech("person approaching ahead"), 0.3, 0.3)
    for t_s in np.arange(0.4, 5.0, 0.1):
        observe(float(t_s))
    evaluation.event("collision", "pedestrian", 5.0, 0.0, 0.0, thing_id=2)
    report = {m["kind"]: m for m in evaluation.report()["moving_objects"]}
    car_report, person_report = report["car"], report["pedestrian"]
    assert car_report["first_announced_s"] == 0.3 and car_report["ttca_when_announced_s"] == pytest.approx(2.7)
    assert car_report["early_enough"] is False  # under 3 s
    assert car_report["min_distance_m"] == pytest.approx(5.0 - 0.9)  # its side passes 4.1 m ahead
    assert 2.7 <= car_report["min_distance_at_s"] <= 3.3  # while abeam, its centre at 3 s
    assert not car_report["hit"] and person_report["hit"]
    assert person_report["announced_by"] == 'speech "person approaching ahead"'
    assert person_report["early_enough"] is None  # the 3 s target is for cars


def test_tracks_are_scored_against_the_moving_truth_within_10_m():
    evaluation = Evaluation(100.0, GRID_6X2)
    car = thing(1, truth_pb2.TRUE_CLASS_CAR, "car", -6.0, 3.0, (1.0, 0.0))
    far = thing(2, truth_pb2.TRUE_CLASS_CAR, "car", 30.0, 30.0, (0.0, 0.0))
    pole = Thing(3, truth_pb2.TRUE_CLASS_POLE, "pole", 2.0, 2.0, 0.1, 0.1, 0.0, 3.0, shape="cylinder")
    for k in range(20):
        car.x_m = -6.0 + k * 0.5
        movers_now, static = movers.states([car, far, pole], 0.0, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0)
        evaluation.movers.frame(k, movers_now, static)
        track = np.array([movers_now[0].nearest_xz_m]) + 0.2
        pole_track = np.array([static[0]])
        ids = [7 if k < 10 else 8]  # a new id halfway: one switch
        evaluation.tracks(k, [*ids, 99], np.vstack([track, pole_track]))  # the pole's track is neither right nor wrong
    report = evaluation.report()
    assert [len(f[1]) for f in report["tracking_truth"]["frames"]] == [1] * 20  # the far car is left out
    scores = report["tracking"]
    assert scores["num_frames"] == 20 and scores["num_false_positives"] == 0 and scores["num_misses"] == 0
    assert scores["num_switches"] == 1 and scores["mota"] == pytest.approx(1 - 1 / 20)
    assert scores["motp_m"] == pytest.approx(0.2 * math.sqrt(2), abs=0.01)
    assert movers.mot_score(evaluation.movers.truth_frames, [])["mota"] == 0.0


def test_a_seeded_series_counts_the_runs_hit_and_arrived():
    from wayfinder.tools.cli import parser
    from wayfinder.tools.evaluate import series_summary

    def run(seed: int, hit: bool, arrived: bool, collisions: int) -> dict:
        return {
            "seed": seed,
            "arrived": arrived,
            "collisions": collisions,
            "moving_objects": [{"hit": hit}],
            "cut": False,
        }

    summary = series_summary([run(1, True, False, 1), run(2, False, True, 1), run(3, False, True, 0)])
    assert summary == {"runs": 3, "seeds": [1, 2, 3], "hit": 1, "collided": 2, "arrived": 2, "cut": 0}
    args = parser().parse_args(["eval", "crossing_car", "--runs", "10"])
    assert args.runs == 10 and args.scenarios == ["crossing_car"]
    assert parser().parse_args(["eval"]).runs is None  # each scenario once, as written


def test_the_report_says_when_the_walker_was_on_the_road():
    evaluation = Evaluation(100.0, GRID_6X2)
    for surface in ["sidewalk"] * 3 + ["crossing"] * 4 + ["sidewalk"] * 2 + ["road"] * 2:
        evaluation.step(1.0, surface)
    assert evaluation.report()["on_road_spells"] == [{"from_s": 4.0, "to_s": 8.0}, {"from_s": 10.0, "to_s": None}]


def test_vehicle_words_are_whole_words():
    assert walker.names("Two cars approaching", walker.VEHICLE_WORDS) and walker.names("BUSES", walker.VEHICLE_WORDS)
    assert walker.names("urgent bus ahead", walker.VEHICLE_WORDS)
    assert not walker.names("bear left, Avenue de Monte-Carlo", walker.VEHICLE_WORDS)
    assert not walker.names("business district", walker.VEHICLE_WORDS)


@needs_shared("osm/monaco.osm.pbf")
def test_an_agent_timed_to_the_walker_sets_off_when_the_walker_gets_there():
    world = build(scenarios.load("person_crossing_path"))
    person = next(t for t in world.things if t.moving)
    assert person.after_walked_m == 24.0 and person.delay_s == 2.4
    present = []
    for i in range(1, 6000):
        t_s = i / 100
        person.arm(t_s, walked_m=t_s / 2)  # a slow walker: half a metre a second
        present.append(person.present(t_s))
    first = present.index(True) / 100 + 0.01
    assert first == pytest.approx(48.0 + 2.4, abs=0.02)
    scenario = scenarios.for_seed(scenarios.load("person_crossing_path"), 4)
    assert build(scenario).things[-1].delay_s == scenario.agents[0].start_s != 2.4  # the jitter moves the delay


def test_a_tracker_that_skips_frames_is_scored_on_its_last_output_for_a_while():
    frame_ns = 66_000_000
    truth = [movers.MotFrame(k * frame_ns, (1,), np.array([[0.0, 5.0]])) for k in range(10)]
    every_other = [movers.MotFrame(k * frame_ns, (7,), np.array([[0.1, 5.0]])) for k in range(0, 10, 2)]
    assert movers.mot_score(truth, every_other)["num_misses"] == 0
    first_only = every_other[:1]  # then silent: its last output is stale after TRACKS_HELD_NS
    held = movers.TRACKS_HELD_NS // frame_ns + 1
    assert movers.mot_score(truth, first_only)["num_misses"] == 10 - held


def test_the_tracking_truth_is_what_the_camera_sees():
    evaluation = Evaluation(100.0, GRID_6X2)
    seen = thing(1, truth_pb2.TRUE_CLASS_CAR, "car", -3.0, 5.0, (1.0, 0.0))
    behind = thing(2, truth_pb2.TRUE_CLASS_BICYCLE, "bicycle", 0.0, -4.0, (0.0, 1.0))
    movers_now, static = movers.states([seen, behind], 0.0, (0.0, 0.0), (0.0, 0.0), 0.0, 0.0)
    evaluation.movers.frame(0, movers_now, static, in_view={1})
    truth = evaluation.report()["tracking_truth"]
    assert [[i for i, *_ in f[1]] for f in truth["frames"]] == [[1]]
    assert truth["out_of_view_object_frames"] == 1


def test_the_table_says_tracking_is_undefined_with_no_mover_in_view():
    evaluation = Evaluation(100.0, GRID_6X2)
    evaluation.movers.frame(0, [], [])
    evaluation.tracks(0, [5], np.array([[0.0, 3.0]]))  # a false track, and nothing to match
    report = evaluation.report()
    assert report["tracking"]["mota"] is None
    assert "MOTA n/a, IDF1 0.000, 0 id switches, 1 false" in format_table({"walk": report})


def test_a_track_beyond_the_tracking_truths_range_is_not_scored_false():
    frame_ns = 66_000_000
    truth = [movers.MotFrame(k * frame_ns, (1,), np.array([[0.0, 5.0]])) for k in range(10)]
    far = np.array([[0.1, 5.0], [-8.0, 30.0]])  # the mover, and a car tracked 31 m off
    near = np.array([[0.1, 5.0], [-3.0, 8.0]])  # the mover, and a false track 8.5 m off
    score = movers.mot_score(truth, [movers.MotFrame(k * frame_ns, (7, 8), far) for k in range(10)])
    assert score["num_false_positives"] == 0 and score["mota"] == 1.0
    assert (
        movers.mot_score(truth, [movers.MotFrame(k * frame_ns, (7, 8), near) for k in range(10)])["num_false_positives"]
        == 10
    )
