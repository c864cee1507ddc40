"""Position: an extended Kalman filter in a local metric frame (x east, y north) on [x, y, step-length scale],
moved by PDR steps along the heading and corrected by GNSS. Fixes are pooled into one update a second (the
mean innovation), weighted by h_accuracy_m, and an innovation far outside its expected spread is down-weighted
in proportion, so a sudden GNSS jump barely moves the estimate while a lasting shift is followed over tens of
seconds. h_accuracy_m is reported like the GNSS driver's (root of the summed east and north variances) and
keeps the GNSS's slowly wandering error that no averaging removes. Map matching projects the estimate onto the
active route's polyline when it lies within the uncertainty."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from services.localization.pdr import Step
from wayfinder.domain.geo import LocalFrame
from wayfinder.domain.route_line import RouteLine
from wayfinder.msgs import navigation_pb2, sensors_pb2

STOPPED_STEPS = 2.0  # no step for this many step periods: standing (one missed step is still walking)


@dataclass(frozen=True)
class PositionConfig:
    gnss_period_s: float = 1.0  # fixes are pooled into one update this often
    gnss_bias_share: float = 0.7  # share of the GNSS variance that wanders slowly (no averaging removes it)
    gate_sigmas: float = 2.0  # innovations beyond this are down-weighted by (d / gate)^2
    gate_patience: int = 5  # after this many down-weighted updates in a row the filter, not GNSS, is wrong
    still_walk_m2_per_s: float = 0.02  # position random walk with no step (sway, missed steps)
    step_length_sigma: float = 0.1  # relative error of one step's length (after the scale state)
    head_body_sigma_deg: float = 10.0  # the head's heading is not always the walking direction
    scale_sigma: float = 0.2
    scale_walk_per_step: float = 0.002
    velocity_fallback_s: float = 1.5  # with no step this long, GNSS velocity moves the estimate
    # A receiver's fix arrives after the IMU samples of its moment (output latency, the bus): one this much older
    # than the filter's time is still used, as of now (at walking speed the lag is well under the fix's error).
    late_fix_s: float = 1.0
    match_min_m: float = 3.0
    match_sigmas: float = 1.5
    reanchor_m: float = 2000.0  # re-centre the local frame this far from its origin


@dataclass(frozen=True)
class MapMatch:
    matched: bool
    latitude_deg: float
    longitude_deg: float
    cross_track_m: float
    along_m: float


class PositionFilter:
    def __init__(self, config: PositionConfig | None = None) -> None:
        self.cfg = config or PositionConfig()
        self.frame: LocalFrame | None = None
        self._x = np.array([0.0, 0.0, 1.0])
        self._p = np.zeros((3, 3))
        self._t_ns = 0
        self._step_ns = -(2**62)
        self._gnss_var = 0.0  # per-axis variance of the latest fix
        self._velocity = (0.0, 0.0)
        self._pool: list[np.ndarray] = []
        self._pool_var: list[float] = []
        self._pool_ns = 0
        self._fix_dt_s = 1.0
        self._last_fix_ns: int | None = None
        self._gated_run = 0
        self._route_points: list[tuple[float, float]] | None = None
        self._route: RouteLine | None = None
        self._gnss_speed_mps = 0.0
        self._step_speed_mps = 0.0
        self._step_period_s = 1.0

    @property
    def ready(self) -> bool:
        return self.frame is not None

    def update_gnss(self, fix: sensors_pb2.GnssFix, stamp_ns: int) -> str:
        """One fix; "" when used, else why not (no fix, out of range, too late)."""
        if fix.fix_type == sensors_pb2.FIX_TYPE_NONE:
            return "no fix"
        if not (-90.0 <= fix.latitude_deg <= 90.0 and -180.0 <= fix.longitude_deg <= 180.0):
            return f"position out of range: {fix.latitude_deg}, {fix.longitude_deg}"
        if self.frame is not None and stamp_ns < self._t_ns - self.cfg.late_fix_s * 1e9:
            return f"too late: {(self._t_ns - stamp_ns) / 1e9:.1f} s behind the IMU"
        stamp_ns = max(stamp_ns, self._t_ns)
        sigma = fix.h_accuracy_m if fix.h_accuracy_m > 0 else (fix.hdop or 2.0) * 2.5
        var = sigma**2 / 2.0
        h = math.radians(fix.course_deg)
        self._velocity = (fix.speed_mps * math.sin(h), fix.speed_mps * math.cos(h))
        self._gnss_speed_mps = fix.speed_mps
        if self.frame is None:
            self.frame = LocalFrame(fix.latitude_deg, fix.longitude_deg)
            self._x, self._t_ns, self._gnss_var = np.array([0.0, 0.0, 1.0]), stamp_ns, var
            self._p = np.diag([var, var, self.cfg.scale_sigma**2])
            self._last_fix_ns = stamp_ns
            return ""
        self._predict_to(stamp_ns)
        self._fix_dt_s += 0.2 * ((stamp_ns - (self._last_fix_ns or stamp_ns)) / 1e9 - self._fix_dt_s)
        self._last_fix_ns = stamp_ns
        if not self._pool:
            self._pool_ns = stamp_ns
        self._pool.append(np.array(self.frame.to_xy(fix.latitude_deg, fix.longitude_deg)) - self._x[:2])
        self._pool_var.append(var)
        if (stamp_ns - self._pool_ns) / 1e9 + self._fix_dt_s >= 0.95 * self.cfg.gnss_period_s:
            self._correct(np.mean(self._pool, axis=0), float(np.mean(self._pool_var)))
            self._pool, self._pool_var = [], []
        return ""

    def _correct(self, nu: np.ndarray, var: float) -> None:
        self._gnss_var = var
        h = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        r = np.eye(2) * var
        s = h @ self._p @ h.T + r
        d2 = float(nu @ np.linalg.solve(s, nu))
        self._gated_run = self._gated_run + 1 if d2 > self.cfg.gate_sigmas**2 else 0
        if self._gated_run > self.cfg.gate_patience:
            self._p[:2, :2] += np.outer(nu, nu)  # lost: widen the estimate so the fixes pull it back at once
            self._gated_run = 0
        elif self._gated_run:
            r *= d2 / self.cfg.gate_sigmas**2
        s = h @ self._p @ h.T + r
        k = self._p @ h.T @ np.linalg.inv(s)
        self._x = self._x + k @ nu
        self._p = (np.eye(3) - k @ h) @ self._p
        self._p = (self._p + self._p.T) / 2
        if math.hypot(self._x[0], self._x[1]) > self.cfg.reanchor_m:
            self._reanchor()

    def _predict_to(self, stamp_ns: int) -> None:
        dt = max(0.0, (stamp_ns - self._t_ns) / 1e9)
        self._t_ns = max(self._t_ns, stamp_ns)
        q = self.cfg.still_walk_m2_per_s * dt
        fresh_fix = self._last_fix_ns is not None and stamp_ns - self._last_fix_ns < 2e9
        if stamp_ns - self._step_ns > self.cfg.velocity_fallback_s * 1e9 and fresh_fix and self._gnss_speed_mps > 0.5:
            self._x[:2] += np.array(self._velocity) * dt  # steps not seen: walk with the GNSS velocity
            q += (0.3 * self._gnss_speed_mps * dt) ** 2
        self._p[0, 0] += q
        self._p[1, 1] += q

    def update_step(self, step: Step, heading_deg: float, heading_accuracy_deg: float) -> None:
        """One PDR step toward a heading (true, degrees) with its 1-sigma accuracy."""
        if self.frame is None:
            return
        self._predict_to(step.stamp_ns)
        self._step_ns = step.stamp_ns
        self._step_speed_mps = self._x[2] * step.length_m * step.cadence_hz
        self._step_period_s = 1.0 / max(step.cadence_hz, 0.5)
        h = math.radians(heading_deg)
        u = np.array([math.sin(h), math.cos(h)])
        length = step.length_m
        self._x[:2] += self._x[2] * length * u
        f = np.eye(3)
        f[:2, 2] = length * u
        sigma_h = math.radians(math.hypot(heading_accuracy_deg, self.cfg.head_body_sigma_deg))
        along = (self.cfg.step_length_sigma * length) ** 2
        across = (self._x[2] * length * sigma_h) ** 2
        side = np.array([u[1], -u[0]])
        q = np.zeros((3, 3))
        q[:2, :2] = along * np.outer(u, u) + across * np.outer(side, side)
        q[2, 2] = self.cfg.scale_walk_per_step**2
        self._p = f @ self._p @ f.T + q

    def _reanchor(self) -> None:
        assert self.frame is not None
        lat, lon = self.frame.to_latlon(float(self._x[0]), float(self._x[1]))
        self.frame = LocalFrame(lat, lon)
        self._x[:2] = 0.0
        self._pool, self._pool_var = [], []
        self._route = None

    def set_route(self, points: Sequence[tuple[float, float]] | None) -> None:
        """The active route's polyline as (lat, lon) points, or None to stop map matching."""
        self._route_points = list(points) if points and len(points) >= 2 else None
        self._route = None

    @property
    def speed_mps(self) -> float:
        """From the steps while they come (the next one due within STOPPED_STEPS of the walker's step period), else
        from fresh GNSS, else 0. A walker who stops is standing after 2 step periods (1.1 s at 1.8 Hz), not after
        `velocity_fallback_s`: detection's far movers need a standing user, and its odometry would walk on."""
        recent_s = min(self.cfg.velocity_fallback_s, STOPPED_STEPS * self._step_period_s)
        if self._t_ns - self._step_ns <= recent_s * 1e9:
            return float(self._step_speed_mps)
        fresh = self._last_fix_ns is not None and self._t_ns - self._last_fix_ns < 2e9
        return self._gnss_speed_mps if fresh else 0.0

    @property
    def step_scale(self) -> float:
        """The learned ratio of true to modelled step length."""
        return float(self._x[2])

    @property
    def h_accuracy_m(self) -> float:
        return math.sqrt(self._p[0, 0] + self._p[1, 1] + 2 * self.cfg.gnss_bias_share * self._gnss_var)

    def latlon(self) -> tuple[float, float]:
        assert self.frame is not None, "no position before the first GNSS fix"
        return self.frame.to_latlon(float(self._x[0]), float(self._x[1]))

    def match(self) -> MapMatch | None:
        """The estimate projected on the route; matched when within max(3 m, 1.5 h_accuracy)."""
        if self.frame is None or self._route_points is None:
            return None
        if self._route is None:
            self._route = RouteLine(self.frame, self._route_points)
        proj = self._route.project(float(self._x[0]), float(self._x[1]))
        lat, lon = self.frame.to_latlon(proj.x_m, proj.y_m)
        radius = max(self.cfg.match_min_m, self.cfg.match_sigmas * self.h_accuracy_m)
        return MapMatch(proj.cross_m <= radius, lat, lon, proj.cross_m, proj.along_m)

    def pose(
        self, stamp_ns: int, heading_deg: float = 0.0, heading_accuracy_deg: float = 0.0
    ) -> navigation_pb2.Pose | None:
        """The estimate as a Pose (None before the first fix); heading passed through from the heading filter."""
        if self.frame is None:
            return None
        self._predict_to(stamp_ns)
        lat, lon = self.latlon()
        msg = navigation_pb2.Pose(
            h_accuracy_m=self.h_accuracy_m,
            heading_deg=heading_deg,
            heading_accuracy_deg=heading_accuracy_deg,
            speed_mps=self.speed_mps,
        )
        msg.header.stamp_ns, msg.header.frame_id, msg.header.valid = stamp_ns, "wgs84", True
        msg.position.latitude_deg, msg.position.longitude_deg = lat, lon
        m = self.match()
        if m and m.matched:
            msg.map_matched = True
            msg.matched_position.latitude_deg, msg.matched_position.longitude_deg = m.latitude_deg, m.longitude_deg
        return msg
