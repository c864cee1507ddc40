"""Detection on the simulator's renders: on a walk past only static things, nothing is said to move."""

from __future__ import annotations

import math

import pytest

from services.depth.pipeline import DepthConfig, Pipeline
from services.detection.pipeline import Config, Perception
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from tests.helpers import needs_shared
from wayfinder.msgs import navigation_pb2, sensors_pb2

pytestmark = [pytest.mark.unit, needs_shared("osm/monaco.osm.pbf")]

FRAME_S, STEP_S = 1 / 15, 0.01


def test_no_mover_is_published_on_a_walk_past_static_obstacles():
    sim = Simulation(scenarios.load("straight_sidewalk"), RigConfig(width_px=320, height_px=240, labels=False))
    depth, perception = Pipeline(DepthConfig()), Perception(Config(), detector=None)
    published = 0
    try:
        for _ in range(150):  # 10 s of walking, at 15 frames a second
            w = sim.walker
            x0, y0 = w.x_m, w.y_m
            for _ in range(round(FRAME_S / STEP_S)):
                w.step(sim.world, sim.world.things, sim.t_s, STEP_S)
                sim.t_s += STEP_S
            t = int(sim.t_s * 1e9)
            pose = navigation_pb2.Pose(
                speed_mps=math.hypot(w.x_m - x0, w.y_m - y0) / FRAME_S,
                heading_deg=math.degrees(math.atan2(w.x_m - x0, w.y_m - y0)),
            )
            heading = sensors_pb2.Heading(heading_deg=w.heading_deg + w.head_yaw_deg)
            pose.header.stamp_ns = heading.header.stamp_ns = t
            perception.pose(pose)
            perception.heading(heading)
            pair = next(m for name, m in sim._frames() if name == "camera.stereo")
            pair.header.stamp_ns = t
            obstacles = depth.stereo(pair).obstacles
            obstacles.header.stamp_ns = t
            perception.depth_obstacles(obstacles)
            perception.track(perception.stereo(pair))
            published += len(perception.obstacles(t).obstacles)
    finally:
        sim.close()
    assert published == 0
