"""The detection pipeline's class-agnostic path: depth's obstacles tracked over the ground, published only while
they move, with the walker's own motion taken out."""

from __future__ import annotations

import math

import pytest

from services.detection.pipeline import CLASS_AGNOSTIC_ID0, Config, Perception
from wayfinder.msgs import navigation_pb2, perception_pb2, sensors_pb2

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
    p = Perception(Config(), detector=None)
    out = P.ObstacleList()
    for i in range(20):
        t = i * S // 15
        motion(p, t, 1.0, 0.0)  # the walker walks north at 1 m/s
        walked = i / 15
        person_fwd = 8.0 - 1.2 * i / 15 - walked  # walking south at 1.2 m/s
        post_fwd = 6.0 - walked
        p.depth_obstacles(depth_list(t, (0.3, person_fwd), (-1.5, post_fwd)))
        out = p.obstacles(t)
    (o,) = out.obstacles
    assert o.id > CLASS_AGNOSTIC_ID0
    assert o.moving and o.approaching
    assert o.ground_velocity_z_mps == pytest.approx(-1.2, abs=0.4)
    assert o.velocity_z_mps == pytest.approx(-2.2, abs=0.5)  # relative: both close in
    assert o.closest_distance_m < 0.8
    assert o.ttc_s == pytest.approx(o.closest_approach_s)
    assert o.range_m == pytest.approx(8.0 - 2.2 * 19 / 15, abs=0.3)


def test_a_standing_object_is_not_published_while_the_walker_turns_its_head():
    p = Perception(Config(), detector=None)
    for i in range(30):
        t = i * S // 15
        yaw = 40.0 * math.sin(i / 4)
        motion(p, t, 0.0, yaw)
        # A bin 4 m north, seen at the bearing the head's yaw gives it.
        b = math.radians(-yaw)
        p.depth_obstacles(depth_list(t, (4.0 * math.sin(b), 4.0 * math.cos(b))))
        assert not p.obstacles(t).obstacles


def test_drop_offs_and_head_level_bins_are_not_tracked():
    p = Perception(Config(), detector=None)
    for i in range(10):
        t = i * S // 15
        msg = depth_list(t, (0.0, 5.0 - i * 0.3))
        msg.obstacles[0].height_band = P.HEIGHT_BAND_HEAD
        p.depth_obstacles(msg)
    assert not p.depth_tracks.tracks
