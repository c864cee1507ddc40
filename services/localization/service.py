"""The localization service: which way the user faces (tilt-compensated compass, WMM declination, gyro, GNSS
course) and where they are (GNSS fused with step counting, matched to the active route)."""

from __future__ import annotations

import datetime as dt
import logging
import threading

from pydantic import Field

from services.localization.declination import DeclinationError, MagneticModel
from services.localization.heading_filter import HeadingFilter
from services.localization.pdr import PdrConfig, StepDetector
from services.localization.position_filter import PositionFilter
from wayfinder import registry
from wayfinder.msgs import navigation_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)
UNKNOWN_HEADING_ACCURACY_DEG = 180.0


class Settings(StrictModel):
    user_height_m: float = Field(1.75, gt=1.0, le=2.3)  # step length by cadence scales with it
    pose_hz: float = Field(10.0, gt=0, le=50)
    heading_hz: float = Field(20.0, gt=0, le=100)


def main(service: Service, settings: Settings) -> None:
    model = MagneticModel()
    heading = HeadingFilter()
    steps = StepDetector(PdrConfig(height_m=settings.user_height_m))
    position = PositionFilter()
    lock = threading.Lock()  # IMU, GNSS and route arrive on different threads
    pose_pub = service.publisher(registry.topic("localization.pose"))
    heading_pub = service.publisher(registry.topic("localization.heading"))
    last_heading_ns = 0

    def on_imu(sample: sensors_pb2.ImuSample) -> None:
        nonlocal last_heading_ns
        stamp = sample.header.stamp_ns
        with lock:
            est = heading.update_imu(sample, stamp)
            step = steps.update(sample.accel_mps2, stamp)
            if est is not None and step is not None:
                position.update_step(step, est.heading_deg, est.accuracy_deg)
        if est is not None and stamp - last_heading_ns >= 1e9 / settings.heading_hz:
            last_heading_ns = stamp
            heading_pub.put(est.to_msg())
            service.condition(
                "compass", "magnetic disturbance: gyro and course only" if est.magnetic_disturbance else None
            )

    def on_fix(fix: sensors_pb2.GnssFix) -> None:
        when = (
            dt.datetime.fromtimestamp(fix.gnss_time_ns / 1e9, dt.UTC) if fix.gnss_time_ns else dt.datetime.now(dt.UTC)
        )
        with lock:
            problem = position.update_gnss(fix, fix.header.stamp_ns)
            if not problem:
                heading.update_gnss(fix, fix.header.stamp_ns)
                try:
                    heading.set_field(model.at(fix.latitude_deg, fix.longitude_deg, when))
                except DeclinationError as exc:
                    problem = str(exc)
        if problem and problem != "no fix":
            service.errors.add("fix_rejected")
            log.warning("GNSS fix not used: %s", problem)

    def on_route(route: navigation_pb2.Route) -> None:
        points = [(w.position.latitude_deg, w.position.longitude_deg) for w in route.waypoints]
        with lock:
            position.set_route(points if route.found and len(points) >= 2 else None)

    service.subscribe(registry.topic("imu.sample"), on_imu)
    service.subscribe(registry.topic("gnss.fix"), on_fix)
    service.subscribe(registry.topic("routing.route"), on_route, required=False)
    service.ready()
    while not service.stop.wait(1.0 / settings.pose_hz):
        now = service.clock.now_ns()
        with lock:
            est = heading.estimate()
            # No heading yet (no compass, no course): the position still goes out, its heading marked unknown.
            pose = (
                position.pose(now, est.heading_deg, est.accuracy_deg)
                if est is not None
                else position.pose(now, 0.0, UNKNOWN_HEADING_ACCURACY_DEG)
            )
        if pose is not None:
            pose_pub.put(pose, valid=position.ready)
