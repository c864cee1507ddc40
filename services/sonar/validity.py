"""Which sonar readings to trust: in range, and not an implausible jump from the last one."""

from __future__ import annotations

from dataclasses import dataclass, field

# Walking into something at 1.5 m/s while it comes at you at 2.5 m/s closes 4 m/s; faster changes
# are crosstalk or a missed echo, unless the new value repeats.
MAX_CLOSING_MPS = 4.0
JUMP_TOLERANCE_M = 0.25
CONFIRM_M = 0.10


@dataclass
class RangeFilter:
    min_m: float
    max_m: float
    _last_raw: float | None = None
    _last_good: float | None = None
    _last_t: float = 0.0
    rejected_jumps: int = field(default=0)

    def update(self, range_m: float | None, t_s: float) -> bool:
        """True if this reading (None for no echo) is a valid obstacle range."""
        dt = t_s - self._last_t
        previous_raw, previous_good = self._last_raw, self._last_good
        self._last_raw, self._last_t = range_m, t_s
        if range_m is None or not self.min_m <= range_m <= self.max_m:
            self._last_good = None
            return False
        jump_ok = previous_good is None or abs(range_m - previous_good) <= JUMP_TOLERANCE_M + MAX_CLOSING_MPS * dt
        repeated = previous_raw is not None and abs(range_m - previous_raw) <= CONFIRM_M
        if jump_ok or repeated:
            self._last_good = range_m
            return True
        self.rejected_jumps += 1
        return False
