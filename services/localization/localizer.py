"""Heading, steps and position together, as the service runs them: each IMU sample drives the heading filter
and the step detector, each step moves the position along the heading, each GNSS fix corrects the position and
(when accepted) the heading and the magnetic model's place. Not thread-safe: the service holds a lock."""

from __future__ import annotations

import datetime as dt

from services.localization.declination import DeclinationError, MagneticModel
from services.localization.heading_filter import HeadingEstimate, HeadingFilter
from services.localization.pdr import PdrConfig, StepDetector
from services.localization.position_filter import PositionFilter
from wayfinder.msgs import navigation_pb2, sensors_pb2

UNKNOWN_HEADING_ACCURACY_DEG = 180.0


class Localizer:
    def __init__(self, user_height_m: float, model: MagneticModel | None = None) -> None:
        self.model = model or MagneticModel()
        self.heading = HeadingFilter()
        self.steps = StepDetector(PdrConfig(height_m=user_height_m))
        self.position = PositionFilter()

    def update_imu(self, sample: sensors_pb2.ImuSample) -> HeadingEstimate | None:
        stamp = sample.header.stamp_ns
        est = self.heading.update_imu(sample, stamp)
        step = self.steps.update(sample.accel_mps2, stamp)
        if est is not None and step is not None:
            self.position.update_step(step, est.heading_deg, est.accuracy_deg)
        return est

    def update_fix(self, fix: sensors_pb2.GnssFix) -> str:
        """A GNSS fix; what was wrong with it ("" when it was used)."""
        when = (
            dt.datetime.fromtimestamp(fix.gnss_time_ns / 1e9, dt.UTC) if fix.gnss_time_ns else dt.datetime.now(dt.UTC)
        )
        problem = self.position.update_gnss(fix, fix.header.stamp_ns)
        if problem:
            return problem
        self.heading.update_gnss(fix, fix.header.stamp_ns)
        try:
            self.heading.set_field(self.model.at(fix.latitude_deg, fix.longitude_deg, when))
        except DeclinationError as exc:
            return str(exc)
        return ""

    def set_route(self, route: navigation_pb2.Route) -> None:
        points = [(w.position.latitude_deg, w.position.longitude_deg) for w in route.waypoints]
        self.position.set_route(points if route.found and len(points) >= 2 else None)

    def pose(self, now_ns: int) -> navigation_pb2.Pose | None:
        est = self.heading.estimate()
        # No heading yet (no compass, no course): the position still goes out, its heading marked unknown.
        if est is None:
            return self.position.pose(now_ns, 0.0, UNKNOWN_HEADING_ACCURACY_DEG)
        return self.position.pose(now_ns, est.heading_deg, est.accuracy_deg)

    @property
    def ready(self) -> bool:
        return self.position.ready
