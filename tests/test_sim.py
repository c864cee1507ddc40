"""The simulator: scenarios build from the real map, sensors match the truth, the walker behaves."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from shapely.geometry import Point

from services.sim import scenario as scenarios
from services.sim import truth, walker
from services.sim.evaluation import Evaluation
from services.sim.sensors import STEEL_UT_AT_1M, Gnss, Imu, MagneticField, steel_field_ut
from services.sim.simulation import RigConfig, Simulation
from services.sim.world import build
from tests.helpers import needs_shared
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.polar_grid import GRID_4X3, GRID_6X2
from wayfinder.msgs import audio_pb2, truth_pb2

pytestmark = pytest.mark.unit


@pytest.fixture(scope="module")
def straight():
    return scenarios.load("straight_sidewalk")


def with_obstacles(base: scenarios.Scenario, obstacles: list[dict], **changes) -> scenarios.Scenario:
    data = base.model_dump()
    data.update(obstacles=obstacles, agents=[], **changes)
    return scenarios.Scenario.model_validate(data)


def test_the_monaco_scenarios_are_there():
    assert {
        "straight_sidewalk",
        "crossing_car",
        "crowded_walkway",
        "head_height_kerb",
        "crossing_car_left",
        "crossing_car_right",
        "cyclist_overtaking",
        "person_crossing_path",
    } <= set(scenarios.all_names())


# One world a test: twelve built in one test outran the 120 s timeout on a loaded machine.
@needs_shared("osm/monaco.osm.pbf", "osm/helsinki.osm.pbf", "osm/andorra.osm.pbf")
@pytest.mark.parametrize("name", scenarios.all_names())
def test_every_scenario_builds_a_walk_on_pedestrian_surfaces(name):
    world = build(scenarios.load(name))
    assert world.walk.length_m > 30
    samples = [world.surface(*world.walk.point(a)) for a in np.arange(0, world.walk.length_m, 1.0)]
    on_foot = sum(s in ("sidewalk", "footway", "crossing") for s in samples) / len(samples)
    assert on_foot > 0.85, f"only {on_foot:.0%} of the walk on pedestrian surfaces"
    assert world.buildings


@needs_shared("osm/monaco.osm.pbf")
def test_kerb_road_and_crossing_levels(straight):
    world = build(scenarios.load("crossing_car"))
    kinds = {world.surface(*world.walk.point(a)) for a in np.arange(0, world.walk.length_m, 0.5)}
    assert "crossing" in kinds and "road" not in kinds
    road_pt = world.road_area.representative_point()
    assert world.ground_z(road_pt.x, road_pt.y) == pytest.approx(-0.12)


@needs_shared("osm/monaco.osm.pbf")
def test_depth_of_a_known_pole_within_2_percent(straight):
    scenario = with_obstacles(straight, [{"kind": "pole", "along_m": 5.0, "offset_m": 0.0}])
    sim = Simulation(scenario, RigConfig(camera_pitch_deg=10.0))
    pole = sim.world.things[0]
    frame = sim.render_eye(0.0, with_labels=True)
    row, col = sim.camera.height_px // 2, sim.camera.width_px // 2
    assert frame.thing_ids[row, col] == pole.id
    head = sim.head()
    d = math.dist((head.x_m, head.y_m), (pole.x_m, pole.y_m)) - pole.length_m / 2
    expected = d / math.cos(math.radians(10.0))
    assert frame.depth_m[row, col] == pytest.approx(expected, rel=0.02)
    assert frame.labels[row, col] == 2  # CamVid "pole"
    sim.close()


@needs_shared("osm/monaco.osm.pbf")
def test_sonar_range_to_a_wall_within_5_cm(straight):
    sim = Simulation(with_obstacles(straight, []), RigConfig())
    world = sim.world
    for poly, _ in world.buildings:  # a long straight wall with open sidewalk in front of it
        ring = list(poly.exterior.coords)
        for (xa, ya), (xb, yb) in itertools.pairwise(ring):
            length = math.hypot(xb - xa, yb - ya)
            if length < 6:
                continue
            normal = np.array([yb - ya, -(xb - xa)]) / length
            mid = np.array([(xa + xb) / 2, (ya + yb) / 2])
            if poly.contains(Point(*(mid + normal * 0.1))):
                normal = -normal
            stand = mid + normal * 2.0
            if world.surface(*stand) in ("sidewalk", "ground", "footway") and world.wall_distance_m(
                *stand
            ) == pytest.approx(2.0, abs=0.01):
                heading = math.degrees(math.atan2(-normal[0], -normal[1])) % 360
                readings = {sid: (r, ok) for sid, r, ok in sim.sonar.measure(*stand, heading, 0.0)}
                for sid in ("centre_left", "centre_right"):
                    r, ok = readings[sid]
                    assert ok and r == pytest.approx(2.0, abs=0.05), (sid, r)
                sim.close()
                return
    pytest.fail("no straight wall found to test against")


@needs_shared("osm/monaco.osm.pbf")
def test_everything_is_stamped_on_the_simulated_clock_so_the_gyro_integrates_to_the_turns(straight):
    """Stamped as sent, a walk rendered slower than real time would stretch the gyro's 10 ms steps."""
    sim = Simulation(straight, RigConfig(camera_rate_hz=1.0))
    last_ns = None
    turned_deg = gyro_deg = widest_deg = worst_deg = 0.0
    previous = sim.head().heading_deg
    while sim.t_s < 14.0:  # the walk turns by 20 degrees after 11 s, and back
        for name, msg in sim.tick():
            if hasattr(msg, "header"):
                assert msg.header.stamp_ns == sim.origin_ns + round(sim.t_s * 1e9), name
            if name == "imu.sample":
                if last_ns is not None:
                    gyro_deg -= math.degrees(msg.gyro_radps.z) * (msg.header.stamp_ns - last_ns) / 1e9
                last_ns = msg.header.stamp_ns
        turned_deg += wrap_deg(sim.head().heading_deg - previous)
        previous = sim.head().heading_deg
        widest_deg, worst_deg = max(widest_deg, abs(turned_deg)), max(worst_deg, abs(gyro_deg - turned_deg))
    sim.close()
    assert widest_deg > 15.0 and worst_deg < 1.0


@needs_shared("osm/monaco.osm.pbf")
def test_gnss_error_stays_in_its_band_and_grows_near_walls(straight):
    sigma = straight.gnss_sigma_m
    errors = {}
    for walls in (math.inf, 1.0):
        gnss = Gnss(build(straight).frame, sigma, np.random.default_rng(3))
        e = np.array([gnss.fix(0.0, 0.0, 0.1, walls)[2:] for _ in range(20000)])
        errors[walls] = np.sqrt((e**2).sum(1).mean())
    assert 0.8 * sigma < errors[math.inf] < 2.0 * sigma, errors
    assert errors[1.0] > 1.8 * errors[math.inf]


def test_polar_grid_edges_and_field_of_view():
    sector, band = GRID_4X3.bin_of(
        np.array([-60.0, -30.0, 0.0, 59.9, 60.0, 60.1, -61, 10]), np.array([0.1, 1.5, 3.0, 4.4, 4.5, 1.0, 1.0, 4.6])
    )
    assert sector.tolist() == [0, 1, 2, 3, 3, -1, -1, -1]
    assert band.tolist() == [0, 1, 2, 2, 2, -1, -1, -1]


@needs_shared("osm/monaco.osm.pbf")
def test_truth_grid_puts_a_pole_ahead_in_both_frontal_bins(straight):
    world = build(with_obstacles(straight, [{"kind": "pole", "along_m": 1.5, "offset_m": 0.0}]))
    w = walker.start(world)
    grid = truth.grid(world, world.things, 0.0, w.x_m, w.y_m, w.heading_deg, GRID_6X2)
    pole_bins = {(b.sector_index, b.range_index) for b in grid.bins if world.things[0].id in b.object_ids}
    assert pole_bins == {(2, 0), (3, 0)}


@needs_shared("osm/monaco.osm.pbf")
def test_a_pit_is_no_obstacle_from_the_sidewalk_but_its_rim_is_from_inside_it(straight):
    world = build(with_obstacles(straight, [{"kind": "drop_off", "along_m": 3.0, "offset_m": 0.0}]))
    pit = next(t for t in world.things if t.name == "drop_off")
    w = walker.start(world)

    def bins_of_pit(x: float, y: float) -> set[tuple[int, int]]:
        grid = truth.grid(world, world.things, 0.0, x, y, w.heading_deg, GRID_6X2)
        return {(b.sector_index, b.range_index) for b in grid.bins if pit.id in b.object_ids}

    assert bins_of_pit(w.x_m, w.y_m) == set()
    assert world.ground_z(pit.x_m, pit.y_m) < -0.1
    assert {(2, 0), (3, 0)} <= bins_of_pit(pit.x_m, pit.y_m)  # the rim ahead, under 1 m away


def run_walker(world, cues=(), seconds=20.0, by_beacon=False):
    w = walker.start(world, by_beacon=by_beacon)
    events = []
    t = 0.0
    while t < seconds and not w.arrived:
        t += 0.01
        for at_s, cue in cues:
            if abs(at_s - t) < 0.005:
                w.hear(cue, t, world)
        events += w.step(world, world.things, t, 0.01)
    return w, events


@needs_shared("osm/monaco.osm.pbf")
def test_cane_finds_low_obstacles_but_not_head_level_ones(straight):
    low = build(with_obstacles(straight, [{"kind": "bollard", "along_m": 6, "offset_m": 0}], duration_s=30))
    _, events = run_walker(low)
    assert {e.detail for e in events if e.kind == "cane"} == {"bollard"}
    assert not [e for e in events if e.kind == "collision"]
    high = build(with_obstacles(straight, [{"kind": "sign_board", "along_m": 6, "offset_m": 0}]))
    _, events = run_walker(high)
    assert [e.detail for e in events if e.kind == "collision"] == ["sign_board"]


@needs_shared("osm/monaco.osm.pbf")
def test_warned_of_a_head_level_obstacle_the_walker_raises_a_forearm_and_ducks_under_it(straight):
    # A banner across the whole sidewalk, 0.7 m ahead: no way round it.
    high = build(
        with_obstacles(straight, [{"kind": "sign_board", "along_m": 6, "offset_m": 0, "width_m": 12}], duration_s=30)
    )
    warning = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_SPEECH,
        priority=audio_pb2.CUE_PRIORITY_URGENT,
        azimuth_deg=0,
        distance_m=0.7,
        text="urgent head-level obstacle ahead",
        reason="head-level obstacle ahead",
    )
    outcomes = {}
    for warned in (False, True):
        w = walker.start(high)
        w.x_m, w.y_m = high.walk.point(5.3)
        if warned:
            w.hear(warning, 0.0, high)
        events = []
        for i in range(400):
            events += w.step(high, high.things, i * 0.01, 0.01)
        outcomes[warned] = ([e.detail for e in events if e.kind == "collision"], w.distance_m)
    assert outcomes[False][0] == ["sign_board"]
    hit, walked_m = outcomes[True]
    assert not hit and walked_m > 1.0  # under it: there is no way round


@needs_shared("osm/monaco.osm.pbf")
def test_walker_stops_on_urgent_vehicle_warning_and_sidesteps_frontal_ones(straight):
    world = build(with_obstacles(straight, []))
    vehicle = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_SPEECH, priority=audio_pb2.CUE_PRIORITY_URGENT, text="stop, car", azimuth_deg=-40
    )
    stopped, _ = run_walker(world, [(2.0, vehicle)], seconds=3.5)
    free, _ = run_walker(world, seconds=3.5)
    assert stopped.distance_m < free.distance_m - 1.2
    frontal = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_BEEP,
        priority=audio_pb2.CUE_PRIORITY_URGENT,
        azimuth_deg=10,
        distance_m=1.5,
        reason="obstruction front right",
    )
    stepped, _ = run_walker(world, [(1.0, frontal)], seconds=2.5)
    assert stepped.offset_m < -0.5  # stepped to the left, away from the obstruction


@needs_shared("osm/monaco.osm.pbf")
def test_told_to_step_right_the_walker_side_steps_at_once_and_keeps_walking(straight):
    """Someone coming head-on at 2.4 m/s closing, told 2 s before: the walker is 0.8 m to the right 1.5 s later,
    where an edge round an obstacle at 0.2 m/s would have gone a third of that; "step" is no step down."""
    world = build(with_obstacles(straight, []))
    told = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_SPEECH,
        priority=audio_pb2.CUE_PRIORITY_URGENT,
        text="obstacle approaching ahead, step right",
        reason="obstacle ahead 4.8 m, approaching, collision in 2.0 s, urgent, range from camera",
        azimuth_deg=3,
        distance_m=4.8,
    )
    free, _ = run_walker(world, seconds=2.5)
    stepped, _ = run_walker(world, [(1.0, told)], seconds=2.5)
    walk = world.walk
    along = walk.project(stepped.x_m, stepped.y_m)
    lateral = float((np.array([stepped.x_m, stepped.y_m]) - np.array(walk.point(along))) @ walk.frame_at(along)[1])
    assert lateral > 0.7
    assert stepped.distance_m > free.distance_m - 1.0  # no cane probe at 0.2 m/s, no stop


@needs_shared("osm/monaco.osm.pbf")
def test_walker_turns_back_on_the_beacon_but_not_off_the_sidewalk(straight):
    world = build(with_obstacles(straight, []))
    start = walker.start(world)
    back = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=180)  # the way it came: sidewalk
    w, _ = run_walker(world, [(0.5, back)], seconds=1.6)
    assert abs(wrap_deg(w.heading_deg - start.heading_deg)) > 60
    for side in (-90, 90):  # the road on one side, the buildings on the other
        w, events = run_walker(
            world, [(0.5, audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=side))], seconds=1.6
        )
        assert abs(wrap_deg(w.heading_deg - start.heading_deg)) < 30 and not [e for e in events if e.kind == "fall"]
    diffuse = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=180, channel=audio_pb2.AUDIO_CHANNEL_BOTH)
    w, _ = run_walker(world, [(0.5, diffuse)], seconds=1.6)
    assert abs(wrap_deg(w.heading_deg - start.heading_deg)) < 30  # a diffuse beacon points nowhere


@needs_shared("osm/monaco.osm.pbf")
def test_a_walker_that_steers_by_the_beacon_follows_it_off_the_kerb(straight):
    """The biased-GNSS scenario's user: where the beacon points across the kerb, it goes (the shoreliner of the
    test above does not), and the evaluation counts the step onto the road."""
    world = build(with_obstacles(straight, []))
    toward_road = walker.start(world).heading_deg - 50  # keep_side right: the road is on the left
    falls = {}
    for by_beacon in (True, False):
        w, events = walker.start(world, by_beacon=by_beacon), []
        for i in range(1, 1001):
            if i % 50 == 0:  # the beacon every 0.5 s, toward the road whichever way the walker faces
                azimuth = wrap_deg(toward_road - w.heading_deg)
                w.hear(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=azimuth), i * 0.01, world)
            events += w.step(world, world.things, i * 0.01, 0.01)
        falls[by_beacon] = [e.detail for e in events if e.kind == "fall"]
    assert falls[True][:1] == ["stepped off onto road"] and falls[False] == []
    # Off its own line and told to walk along the sidewalk, it walks at its pace: it has no line to edge back to.
    w = walker.start(world, by_beacon=True)
    _, right = world.walk.frame_at(0.0)
    w.x_m, w.y_m = w.x_m + right[0] * 0.5, w.y_m + right[1] * 0.5
    along = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEACON, azimuth_deg=0.0)
    for i in range(1, 301):
        if i % 50 == 1:
            w.hear(along, i * 0.01, world)
        w.step(world, world.things, i * 0.01, 0.01)
    assert w.speed_mps == walker.WALK_SPEED_MPS
    ev = Evaluation(100.0, GRID_4X3)
    ev.event("fall", "stepped off onto road", 3.0, 0.0, 0.0)
    for surface in ("sidewalk", "road", "road", "crossing", "road", "sidewalk"):
        ev.step(0.01, surface)
    assert ev.report()["road_steps_outside_crossings"] == 3  # the fall, and two walked onto


def test_the_pedestrian_share_counts_unmapped_paving_and_drop_offs_but_not_road_or_buildings():
    ev = Evaluation(100.0, GRID_4X3)
    for surface in ("sidewalk", "ground", "drop", "footway", "crossing", "road", "building", "sidewalk"):
        ev.step(1.0, surface)
    report = ev.report()
    assert report["pedestrian_surface_share"] == 0.75
    assert report["surface_shares"]["ground"] == report["surface_shares"]["drop"] == 0.125  # still shown apart


@needs_shared("osm/helsinki.osm.pbf")
def test_a_biased_stretch_moves_every_fix_to_the_side_of_the_walk():
    scenario = scenarios.load("helsinki_gnss_bias")
    bias = scenario.gnss_bias
    assert bias is not None
    sim = Simulation(scenario, RigConfig(camera="stereo", labels=False))
    try:
        walk = sim.world.walk
        for along, expected in ((5.0, 0.0), ((bias.from_m + bias.to_m) / 2, bias.right_m), (bias.to_m + 5, 0.0)):
            sim.walker.x_m, sim.walker.y_m = walk.point(along)
            offset = sim._gnss_bias_m()
            assert float(offset @ walk.frame_at(along)[1]) == pytest.approx(expected, abs=1e-6)
            assert np.linalg.norm(offset) == pytest.approx(abs(expected), abs=1e-6)
    finally:
        sim.close()


@needs_shared("osm/monaco.osm.pbf")
def test_stepping_off_the_kerb_is_a_fall(straight):
    world = build(with_obstacles(straight, []))
    w = walker.start(world)
    _, right = world.walk.frame_at(0.0)
    events = []
    for _ in range(400):  # shove the walker sideways toward the road
        w.x_m, w.y_m = w.x_m - right[0] * 0.01, w.y_m - right[1] * 0.01
        events += w._contacts(world, [], 0.0)
        if events:
            break
    assert [e.kind for e in events] == ["fall"]


@needs_shared("osm/monaco.osm.pbf")
def test_imu_sees_gravity_and_a_compass_heading_off_by_the_declination(straight):
    sim = Simulation(with_obstacles(straight, []), RigConfig())
    imu = sim._imu()
    sim.close()
    assert imu.accel_mps2.z == pytest.approx(9.81, abs=0.2)
    assert math.hypot(imu.accel_mps2.x, imu.accel_mps2.y) < 0.2
    magnetic = math.degrees(math.atan2(imu.mag_ut.y, imu.mag_ut.x))
    true_heading = (magnetic + straight.declination_deg) % 360
    assert abs((true_heading - sim.walker.heading_deg + 180) % 360 - 180) < 2.0
    assert math.hypot(imu.mag_ut.x, imu.mag_ut.y, imu.mag_ut.z) == pytest.approx(45.6, abs=1.5)


def test_layout_names_accepted_by_settings_are_the_layouts():
    import typing

    from wayfinder.domain.polar_grid import LAYOUTS, LayoutName

    assert set(typing.get_args(LayoutName)) == set(LAYOUTS)


@needs_shared("osm/monaco.osm.pbf")
def test_what_holds_up_a_branch_or_a_sign_is_an_obstacle_in_the_truth_and_the_picture(straight):
    scenario = with_obstacles(
        straight,
        [{"kind": "branch", "along_m": 6.0, "offset_m": 0.0}, {"kind": "sign_board", "along_m": 12.0, "offset_m": 0.0}],
    )
    sim = Simulation(scenario, RigConfig(camera_pitch_deg=10.0))
    supports = {t.name: t for t in sim.world.things if t.name in ("trunk", "post")}
    assert set(supports) == {"trunk", "post"}
    trunk = supports["trunk"]
    w = sim.walker
    w.x_m, w.y_m, w.heading_deg = trunk.x_m, trunk.y_m - 2.0, 0.0  # 2 m south of it, facing north
    frame = sim.render_eye(0.0, with_labels=True)
    assert (frame.thing_ids[:, sim.camera.width_px // 2] == trunk.id).sum() > 10
    in_grid = truth.grid(sim.world, sim.world.things, 0.0, w.x_m, w.y_m, 0.0, GRID_6X2)
    assert any(trunk.id in b.object_ids and b.range_index == 0 for b in in_grid.bins)
    sim.close()


def test_steel_bends_the_field_as_an_induced_dipole_and_only_nearby():
    imu = Imu(MagneticField(), np.random.default_rng(1), np.random.default_rng(2))
    earth = imu.earth_world_ut()
    axis = earth / np.linalg.norm(earth)
    car = [(STEEL_UT_AT_1M[truth_pb2.TRUE_CLASS_PARKED_CAR], np.zeros(3))]
    on_axis_1m, on_axis_2m = (steel_field_ut(earth, -axis * d, car) for d in (1.0, 2.0))
    assert np.linalg.norm(on_axis_1m) == pytest.approx(40.0) and np.allclose(on_axis_1m, 40.0 * axis)
    assert np.linalg.norm(on_axis_2m) == pytest.approx(40.0 / 8)
    assert not steel_field_ut(earth, np.array([9.0, 0.0, 0.0]), car).any()
    # A car 2 m away changes |B| by about a tenth: within what a compass check lets through, but off by degrees.
    assert 0.05 < np.linalg.norm(on_axis_2m) / np.linalg.norm(earth) < 0.15
    bias_dps = np.degrees(imu.gyro_bias_radps)
    assert bias_dps.any() and np.abs(bias_dps).max() < 4 * Imu.GYRO_BIAS_DPS


@needs_shared("osm/monaco.osm.pbf")
def test_chatter_truth_corridor_and_kerb_probe(straight):
    """The simulator's side of services/sim/chatter.py: the walking corridor is clear of a pole 5 m on but not of
    one 1 m ahead; a kerb cue ahead on the flat sidewalk finds no change of level, one toward the road does."""
    sim = Simulation(with_obstacles(straight, [{"kind": "pole", "along_m": 6, "offset_m": 0.0}]), RigConfig())
    w = sim.walker
    w.x_m, w.y_m = sim.world.walk.point(1.0)
    assert sim.corridor_clear()
    w.x_m, w.y_m = sim.world.walk.point(5.0)
    assert not sim.corridor_clear()
    w.x_m, w.y_m = sim.world.walk.point(1.0)
    ahead = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_BEEP,
        azimuth_deg=-sim.head().heading_deg + w.heading_deg,
        distance_m=1.8,
        reason="kerb ahead 1.8 m",
    )
    assert not sim.level_change(ahead)
    _, right = sim.world.walk.frame_at(1.0)
    road = math.degrees(math.atan2(-right[0], -right[1]))  # the road lies to the walk's left (-right)
    side = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_BEEP,
        azimuth_deg=wrap_deg(road - sim.head().heading_deg),
        distance_m=3.0,
        reason="kerb left 3.0 m",
    )
    assert sim.level_change(side)
    sim.close()


@needs_shared("osm/monaco.osm.pbf")
def test_echo_probe_for_sonar_cues_beyond_the_grid(straight):
    """The echo judge's probe (services/sim/chatter.py): a bin 0.8 m right of the walker, at about 70 degrees, past
    the grid's 60, is in the right beam's true echo; cues in no outer beam, or not ranged by sonar, are not probed."""
    sim = Simulation(with_obstacles(straight, [{"kind": "bin", "along_m": 1.3, "offset_m": 0.9}]), RigConfig())
    w = sim.walker
    w.x_m, w.y_m = sim.world.walk.point(1.0)
    turn = w.heading_deg - sim.head().heading_deg  # cues are in the head's frame, the belt turns with the body

    def cue(body_deg: float, reason: str) -> audio_pb2.Cue:
        return audio_pb2.Cue(azimuth_deg=wrap_deg(body_deg + turn), distance_m=0.8, reason=reason)

    echo_m = sim.echo_beyond_grid_m(cue(65.0, "obstacle right 0.8 m, range from sonar"))
    assert echo_m is not None and 0.4 < echo_m < 1.0
    assert sim.echo_beyond_grid_m(cue(0.0, "obstacle ahead 0.8 m, range from sonar")) is None  # inner beams only
    assert sim.echo_beyond_grid_m(cue(65.0, "obstacle right 0.8 m, range from camera")) is None
    assert sim.echo_beyond_grid_m(cue(-65.0, "obstacle left 0.8 m, range from sonar")) > 1.3  # nothing left
    sim.close()
