"""The localization service on the simulator's IMU and GNSS: pose and heading agree with the truth, each with
an honest accuracy."""

from __future__ import annotations

import math

import pytest
import zenoh

from tests.helpers import LivelinessWatch, Watch, bus_env, needs_shared, needs_simulator, start, wait_until
from wayfinder.bus import zenoh_config
from wayfinder.domain.geo import EARTH_RADIUS_M, wrap_deg
from wayfinder.settings import RuntimeSettings

pytestmark = [pytest.mark.process, needs_shared("osm/monaco.osm.pbf"), needs_simulator]


def distance_m(a, b) -> float:
    dlat = math.radians(b.latitude_deg - a.latitude_deg)
    dlon = math.radians(b.longitude_deg - a.longitude_deg) * math.cos(math.radians(a.latitude_deg))
    return EARTH_RADIUS_M * math.hypot(dlat, dlon)


def truth_at(truth: Watch, stamp_ns: int):
    """The truth nearest in time to an estimate: the newest of each lags by a different delivery delay, and the
    head turns at up to 60 deg/s."""
    return min(truth.snapshot(), key=lambda t: abs(t.header.stamp_ns - stamp_ns))


def test_pose_and_heading_follow_the_simulated_walk(runtime: RuntimeSettings):
    env = bus_env(runtime)
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        poses = Watch(session, runtime.rig, "localization.pose", "localization")
        headings = Watch(session, runtime.rig, "localization.heading", "localization")
        truth = Watch(session, runtime.rig, "sim.truth.pose", "sim")
        procs = [start(["run", "sim", "--set", "camera_rate_hz=2"], env), start(["run", "localization"], env)]
        try:
            alive.wait_for("localization", "put", timeout_s=30)
            wait_until(lambda: poses.count() >= 150 and truth.count() > 0, 60, "15 s of poses")
            pose, head = poses.snapshot()[-1], headings.snapshot()[-1]
            assert pose.header.valid and 0 < pose.h_accuracy_m < 10
            assert distance_m(pose.position, truth_at(truth, pose.header.stamp_ns).position) < max(
                5.0, 3 * pose.h_accuracy_m
            )
            now = truth_at(truth, head.header.stamp_ns)
            true_head = (now.heading_deg + now.head_yaw_deg) % 360
            assert abs(wrap_deg(head.heading_deg - true_head)) < max(10.0, 3 * head.accuracy_deg)
            assert 0 < head.accuracy_deg < 10 and abs(head.declination_deg - 3.2) < 0.5  # Monaco, WMM2025
        finally:
            for p in procs:
                p.terminate()
            for p in procs:
                p.communicate(timeout=15)
