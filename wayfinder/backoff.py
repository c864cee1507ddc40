"""Exponential backoff for re-opening devices and restarting processes."""

from __future__ import annotations


class Backoff:
    def __init__(self, initial_s: float, maximum_s: float) -> None:
        self.initial_s, self.maximum_s = initial_s, maximum_s
        self.delay_s = initial_s

    @property
    def first(self) -> bool:
        """True until the first delay has been taken (log a failure once, not on every retry)."""
        return self.delay_s == self.initial_s

    def next(self) -> float:
        """The delay to wait now; the next one doubles, up to the maximum."""
        delay, self.delay_s = self.delay_s, min(self.delay_s * 2, self.maximum_s)
        return delay

    def reset(self) -> None:
        self.delay_s = self.initial_s
