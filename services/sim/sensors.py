"""Sensor models of the rig: helmet cameras, the four-sensor sonar belt, GNSS with realistic error,
and a 100 Hz IMU with gravity, head bob and a magnetometer that sees the local declination."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from services.sim.scene import Scene
from wayfinder.domain.geo import LocalFrame
from wayfinder.domain.rig import BELT, BELT_HEIGHT_M, SONAR_FOV_DEG, SONAR_MAX_M, SONAR_MIN_M
from wayfinder.msgs import truth_pb2

GRAVITY_MPS2 = 9.80665


@dataclass(frozen=True)
class HeadPose:
    """Where the helmet is: position (local frame) and the yaw it faces (compass degrees)."""

    x_m: float
    y_m: float
    z_m: float  # camera height above the sidewalk plane
    heading_deg: float
    pitch_deg: float  # camera tilt down, positive
    roll_deg: float = 0.0

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Camera forward, right and up unit vectors in the local frame."""
        h, p, r = (math.radians(a) for a in (self.heading_deg, self.pitch_deg, self.roll_deg))
        flat = np.array([math.sin(h), math.cos(h), 0.0])
        side = np.array([math.cos(h), -math.sin(h), 0.0])
        fwd = flat * math.cos(p) - np.array([0, 0, 1.0]) * math.sin(p)
        up0 = flat * math.sin(p) + np.array([0, 0, 1.0]) * math.cos(p)
        right = side * math.cos(r) - up0 * math.sin(r)
        up = up0 * math.cos(r) + side * math.sin(r)
        return fwd, right, up

    @property
    def eye(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])


SONAR_NOISE_M = 0.02
SONAR_VERTICAL_DEG = (-6.0, 0.0, 6.0)
SONAR_RAYS_PER_ROW = 13
# A surface returns an echo only if the beam meets it within this angle of its normal.
ECHO_MAX_INCIDENCE_DEG = 65.0
# Thin poles (under 15 cm) only echo near the beam's axis.
THIN_ECHO_HALF_ANGLE_DEG = 12.0


class Sonar:
    def __init__(self, scene: Scene, rng: np.random.Generator) -> None:
        self.scene = scene
        self.rng = rng
        half = SONAR_FOV_DEG / 2
        az, el = np.meshgrid(np.linspace(-half, half, SONAR_RAYS_PER_ROW), SONAR_VERTICAL_DEG)
        self._off_axis = np.hypot(az, el).ravel()
        self._az, self._el = np.radians(az.ravel()), np.radians(el.ravel())

    def measure(
        self, x_m: float, y_m: float, heading_deg: float, ground_z_m: float, noise: bool = True
    ) -> list[tuple[str, float, bool]]:
        """(sensor id, range, valid) per belt sensor; range is SONAR_MAX_M when nothing echoed. Without `noise` the
        true echoes (the evaluation's), drawing nothing from the simulation's random numbers."""
        starts, ends, owner = [], [], []
        h = math.radians(heading_deg)
        side = np.array([math.cos(h), -math.sin(h)])
        for k, sensor in enumerate(BELT):
            origin = np.array([x_m, y_m]) + sensor.lateral_m * side
            yaw = h + math.radians(sensor.azimuth_deg) + self._az
            d = np.stack([np.sin(yaw) * np.cos(self._el), np.cos(yaw) * np.cos(self._el), np.sin(self._el)], 1)
            start = np.array([*origin, ground_z_m + BELT_HEIGHT_M])
            starts.append(np.repeat(start[None], len(d), 0))
            ends.append(start + d * SONAR_MAX_M)
            owner.append(np.full(len(d), k))
        starts_a, ends_a, owner_a = np.concatenate(starts), np.concatenate(ends), np.concatenate(owner)
        hits = self.scene.cast(starts_a, ends_a)
        best = np.full(len(BELT), np.inf)
        dirs = (ends_a - starts_a) / SONAR_MAX_M
        off_axis = np.tile(self._off_axis, len(BELT))
        for i, (uid, fraction, normal) in enumerate(hits):
            if uid < 0:
                continue
            incidence = math.degrees(math.acos(min(1.0, abs(float(np.dot(dirs[i], normal))))))
            if incidence > ECHO_MAX_INCIDENCE_DEG:
                continue
            if self.scene.is_thin(uid) and off_axis[i] > THIN_ECHO_HALF_ANGLE_DEG:
                continue
            best[owner_a[i]] = min(best[owner_a[i]], fraction * SONAR_MAX_M)
        out = []
        for sensor, r in zip(BELT, best, strict=True):
            if not math.isfinite(r):
                out.append((sensor.sensor_id, SONAR_MAX_M, False))
                continue
            if not noise:
                out.append((sensor.sensor_id, r, True))
                continue
            noisy = max(SONAR_MIN_M, r + self.rng.normal(0, SONAR_NOISE_M))
            out.append((sensor.sensor_id, round(noisy / 0.0254) * 0.0254, True))  # the EZ0 reports inches
        return out


class Gnss:
    """Fixes with a slowly wandering bias (Gauss-Markov, tau 30 s) plus white noise; both grow near
    walls (multipath, blocked sky)."""

    BIAS_TAU_S = 30.0
    WALL_RANGE_M = 8.0
    WALL_GAIN = 1.5

    def __init__(self, frame: LocalFrame, sigma_m: float, rng: np.random.Generator) -> None:
        self.frame, self.rng = frame, rng
        self.bias_sigma_m = sigma_m * 0.85
        self.white_sigma_m = sigma_m * 0.5
        self.bias = rng.normal(0, self.bias_sigma_m, 2)

    def sigma_m(self, wall_distance_m: float) -> float:
        base = math.hypot(self.bias_sigma_m, self.white_sigma_m)
        return base * self._wall_factor(wall_distance_m)

    def _wall_factor(self, wall_distance_m: float) -> float:
        closeness = max(0.0, (self.WALL_RANGE_M - wall_distance_m) / self.WALL_RANGE_M)
        return 1.0 + self.WALL_GAIN * closeness

    def fix(self, x_m: float, y_m: float, dt_s: float, wall_distance_m: float) -> tuple[float, float, float, float]:
        """(lat, lon, error x, error y) of one fix."""
        a = math.exp(-dt_s / self.BIAS_TAU_S)
        self.bias = a * self.bias + math.sqrt(1 - a * a) * self.rng.normal(0, self.bias_sigma_m, 2)
        err = (self.bias + self.rng.normal(0, self.white_sigma_m, 2)) * self._wall_factor(wall_distance_m)
        lat, lon = self.frame.to_latlon(x_m + err[0], y_m + err[1])
        return lat, lon, float(err[0]), float(err[1])


@dataclass(frozen=True)
class MagneticField:
    """Earth's field at the place: horizontal and vertical intensity, declination east of true north."""

    horizontal_ut: float = 24.5
    down_ut: float = 38.5
    declination_deg: float = 2.9


# Steel bends the Earth's field near it: the field an object adds, as a dipole induced along the Earth's field, is
# this many uT at 1 m from its centre (falling with the cube of the distance). A car adds about 5 uT 2 m away, a
# lamp post's steel 2 uT at 1 m; stone, wood and people nothing.
STEEL_UT_AT_1M = {
    truth_pb2.TRUE_CLASS_PARKED_CAR: 40.0,
    truth_pb2.TRUE_CLASS_CAR: 40.0,
    truth_pb2.TRUE_CLASS_POLE: 2.0,
    truth_pb2.TRUE_CLASS_BOLLARD: 1.0,
    truth_pb2.TRUE_CLASS_BICYCLE: 1.0,
}
STEEL_NEAREST_M = 0.3
STEEL_REACH_M = 8.0


def steel_field_ut(
    earth_world_ut: np.ndarray, head_xyz_m: np.ndarray, steel: list[tuple[float, np.ndarray]]
) -> np.ndarray:
    """The field (east, north, up, uT) that the steel objects (strength at 1 m, centre) add at the head."""
    total = np.zeros(3)
    axis = earth_world_ut / np.linalg.norm(earth_world_ut)
    for strength, centre in steel:
        r = head_xyz_m - centre
        d = float(np.linalg.norm(r))
        if d > STEEL_REACH_M:
            continue
        d = max(d, STEEL_NEAREST_M)
        u = r / max(float(np.linalg.norm(r)), 1e-9)
        total += strength * (3 * (axis @ u) * u - axis) / d**3 / 2  # |dipole| on its axis at 1 m = strength
    return total


class Imu:
    """Specific force, rates and field in the sensor frame (x forward, y left, z up) of the helmet: white noise on
    each, a gyro zero-rate offset per axis (a BNO055 after its calibration: a few tenths of a degree per second)
    and whatever steel nearby adds to the field."""

    ACCEL_NOISE = 0.05
    GYRO_NOISE = 0.005
    MAG_NOISE = 0.3
    GYRO_BIAS_DPS = 0.3

    def __init__(
        self, field: MagneticField, rng: np.random.Generator, bias_rng: np.random.Generator | None = None
    ) -> None:
        self.field, self.rng = field, rng
        self.gyro_bias_radps = (
            np.radians(bias_rng.normal(0, self.GYRO_BIAS_DPS, 3)) if bias_rng is not None else np.zeros(3)
        )

    def earth_world_ut(self) -> np.ndarray:
        d = math.radians(self.field.declination_deg)
        return np.array(
            [self.field.horizontal_ut * math.sin(d), self.field.horizontal_ut * math.cos(d), -self.field.down_ut]
        )

    def sample(
        self,
        heading_deg: float,
        yaw_rate_dps: float,
        accel_world: np.ndarray,
        pitch_deg: float,
        roll_deg: float,
        pitch_rate_dps: float,
        roll_rate_dps: float,
        disturbance_world_ut: np.ndarray | None = None,
    ):
        """accel_world: the helmet's acceleration in (east, north, up); disturbance_world_ut: what steel adds to
        the field there. Returns accel, gyro, mag arrays."""
        r = _world_to_sensor(heading_deg, pitch_deg, roll_deg)
        specific = accel_world + np.array([0, 0, GRAVITY_MPS2])
        accel = r @ specific + self.rng.normal(0, self.ACCEL_NOISE, 3)
        gyro = (
            np.radians([roll_rate_dps, pitch_rate_dps, -yaw_rate_dps])
            + self.gyro_bias_radps
            + self.rng.normal(0, self.GYRO_NOISE, 3)
        )
        b_world = self.earth_world_ut()
        if disturbance_world_ut is not None:
            b_world = b_world + disturbance_world_ut
        mag = r @ b_world + self.rng.normal(0, self.MAG_NOISE, 3)
        return accel, gyro, mag


def _world_to_sensor(heading_deg: float, pitch_deg: float, roll_deg: float) -> np.ndarray:
    """Rotation taking (east, north, up) vectors into the sensor frame (forward, left, up).

    Pitch is positive nose down, roll positive right side down, heading clockwise from north.
    """
    h, p, r = (math.radians(a) for a in (heading_deg, pitch_deg, roll_deg))
    fwd = np.array([math.sin(h), math.cos(h), 0.0])
    left = np.array([-math.cos(h), math.sin(h), 0.0])
    up = np.array([0.0, 0.0, 1.0])
    fwd_p = fwd * math.cos(p) - up * math.sin(p)
    up_p = up * math.cos(p) + fwd * math.sin(p)
    left_r = left * math.cos(r) + up_p * math.sin(r)
    up_r = up_p * math.cos(r) - left * math.sin(r)
    return np.stack([fwd_p, left_r, up_r])
