"""Where a box is: bearing, range, width and height from the camera's calibration and the depth under the box.

The range is a robust statistic (median) over the box's lower middle part, not its centre: the centre of a person
or a bicycle is often background, and the bottom rows are ground. From a stereo pair only that strip is matched
(SGBM on the rows and columns it spans, plus the disparity search to its left), so ranging a handful of boxes
costs a fraction of a full disparity image.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from wayfinder.domain.stereo import Intrinsics, Matcher

# The lower middle part of a box, as fractions of its width and height.
ROI_X = (0.25, 0.75)
ROI_Y = (0.45, 0.9)
MIN_VALID_SHARE = 0.15  # fewer valid pixels than this in the strip: no range
BLOCK_PAD_PX = 4
NEAREST_PERCENTILE = 80.0
HALF_PX = 0.5


@dataclass(frozen=True)
class Placed:
    bearing_deg: float  # positive right of the camera's forward direction
    range_m: float  # over the ground, from the camera; 0 when unknown
    width_m: float
    height_m: float
    forward_m: float  # depth along the optical axis; 0 when unknown


def roi(
    box: tuple[float, float, float, float], width_px: int, height_px: int, span_x: tuple[float, float] = ROI_X
) -> tuple[int, int, int, int]:
    """Pixel bounds (x0, y0, x1, y1) of the box's lower middle part (its columns `span_x`, fractions of its width),
    clipped to the image, at least 2x2."""
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    a = int(np.clip(math.floor(x0 + span_x[0] * w), 0, width_px - 2))
    b = int(np.clip(math.ceil(x0 + span_x[1] * w), a + 2, width_px))
    c = int(np.clip(math.floor(y0 + ROI_Y[0] * h), 0, height_px - 2))
    d = int(np.clip(math.ceil(y0 + ROI_Y[1] * h), c + 2, height_px))
    return a, c, b, d


def place(
    box: tuple[float, float, float, float], forward_m: float, k: Intrinsics, column_px: float | None = None
) -> Placed:
    """Bearing of the box's centre column (or of `column_px`); range, width and height at the given depth
    (0: unknown)."""
    x0, y0, x1, y1 = box
    u = (x0 + x1) / 2 if column_px is None else column_px
    bearing = math.degrees(math.atan2(u - k.cx, k.fx))
    if forward_m <= 0 or not math.isfinite(forward_m):
        return Placed(bearing, 0.0, 0.0, 0.0, 0.0)
    lateral = (u - k.cx) * forward_m / k.fx
    return Placed(
        bearing,
        math.hypot(lateral, forward_m),
        (x1 - x0) * forward_m / k.fx,
        (y1 - y0) * forward_m / k.fy,
        forward_m,
    )


def depth_from_image(box: tuple[float, float, float, float], depth_m: np.ndarray) -> float:
    """Median depth (m) over the box's lower middle part of a depth image (NaN or 0 = no measurement); 0 when
    too little of it is measured."""
    a, c, b, d = roi(box, depth_m.shape[1], depth_m.shape[0])
    patch = depth_m[c:d, a:b]
    valid = patch[np.isfinite(patch) & (patch > 0)]
    if valid.size < MIN_VALID_SHARE * patch.size:
        return 0.0
    return float(np.median(valid))


class StereoRanger:
    """Depth of boxes from a rectified pair, matching only each box's strip."""

    def __init__(self, k: Intrinsics, num_disparities: int, block: int = 5) -> None:
        self.k = k
        self.matcher = Matcher("sgbm", num_disparities, block)

    def forward_m(self, box: tuple[float, float, float, float], left: np.ndarray, right: np.ndarray) -> float:
        """Median depth over the box's lower middle part; 0 when too little of it matches."""
        patch = self._disparity(box, left, right, ROI_X)
        valid = patch[np.isfinite(patch) & (patch > 0)]
        if valid.size < MIN_VALID_SHARE * patch.size or self.k.baseline_m <= 0:
            return 0.0
        return float(self.k.fx * self.k.baseline_m / np.median(valid))

    def nearest(
        self, box: tuple[float, float, float, float], left: np.ndarray, right: np.ndarray
    ) -> tuple[float, float]:
        """(column, depth) of the box's nearest part: the columns whose median disparity over the box's lower rows
        is largest. A car passing a metre away fills half the frame, and its box centre is metres from its nearest
        point; (box centre, 0) when too little matches."""
        full = (0.0, 1.0)
        x0 = roi(box, left.shape[1], left.shape[0], full)[0]
        patch = self._disparity(box, left, right, full)
        ok = np.isfinite(patch) & (patch > 0)
        counts = ok.sum(axis=0)
        if ok.sum() < MIN_VALID_SHARE * patch.size or self.k.baseline_m <= 0:
            return (box[0] + box[2]) / 2, 0.0
        columns = np.where(counts >= max(2, patch.shape[0] // 4))[0]
        if not len(columns):
            return (box[0] + box[2]) / 2, 0.0
        medians = np.array([np.median(patch[ok[:, j], j]) for j in columns])
        # The nearest fifth of the columns, not the one nearest: a column at an occluding edge can match wrong.
        near = medians >= np.percentile(medians, NEAREST_PERCENTILE)
        return x0 + float(np.median(columns[near])), float(self.k.fx * self.k.baseline_m / np.median(medians[near]))

    def _disparity(
        self, box: tuple[float, float, float, float], left: np.ndarray, right: np.ndarray, span_x: tuple[float, float]
    ) -> np.ndarray:
        """The disparity over the box's lower rows and the columns `span_x` (fractions of its width)."""
        h, w = left.shape[:2]
        return self.disparity_in(roi(box, w, h, span_x), left, right)

    def fine_disparity_in(self, bounds: tuple[int, int, int, int], left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """`disparity_in`, averaged with the same matched against the right image shifted half a pixel. SGBM locks a
        weakly textured surface to whole pixels (a person walking from 7.5 m to 5.5 m reads 4.0 px over a metre
        and a half, 0.4 px off at worst); the shifted match locks half a pixel away, and the mean of the two is off
        by 0.1 px (RMS, on the simulator's renders) where either is off by 0.25."""
        shifted = cv2.warpAffine(
            right, np.float32([[1, 0, HALF_PX], [0, 1, 0]]), right.shape[1::-1], borderMode=cv2.BORDER_REPLICATE
        )
        both = np.stack([self.disparity_in(bounds, left, right), self.disparity_in(bounds, left, shifted) + HALF_PX])
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a pixel neither match found: NaN, as either gives
            return np.nanmean(both, axis=0)

    def disparity_in(self, bounds: tuple[int, int, int, int], left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """The disparity over pixel bounds (x0, y0, x1, y1, exclusive), matched with the search to their left."""
        h, w = left.shape[:2]
        a, c, b, d = bounds
        pad = self.matcher.num_disparities + BLOCK_PAD_PX
        lo = max(0, a - pad)
        top, bottom = max(0, c - BLOCK_PAD_PX), min(h, d + BLOCK_PAD_PX)
        # SGBM needs a strip wider than its search (narrower ones crash OpenCV): widen to the right.
        end = min(w, max(b, lo + pad + BLOCK_PAD_PX))
        if end - lo <= pad:
            return np.zeros((d - c, b - a), np.float32)
        disp = self.matcher.disparity(left[top:bottom, lo:end], right[top:bottom, lo:end])
        # Columns nearer the strip's left edge than the search range cannot see their whole match: only the ROI.
        return disp[c - top : d - top, a - lo : b - lo]
