"""The last stage of the mix: a look-ahead peak limiter, so that cues which overlap (a beep over a phrase, tones,
the beacon) are turned down together, smoothly, rather than hard-clipped into distortion.

Per frame the gain needed to keep the louder ear under the ceiling is held over the look-ahead window, released
exponentially towards 1 and smoothed by a moving average as long as the window. The output is the input delayed by
the look-ahead, so the gain has reached what a peak needs by the time the peak comes out (the attack is a ramp
across the look-ahead, never a step). Every frame under the ceiling with no louder one within the look-ahead and
no gain still recovering passes bit for bit. Stateful across blocks: blocks of any size give the same output, to
rounding, as one long block.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import minimum_filter1d, uniform_filter1d

REDUCTION_FLOOR = 1e-9  # a gain this close to 1 is 1: the release ends (after 21 release times), bit-exact again


def ceiling_gain(ceiling_db: float) -> float:
    """The ceiling as a gain, exactly a float32 value: a sound scaled to it in float64 is not over it in float32."""
    return float(np.float32(10.0 ** (ceiling_db / 20.0)))


class Limiter:
    def __init__(
        self, sample_rate_hz: int, ceiling_db: float = -1.0, lookahead_s: float = 0.002, release_s: float = 0.06
    ) -> None:
        self.ceiling = ceiling_gain(ceiling_db)
        self._ceiling64 = np.float64(self.ceiling)  # the needed gains in float64: float32 could round over
        self.latency_frames = max(1, round(lookahead_s * sample_rate_hz))
        self._decay = math.exp(-1.0 / (release_s * sample_rate_hz))  # per frame, of the gain's distance below 1
        self._max_frames = max(1, int(100 * release_s * sample_rate_hz))  # decay^-n stays finite in _release
        n = self.latency_frames
        self._delayed = np.zeros((n, 2), dtype=np.float32)  # the last input frames, not yet output
        self._needed = np.ones(n)  # the gain each of them needs
        self._unity = np.ones(n)
        self._released = self._unity  # the released gain of the last frames, for the moving average
        self._reduction = 0.0  # 1 - the released gain of the last frame
        self._steps = np.ones(0)  # decay^1 .. decay^n for the last block size
        self.limiting = False  # the last block was turned down somewhere

    def process(self, block: np.ndarray) -> np.ndarray:
        """(n, 2) float32 in, the same number of frames out, `latency_frames` later, peaks at most the ceiling."""
        step = self._max_frames
        pieces = [self._limit(block[i : i + step]) for i in range(0, len(block), step)]
        self.limiting = any(limited for _, limited in pieces)
        return np.concatenate([out for out, _ in pieces]) if pieces else block.copy()

    def _limit(self, block: np.ndarray) -> tuple[np.ndarray, bool]:
        n, window = len(block), self.latency_frames + 1
        delayed = np.concatenate([self._delayed, block])
        peak = np.maximum(np.abs(block[:, 0]), np.abs(block[:, 1]))
        needed = np.concatenate([self._needed, self._ceiling64 / np.maximum(peak, self.ceiling)])
        self._delayed, self._needed = delayed[n:], needed[n:]
        if self._reduction == 0.0 and needed.min() == 1.0:  # nothing to turn down, nothing recovering
            self._released = self._unity
            return delayed[:n], False
        # held: the least gain needed by a frame and the L after it; gain: the mean of the released held values of
        # a frame and the L before it. Each of those covers the frame, so it gets at most the gain it needs, and the
        # fall is spread over the L frames ahead of it.
        held = minimum_filter1d(needed, window, origin=-(window // 2))[:n]
        released = np.concatenate([self._released, self._release(held)])
        self._released = released[n:]
        gain = np.minimum(uniform_filter1d(released, window, origin=-(window // 2))[:n], 1.0)  # no rounding over 1
        return (delayed[:n] * gain[:, None]).astype(np.float32), True

    def _release(self, held: np.ndarray) -> np.ndarray:
        """g[i] = min(held[i], 1 - (1 - g[i-1]) * decay): instant down, exponential back up, without a loop.

        With r = 1 - g, r[i] = max(1 - held[i], decay * r[i-1]) unrolls to decay^(i+1) * max(r[-1], max over
        j <= i of (1 - held[j]) / decay^(j+1)): a running maximum.
        """
        if len(self._steps) != len(held):
            self._steps = self._decay ** np.arange(1, len(held) + 1)
        steps = self._steps
        reduction = steps * np.maximum(self._reduction, np.maximum.accumulate((1.0 - held) / steps))
        self._reduction = float(reduction[-1]) if reduction[-1] > REDUCTION_FLOOR else 0.0
        return 1.0 - reduction
