"""How right and how honest localization is against the simulator's truth: the helmet heading it publishes
against the true head heading at the same stamp, and the position against the true one, each with the share of
samples within twice their stated 1-sigma accuracy (an honest Gaussian estimate has 95 % there).

Heading errors are also split by what the user was doing at that instant: standing, walking straight, or
turning (body or head faster than TURNING_DPS), since turns are where a gyro integrated over wrong sample
periods goes wrong."""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from wayfinder.domain.geo import wrap_deg

HISTORY_S = 5.0  # truth kept for estimates that arrive late
MATCH_NS = 20_000_000  # an estimate is scored against the truth within 20 ms of its stamp, or not at all
STANDING_MPS = 0.2
TURNING_DPS = 10.0


@dataclass(frozen=True)
class TrueState:
    x_m: float
    y_m: float
    head_heading_deg: float
    turn_rate_dps: float  # the head's, about the vertical: body turn plus head turn
    speed_mps: float

    @property
    def activity(self) -> str:
        if abs(self.turn_rate_dps) > TURNING_DPS:
            return "turning"
        return "standing" if self.speed_mps < STANDING_MPS else "walking"


class LocalizationScore:
    def __init__(self) -> None:
        self._stamps: deque[int] = deque()
        self._states: deque[TrueState] = deque()
        self._heading: list[tuple[float, float, str]] = []  # (error deg, stated accuracy deg, activity)
        self._position: list[tuple[float, float]] = []  # (error m, stated accuracy m)
        self._speed: list[float] = []  # error m/s (signed)
        self.unmatched = 0

    def truth(self, stamp_ns: int, state: TrueState) -> None:
        self._stamps.append(stamp_ns)
        self._states.append(state)
        while stamp_ns - self._stamps[0] > HISTORY_S * 1e9:
            self._stamps.popleft()
            self._states.popleft()

    def _at(self, stamp_ns: int) -> TrueState | None:
        i = bisect.bisect_left(self._stamps, stamp_ns)
        best = min(
            (j for j in (i - 1, i) if 0 <= j < len(self._stamps)),
            key=lambda j: abs(self._stamps[j] - stamp_ns),
            default=None,
        )
        if best is None or abs(self._stamps[best] - stamp_ns) > MATCH_NS:
            self.unmatched += 1
            return None
        return self._states[best]

    def heading(self, stamp_ns: int, heading_deg: float, accuracy_deg: float) -> None:
        state = self._at(stamp_ns)
        if state is not None:
            self._heading.append((abs(wrap_deg(heading_deg - state.head_heading_deg)), accuracy_deg, state.activity))

    def position(self, stamp_ns: int, x_m: float, y_m: float, accuracy_m: float, speed_mps: float) -> None:
        """A pose: its position and its speed (every ground velocity detection gives is placed with it)."""
        state = self._at(stamp_ns)
        if state is not None:
            self._position.append((math.hypot(x_m - state.x_m, y_m - state.y_m), accuracy_m))
            self._speed.append(speed_mps - state.speed_mps)

    def report(self) -> dict:
        heading = {"all": _errors([(e, a) for e, a, _ in self._heading])}
        for activity in ("standing", "walking", "turning"):
            heading[activity] = _errors([(e, a) for e, a, act in self._heading if act == activity])
        heading["moving"] = _errors([(e, a) for e, a, act in self._heading if act != "standing"])
        return {
            "heading_deg": heading,
            "position_m": _errors(self._position),
            "speed_mps": _speed_errors(self._speed),
            "unmatched": self.unmatched,
        }


def _spread(err: np.ndarray) -> dict:
    p50, p95 = np.percentile(err, [50, 95])
    return {
        "samples": len(err),
        "p50": round(float(p50), 2),
        "p95": round(float(p95), 2),
        "max": round(float(err.max()), 2),
    }


def _errors(pairs: list[tuple[float, float]]) -> dict:
    """Error percentiles, the stated accuracy's median and the share of errors within twice the stated."""
    if not pairs:
        return {"samples": 0}
    err, acc = np.array(pairs).T
    return {
        **_spread(err),
        "stated_p50": round(float(np.median(acc)), 2),
        "within_2_stated": round(float(np.mean(err <= 2 * acc)), 4),
    }


def _speed_errors(signed: list[float]) -> dict:
    if not signed:
        return {"samples": 0}
    return {**_spread(np.abs(signed)), "bias": round(float(np.mean(signed)), 2)}


def summary_line(report: dict) -> str | None:
    """The report's localization in one line, with the simulator's speed: both are judged against it."""
    score = report.get("localization_vs_truth")
    if not score:
        return None
    parts = []
    moving = score["heading_deg"]["moving"]
    if moving["samples"]:
        parts.append(
            f"heading moving p50 {moving['p50']:.1f}, p95 {moving['p95']:.1f} deg, "
            f"{moving['within_2_stated']:.0%} within 2x stated"
        )
    position = score["position_m"]
    if position["samples"]:
        parts.append(
            f"position p50 {position['p50']:.1f}, p95 {position['p95']:.1f} m, "
            f"{position['within_2_stated']:.0%} within 2x stated"
        )
    speed = score.get("speed_mps", {})
    if speed.get("samples"):
        parts.append(f"speed p50 {speed['p50']:.2f}, p95 {speed['p95']:.2f} m/s")
    if report.get("real_time_factor"):
        parts.append(f"simulator at {report['real_time_factor']:.2f}x real time")
    return "; ".join(parts) or None
