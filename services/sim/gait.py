"""The simulated walker's gait: how often they step at a speed, and what the steps do to the head (and so to the
helmet's IMU and camera).

People walk slower by taking both fewer and shorter steps. Their walk ratio, step length over cadence in steps per
minute, stays about constant across speeds (Sekiya and Nagasaki 1998: 0.0064 m per step per minute in healthy
adults), so a walker at 1.0 m/s steps 1.6 times a second 0.62 m at a time, and at 0.4 m/s, edging round an
obstacle, 1.0 times a second 0.39 m at a time. A gait that kept its cadence at every speed would make a
pedometer's speed, and everything placed with it, wrong by as much as the walker slows down.

The head rises and falls once per step (BOB_M at a 1 m/s step, in proportion to the step's length), nods with it,
and rolls once per stride (two steps).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

WALK_RATIO_M_MIN = 0.0064  # step length (m) per cadence (steps per minute)
BOB_M = 0.02  # the head's vertical swing (amplitude) at a 1 m/s walk: 4 cm from top to bottom
HEAD_NOD_DEG = 1.0  # pitch nod once per step, roll once per stride, at a 1 m/s walk
STANDING_MPS = 0.05  # slower than this, no steps


def cadence_hz(speed_mps: float) -> float:
    """Steps per second at `speed_mps` (0 standing): speed = walk ratio x cadence squared."""
    if speed_mps < STANDING_MPS:
        return 0.0
    return math.sqrt(speed_mps / (60.0 * WALK_RATIO_M_MIN))


def step_length_m(speed_mps: float) -> float:
    return 60.0 * WALK_RATIO_M_MIN * cadence_hz(speed_mps)


WALKING_STEP_M = step_length_m(1.0)  # the step BOB_M and HEAD_NOD_DEG are given for


@dataclass(frozen=True)
class HeadMotion:
    """What the steps add to the head now: its rise (m) and vertical acceleration, pitch and roll (deg) and their
    rates (deg/s)."""

    rise_m: float
    accel_up_mps2: float
    pitch_deg: float
    pitch_rate_dps: float
    roll_deg: float
    roll_rate_dps: float


class Gait:
    """The gait's phase, advanced at the cadence of the walker's speed, so that slowing down slows the steps."""

    def __init__(self) -> None:
        self.steps = 0.0  # steps taken so far (its fraction: where in the step the walker is)
        self._speed_mps = 0.0

    def advance(self, speed_mps: float, dt_s: float) -> None:
        self._speed_mps = speed_mps
        self.steps += cadence_hz(speed_mps) * dt_s

    def head(self) -> HeadMotion:
        c = cadence_hz(self._speed_mps)
        if c == 0.0:
            return HeadMotion(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        size = step_length_m(self._speed_mps) / WALKING_STEP_M
        phase, w = 2 * math.pi * self.steps, 2 * math.pi * c
        bob, nod = BOB_M * size, HEAD_NOD_DEG * size
        return HeadMotion(
            bob * math.sin(phase),
            -bob * w * w * math.sin(phase),
            nod * math.sin(phase),
            nod * w * math.cos(phase),
            nod * math.sin(phase / 2),
            nod * w / 2 * math.cos(phase / 2),
        )
