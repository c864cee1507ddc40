"""What time it is for a service: the host's monotonic clock, or in a simulation the simulator's.

The simulator stamps what it sends on its own clock (its start on the host's monotonic clock plus simulated time).
When the machine cannot render the walk in real time, simulated time runs slower than the host's; a service that
judged those stamps by the host's clock would see stale inputs, tracks that age too fast and a world in slow
motion. Run with ``clock=sim`` (ROS's use_sim_time) a service follows ``sim.clock`` instead: now is the newest
simulated step heard, never going back. Until the first step arrives, and always with ``clock=host``, it is the
host's monotonic clock. A simulator that stops stops the clock: nothing goes stale after it. What counts from a
start (a startup grace) counts from ``began_ns``: a simulation's time begins with its first step, however long the
simulator took to build its world, and before that step it has not begun.
"""

from __future__ import annotations

import threading
import time


class Clock:
    def __init__(self, follows_sim: bool = False) -> None:
        self._lock = threading.Lock()
        self._sim_ns: int | None = None
        self._last_ns = 0
        self._began_ns: int | None = None if follows_sim else time.monotonic_ns()

    @property
    def simulated(self) -> bool:
        return self._sim_ns is not None

    def now_ns(self) -> int:
        with self._lock:
            now = time.monotonic_ns() if self._sim_ns is None else self._sim_ns
            self._last_ns = max(self._last_ns, now)
            return self._last_ns

    @property
    def began_ns(self) -> int | None:
        """When this clock's time began: its creation, or for one that follows a simulator its first step (None
        until that step is heard)."""
        with self._lock:
            return self._began_ns

    def now_s(self) -> float:
        return self.now_ns() / 1e9

    def follow(self, stamp_ns: int) -> None:
        """One step of the simulator's clock."""
        with self._lock:
            if self._sim_ns is None:
                self._began_ns = stamp_ns
            self._sim_ns = max(self._sim_ns or 0, stamp_ns)
