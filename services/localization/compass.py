"""Tilt-compensated compass (seed 001 eq. 2): roll and pitch from the gravity the accelerometer sees, the
magnetometer rotated into the level frame, and the magnetic heading from its horizontal part. The sensor frame
is x forward, y left, z up (sensors.proto); pitch is positive nose down and roll positive right side down, as
in the simulator. Eq. 2 is written for x forward, y right, z down with pitch nose up: with y and z negated
and pitch's sign flipped it is exactly `heading = atan2(b_left, b_forward)` below. Exact at any roll, and at
any pitch short of straight up or down."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

# Below this the accelerometer sees no usable gravity direction (free fall, a bad sample).
MIN_GRAVITY_MPS2 = 2.0
MIN_FIELD_UT = 1.0


class CompassError(ValueError):
    """A sample the compass cannot use (no gravity, no field)."""


@dataclass(frozen=True)
class CompassReading:
    heading_deg: float  # magnetic heading of the x axis, clockwise from magnetic north, [0, 360)
    pitch_deg: float
    roll_deg: float
    field_ut: float  # |B|
    dip_deg: float  # inclination of the field below the horizontal, as the model's (positive north of the equator)
    horizontal_ut: float


def tilt_deg(up: Sequence[float]) -> tuple[float, float]:
    """(pitch, roll) of the sensor from a vector along the specific force at rest (pointing up)."""
    ax, ay, az = up
    if math.hypot(ax, ay, az) < MIN_GRAVITY_MPS2:
        raise CompassError(f"accelerometer reads {math.hypot(ax, ay, az):.2f} m/s^2: no gravity direction")
    roll = math.atan2(ay, az)
    pitch = math.atan2(-ax, ay * math.sin(roll) + az * math.cos(roll))
    return math.degrees(pitch), math.degrees(roll)


def tilt_compensated(up: Sequence[float], mag_ut: Sequence[float]) -> CompassReading:
    """Magnetic heading, tilt and field geometry from one accelerometer (or gravity estimate) and magnetometer
    sample, both in the sensor frame."""
    pitch_deg, roll_deg = tilt_deg(up)
    mx, my, mz = mag_ut
    field = math.hypot(mx, my, mz)
    if field < MIN_FIELD_UT:
        raise CompassError(f"magnetometer reads {field:.2f} uT: no field")
    p, r = math.radians(pitch_deg), math.radians(roll_deg)
    forward = mx * math.cos(p) + my * math.sin(p) * math.sin(r) + mz * math.sin(p) * math.cos(r)
    left = my * math.cos(r) - mz * math.sin(r)
    upward = -mx * math.sin(p) + my * math.cos(p) * math.sin(r) + mz * math.cos(p) * math.cos(r)
    horizontal = math.hypot(forward, left)
    return CompassReading(
        heading_deg=math.degrees(math.atan2(left, forward)) % 360.0,
        pitch_deg=pitch_deg,
        roll_deg=roll_deg,
        field_ut=field,
        dip_deg=math.degrees(math.atan2(-upward, horizontal)),
        horizontal_ut=horizontal,
    )
