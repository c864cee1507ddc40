"""Which way is up, from the helmet IMU (x forward, y left, z up; specific force, so at rest it reads +g up), by a
complementary filter. The gyro turns the up direction from sample to sample, so it follows a head nod within a
camera frame (a low-passed accelerometer lags a nod at twice the step rate by most of a frame); the accelerometer
pulls it back slowly, so the gyro's bias does not build up and a turn's centripetal push or a step's bounce moves
it little."""

from __future__ import annotations

import math

import numpy as np

ACCEL_GAIN = 0.02  # per sample: a 0.5 s time constant at 100 Hz
ACCEL_RANGE_MPS2 = (7.0, 12.5)  # outside it the specific force is mostly motion (a jolt, a fall): not used
MAX_GAP_S = 0.1  # a longer gap between samples is not integrated


class UpFilter:
    def __init__(self, nominal_period_s: float) -> None:
        self.nominal_period_s = nominal_period_s
        self.up: np.ndarray | None = None  # unit vector in the IMU frame; None until a usable sample
        self._stamp_ns = 0

    def update(self, accel_mps2: np.ndarray, gyro_radps: np.ndarray, stamp_ns: int = 0) -> None:
        """One sample; without stamps (offline) the samples are taken to come at the nominal rate."""
        dt = (stamp_ns - self._stamp_ns) / 1e9 if stamp_ns and self._stamp_ns else self.nominal_period_s
        self._stamp_ns = stamp_ns
        norm = float(np.linalg.norm(accel_mps2))
        usable = ACCEL_RANGE_MPS2[0] < norm < ACCEL_RANGE_MPS2[1]
        if self.up is None:
            if usable:
                self.up = accel_mps2 / norm
            return
        if 0 < dt <= MAX_GAP_S:
            self.up = self.up - np.cross(gyro_radps, self.up) * dt  # a fixed direction seen from a turning frame
        if usable:
            self.up = self.up + ACCEL_GAIN * (accel_mps2 / norm - self.up)
        self.up = self.up / np.linalg.norm(self.up)


def camera_up(imu_up: np.ndarray, mount_pitch_deg: float) -> np.ndarray:
    """The IMU's up in the camera frame (x right, y down, z forward) of a camera tilted down by `mount_pitch_deg`
    on the helmet."""
    x, y, z = -imu_up[1], -imu_up[2], imu_up[0]  # the camera's axes before the tilt
    m = math.radians(mount_pitch_deg)
    return np.array([x, y * math.cos(m) - z * math.sin(m), z * math.cos(m) + y * math.sin(m)])
