"""Pure bookkeeping behind a service's health message: input rates and ages, latencies, errors."""

from __future__ import annotations

import collections
import threading
from collections.abc import Sequence

import numpy as np

from wayfinder.msgs import health_pb2

RATE_WINDOW_S = 2.0


class RateMeter:
    """Events per second over the last RATE_WINDOW_S, and the age of the newest event."""

    def __init__(self) -> None:
        self._stamps: collections.deque[float] = collections.deque(maxlen=4096)
        self.count = 0

    def mark(self, now: float) -> None:
        self._stamps.append(now)
        self.count += 1

    def rate_hz(self, now: float) -> float:
        recent = [t for t in tuple(self._stamps) if now - t <= RATE_WINDOW_S]
        if len(recent) < 2:
            return 0.0
        return (len(recent) - 1) / max(recent[-1] - recent[0], 1e-9)

    def age_s(self, now: float) -> float:
        return now - self._stamps[-1] if self._stamps else -1.0


class InputStats:
    def __init__(self, topic: str, nominal_rate_hz: float, required: bool) -> None:
        self.topic = topic
        self.nominal_rate_hz = nominal_rate_hz
        self.required = required
        self.meter = RateMeter()
        self.dropped = 0
        self._last_seq: dict[str, int] = {}

    def arrived(self, now: float) -> None:
        self.meter.mark(now)

    def sequence(self, source: str, seq: int) -> None:
        """Count the messages lost between two consecutive ones from the same source."""
        last = self._last_seq.get(source)
        if last is not None and seq > last + 1:
            self.dropped += seq - last - 1
        self._last_seq[source] = seq

    def fresh(self, now: float, stale_after_periods: float, stale_min_s: float) -> bool:
        if self.nominal_rate_hz <= 0:
            return True
        age = self.meter.age_s(now)
        return 0 <= age <= max(stale_after_periods / self.nominal_rate_hz, stale_min_s)

    def report(self, now: float, stale_after_periods: float, stale_min_s: float) -> health_pb2.InputHealth:
        return health_pb2.InputHealth(
            topic=self.topic,
            rate_hz=self.meter.rate_hz(now),
            nominal_rate_hz=self.nominal_rate_hz,
            age_s=self.meter.age_s(now),
            fresh=self.fresh(now, stale_after_periods, stale_min_s),
            received=self.meter.count,
            dropped=self.dropped,
        )


class LatencyWindow:
    """The last `size` durations of one stage, reported as percentiles."""

    def __init__(self, name: str, size: int = 1000) -> None:
        self.name = name
        self._ms: collections.deque[float] = collections.deque(maxlen=size)
        self.count = 0

    def observe_ms(self, ms: float) -> None:
        self._ms.append(ms)
        self.count += 1

    def report(self) -> health_pb2.LatencyStats | None:
        if not self._ms:
            return None
        values = np.fromiter(tuple(self._ms), dtype=float)
        p50, p95, p99 = np.percentile(values, [50, 95, 99])
        return health_pb2.LatencyStats(
            name=self.name, p50_ms=p50, p95_ms=p95, p99_ms=p99, max_ms=values.max(), count=self.count
        )


class ErrorCounters:
    def __init__(self) -> None:
        self._counts: collections.Counter[str] = collections.Counter()
        self._lock = threading.Lock()

    def add(self, kind: str, n: int = 1) -> None:
        with self._lock:
            self._counts[kind] += n

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self._counts)


def overall_state(
    inputs: list[health_pb2.InputHealth], required: set[str], stopping: bool, problems: Sequence[str] = ()
) -> tuple[health_pb2.ServiceState, str]:
    """State and a one-line reason, from the freshness of the required inputs and other problems."""
    if stopping:
        return health_pb2.SERVICE_STATE_STOPPING, "stopping"
    stale = [i.topic for i in inputs if i.topic in required and not i.fresh]
    reasons = list(problems) + (["stale input: " + ", ".join(stale)] if stale else [])
    if reasons:
        return health_pb2.SERVICE_STATE_DEGRADED, "; ".join(reasons)
    return health_pb2.SERVICE_STATE_OK, ""
