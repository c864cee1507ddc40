"""Pedestrian dead reckoning: steps from the accelerometer's magnitude (orientation-free), the step's length
from the cadence (or Weinberg's model from the acceleration swing), and the displacement along a heading.
The magnitude minus g is low-passed; a step is a peak above an adaptive threshold (a share of the recent peaks,
never below a floor that standing still and small head movements stay under), ended by falling back under a
lower threshold, and at least a minimum interval after the previous step."""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

from wayfinder.msgs import sensors_pb2

GRAVITY_MPS2 = 9.80665
# Each step's own interval moves the cadence this far: a walker who slows from 1.0 to 0.4 m/s steps 1.6 and then 1.0
# times a second, and the speed (length grows with cadence) should follow within two or three steps, not six.
CADENCE_WEIGHT = 0.5


class StepModel(Enum):
    CADENCE = "cadence"  # length grows with step frequency: needs only the user's height
    WEINBERG = "weinberg"  # length = K * (a_max - a_min) ** 0.25: K depends on where the sensor is worn


@dataclass(frozen=True)
class PdrConfig:
    lowpass_hz: float = 3.0
    # A peak must rise this far above g at least: a head's bob at 0.4 m/s, edging round an obstacle, swings 0.5 m/s2
    # (at 1 m/s, 2 m/s2); standing, looking round or nodding moves the magnitude a few hundredths.
    min_peak_mps2: float = 0.35
    peak_share: float = 0.4  # ... and reach this share of the recent peaks' mean
    # A step overdue by this many of its periods: the walker slowed, their steps softened, and the recent peaks' mean
    # decays (with this time constant) until the softer steps pass the threshold again.
    overdue_periods: float = 1.5
    peak_decay_s: float = 0.5
    release_share: float = 0.3  # the step ends when the signal falls under this share of the threshold
    min_interval_s: float = 0.3  # about 3.3 steps/s, faster than anyone walks
    max_interval_s: float = 2.0  # a longer gap starts a new walk: cadence unknown for that step
    height_m: float = 1.75
    model: StepModel = StepModel.CADENCE
    weinberg_k: float = 0.48
    default_cadence_hz: float = 1.8


@dataclass(frozen=True)
class Step:
    stamp_ns: int  # time of the peak
    length_m: float
    cadence_hz: float
    peak_mps2: float  # above g


def step_length_m(cadence_hz: float, swing_mps2: float, cfg: PdrConfig) -> float:
    if cfg.model is StepModel.WEINBERG:
        return cfg.weinberg_k * max(swing_mps2, 0.0) ** 0.25
    # Linear in cadence, ~0.71 m at 1.8 steps/s for a 1.75 m tall walker; kept within walking's range.
    cadence = min(max(cadence_hz, 1.0), 2.6)
    return (0.30 + 0.23 * cadence) * cfg.height_m / 1.75


def displacement_m(step: Step, heading_deg: float) -> tuple[float, float]:
    """(east, north) of one step taken toward a heading."""
    h = math.radians(heading_deg)
    return step.length_m * math.sin(h), step.length_m * math.cos(h)


class StepDetector:
    def __init__(self, config: PdrConfig | None = None) -> None:
        self.cfg = config or PdrConfig()
        self.steps = 0
        self._last_ns: int | None = None
        self._stage1 = self._filtered = 0.0
        self._mean_peak = 0.0
        self._peak = self._valley = 0.0
        self._peak_ns = 0
        self._in_peak = False
        self._step_ns: int | None = None
        self._cadence_hz = self.cfg.default_cadence_hz

    @property
    def threshold_mps2(self) -> float:
        return max(self.cfg.min_peak_mps2, self.cfg.peak_share * self._mean_peak)

    def update(self, accel_mps2: sensors_pb2.Vector3, stamp_ns: int) -> Step | None:
        """One accelerometer sample (any orientation); the step that ended with it, if one did."""
        magnitude = math.sqrt(accel_mps2.x**2 + accel_mps2.y**2 + accel_mps2.z**2) - GRAVITY_MPS2
        if self._last_ns is None or not 0 < stamp_ns - self._last_ns < 0.5e9:
            self._stage1 = self._filtered = magnitude
            self._last_ns = stamp_ns
            return None
        dt = (stamp_ns - self._last_ns) / 1e9
        self._last_ns = stamp_ns
        alpha = dt / (dt + 1.0 / (2 * math.pi * self.cfg.lowpass_hz))
        self._stage1 += alpha * (magnitude - self._stage1)
        self._filtered += alpha * (self._stage1 - self._filtered)
        a = self._filtered
        if not self._in_peak:
            self._valley = min(self._valley, a)
            since_s = None if self._step_ns is None else (stamp_ns - self._step_ns) / 1e9
            if since_s is not None and since_s > self.cfg.max_interval_s:
                self._mean_peak = 0.0  # stopped: the next walk's peaks set the threshold afresh
            elif since_s is not None and since_s > self.cfg.overdue_periods / self._cadence_hz:
                self._mean_peak *= math.exp(-dt / self.cfg.peak_decay_s)
            if a > self.threshold_mps2:
                self._in_peak, self._peak, self._peak_ns = True, a, stamp_ns
            return None
        if a > self._peak:
            self._peak, self._peak_ns = a, stamp_ns
        if a > self.release_mps2:
            return None
        self._in_peak = False
        return self._accept()

    @property
    def release_mps2(self) -> float:
        return self.cfg.release_share * self.threshold_mps2

    def _accept(self) -> Step | None:
        cfg = self.cfg
        if self._step_ns is not None and self._peak_ns - self._step_ns < cfg.min_interval_s * 1e9:
            return None  # a bounce within the same step
        if self._step_ns is not None and self._peak_ns - self._step_ns <= cfg.max_interval_s * 1e9:
            cadence = 1e9 / (self._peak_ns - self._step_ns)
            self._cadence_hz += CADENCE_WEIGHT * (cadence - self._cadence_hz)
        else:
            self._cadence_hz = cfg.default_cadence_hz
        self._mean_peak = (
            self._peak if self._mean_peak == 0.0 else self._mean_peak + 0.2 * (self._peak - self._mean_peak)
        )
        step = Step(
            self._peak_ns, step_length_m(self._cadence_hz, self._peak - self._valley, cfg), self._cadence_hz, self._peak
        )
        self._step_ns = self._peak_ns
        self._valley = 0.0
        self.steps += 1
        return step
