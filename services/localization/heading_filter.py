"""Heading of the helmet: a Kalman filter (heading, gyro bias about the vertical, the compass's lasting error) driven
by the gyro's rate about gravity, corrected slowly by the tilt-compensated compass and, while the user walks
straight, by GNSS course over ground. Gravity in the sensor frame is the gyro-propagated up vector pulled gently
toward the accelerometer, so head bob does not tilt the compass. The compass is ignored while the magnetometer's |B|
or dip disagree with the World Magnetic Model's (steel, cars, rebar); a course over ground is the body's direction,
not the head's, so it counts only after a few seconds without head turns and with a wide error. The reported heading
is true (declination applied) with a 1-sigma accuracy from the filter's variance."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from services.localization.compass import CompassError, CompassReading, tilt_compensated
from services.localization.declination import EarthField
from wayfinder.domain.geo import wrap_deg
from wayfinder.msgs import sensors_pb2

GRAVITY_MPS2 = 9.80665
COMPASS = np.array([1.0, 0.0, 1.0])  # a compass heading: the true heading plus the compass's lasting error
COURSE = np.array([1.0, 0.0, 0.0])
EARTH_FIELD_UT = (22.0, 67.0)  # the weakest and strongest field at the surface, used until the model's is known
UNKNOWN_DECLINATION_SIGMA_DEG = 10.0


@dataclass(frozen=True)
class HeadingConfig:
    gravity_tau_s: float = 1.0  # time constant of the accelerometer's pull on the gravity estimate
    gravity_gate: float = 0.2  # accelerations beyond +-20 % of g do not pull it
    gyro_walk_deg: float = 0.3  # heading random walk per sqrt(s): gyro noise and tilt-coupling errors
    bias_walk_dps: float = 0.01  # gyro bias random walk per sqrt(s)
    initial_bias_sigma_dps: float = 1.0
    compass_period_s: float = 0.2
    compass_sigma_deg: float = 5.0  # one compass heading: noise, residual calibration, tilt errors while walking
    # The part of the compass's error that lasts: steel and wiring nearby bend the field by degrees for as long
    # as the user is near them, which no number of readings averages away. Without it in the model, the filter
    # took 5 readings a second as independent and claimed 1.5 degrees while 3-6 off (24-50 % of samples within
    # twice the claim, beside the simulator's cars and posts).
    compass_bias_sigma_deg: float = 4.0
    compass_bias_tau_s: float = 10.0
    field_tolerance: float = 0.15  # |B| beyond +-15 % of the model's: a disturbed field
    dip_tolerance_deg: float = 6.0
    outlier_sigmas: float = 3.0  # compass innovations beyond this many sigmas are down-weighted
    course_min_speed_mps: float = 0.8
    course_window_s: float = 3.0  # walking straight, head still, this long before a course counts
    course_max_turn_dps: float = 10.0
    course_max_spread_deg: float = 8.0
    course_sigma_deg: float = 6.0  # GNSS course at walking speed
    head_body_sigma_deg: float = 8.0  # the head's offset from the walking direction: slow, averaging keeps it
    compass_stale_s: float = 10.0  # with no compass this long the heading rests on courses: keep that offset
    course_period_s: float = 1.0
    accuracy_floor_deg: float = 1.0
    max_gap_s: float = 0.5
    gap_turn_dps: float = 45.0  # how fast the head may have turned during a gap in the IMU stream


@dataclass(frozen=True)
class HeadingEstimate:
    stamp_ns: int
    heading_deg: float  # true heading of the helmet, clockwise from north, [0, 360)
    accuracy_deg: float  # 1 sigma
    declination_deg: float
    pitch_deg: float
    roll_deg: float
    gyro_bias_dps: float
    magnetic_disturbance: bool  # the last compass reading was ignored (field or dip off the model's)

    def to_msg(self) -> sensors_pb2.Heading:
        msg = sensors_pb2.Heading(
            heading_deg=self.heading_deg,
            accuracy_deg=self.accuracy_deg,
            source=sensors_pb2.HEADING_SOURCE_FUSED,
            declination_deg=self.declination_deg,
            pitch_deg=self.pitch_deg,
            roll_deg=self.roll_deg,
        )
        msg.header.stamp_ns, msg.header.frame_id, msg.header.valid = self.stamp_ns, "helmet", True
        return msg


def _vec(v: sensors_pb2.Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


class HeadingFilter:
    def __init__(self, field: EarthField | None = None, config: HeadingConfig | None = None) -> None:
        self.cfg = config or HeadingConfig()
        self.field = field
        # True heading (deg), gyro bias on the heading rate (deg/s), the compass's lasting error (deg).
        self._x = np.zeros(3)
        self._p = np.zeros((3, 3))
        self._ready = False
        self._up: np.ndarray | None = None
        self._gyro: np.ndarray | None = None  # the last sample's rates, for the trapezoid
        self._last_ns: int | None = None
        self._compass_ns = self._course_ns = self._compass_used_ns = -(2**62)
        self._turning_ns = 0
        self._turn_dps = 0.0
        self._walking_ns: int | None = None
        self._courses: deque[tuple[int, float]] = deque()
        self._reading: CompassReading | None = None
        self._disturbed = False

    @property
    def declination_deg(self) -> float:
        return self.field.declination_deg if self.field else 0.0

    def set_field(self, field: EarthField) -> None:
        """The model's field where the user is now (call when the position moves to another cache cell)."""
        self._x[0] = (self._x[0] + field.declination_deg - self.declination_deg) % 360.0
        self.field = field

    def update_imu(self, sample: sensors_pb2.ImuSample, stamp_ns: int) -> HeadingEstimate | None:
        """One IMU sample; the estimate, or None until the first usable compass or course reading."""
        accel, gyro = _vec(sample.accel_mps2), _vec(sample.gyro_radps)
        dt = (stamp_ns - self._last_ns) / 1e9 if self._last_ns is not None else math.inf
        if dt <= 0.0:
            return self.estimate()
        self._last_ns = stamp_ns
        norm = float(np.linalg.norm(accel))
        if dt > self.cfg.max_gap_s or self._up is None:
            if norm > 0.5 * GRAVITY_MPS2:
                self._up = accel / norm
            if self._ready and math.isfinite(dt):
                self._p[0, 0] = min(self._p[0, 0] + (self.cfg.gap_turn_dps * dt) ** 2, 180.0**2)
        else:
            # A busy link delivers samples in bursts with stalls between: each interval is integrated with the
            # mean of the rates at its two ends (trapezoid), not the newest rate over all of it.
            mean_gyro = (gyro + self._gyro) / 2 if self._gyro is not None else gyro
            up = self._up - np.cross(mean_gyro, self._up) * dt
            if abs(norm - GRAVITY_MPS2) < self.cfg.gravity_gate * GRAVITY_MPS2:
                up += (accel / norm - up) * min(1.0, dt / self.cfg.gravity_tau_s)
            self._up = up / np.linalg.norm(up)
            rate = -math.degrees(float(gyro @ self._up))
            before = -math.degrees(float(self._gyro @ self._up)) if self._gyro is not None else rate
            self._predict(rate, before, dt, stamp_ns)
        self._gyro = gyro
        if self._up is not None and stamp_ns - self._compass_ns >= self.cfg.compass_period_s * 1e9:
            self._compass_ns = stamp_ns
            self._compass(_vec(sample.mag_ut))
        return self.estimate()

    def _predict(self, rate_dps: float, rate_before_dps: float, dt: float, stamp_ns: int) -> None:
        self._turn_dps += (rate_dps - self._x[1] - self._turn_dps) * min(1.0, dt / 0.5)
        if abs(self._turn_dps) > self.cfg.course_max_turn_dps:
            self._turning_ns = stamp_ns
        if not self._ready:
            return
        self._x[0] = (self._x[0] + ((rate_dps + rate_before_dps) / 2 - self._x[1]) * dt) % 360.0
        keep = math.exp(-dt / self.cfg.compass_bias_tau_s)
        f = np.array([[1.0, -dt, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, keep]])
        # How the rate ran between the two samples is unknown. On a smooth turn the trapezoid's error is a
        # fraction of its gap to either end's rectangle (change x interval / 2): a third of that, in variance,
        # which only counts when samples are far apart while the head turns hard.
        between = (rate_dps - rate_before_dps) * dt / 6
        q = np.diag(
            [
                self.cfg.gyro_walk_deg**2 * dt + between**2,
                self.cfg.bias_walk_dps**2 * dt,
                self.cfg.compass_bias_sigma_deg**2 * (1.0 - keep * keep),
            ]
        )
        self._x[2] *= keep
        self._p = f @ self._p @ f.T + q

    def _compass(self, mag: np.ndarray) -> None:
        try:
            reading = tilt_compensated(self._up * GRAVITY_MPS2, mag)
        except CompassError:
            return
        self._reading = reading
        self._disturbed = not self._field_ok(reading)
        if self._disturbed:
            return
        sigma = self.cfg.compass_sigma_deg
        if self.field:
            sigma = math.hypot(sigma, self.field.declination_sigma_deg)
        self._compass_used_ns = self._last_ns or 0
        self._measure((reading.heading_deg + self.declination_deg) % 360.0, sigma**2, COMPASS)

    def _field_ok(self, r: CompassReading) -> bool:
        if self.field is None:
            return EARTH_FIELD_UT[0] <= r.field_ut <= EARTH_FIELD_UT[1]
        return (
            abs(r.field_ut / self.field.total_ut - 1.0) <= self.cfg.field_tolerance
            and abs(r.dip_deg - self.field.inclination_deg) <= self.cfg.dip_tolerance_deg
        )

    def _measure(self, z_deg: float, r: float, h: np.ndarray) -> None:
        """One heading measurement `z_deg` of variance `r`: h picks what it sees (the heading, and for a compass
        its lasting error too)."""
        if not self._ready:
            # Nothing known but the gyro bias's spread and the compass's lasting error: the first reading sets
            # the heading as well as it can, with that error in its variance.
            self._x = np.array([z_deg, 0.0, 0.0])
            self._p = np.diag([180.0**2, self.cfg.initial_bias_sigma_dps**2, self.cfg.compass_bias_sigma_deg**2])
            self._ready = True
            gate = math.inf
        else:
            gate = self.cfg.outlier_sigmas**2
        nu = wrap_deg(z_deg - float(h @ self._x))
        ph = self._p @ h
        s = float(h @ ph) + r
        if nu * nu > gate * s:  # soft gate: an outlier pulls as if it lay on the gate
            r *= nu * nu / (gate * s)
            s = float(h @ ph) + r
        k = ph / s
        self._x = self._x + k * nu
        self._x[0] %= 360.0
        self._p = self._p - np.outer(k, ph)

    def update_gnss(self, fix: sensors_pb2.GnssFix, stamp_ns: int) -> bool:
        """A GNSS fix; True when its course over ground corrected the heading."""
        cfg = self.cfg
        if fix.fix_type == sensors_pb2.FIX_TYPE_NONE or fix.speed_mps < cfg.course_min_speed_mps:
            self._walking_ns = None
            self._courses.clear()
            return False
        self._walking_ns = stamp_ns if self._walking_ns is None else self._walking_ns
        self._courses.append((stamp_ns, fix.course_deg))
        while stamp_ns - self._courses[0][0] > cfg.course_window_s * 1e9:
            self._courses.popleft()
        window_ns = cfg.course_window_s * 1e9
        if (
            stamp_ns - self._walking_ns < window_ns
            or stamp_ns - self._turning_ns < window_ns
            or stamp_ns - self._course_ns < cfg.course_period_s * 1e9
        ):
            return False
        mean = math.degrees(
            math.atan2(
                sum(math.sin(math.radians(c)) for _, c in self._courses),
                sum(math.cos(math.radians(c)) for _, c in self._courses),
            )
        )
        if max(abs(wrap_deg(c - mean)) for _, c in self._courses) > cfg.course_max_spread_deg:
            return False
        self._course_ns = stamp_ns
        self._measure(fix.course_deg % 360.0, cfg.course_sigma_deg**2 + cfg.head_body_sigma_deg**2, COURSE)
        return True

    def estimate(self) -> HeadingEstimate | None:
        if not self._ready or self._last_ns is None:
            return None
        var = self._p[0, 0] + self.cfg.accuracy_floor_deg**2
        if self.field is None:
            var += UNKNOWN_DECLINATION_SIGMA_DEG**2
        if self._last_ns - self._compass_used_ns > self.cfg.compass_stale_s * 1e9:
            var += self.cfg.head_body_sigma_deg**2
        r = self._reading
        return HeadingEstimate(
            self._last_ns,
            float(self._x[0]) % 360.0,
            min(math.sqrt(var), 180.0),
            self.declination_deg,
            r.pitch_deg if r else 0.0,
            r.roll_deg if r else 0.0,
            float(self._x[1]),
            self._disturbed,
        )
