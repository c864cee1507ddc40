"""Geometry of the rig that more than one service needs: the sonar belt, the stereo baseline, the camera's tilt."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SonarMount:
    sensor_id: str
    azimuth_deg: float  # beam axis, positive right of the user's forward direction
    lateral_m: float  # offset to the right of the belt's centre


# Seed 004's belt: four MaxSonar LV-EZ0 at waist height, left to right.
BELT = (
    SonarMount("left", -45.0, -0.15),
    SonarMount("centre_left", -15.0, -0.06),
    SonarMount("centre_right", 15.0, 0.06),
    SonarMount("right", 45.0, 0.15),
)
BELT_HEIGHT_M = 1.0
SONAR_FOV_DEG = 60.0  # LV-EZ0: the widest beam of the EZ range
SONAR_MIN_M, SONAR_MAX_M = 0.2, 4.5  # reported range limits used on the belt (the EZ0 reads to 6.45 m)
STEREO_BASELINE_M = 0.12  # Bumblebee2 (seed 002)


def up_from_pitch(pitch_deg: float) -> np.ndarray:
    """The up direction in the camera frame (x right, y down, z forward) of a camera tilted down by pitch."""
    p = math.radians(pitch_deg)
    return np.array([0.0, -math.cos(p), -math.sin(p)])
