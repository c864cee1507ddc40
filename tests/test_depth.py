"""Depth obstacles: plane, grid, rules and hazards on synthetic clouds; SGBM on Middlebury."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
import skimage.data
from pydantic import ValidationError

from bench import depth_real
from services.depth import avoidance, disparity_avoidance, hazards
from services.depth import service as depth_service
from services.depth.grid import BinCounts, Persistence, accumulate, point_threshold, to_ground
from services.depth.ground import (
    LEVEL_HOLD_FRAMES,
    MAX_HELD_FRAMES,
    TRUST_FRAMES,
    GroundEstimator,
    Plane,
    _step_up,
)
from services.depth.layers import layers
from services.depth.phemd import filter_disparity, hilbert_order
from services.depth.pipeline import DepthConfig, Pipeline
from services.sim import scenario as scenarios
from services.sim.scene import CameraModel
from services.sim.sensors import HeadPose, Imu, MagneticField
from services.sim.simulation import RigConfig, Simulation
from tests.helpers import TEST_DATA, needs_shared
from wayfinder.domain.frames import stereo_pair
from wayfinder.domain.polar_grid import GRID_4X3, GRID_6X2, bins_to_announce
from wayfinder.domain.rig import up_from_pitch
from wayfinder.domain.stereo import Intrinsics, Matcher, RangedMatcher, disparity_range
from wayfinder.msgs import perception_pb2, sensors_pb2

pytestmark = pytest.mark.unit

HEIGHT, PITCH = 1.65, 18.0


def camera_frame(world: np.ndarray, height: float = HEIGHT, pitch_deg: float = PITCH) -> np.ndarray:
    """World points (x right, y forward, z up, ground at z=0) into the camera frame (x right, y down,
    z forward) of a camera at `height` tilted down by `pitch_deg`."""
    p = np.radians(pitch_deg)
    rel = world - np.array([0.0, 0.0, height])
    forward = np.array([0.0, np.cos(p), -np.sin(p)])
    down = np.array([0.0, -np.sin(p), -np.cos(p)])
    return np.stack([rel[:, 0], rel @ down, rel @ forward], axis=1)


def ground_points(rng: np.random.Generator, n: int = 20000, noise: float = 0.01) -> np.ndarray:
    xy = np.column_stack([rng.uniform(-3, 3, n), rng.uniform(0.8, 8, n)])
    return np.column_stack([xy, rng.normal(0, noise, n)])


def box(rng, x: float, y: float, w: float, d: float, z0: float, z1: float, n: int) -> np.ndarray:
    return np.column_stack(
        [rng.uniform(x - w / 2, x + w / 2, n), rng.uniform(y - d / 2, y + d / 2, n), rng.uniform(z0, z1, n)]
    )


def test_plane_recovered_within_1_degree_and_2_cm():
    rng = np.random.default_rng(1)
    clutter = np.vstack([box(rng, 0.8, 3, 0.5, 0.5, 0, 1.5, 3000), box(rng, -2.5, 4, 0.2, 4, 0, 3, 4000)])
    pts = camera_frame(np.vstack([ground_points(rng), clutter]))
    est = GroundEstimator(1.5, up_from_pitch(15.0))  # a rough prior, as at start-up
    for _ in range(10):
        plane = est.estimate(pts)
    true_up = up_from_pitch(PITCH)
    assert np.degrees(np.arccos(plane.normal @ true_up)) < 1.0
    assert plane.camera_height_m == pytest.approx(HEIGHT, abs=0.02)
    assert plane.pitch_deg == pytest.approx(PITCH, abs=1.0)


def test_a_wall_filling_the_view_is_not_taken_for_the_ground():
    rng = np.random.default_rng(2)
    wall = np.column_stack(
        [rng.uniform(-3, 3, 20000), np.full(20000, 2.0) + rng.normal(0, 0.01, 20000), rng.uniform(0, 3, 20000)]
    )
    est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
    assert est.estimate(camera_frame(wall)) is None


def test_a_low_platform_filling_the_view_does_not_lift_the_ground():
    rng = np.random.default_rng(3)
    est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
    for _ in range(3):
        est.estimate(camera_frame(ground_points(rng)))
    platform = ground_points(rng) + np.array([0.0, 0.0, 0.3])  # a car bonnet or a low wall top, 30 cm up
    held = [est.estimate(camera_frame(platform)) for _ in range(MAX_HELD_FRAMES)]
    assert all(p.camera_height_m == pytest.approx(HEIGHT, abs=0.03) and p.held for p in held)
    believed = est.estimate(camera_frame(platform))  # it stayed: the ground did move
    assert not believed.held
    assert believed.camera_height_m == pytest.approx(HEIGHT - 0.3, abs=0.03)


def test_the_ground_underfoot_is_the_level_ahead_in_the_walking_corridor_not_the_biggest_plane():
    rng = np.random.default_rng(4)
    est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
    kerb = np.array([0.0, 0.0, 0.12])
    ground = ground_points(rng, 30000)
    # On a 2.1 m sidewalk (x < 0.9) beside the road: more road than sidewalk in view.
    beside = np.vstack([ground[ground[:, 0] < 0.9][:6000], ground[ground[:, 0] >= 0.9][:9000] - kerb])
    for _ in range(8):
        plane = est.estimate(camera_frame(beside))
        assert plane.camera_height_m == pytest.approx(HEIGHT, abs=0.02)
    # Stepped down onto the crossing (y < 3 m ahead), facing the far sidewalk, which fills most of the view.
    crossing = np.vstack([ground[ground[:, 1] < 3.0][:3000] - kerb, ground[ground[:, 1] >= 3.0][:12000]])
    heights = [est.estimate(camera_frame(crossing, height=HEIGHT - 0.12)).camera_height_m for _ in range(3)]
    assert all(h == pytest.approx(HEIGHT, abs=0.02) for h in heights)  # 1.65 m above the crossing, at once


def test_another_level_ahead_is_not_underfoot_until_walked_onto():
    """The camera sees the ground from 1.4 m on: a pit or a road ahead keeps the level underfoot (and so its drop),
    until the walker steps down (the road then reads as the current level) or has stood there 10 s."""
    rng = np.random.default_rng(6)
    ground = ground_points(rng, 30000)
    ground = ground[ground[:, 1] > 1.4]
    pit = ground.copy()
    pit[(pit[:, 1] > 1.0) & (pit[:, 1] < 2.2), 2] -= 0.2  # 1.2 m long, 20 cm deep, 1 m ahead
    road = ground.copy()
    road[road[:, 1] > 1.0, 2] -= 0.12  # from the kerb, a road 7 m wide and more
    ledge = ground.copy()
    ledge[ledge[:, 1] > 1.0, 2] -= 0.3  # deeper than any kerb
    for ahead in (pit, ledge, road):
        est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
        for _ in range(TRUST_FRAMES + 1):  # the first frame locks, then the level is seen
            est.estimate(camera_frame(ground))
        planes = [est.estimate(camera_frame(ahead)) for _ in range(MAX_HELD_FRAMES + 5)]
        assert all(p.camera_height_m == pytest.approx(HEIGHT, abs=0.02) for p in planes)
        assert hazards.drops(to_ground(camera_frame(ahead), planes[-1]), kerb_m=0.08)
    stepped_down = est.estimate(camera_frame(road, height=HEIGHT - 0.12))
    assert stepped_down.camera_height_m == pytest.approx(HEIGHT, abs=0.02)
    for _ in range(TRUST_FRAMES + 1):
        est.estimate(camera_frame(ground))
    waited = [est.estimate(camera_frame(road)).camera_height_m for _ in range(LEVEL_HOLD_FRAMES + 1)]
    assert waited[-2] == pytest.approx(HEIGHT, abs=0.02) and waited[-1] == pytest.approx(HEIGHT + 0.12, abs=0.02)
    # That belief was not earned on the ground underfoot: stepping down, the road is believed at once.
    assert est.estimate(camera_frame(road, height=HEIGHT - 0.12)).camera_height_m == pytest.approx(HEIGHT, abs=0.02)
    # Stepped into a pit, the sidewalk beyond it is a step up, not the ground underfoot.
    est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
    for _ in range(TRUST_FRAMES + 1):
        est.estimate(camera_frame(ground))
    in_pit = [est.estimate(camera_frame(ground, height=HEIGHT - 0.2)) for _ in range(MAX_HELD_FRAMES + 5)]
    assert all(p.camera_height_m == pytest.approx(HEIGHT, abs=0.02) for p in in_pit)


def test_a_car_passing_close_at_the_kerb_does_not_move_the_level_underfoot():
    """Waiting at a kerb, the road ahead held as another level: a car passing 2 m ahead hides the road and fills
    the walking corridor with its side. No level is found underfoot then, and RANSAC's plane mixes the car's
    lower body with the road: its height, smoothed in, once crept 12 cm onto the road's level and stayed there."""
    rng = np.random.default_rng(11)
    up = up_from_pitch(PITCH)

    def in_view(world: np.ndarray, nearer_than_m: float = 8.0) -> np.ndarray:
        return world[(world[:, 1] > 1.4) & (world[:, 1] < nearer_than_m)]  # the camera sees from 1.4 m on

    est = GroundEstimator(HEIGHT, up)
    for _ in range(TRUST_FRAMES + 1):
        est.estimate(camera_frame(in_view(ground_points(rng))))
    road = np.array([0.0, 0.0, -0.12])
    frames = [in_view(ground_points(rng) + road) for _ in range(5)]
    car_side = [rng.uniform(-3, 3, 15000), rng.normal(2.0, 0.02, 15000), rng.uniform(0.05, 1.4, 15000)]
    frames += [np.vstack([in_view(ground_points(rng) + road, 2.0), np.column_stack(car_side)])] * (MAX_HELD_FRAMES - 3)
    frames += [in_view(ground_points(rng) + road) for _ in range(10)]  # the car has passed
    for world in frames:
        est.set_gravity(up)
        plane = est.estimate(camera_frame(world))
        assert plane is None or plane.camera_height_m == pytest.approx(HEIGHT, abs=0.03)


def rolled(normal: np.ndarray, roll_deg: float) -> np.ndarray:
    r = np.radians(roll_deg)
    return np.array(
        [normal[0] * np.cos(r) - normal[1] * np.sin(r), normal[0] * np.sin(r) + normal[1] * np.cos(r), normal[2]]
    )


def test_a_kept_level_that_went_wrong_comes_back_to_the_ground():
    """The guards against creep at a corner (a refit may not move the kept level 5 cm or turn it 1 degree) must not
    lock in an error: stepping up off a crossing the fit once stayed 8 cm high and 4 degrees rolled for 62 s."""
    rng = np.random.default_rng(7)
    ground = ground_points(rng, 30000)
    ground = ground[ground[:, 1] > 1.4]
    true_up = up_from_pitch(PITCH)
    for height_error_m, roll_deg in ((-0.08, 0.0), (0.0, 4.0), (-0.08, 4.0)):
        est = GroundEstimator(HEIGHT, true_up)
        for _ in range(TRUST_FRAMES + 1):
            est.estimate(camera_frame(ground))
        # However it got there (a fit tilted across a kerb, in small steps), the kept level is now wrong.
        est.height_m += height_error_m
        est._last = rolled(est._last[0], roll_deg), est._last[1]
        planes = [est.estimate(camera_frame(ground)) for _ in range(10)]
        assert planes[-1].camera_height_m == pytest.approx(HEIGHT, abs=0.02), (height_error_m, roll_deg)
        assert np.degrees(np.arccos(planes[-1].normal @ true_up)) < 1.0, (height_error_m, roll_deg)


def flat_ground(rng: np.random.Generator, n: int = 25000) -> np.ndarray:
    """Exactly flat ground from 1.3 m to 10 m ahead, 8 m wide: the noise comes from `seen_by_stereo`."""
    return np.column_stack([rng.uniform(-4, 4, n), rng.uniform(1.3, 10, n), np.zeros(n)])


def seen_by_stereo(world: np.ndarray, rng: np.random.Generator, pitch_deg: float, f_b_px_m: float = 27.0) -> np.ndarray:
    """World points in a 70 x 56 degree view of the camera at HEIGHT, each moved along its ray by stereo's range
    noise (0.25 px of disparity: sigma z^2 / (f B), 8 cm at 3 m for the simulator's 320 px camera)."""
    pts = camera_frame(world, pitch_deg=pitch_deg)
    tan_x, tan_y = pts[:, 0] / pts[:, 2], pts[:, 1] / pts[:, 2]
    pts = pts[(pts[:, 2] > 0) & (np.abs(tan_x) < np.tan(np.radians(35))) & (np.abs(tan_y) < np.tan(np.radians(28)))]
    sigma_m = pts[:, 2] ** 2 * 0.25 / f_b_px_m
    return pts * (1 + rng.normal(0, 1, len(pts)) * sigma_m / pts[:, 2])[:, None]


def test_with_the_imus_gravity_the_plane_follows_a_nodding_head_on_flat_ground():
    """Each frame's fit starts from the IMU's gravity, not from the last fit, whose error its own band keeps and
    frame after frame adds to (waiting at a kerb in the simulator: 3.5 degrees in half a second, 1 degree before
    the change on this flat ground)."""
    p95s = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        ground = flat_ground(rng)
        est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
        errors = []
        for i in range(TRUST_FRAMES + 65):
            pitch = PITCH + np.sin(2 * np.pi * 0.9 * i / 15)  # a 1-degree nod at 0.9 Hz, 15 frames a second
            est.set_gravity(up_from_pitch(pitch))
            plane = est.estimate(seen_by_stereo(ground, rng, pitch))
            if i > TRUST_FRAMES:
                errors.append(abs(plane.pitch_deg - pitch))
        p95s.append(np.percentile(errors, 95))
    assert np.mean(p95s) < 0.75, p95s


def test_a_lost_imus_last_gravity_does_not_start_the_fit_once_the_head_has_moved():
    """Its last up holds the head's tilt of that moment: looking 4 degrees further down since, a fit started from
    it stayed 1.5-2 degrees off; from the last fit, 1."""
    worst = []
    for seed in range(3):
        rng = np.random.default_rng(seed)
        ground = flat_ground(rng)
        est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
        for _ in range(TRUST_FRAMES + 5):
            est.set_gravity(up_from_pitch(PITCH))
            est.estimate(seen_by_stereo(ground, rng, PITCH))
        errors = []
        for i in range(30):  # no more IMU; the head looks down 4 degrees over 10 frames and stays
            pitch = PITCH + 4.0 * min(1.0, i / 10)
            errors.append(abs(est.estimate(seen_by_stereo(ground, rng, pitch)).pitch_deg - pitch))
        worst.append(max(errors[15:]))
    assert max(worst) < 1.25, worst


def test_the_imu_up_follows_a_nodding_rolling_head_into_the_camera_frame():
    """Nose down and right side down are positive (as in the compass); the camera's up must follow nods at twice the
    step rate within a frame, which the gyro gives and a low-passed accelerometer lags."""
    imu = Imu(MagneticField(declination_deg=0.0), np.random.default_rng(8))
    pipeline = Pipeline(DepthConfig(mount_pitch_deg=20.0))
    nod_hz, sway_hz = 3.6, 1.8
    errors = []
    for i in range(400):
        t = i * 0.01
        pitch, roll = 3.0 * np.sin(2 * np.pi * nod_hz * t), 2.0 * np.sin(2 * np.pi * sway_hz * t)
        pitch_rate = 3.0 * 2 * np.pi * nod_hz * np.cos(2 * np.pi * nod_hz * t)
        roll_rate = 2.0 * 2 * np.pi * sway_hz * np.cos(2 * np.pi * sway_hz * t)
        accel, gyro, _ = imu.sample(0.0, 0.0, np.zeros(3), pitch, roll, pitch_rate, roll_rate)
        pipeline.imu(
            sensors_pb2.ImuSample(
                accel_mps2=sensors_pb2.Vector3(x=accel[0], y=accel[1], z=accel[2]),
                gyro_radps=sensors_pb2.Vector3(x=gyro[0], y=gyro[1], z=gyro[2]),
            )
        )
        fwd, right, up = HeadPose(0.0, 0.0, HEIGHT, 0.0, 20.0 + pitch, roll).axes()
        true_up = np.array([right[2], -up[2], fwd[2]])  # the world's up in the camera frame (x right, y down)
        errors.append(np.degrees(np.arccos(np.clip(pipeline.ground.up @ true_up, -1, 1))))
    assert max(errors[100:]) < 0.5, max(errors[100:])


def test_from_the_road_the_sidewalk_beyond_the_kerb_is_ground_to_step_onto_not_an_obstacle():
    rng = np.random.default_rng(9)
    road = ground_points(rng, 80000, noise=0.025)
    road = road[road[:, 1] > 1.4]
    est = GroundEstimator(HEIGHT, up_from_pitch(PITCH))
    for _ in range(TRUST_FRAMES + 1):
        est.estimate(camera_frame(road))
    ahead = road.copy()
    ahead[ahead[:, 1] > 1.7, 2] += 0.12  # the far kerb 1.7 m ahead
    pole = box(rng, 0.0, 3.0, 0.3, 0.3, 0.12, 1.2, 800)  # and a pole on the sidewalk beyond it
    for scene, occupied_bins in ((ahead, set()), (np.vstack([ahead, pole]), {(2, 1), (3, 1)})):
        points = camera_frame(scene)
        plane = est.estimate(points)
        assert plane.camera_height_m == pytest.approx(HEIGHT, abs=0.02)  # still on the road
        assert plane.step_up_m == pytest.approx(0.12, abs=0.02)
        counts = accumulate(to_ground(points, plane), GRID_6X2, 1.9, threshold=31)
        assert {(int(s), int(b)) for s, b in zip(*np.nonzero(counts.occupied), strict=True)} == occupied_bins


def test_a_step_found_stays_while_its_level_holds_a_lower_share_of_the_raised_points():
    """Seen from andorra_crossing_people's zebra, the share of the far sidewalk's points on its level swung 0.47-0.77
    from frame to frame, and in each frame under 0.6 the sidewalk was an obstacle ahead at 2-3 m (issue 16)."""
    h = np.concatenate([np.full(500, 0.13), np.full(250, 0.07), np.full(250, 0.24)])  # half of them on the level
    assert _step_up(h) is None
    assert _step_up(h, previous_m=0.13) == pytest.approx(0.13)
    assert _step_up(h, previous_m=0.24) is None  # not the last frame's level
    scattered = np.concatenate([np.full(350, 0.13), np.full(325, 0.07), np.full(325, 0.24)])
    assert _step_up(scattered, previous_m=0.13) is None  # under STEP_KEEP_SHARE: no level any more


def flat_plane() -> Plane:
    return Plane(up_from_pitch(PITCH), HEIGHT, 1, 1.0)


def test_bins_edges_field_of_view_height_limit_and_threshold():
    layout = GRID_4X3
    plane = flat_plane()

    def world_at(az_deg: float, rng_m: float, z: float, n: int = 10) -> np.ndarray:
        a = np.radians(az_deg)
        return np.tile([rng_m * np.sin(a), rng_m * np.cos(a), z], (n, 1))

    pts = np.vstack(
        [
            world_at(0.0, 1.0, 0.5),  # exactly on the 0-degree edge: the right-hand sector (index 2)
            world_at(-30.0, 2.0, 0.5),  # on the -30 edge: sector 1
            world_at(-60.5, 2.0, 0.5),  # just outside the field of view: nowhere
            world_at(59.9, 4.4, 1.0),  # last sector, last band
            world_at(20.0, 2.0, 1.95),  # above the 1.9 m height limit: ignored
            world_at(20.0, 3.5, 0.5, 9),  # under the threshold of 10
        ]
    )
    counts = accumulate(to_ground(camera_frame(pts), plane), layout, 1.9, threshold=10)
    occupied = {(int(s), int(b)) for s, b in zip(*np.nonzero(counts.occupied), strict=True)}
    assert occupied == {(2, 0), (1, 1), (3, 2)}
    assert counts.nearest_m[2, 0] == pytest.approx(1.0, abs=1e-3)
    assert counts.count[2, 2] == 9


def test_point_threshold_scales_with_resolution():
    assert point_threshold(640, 480, 1) == 500
    assert point_threshold(320, 240, 1) == 125 and point_threshold(320, 240, 2) == 31


def occupancy(layout, bins):
    occ = np.zeros((layout.sectors, layout.ranges), bool)
    for s, b in bins:
        occ[s, b] = True
    return occ


# The seed's b_ij: i = 1 for 2-4 m, 2 for 0-2 m; j = 1..6 from its [-60,-50] sector (on the right in the
# seed's convention) to [50,60]. Mirrored into this code's (sector index, band index), positive right.
def seed_bin(i: int, j: int) -> tuple[int, int]:
    return 6 - j, 1 if i == 1 else 0


@pytest.mark.parametrize(
    ("present", "told"),
    [
        ([(1, 5), (2, 2)], [(2, 2)]),  # example 1: the closer one
        ([(1, 5), (1, 1)], [(1, 5)]),  # example 2: the more frontal at the same depth
        ([(2, 2), (2, 5)], [(2, 2), (2, 5)]),  # example 3: symmetric lateral bins, both ears
    ],
)
def test_seed_002_announcement_examples(present, told):
    occ = occupancy(GRID_6X2, [seed_bin(*b) for b in present])
    assert sorted(bins_to_announce(occ, GRID_6X2)) == sorted(seed_bin(*b) for b in told)


def test_head_level_obstacle_is_flagged_separately():
    rng = np.random.default_rng(3)
    sign = box(rng, 0.0, 2.5, 0.8, 0.05, 1.4, 1.85, 200)
    pole = box(rng, 1.5, 2.6, 0.1, 0.1, 0.0, 1.85, 200)  # 30 degrees right, 3 m
    # Close up on the left only a wall's top is in view: the camera sees the ground from 1.4 m on.
    wall_top = box(rng, -0.7, 0.7, 0.05, 0.8, 0.9, 1.85, 400)
    ground = ground_points(rng, 4000)
    ground = ground[np.hypot(ground[:, 0], ground[:, 1]) > 1.4]
    cloud = camera_frame(np.vstack([sign, pole, wall_top, ground]))
    counts = accumulate(to_ground(cloud, flat_plane()), GRID_6X2, 1.9, 20)
    head = {(int(s), int(b)) for s, b in zip(*np.nonzero(counts.head_only), strict=True)}
    assert head == {(2, 1), (3, 1)}  # the sign, in both frontal sectors at 2-4 m
    assert not counts.head_only[4, 1] and counts.occupied[4, 1]
    assert counts.occupied[1, 0] and not counts.head_only[1, 0]  # the wall: its lower part was not seen


def test_a_bin_needs_points_covering_a_hands_breadth_not_just_many_points():
    rng = np.random.default_rng(5)
    speckle = box(rng, 0.0, 0.7, 0.1, 0.02, 1.0, 1.1, 200)  # mismatched disparities: many points, 1 cm2 each
    pole = box(rng, 0.3, 3.0, 0.1, 0.1, 0.0, 1.8, 60)  # far: few points, each a few cm2
    cloud = camera_frame(np.vstack([speckle, pole]))
    footprint_m2 = (cloud[:, 2] * 2 / 208.0) ** 2  # a 320x240 camera (f = 208 px), every 2nd pixel
    g = to_ground(cloud, flat_plane())
    counts = accumulate(g, GRID_6X2, 1.9, 20, footprint_m2)
    assert counts.count[2, 0] + counts.count[3, 0] >= 200  # over the point threshold ...
    assert not counts.occupied[:, 0].any()  # ... but a few square centimetres: not an obstacle
    assert counts.occupied[3, 1]
    assert accumulate(g, GRID_6X2, 1.9, 20).occupied[:, 0].any()  # by points alone it would warn


def test_a_bins_range_is_its_nearest_surface_not_a_few_stray_points_in_front_of_it():
    # andorra_crossing_people, 16.3 s: a pole at 3.4 m, and in its bin 7-15 points of a zebra's stripes matched a
    # period off, at 1.4 m height 0.5-1.2 m nearer: "obstacle ahead 2.9 m" (issue 16's false cues); at 11.9 s 51
    # points in a run of rows beside a person's top, 0.6 m nearer than the person, heights within 5 cm.
    rng = np.random.default_rng(11)
    pole = box(rng, 0.3, 3.4, 0.1, 0.1, 0.2, 1.8, 300)
    stray = np.vstack([box(rng, 0.25, 2.5, 0.1, 0.8, 1.35, 1.45, 12), box(rng, 0.35, 2.75, 0.3, 0.2, 1.41, 1.46, 50)])
    near_bin = box(rng, 0.3, 1.2, 0.3, 0.05, 0.2, 1.1, 300)  # a dense near thing keeps its front
    spread = box(rng, -1.2, 2.9, 0.1, 1.6, 0.3, 1.0, 40)  # points spread thin in depth: the nearest point stands
    cloud = camera_frame(np.vstack([pole, stray, near_bin, spread]))
    counts = accumulate(to_ground(cloud, flat_plane()), GRID_6X2, 1.9, 30)
    assert counts.nearest_m[3, 1] == pytest.approx(3.35, abs=0.1)
    assert counts.nearest_m[3, 0] == pytest.approx(1.175, abs=0.05)
    assert counts.occupied[1, 1]
    assert counts.nearest_m[1, 1] == pytest.approx(np.hypot(spread[:, 0], spread[:, 1]).min(), abs=0.01)


def test_a_clipped_sky_takes_no_disparity_from_a_pole_against_it():
    # andorra_crossing_people, 17.0 s: above the horizon the sky is white (255), a pole rises into it, and SGBM's
    # paths carried the pole's disparity across the sky: 222 points 1.7-1.9 m high, "head-level obstacle" for
    # nothing. A clipped block has nothing to match.
    rng = np.random.default_rng(12)
    h, w, pole_d, ground_d = 120, 320, 24, 8
    scene = rng.integers(40, 200, (h, w + ground_d), dtype=np.uint8)  # ground texture below row 60
    left, right = scene[:, :w].copy(), scene[:, ground_d:].copy()
    left[:60], right[:60] = 255, 255
    bar = rng.integers(40, 200, (h, 16), dtype=np.uint8)
    left[:, 150:166], right[:, 150 - pole_d : 166 - pole_d] = bar, bar
    disp = Matcher("sgbm", 64, 5).disparity(left, right)
    sky = np.zeros_like(left, bool)
    sky[:57, 80:147] = sky[:57, 169:] = True  # the sky more than a block's half from the pole
    assert np.isfinite(disp[sky]).mean() == 0
    assert np.nanmedian(disp[:, 152:164]) == pytest.approx(pole_d, abs=1)  # the pole itself still matched
    assert np.nanmedian(disp[70:, 200:300]) == pytest.approx(ground_d, abs=1)


def test_kerb_drop_ahead_is_a_negative_obstacle():
    rng = np.random.default_rng(4)
    world = ground_points(rng, 30000)
    world[world[:, 1] > 1.6, 2] -= 0.12  # the road, a kerb down at 1.6 m
    found = hazards.drops(to_ground(camera_frame(world), flat_plane()), kerb_m=0.08)
    assert found and found[0].kind == "drop" and found[0].range_m == pytest.approx(1.6, abs=0.15)
    assert found[0].depth_m == pytest.approx(0.12, abs=0.03)
    assert hazards.drops(to_ground(camera_frame(ground_points(rng, 30000)), flat_plane()), kerb_m=0.08) == []
    # Flat ground seen through stereo noise and a plane 1 degree off in pitch: 4-5 cm low at 2.5 m, no drop.
    noisy = ground_points(rng, 30000, noise=0.02)
    assert hazards.drops(to_ground(camera_frame(noisy, pitch_deg=PITCH + 1.0), flat_plane()), kerb_m=0.08) == []
    # The tail of that noise: one point in ten 20 cm low at 3 m is a few dozen points, not a drop.
    tail = ground_points(rng, 30000)
    tail[(np.abs(tail[:, 1] - 3.0) < 0.15) & (rng.random(len(tail)) < 0.1), 2] -= 0.2
    assert hazards.drops(to_ground(camera_frame(tail), flat_plane()), kerb_m=0.08) == []
    # Nor is a stripe mismatched across one band: beyond a real drop the ground stays low.
    stripe = ground_points(rng, 30000)
    stripe[(stripe[:, 1] > 3.02) & (stripe[:, 1] < 3.23), 2] -= 0.25
    assert hazards.drops(to_ground(camera_frame(stripe), flat_plane()), kerb_m=0.08) == []
    # Ground missing for half a metre and seen again beyond (a deep hole, its floor out of sight) is a drop-off;
    # a single empty band is SGBM's disparities crowding near whole pixels.
    for gap_m, reported in ((0.5, True), (0.25, False)):
        holed = ground_points(rng, 30000)
        holed = holed[(holed[:, 1] < 2.5) | (holed[:, 1] > 2.5 + gap_m)]
        found = hazards.drops(to_ground(camera_frame(holed), flat_plane()), kerb_m=0.08)
        assert [(d.kind, round(d.range_m, 2)) for d in found] == ([("missing", 2.5)] if reported else []), gap_m
    # A hole half the corridor wide is.
    hole = ground_points(rng, 30000)
    hole[(hole[:, 1] > 2.0) & (hole[:, 1] < 2.6) & (np.abs(hole[:, 0]) < 0.3), 2] -= 0.2
    found = hazards.drops(to_ground(camera_frame(hole), flat_plane()), kerb_m=0.08)
    assert found and found[0].range_m == pytest.approx(2.0, abs=0.15)


def test_free_direction_goes_round_a_frontal_obstacle():
    az = np.array([0.0, 2.0, -5.0, 40.0])
    rng = np.array([1.4, 1.5, 1.6, 0.8])
    direction, bearing, free_m = avoidance.choose(avoidance.free_ranges(az, rng))
    assert direction in (perception_pb2.AVOID_DIRECTION_LEFT, perception_pb2.AVOID_DIRECTION_LEFT_DIAGONAL)
    assert bearing < 0 and free_m == 4.0
    assert (
        avoidance.choose(avoidance.free_ranges(np.linspace(-60, 60, 50), np.full(50, 0.6)))[0]
        == perception_pb2.AVOID_DIRECTION_NONE
    )


def test_sgbm_on_middlebury_motorcycle_within_12_percent_bad_2px():
    left, right, truth = skimage.data.stereo_motorcycle()
    bgr = [cv2.cvtColor(im, cv2.COLOR_RGB2BGR) for im in (left, right)]
    disp = Matcher("sgbm", 64, 5).disparity(*bgr)
    valid = np.isfinite(truth)
    valid[:, :64] = False  # the left strip no right-image pixel can match
    bad = ~np.isfinite(disp) | (np.abs(disp - truth) > 2)
    assert bad[valid].mean() <= 0.12


def test_hilbert_order_visits_every_pixel_through_neighbours():
    order = hilbert_order(16)
    rows, cols = np.divmod(order, 16)
    assert sorted(order) == list(range(256))
    assert np.all(np.abs(np.diff(rows)) + np.abs(np.diff(cols)) == 1)


def test_ph_eemd_removes_noise_and_keeps_edges():
    rng = np.random.default_rng(0)
    clean = np.tile(np.linspace(10, 40, 128), (128, 1))
    clean[40:80, 50:90] = 60.0  # an object: a step of 20-40 px of disparity
    noisy = clean + rng.normal(0, 2.0, clean.shape)
    filtered = filter_disparity(noisy.astype(np.float32))
    assert np.sqrt(((filtered - clean) ** 2).mean()) < 0.75 * np.sqrt(((noisy - clean) ** 2).mean())
    assert filtered[60, 70] - filtered[60, 30] > 25  # the object still stands out


def test_two_layers_at_1_and_2_metres():
    fx, baseline = 400.0, 0.12  # 1 m is 48 px of disparity, 2 m is 24 px
    disp = np.full((120, 160), 10.0)
    disp[40:100, 20:50] = 30.0  # 1.6 m: general only
    disp[50:110, 100:140] = 60.0  # 0.8 m: critical (and general)
    found = layers(disp, fx, baseline)
    critical = [r for r in found if r.layer == "critical"]
    assert [(r.left_px, r.right_px) for r in critical] == [(100, 139)]
    assert {(r.left_px, r.right_px) for r in found if r.layer == "general"} == {(20, 49), (100, 139)}


def rendered_disparity(
    panels: list[tuple[float, float, float, float]],
    fx: float = 250.0,
    baseline: float = 0.12,
    size: tuple[int, int] = (320, 240),
) -> tuple[np.ndarray, Intrinsics]:
    """Disparity image of flat ground plus upright panels (forward_m, left_m, right_m, top_m) seen by the camera
    of camera_frame(); NaN where the ray meets neither (sky)."""
    w, h = size
    k = Intrinsics(fx, fx, w / 2, h / 2, baseline)
    p = np.radians(PITCH)
    up, fwd = np.array([0, -np.cos(p), -np.sin(p)]), np.array([0, -np.sin(p), np.cos(p)])
    v, u = np.mgrid[0:h, 0:w]
    rays = np.stack([(u - k.cx) / fx, (v - k.cy) / fx, np.ones((h, w))], axis=-1)
    with np.errstate(divide="ignore"):
        t_ground = np.where(rays @ up < 0, -HEIGHT / (rays @ up), np.inf)
    t = t_ground
    for forward_m, left_m, right_m, top_m in panels:
        t_panel = forward_m / np.maximum(rays @ fwd, 1e-9)
        hit = rays * t_panel[..., None]
        lateral, height = hit[..., 0], hit @ up + HEIGHT
        on = (lateral >= left_m) & (lateral <= right_m) & (height >= 0) & (height <= top_m) & (t_panel < t)
        t = np.where(on, t_panel, t)
    with np.errstate(divide="ignore"):
        disp = np.where(np.isfinite(t), fx * baseline / t, np.nan)  # z = t: the rays have unit z
    return disp.astype(np.float32), k


def test_disparity_avoidance_goes_straight_when_clear_and_round_a_near_obstacle():
    clear, k = rendered_disparity([])
    decide = disparity_avoidance.decide
    assert decide(clear, k, flat_plane(), 1.9).direction == perception_pb2.AVOID_DIRECTION_STRAIGHT
    near_left, k = rendered_disparity([(0.7, -0.7, 0.0, 1.8)])  # a panel 0.7 m ahead across straight and left
    d = decide(near_left, k, flat_plane(), 1.9)
    nearest_z = k.fx * k.baseline_m / np.nanmax(near_left)  # the layers cut optical depth, as in seed 000
    assert any(r.layer == "critical" and r.nearest_m == pytest.approx(nearest_z, abs=0.15) for r in d.regions)
    assert d.direction == perception_pb2.AVOID_DIRECTION_RIGHT_DIAGONAL and d.bearing_deg > 0
    wall, k = rendered_disparity([(0.8, -3.0, 3.0, 1.5)])
    assert decide(wall, k, flat_plane(), 1.9).direction == perception_pb2.AVOID_DIRECTION_NONE


def test_unseen_sectors_are_not_free():
    half = avoidance.view_half_deg(320, 160.0, 250.0)  # +-32.6 degrees: the outer sectors (centres 48) unseen
    free = avoidance.free_ranges(np.array([0.0, -24.0, 24.0]), np.array([0.8, 1.2, 1.5]), half)
    assert free[0] == free[4] == 0.0
    assert avoidance.choose(free)[0] == perception_pb2.AVOID_DIRECTION_RIGHT_DIAGONAL


def test_a_bin_over_the_threshold_for_one_frame_only_is_speckle_unless_strong():
    shape = (GRID_6X2.sectors, GRID_6X2.ranges)

    def counts(weak: int, strong: int) -> BinCounts:
        body = np.zeros(shape, int)
        body[2, 0], body[3, 0] = weak, strong
        return BinCounts(GRID_6X2, body, np.zeros(shape, int), np.full(shape, 1.0), threshold=10)

    persistence = Persistence()
    first = persistence.confirm(counts(12, 25))
    assert not first.occupied[2, 0] and first.occupied[3, 0]  # 25 >= 2 x 10: no frame of delay
    assert persistence.confirm(counts(12, 25)).occupied[2, 0]  # twice running: an obstacle
    assert not persistence.confirm(counts(0, 0)).occupied.any()


def test_beyond_2_m_a_bin_counts_only_after_three_frames_running_however_strong():
    shape = (GRID_6X2.sectors, GRID_6X2.ranges)

    def counts(far: int) -> BinCounts:
        body = np.zeros(shape, int)
        body[2, 1], body[3, 0] = far, 25  # 2-4 m, and 0-2 m at 2.5 x the threshold
        return BinCounts(GRID_6X2, body, np.zeros(shape, int), np.full(shape, 2.5), threshold=10)

    persistence = Persistence()
    first = persistence.confirm(counts(40))
    assert first.occupied[3, 0] and not first.occupied[2, 1]  # near: no frame of delay; far: 4 x is not enough
    assert not persistence.confirm(counts(40)).occupied[2, 1]
    assert persistence.confirm(counts(12)).occupied[2, 1]  # the third frame running over the threshold
    assert not persistence.confirm(counts(0)).occupied[2, 1]
    for n in (40, 40, 0, 40, 40):  # a run broken by one frame starts again
        assert not persistence.confirm(counts(n)).occupied[2, 1]


def test_an_obstacle_last_seen_within_80_cm_is_held_three_frames_when_it_comes_too_near_to_match():
    shape = (GRID_6X2.sectors, GRID_6X2.ranges)

    def counts(n: int, nearest_m: float) -> BinCounts:
        body, near = np.zeros(shape, int), np.full(shape, np.inf)
        body[2, 0], near[2, 0] = n, nearest_m if n else np.inf
        return BinCounts(GRID_6X2, body, np.zeros(shape, int), near, threshold=10)

    for last_seen_m, held_frames in ((0.6, Persistence.NEAR_HOLD_FRAMES), (1.2, 0)):
        persistence = Persistence()
        persistence.confirm(counts(25, last_seen_m + 0.3))
        assert persistence.confirm(counts(25, last_seen_m)).occupied[2, 0]
        after = [persistence.confirm(counts(0, 0.0)) for _ in range(5)]
        assert [bool(c.occupied[2, 0]) for c in after] == [True] * held_frames + [False] * (5 - held_frames)
        assert all(c.nearest_m[2, 0] == last_seen_m for c in after[:held_frames])


@needs_shared("osm/monaco.osm.pbf")
@pytest.mark.parametrize("row_binning", [False, True])
def test_at_640x480_the_pipeline_finds_a_pole_at_its_range_with_rows_binned_or_not(row_binning):
    data = scenarios.load("straight_sidewalk").model_dump()
    data.update(obstacles=[{"kind": "pole", "along_m": 2.0, "offset_m": 0.0}], agents=[])
    rig = RigConfig(width_px=640, height_px=480)
    sim = Simulation(scenarios.Scenario.model_validate(data), rig)
    head, pole = sim.head(), sim.world.things[0]
    expected_m = float(np.hypot(head.x_m - pole.x_m, head.y_m - pole.y_m)) - pole.length_m / 2
    left, right = (sim.render_eye(offset, False).rgb[..., ::-1] for offset in (-rig.baseline_m / 2, rig.baseline_m / 2))
    pair = stereo_pair(left, right, sim.intrinsics())
    sim.close()
    pipe = Pipeline(DepthConfig(row_binning=row_binning))
    for _ in range(2):  # a new bin needs two frames
        out = pipe.stereo(pair)
    assert out.disparity.shape == ((240, 640) if row_binning else (480, 640))
    assert out.plane.camera_height_m == pytest.approx(rig.camera_height_m, abs=0.05)
    pole_bin = next(b for b in out.grid.bins if b.azimuth_min_deg == 0 and b.range_min_m == 0)
    assert pole_bin.occupied and pole_bin.nearest_range_m == pytest.approx(expected_m, abs=0.15)


def test_the_search_range_comes_from_the_calibration_and_the_nearest_range():
    fx_320 = CameraModel(320, 240).fx_px
    assert disparity_range(fx_320, 0.12, 0.5) == 64  # 49.9 px, rounded up to SGBM's multiple of 16
    assert disparity_range(2 * fx_320, 0.12, 0.5) == 112
    assert disparity_range(fx_320, 0.12, 1.0) == 32
    assert depth_service.Settings().nearest_m == 0.5
    with pytest.raises(ValidationError):
        depth_service.Settings(nearest_m=0.1)  # 250 px at 320x240, 500 at 640x480


def sim_frame(
    kind: str, along_m: float, offset_m: float = 0.0, scenario: str = "straight_sidewalk"
) -> tuple[perception_pb2.ObstacleGrid, float]:
    """A 320x240 pair of the scenario's sidewalk with one obstacle `along_m` ahead (`offset_m` right of the walk's
    line); the nearest distance the left camera sees."""
    data = scenarios.load(scenario).model_dump()
    data.update(obstacles=[{"kind": kind, "along_m": along_m, "offset_m": offset_m}], agents=[])
    rig = RigConfig(width_px=320, height_px=240)
    sim = Simulation(scenarios.Scenario.model_validate(data), rig)
    left, right = (sim.render_eye(offset, False) for offset in (-rig.baseline_m / 2, rig.baseline_m / 2))
    pair = stereo_pair(left.rgb[..., ::-1], right.rgb[..., ::-1], sim.intrinsics())
    sim.close()
    pipe = Pipeline(depth_service.pipeline_config(depth_service.Settings()))
    for _ in range(2):  # a new bin needs two frames
        out = pipe.stereo(pair)
    return out.grid, float(np.nanmin(left.depth_m))


@needs_shared("osm/monaco.osm.pbf")
@pytest.mark.parametrize(
    ("kind", "along_m"),
    # 0.41, 0.34 and 0.32 m away: 62, 74 and 79 px of disparity, over the 48 it was; the last two over today's 64
    [("sign_board", 0.5), ("branch", 0.5), ("sign_board", 0.4)],
)
def test_a_head_level_obstacle_nearer_than_the_old_fixed_range_reads_near_not_two_metres_away(kind, along_m):
    grid, nearest_m = sim_frame(kind, along_m)
    ahead = [b for b in grid.bins if b.occupied and abs(b.azimuth_min_deg + b.azimuth_max_deg) < 40]
    assert ahead and min(b.nearest_range_m for b in ahead) == pytest.approx(nearest_m, abs=0.1)
    assert all(b.nearest_range_m < 0.6 for b in ahead)  # with 48 disparities, bins at 2.0-2.3 m as well


@needs_shared("osm/monaco.osm.pbf", "osm/helsinki.osm.pbf")
@pytest.mark.parametrize(
    ("scenario", "along_m"),
    [("straight_sidewalk", 1.4), ("helsinki_sidewalk_furniture", 1.5), ("helsinki_sidewalk_furniture", 1.7)],
)
def test_a_pole_beside_the_walk_reads_at_its_range_not_as_near_as_the_search_reaches(scenario, along_m):
    # A kerbside pole 1.2 m left, 1.9-2.1 m from the walker: SGBM matched the ground and the street beyond it, just
    # right of the strip where the right camera sees less, at the top of its search (55-63 of 64 px), and the pole's
    # sector read 0.42-0.49 m: "urgent obstacle on the left" at every pole, bollard and tree passed (issue 16).
    grid, _ = sim_frame("pole", along_m, offset_m=-1.2, scenario=scenario)
    occupied = [b.nearest_range_m for b in grid.bins if b.occupied]
    assert occupied and min(occupied) > 1.4, occupied


def test_no_near_island_on_a_far_wall_at_the_rim_of_what_matched_the_padding():
    # Rows 0-47 of a straight_sidewalk frame (re-walked from a `wayfinder demo` recording, t = 29.4 s): a brick wall
    # 2.8 m away (8-9 px). At half size the wall's left edge matched the replicated padding, SGBM's speckle filter
    # took those matches and the wall's as one region, and the rim left when they were dropped read 59 of 64 px:
    # 36 pixels "nearer than the search sees", 0.23 m, and a spoken "urgent obstacle ahead" for nothing (issue 16).
    left, right = (cv2.imread(str(TEST_DATA / f"stereo_padding_rim_{side}.png")) for side in ("left", "right"))
    k = Intrinsics(207.846, 207.846, 159.5, 119.5, 0.12)  # the simulator's 320x240 camera, 12 cm baseline
    disp, too_near = RangedMatcher().disparity(left, right, k)
    assert too_near == 0
    assert np.nanmax(disp) < 40


def test_on_middlebury_pixels_nearer_than_the_old_fixed_range_do_not_read_farther():
    pair = depth_real.motorcycle(640)
    disp = depth_real.pipeline_disparity(Pipeline(depth_real.default_config()), pair)
    near = pair.truth > 48
    assert near.sum() > 10000
    too_far = float((np.isfinite(disp) & (disp < pair.truth - depth_real.BAD_PX))[near].mean())
    assert too_far < 0.03  # with 48 disparities, a third


@pytest.mark.parametrize("width_px", depth_real.WIDTHS_PX)
def test_on_middlebury_the_pipeline_is_within_1_point_bad_2px_of_plain_sgbm(width_px):
    pair = depth_real.motorcycle(width_px)
    pipeline = depth_real.bad_percent(
        depth_real.pipeline_disparity(Pipeline(depth_real.default_config()), pair), pair.truth
    )
    plain = depth_real.bad_percent(depth_real.plain_sgbm(pair), pair.truth)
    assert pipeline <= plain + 1.0


def test_a_kerb_alongside_the_walk_is_no_drop_ahead_but_one_the_feet_reach_is():
    # straight_sidewalk: the road's kerb 0.4-0.5 m left of the walker, all along; "urgent kerb ahead 1.5 m" every
    # few seconds (issue 16), the corridor's outer 0.1-0.2 m lowered in every band.
    rng = np.random.default_rng(7)
    for kerb_left_m, reported in ((0.4, False), (0.6, False), (0.15, True)):  # 0.15: under the left foot
        world = ground_points(rng, 30000)
        world[world[:, 0] < -kerb_left_m, 2] -= 0.12
        found = hazards.drops(to_ground(camera_frame(world), flat_plane()), kerb_m=0.08)
        assert bool(found) == reported, (kerb_left_m, found)
    # Met at an angle, the kerb is a drop where it comes under the feet (0.2 m left at 2.2 m ahead).
    world = ground_points(rng, 30000)
    world[world[:, 0] < -0.5 + 0.25 * (world[:, 1] - 1.0), 2] -= 0.12  # 0.5 m left at 1 m ahead, on the line at 3 m
    found = hazards.drops(to_ground(camera_frame(world), flat_plane()), kerb_m=0.08)
    assert found and found[0].kind == "drop" and 1.9 < found[0].range_m < 2.5, found
