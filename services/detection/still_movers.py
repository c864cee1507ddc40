"""Far movers seen while the user stands: at a kerb, a car 30 m away is 15x11 px and closes head-on, too small and too
slow across the image for seed 004's point flow (1-6 grid points, under a pixel a frame). Standing still, the scene
itself stands still, so whatever changed between a frame and one `baseline_s` before it moved: the older frame is
warped by the head's turn (the heading history) and by the residual shift of head sway (phase correlation), the two
are differenced per colour channel, the changes above the difference's own noise become regions, and each region
is ranged by where its lowest row meets the ground (camera height and pitch): the monocular range a stereo pair
cannot give at 30 m (0.5-1 px of disparity). Only regions beyond `min_range_m` are kept: nearer, the stereo paths
see, and the head's sway moves near ground texture by pixels.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import cv2
import numpy as np

NS = 1_000_000_000


@dataclass(frozen=True)
class StillConfig:
    width_px: int = 320
    height_px: int = 240
    baseline_s: float = 0.4  # differenced against the frame this long before: a car at 30 m moves 2-3 px
    blur_px: int = 5  # the difference of 5x5 means: the sensor's per-pixel noise (18 grey levels) averaged down
    noise_k: float = 6.0  # a change above this many robust sigmas of the difference
    min_area_px: int = 12
    max_area_share: float = 0.04  # a region this large is a lighting change or a bad warp, not a far mover
    standing_mps: float = 0.3  # walking faster, the scene moves with parallax: nothing is kept
    max_turn_dps: float = 20.0  # turning faster, the warp is not trusted
    registration_px: float = 0.5  # what is left of the registration's error, as a shift of each edge
    max_sway_px: float = 4.0  # a residual shift larger than this after the turn's warp: the frames do not match
    min_range_m: float = 6.0
    max_range_m: float = 60.0
    edge_px: int = 6  # warped borders and the image's own edge
    group_cols_px: int = 21
    group_rows_px: int = 7
    # The lowest changed pixels miss the foot when only a mover's upper part changed (a car closing head-on
    # moves its bottom edge 1 px in the baseline): its foot is the strongest horizontal edge this far below them.
    foot_search_px: int = 6


@dataclass(frozen=True)
class StillRegion:
    box_px: tuple[int, int, int, int]  # x0, y0, x1, y1 at the configured size
    foot_px: tuple[float, float]  # column and row of its lowest changed pixels: where it meets the ground


class StillMovers:
    """Holds the last `baseline_s` of frames while the user stands; `step` gives the regions that changed."""

    def __init__(self, config: StillConfig | None = None) -> None:
        self.config = config or StillConfig()
        # (stamp, heading, blurred frame, its grey image, its edges) since the user stood and the head held
        self._frames: deque[tuple[int, float, np.ndarray, np.ndarray, np.ndarray]] = deque()

    def step(
        self,
        bgr: np.ndarray,
        stamp_ns: int,
        heading_deg: float,
        turn_homography: Callable[[float, float], np.ndarray],
        speed_mps: float,
    ) -> list[StillRegion]:
        """One frame at the configured size with the camera's heading then. `turn_homography(from_deg, to_deg)`
        gives the 3x3 map of a frame's pixels at one heading onto one at another."""
        c = self.config
        if speed_mps > c.standing_mps:
            self._frames.clear()
            return []
        if self._turning(stamp_ns, heading_deg):
            self._frames.clear()
        blurred = cv2.blur(bgr, (c.blur_px, c.blur_px))
        gray = cv2.cvtColor(blurred, cv2.COLOR_BGR2GRAY)
        self._frames.append((stamp_ns, heading_deg, blurred, gray, _gradient(blurred)))
        while len(self._frames) > 1 and stamp_ns - self._frames[1][0] >= c.baseline_s * NS:
            self._frames.popleft()
        ref_ns, ref_heading, ref, ref_gray, ref_edges = self._frames[0]
        if stamp_ns - ref_ns < 0.75 * c.baseline_s * NS:
            return []
        h, w = gray.shape
        turned = np.asarray(turn_homography(ref_heading, heading_deg), float)
        warped_gray = cv2.warpPerspective(ref_gray, turned, (w, h), flags=cv2.INTER_LINEAR)
        (dx, dy), _ = cv2.phaseCorrelate(warped_gray.astype(np.float32), gray.astype(np.float32))
        if math.hypot(dx, dy) > c.max_sway_px:
            return []
        warp = np.array([[1.0, 0.0, dx], [0.0, 1.0, dy], [0.0, 0.0, 1.0]]) @ turned
        warped = cv2.warpPerspective(ref, warp, (w, h), flags=cv2.INTER_LINEAR)
        edges = np.maximum(self._frames[-1][4], cv2.warpPerspective(ref_edges, warp, (w, h)))
        valid = cv2.warpPerspective(np.ones((h, w), np.uint8), warp, (w, h), flags=cv2.INTER_NEAREST)
        valid = cv2.erode(valid, np.ones((2 * c.edge_px + 1, 2 * c.edge_px + 1), np.uint8), borderValue=0) > 0
        diff = _channel_max(cv2.absdiff(blurred, warped)).astype(np.float32)
        sample = diff[::3, ::3][valid[::3, ::3]]
        if sample.size < diff.size // 36:
            return []
        median = float(np.median(sample))
        sigma = 1.4826 * float(np.median(np.abs(sample - median))) + 1e-3
        # An edge misregistered by a fraction of a pixel changes by its gradient times that fraction: not a mover.
        threshold = median + c.noise_k * sigma + c.registration_px * edges
        changed = ((diff > threshold) & valid).astype(np.uint8)
        changed = cv2.morphologyEx(changed, cv2.MORPH_OPEN, np.ones((2, 2), np.uint8))
        return self._regions(changed, gray)

    def _turning(self, stamp_ns: int, heading_deg: float) -> bool:
        if not self._frames:
            return False
        last_ns, last_heading = self._frames[-1][:2]
        dt = (stamp_ns - last_ns) / NS
        return dt <= 0 or abs(heading_deg - last_heading) / dt > self.config.max_turn_dps

    def _regions(self, changed: np.ndarray, gray: np.ndarray) -> list[StillRegion]:
        """Changed pixels grouped by a dilation, wider than high: the leading and trailing edges of a car 30 m away,
        18 px apart, are one region."""
        c = self.config
        grouped = cv2.dilate(changed, np.ones((c.group_rows_px, c.group_cols_px), np.uint8))
        n, labels = cv2.connectedComponents(grouped, connectivity=8)
        out = []
        for i in range(1, n):
            mask = (labels == i) & (changed > 0)
            area = int(mask.sum())
            if area < c.min_area_px or area > c.max_area_share * changed.size:
                continue
            rows, cols = np.nonzero(mask)
            x0, x1, lowest = int(cols.min()), int(cols.max()) + 1, int(rows.max())
            foot = _foot_row(gray, x0, x1, lowest, c.foot_search_px)
            foot_cols = cols[rows >= lowest - 1]
            out.append(StillRegion((x0, int(rows.min()), x1, foot + 1), (float(np.median(foot_cols)), float(foot))))
        return out


def _foot_row(gray: np.ndarray, x0: int, x1: int, lowest: int, search_px: int) -> int:
    """The row at or below `lowest`, within `search_px`, where the columns x0..x1 change most from above to below:
    where the mover meets the ground."""
    top, bottom = max(1, lowest - 1), min(gray.shape[0] - 2, lowest + search_px)
    if bottom < top:
        return lowest
    band = gray[top - 1 : bottom + 2, x0:x1].astype(np.float32)
    step = np.abs(band[2:] - band[:-2]).mean(axis=1)  # rows top..bottom
    return top + int(np.argmax(step))


def _gradient(bgr: np.ndarray) -> np.ndarray:
    """Per pixel, the largest gradient magnitude over the colour channels (grey levels a pixel)."""
    gx, gy = cv2.Sobel(bgr, cv2.CV_32F, 1, 0, ksize=3), cv2.Sobel(bgr, cv2.CV_32F, 0, 1, ksize=3)
    return _channel_max(cv2.magnitude(gx, gy)) / 8


def _channel_max(image: np.ndarray) -> np.ndarray:
    """The largest of the channels per pixel (numpy's reduction over the last axis is 20x slower)."""
    b, g, r = cv2.split(image)
    return cv2.max(cv2.max(b, g), r)
