"""The localization service: which way the user faces (tilt-compensated compass, WMM declination, gyro, GNSS
course) and where they are (GNSS fused with step counting, matched to the active route)."""

from __future__ import annotations

import logging
import threading

from pydantic import Field

from services.localization.localizer import Localizer
from wayfinder import registry
from wayfinder.msgs import navigation_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)


class Settings(StrictModel):
    user_height_m: float = Field(1.75, gt=1.0, le=2.3)  # step length by cadence scales with it
    pose_hz: float = Field(10.0, gt=0, le=50)
    heading_hz: float = Field(20.0, gt=0, le=100)


def main(service: Service, settings: Settings) -> None:
    localizer = Localizer(settings.user_height_m)
    lock = threading.Lock()  # IMU, GNSS and route arrive on different threads
    pose_pub = service.publisher(registry.topic("localization.pose"))
    heading_pub = service.publisher(registry.topic("localization.heading"))
    last_heading_ns = 0

    def on_imu(sample: sensors_pb2.ImuSample) -> None:
        nonlocal last_heading_ns
        with lock:
            est = localizer.update_imu(sample)
        stamp = sample.header.stamp_ns
        if est is not None and stamp - last_heading_ns >= 1e9 / settings.heading_hz:
            last_heading_ns = stamp
            heading_pub.put(est.to_msg())
            service.condition(
                "compass", "magnetic disturbance: gyro and course only" if est.magnetic_disturbance else None
            )

    def on_fix(fix: sensors_pb2.GnssFix) -> None:
        with lock:
            problem = localizer.update_fix(fix)
        if problem and problem != "no fix":
            service.errors.add("fix_rejected")
            log.warning("GNSS fix not used: %s", problem)

    def on_route(route: navigation_pb2.Route) -> None:
        with lock:
            localizer.set_route(route)

    service.subscribe(registry.topic("imu.sample"), on_imu)
    service.subscribe(registry.topic("gnss.fix"), on_fix)
    service.subscribe(registry.topic("routing.route"), on_route, required=False)
    service.ready()
    while not service.stop.wait(1.0 / settings.pose_hz):
        with lock:
            pose = localizer.pose(service.clock.now_ns())
            ready = localizer.ready
        if pose is not None:
            pose_pub.put(pose, valid=ready)
