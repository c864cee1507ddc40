"""Detection on the simulator's renders: on a walk past only static things, nothing is said to move; a person
walking head-on is said to come toward the walker while still beyond depth's grid."""

from __future__ import annotations

import math
from collections.abc import Iterator

import pytest

from services.depth.pipeline import DepthConfig, Pipeline
from services.detection.pipeline import Config, Perception
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from tests.helpers import needs_shared
from wayfinder.msgs import navigation_pb2, perception_pb2, sensors_pb2

pytestmark = [pytest.mark.unit, needs_shared("osm/monaco.osm.pbf")]

FRAME_S, STEP_S = 1 / 15, 0.01


def walk(
    scenario: scenarios.Scenario, frames: int, course_error_deg: float = 0.0, speed_short_mps: float = 0.0
) -> Iterator[tuple[Simulation, perception_pb2.ObstacleList]]:
    """The walker walks on without cues; each frame, what detection publishes (depth running beside it), with the
    walker's course from localization off by `course_error_deg` and its speed `speed_short_mps` short."""
    sim = Simulation(scenario, RigConfig(width_px=320, height_px=240, labels=False))
    depth, perception = Pipeline(DepthConfig()), Perception(Config(), detector=None)
    try:
        for _ in range(frames):
            w = sim.walker
            x0, y0 = w.x_m, w.y_m
            for _ in range(round(FRAME_S / STEP_S)):
                sim.t_s += STEP_S
                for thing in sim.world.things:
                    thing.advance(sim.t_s, (w.x_m, w.y_m), STEP_S)
                w.step(sim.world, sim.world.things, sim.t_s, STEP_S)
            sim.scene.move(sim.world.things, sim.t_s)
            t = int(sim.t_s * 1e9)
            pose = navigation_pb2.Pose(
                speed_mps=max(0.0, math.hypot(w.x_m - x0, w.y_m - y0) / FRAME_S - speed_short_mps),
                heading_deg=math.degrees(math.atan2(w.x_m - x0, w.y_m - y0)) + course_error_deg,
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
            yield sim, perception.obstacles(t)
    finally:
        sim.close()


@pytest.mark.parametrize(("course_error_deg", "speed_short_mps"), [(0.0, 0.0), (30.0, 0.0), (0.0, 0.6)])
def test_no_mover_is_published_on_a_walk_past_static_obstacles(course_error_deg, speed_short_mps):
    """Also with localization's course 30 degrees off (issue 16: spells of 30-45 degrees while turning): a static
    thing ahead then seems to drift sideways at half the walking speed, which is no reason to call it moving. And
    with its speed 0.6 m/s short (the step speed lagging the walker's pace from 0.4 to 1.0 m/s): a static thing
    ahead then seems to come at 0.6 m/s."""
    scenario = scenarios.load("straight_sidewalk")
    published = sum(len(out.obstacles) for _, out in walk(scenario, 150, course_error_deg, speed_short_mps))  # 10 s
    assert published == 0


def test_a_person_walking_head_on_is_told_coming_at_the_walker_beyond_depths_grid():
    data = scenarios.load("straight_sidewalk").model_dump()
    person = {"kind": "pedestrian", "along_m": 16.0, "offset_m": 0.0, "velocity_mps": [-1.4, 0.0], "travel_m": 20}
    data.update(obstacles=[], agents=[person])  # looking at a phone: it does not step aside
    first_told_m = None
    for sim, out in walk(scenarios.Scenario.model_validate(data), 75):  # 5 s: they meet after 5.7 s
        head, thing = sim.head(), sim.world.things[0]
        range_m = math.hypot(thing.x_m - head.x_m, thing.y_m - head.y_m)
        coming = [o for o in out.obstacles if o.moving and o.approaching and o.closest_distance_m < 1.0]
        if coming and first_told_m is None:
            first_told_m = range_m
            told = coming[0]
            assert told.range_m == pytest.approx(range_m, abs=1.0)
            assert abs(told.bearing_deg) < 10
            # Its own motion over ground, not the walker's: about 1.4 m/s toward the camera.
            assert told.ground_velocity_z_mps == pytest.approx(-1.4, abs=0.6)
    # Depth's grid reaches 4 m, 1.5 s before contact at the 2.4 m/s they close at (and tells what is there, not
    # that it comes); told as coming 2 s or more before.
    assert first_told_m is not None and first_told_m >= 5.3


def test_the_corridor_is_not_matched_while_the_head_turns():
    """Turning, the corridor sweeps across what stands beside it and its fixes jump from one thing to the next."""
    data = scenarios.load("straight_sidewalk").model_dump()
    data.update(obstacles=[], agents=[{"kind": "pedestrian", "along_m": 5.0, "velocity_mps": [0.0, 0.0]}])
    sim = Simulation(scenarios.Scenario.model_validate(data), RigConfig(width_px=320, height_px=240, labels=False))
    try:
        pair = next(m for name, m in sim._frames() if name == "camera.stereo")
    finally:
        sim.close()
    perception = Perception(Config(), detector=None)

    def seen_after(turn_dps: float, start_s: float) -> int:
        for k in range(11):  # a second of headings at 10 Hz
            heading = sensors_pb2.Heading(heading_deg=turn_dps * k / 10)
            heading.header.stamp_ns = int((start_s + k / 10) * 1e9)
            perception.heading(heading)
        pair.header.stamp_ns = int((start_s + 1.0) * 1e9)
        return len(perception.stereo(pair).corridor)

    assert seen_after(0.0, 0.0) == 1
    assert seen_after(20.0, 10.0) == 0
