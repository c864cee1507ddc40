"""The detection pipeline's class-agnostic paths: depth's obstacles and seed 004's moving regions tracked over
the ground, published only while they move, with the walker's own motion taken out."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.detection.pipeline import DEPTH_ID0, MOTION_ID0, Config, Perception
from wayfinder.domain.frames import stereo_pair
from wayfinder.msgs import image_pb2, navigation_pb2, perception_pb2, sensors_pb2

pytestmark = pytest.mark.unit

S = 1_000_000_000
P = perception_pb2


def depth_list(t_ns: int, *where: tuple[float, float]) -> P.ObstacleList:
    """Depth's obstacles at (right, forward) metres in the camera frame."""
    msg = P.ObstacleList()
    msg.header.stamp_ns = t_ns
    for right, fwd in where:
        msg.obstacles.add(
            bearing_deg=math.degrees(math.atan2(right, fwd)),
            range_m=math.hypot(right, fwd),
            obstacle_class=P.OBSTACLE_CLASS_UNSPECIFIED,
            height_band=P.HEIGHT_BAND_BODY,
        )
    return msg


def motion(p: Perception, t_ns: int, speed_mps: float, heading_deg: float) -> None:
    pose = navigation_pb2.Pose(speed_mps=speed_mps, heading_deg=heading_deg)
    pose.header.stamp_ns = t_ns
    heading = sensors_pb2.Heading(heading_deg=heading_deg)
    heading.header.stamp_ns = t_ns
    p.pose(pose)
    p.heading(heading)


def test_a_person_walking_toward_the_walker_is_published_moving_and_approaching_a_post_is_not():
    p = Perception(Config(depth_tracks=True), detector=None)
    out = P.ObstacleList()
    for i in range(36):  # 2.4 s: from 8 m to 2.7 m
        t = i * S // 15
        motion(p, t, 1.0, 0.0)  # the walker walks north at 1 m/s
        walked = i / 15
        person_fwd = 8.0 - 1.2 * i / 15 - walked  # walking south at 1.2 m/s
        post_fwd = 6.0 - walked
        p.depth_obstacles(depth_list(t, (0.3, person_fwd), (-1.5, post_fwd)))
        out = p.obstacles(t)
    (o,) = out.obstacles
    assert o.id > DEPTH_ID0
    assert o.moving and o.approaching
    assert o.ground_velocity_z_mps == pytest.approx(-1.2, abs=0.4)
    assert o.velocity_z_mps == pytest.approx(-2.2, abs=0.5)  # relative: both close in
    assert o.closest_distance_m < 0.8
    assert o.ttc_s == pytest.approx(o.closest_approach_s)
    assert o.range_m == pytest.approx(8.0 - 2.2 * 35 / 15, abs=0.3)


def test_a_standing_object_is_not_published_while_the_walker_turns_its_head():
    p = Perception(Config(depth_tracks=True), detector=None)
    for i in range(30):
        t = i * S // 15
        yaw = 40.0 * math.sin(i / 4)
        motion(p, t, 0.0, yaw)
        # A bin 4 m north, seen at the bearing the head's yaw gives it.
        b = math.radians(-yaw)
        p.depth_obstacles(depth_list(t, (4.0 * math.sin(b), 4.0 * math.cos(b))))
        assert not p.obstacles(t).obstacles


def test_drop_offs_and_head_level_bins_are_not_tracked():
    p = Perception(Config(depth_tracks=True), detector=None)
    for i in range(10):
        t = i * S // 15
        msg = depth_list(t, (0.0, 5.0 - i * 0.3))
        msg.obstacles[0].height_band = P.HEIGHT_BAND_HEAD
        p.depth_obstacles(msg)
    assert not p.depth_tracks.tracks


def test_a_textured_box_moving_in_front_of_a_wall_is_found_by_the_motion_path_ranged_and_moving():
    rng = np.random.default_rng(3)
    wall = cv2.GaussianBlur((rng.random((240, 400)) * 255).astype(np.uint8), (0, 0), 1.2)
    box = cv2.GaussianBlur((rng.random((90, 60)) * 255).astype(np.uint8), (0, 0), 1.2)
    k = image_pb2.CameraIntrinsics(
        width_px=320, height_px=240, fx_px=228, fy_px=228, cx_px=160, cy_px=120, baseline_m=0.12
    )
    p = Perception(Config(), detector=None)
    wall_d, box_d = 4, 10  # disparities: the wall 6.8 m away, the box 2.7 m
    found = []
    for i in range(18):
        t = i * S // 15
        motion(p, t, 0.0, 0.0)
        x = 30 + 8 * i  # 8 px a frame to the right: about 1.4 m/s at 2.7 m
        left = wall[:, 40:360].copy()
        right = wall[:, 40 + wall_d : 360 + wall_d].copy()
        left[100:190, x : x + 60] = box
        right[100:190, x - box_d : x - box_d + 60] = box
        pair = stereo_pair(cv2.cvtColor(left, cv2.COLOR_GRAY2BGR), cv2.cvtColor(right, cv2.COLOR_GRAY2BGR), k, t)
        p.track(p.stereo(pair))
        found = [o for o in p.obstacles(t).obstacles if o.id > MOTION_ID0]
    assert len(found) == 1
    (o,) = found
    assert o.moving
    assert o.range_m == pytest.approx(228 * 0.12 / box_d, rel=0.25)
    assert o.ground_velocity_x_mps == pytest.approx(8 * 15 * 2.74 / 228, rel=0.4)
