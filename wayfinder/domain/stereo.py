"""Depth from a rectified stereo pair (OpenCV SGBM, 3-way mode, or BM), and 3D points (seed 002 eqs. 1-3):
Z = f·B/d, X = (u - cx)·Z/f, Y = (v - cy)·Z/f in the camera frame (x right, y down, z forward).
Invalid disparities stay invalid (NaN), never zero-depth points."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    baseline_m: float = 0.0


class Matcher:
    """SGBM in 3-way mode (the best speed/accuracy point measured here) or block matching (faster)."""

    BM_BLOCK = 15
    SPECKLE_PX, SPECKLE_RANGE_PX = 100, 2
    # Where the block around a pixel is clipped (all of it within CLIPPED_DN of white or of black: a saturated sky, a
    # blown highlight, crushed shadow) the scene left nothing to match, but SGBM's paths carry a disparity into it
    # from its edge: a white sky beside a pole 3 m away read as 222 points 1.7-1.9 m high over the road, "head-level
    # obstacle" with nothing there. Such pixels are left unmatched. Flat but unclipped blocks are kept: on the
    # Middlebury motorcycle 2 % of the pixels lie in blocks spanning 2 grey levels, and SGBM's disparity there is
    # right (leaving them unmatched took bad-2px from 10.6 to 12.6 %).
    CLIPPED_DN = 2

    def __init__(
        self, method: str = "sgbm", num_disparities: int = 64, block: int = 5, whole_width: bool = False
    ) -> None:
        """`whole_width`: also match the left strip, as wide as the search, that OpenCV leaves unmatched (its
        pixels' far matches lie inside the right image, their near ones left of it): the pair is padded on the
        left by the search range, its edge column repeated."""
        self.num_disparities = max(16, int(np.ceil(num_disparities / 16)) * 16)
        self._pad = self.num_disparities if whole_width else 0
        # A match whose block reaches into the padding matched repeated pixels, not the scene. SGBM's speckle filter
        # saw such matches and the scene's beside them as one big region, so its rim stayed when they were removed:
        # islands at 59 of 64 px on a wall 2.8 m away (a spoken "urgent obstacle ahead 0.2 m" on straight_sidewalk).
        # The filter is run again once they are gone.
        self._edge_px = (self.BM_BLOCK if method == "bm" else block) // 2
        self._speckle_px = 0 if method == "bm" else self.SPECKLE_PX
        self._m: cv2.StereoMatcher
        if method == "bm":
            self._m = cv2.StereoBM.create(numDisparities=self.num_disparities, blockSize=self.BM_BLOCK)
        else:
            self._m = cv2.StereoSGBM.create(
                minDisparity=0,
                numDisparities=self.num_disparities,
                blockSize=block,
                P1=8 * block * block,
                P2=32 * block * block,
                disp12MaxDiff=1,
                uniquenessRatio=10,
                speckleWindowSize=self.SPECKLE_PX,
                speckleRange=self.SPECKLE_RANGE_PX,
                mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
            )

    def disparity(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Disparity in pixels (float32), NaN where there is no match."""
        if left.ndim == 3:
            left, right = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
        clipped = _clipped(left, 2 * self._edge_px + 1, self.CLIPPED_DN)
        if self._pad:
            left, right = (cv2.copyMakeBorder(im, 0, 0, self._pad, 0, cv2.BORDER_REPLICATE) for im in (left, right))
        raw = np.ascontiguousarray(self._m.compute(left, right)[:, self._pad :])
        raw[clipped] = -16
        if self._pad:
            raw[raw > 16 * (np.arange(raw.shape[1]) - self._edge_px)] = -16  # a match in the padding
            if self._speckle_px:
                cv2.filterSpeckles(raw, -16, self._speckle_px, 16 * self.SPECKLE_RANGE_PX)
        disp = raw.astype(np.float32) / 16.0
        disp[raw <= 0] = np.nan
        return disp


def _clipped(gray: np.ndarray, block: int, within_dn: int) -> np.ndarray:
    """Where the whole block around each pixel lies within `within_dn` grey levels of white, or of black."""
    kernel = np.ones((block, block), np.uint8)
    return (cv2.erode(gray, kernel) >= 255 - within_dn) | (cv2.dilate(gray, kernel) <= within_dn)


def disparity_range(fx_px: float, baseline_m: float, nearest_m: float) -> int:
    """The search range that sees a surface `nearest_m` away: f·B/Z rounded up to the multiple of 16 SGBM needs."""
    return max(16, math.ceil(fx_px * baseline_m / nearest_m / 16) * 16)


class RangedMatcher:
    """Matches each pair over the range its own calibration needs to see `nearest_m` (whatever the resolution:
    a matcher per range), the whole width. A surface nearer than that reads as near, never as a wrong far range:
    past its range SGBM finds a wrong, smaller disparity (or none), but the pair at half size, matched over the
    same range, sees disparities up to twice as large; where that one finds a disparity beyond the range, it
    stands. Nearer than half the nearest range is beyond both.
    In the left strip as wide as the range, a pixel at column u sees only disparities up to u: a nearer surface
    there is outside the right camera's view and SGBM reads it far. A reading there stands only where the
    half-size pass agrees (the two seldom misread alike: of a sign board 32 cm ahead, 1738 pixels in the strip
    read far without this and none with it; on a far scene it keeps 70 % of the strip's good pixels). So does a
    reading in the nearer half of the search anywhere (under 0.8 m at 320x240): SGBM's misses pile up at the top of
    its search, as where the ground and the street beside a kerbside pole 2 m away matched at 55-63 of 64 px."""

    AGREE_PX = 2.0

    def __init__(self, method: str = "sgbm", block: int = 5, nearest_m: float = 0.5) -> None:
        self.method, self.block, self.nearest_m = method, block, nearest_m
        self._matchers: dict[int, Matcher] = {}

    def disparity(self, left: np.ndarray, right: np.ndarray, k: Intrinsics) -> tuple[np.ndarray, int]:
        """(disparity in pixels, NaN where there is no match; how many pixels are nearer than the range)."""
        n = disparity_range(k.fx, k.baseline_m, self.nearest_m)
        matcher = self._matchers.get(n) or self._matchers.setdefault(
            n, Matcher(self.method, n, self.block, whole_width=True)
        )
        if left.ndim == 3:
            left, right = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
        disp = matcher.disparity(left, right)
        coarse = _half_size_disparity(matcher, left, right)
        near = coarse > n
        vetted = disp > n / 2
        vetted[:, :n] = True
        disp[vetted & ~_agrees(disp, coarse, self.AGREE_PX)] = np.nan
        disp[near] = coarse[near]
        return disp, int(near.sum())


def _agrees(disp: np.ndarray, coarse: np.ndarray, tol_px: float) -> np.ndarray:
    """Where `disp` lies within `tol_px` of what `coarse` spans around it (3x3: its upsampling is blocky)."""
    kernel = np.ones((3, 3), np.uint8)
    lo = cv2.erode(np.where(np.isnan(coarse), np.inf, coarse).astype(np.float32), kernel)
    hi = cv2.dilate(np.where(np.isnan(coarse), -np.inf, coarse).astype(np.float32), kernel)
    return (disp >= lo - tol_px) & (disp <= hi + tol_px)


def _half_size_disparity(matcher: Matcher, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """The disparity of the pair at half size, in the full size's pixels and at its size."""
    h, w = left.shape
    half = (max(1, w // 2), max(1, h // 2))
    coarse = matcher.disparity(*(cv2.resize(im, half, interpolation=cv2.INTER_AREA) for im in (left, right)))
    return 2.0 * cv2.resize(coarse, (w, h), interpolation=cv2.INTER_NEAREST)


def depth_from_disparity(disp: np.ndarray, k: Intrinsics) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return (k.fx * k.baseline_m / disp).astype(np.float32)


def bin_rows(image: np.ndarray, factor: int) -> np.ndarray:
    """Rows averaged in groups of `factor` (a last, incomplete group is dropped)."""
    rows = image.shape[0] // factor
    return cv2.resize(image[: rows * factor], (image.shape[1], rows), interpolation=cv2.INTER_AREA)


def rows_binned(k: Intrinsics, factor: int) -> Intrinsics:
    """The camera of an image made by `bin_rows`."""
    return Intrinsics(k.fx, k.fy / factor, k.cx, (k.cy + 0.5) / factor - 0.5, k.baseline_m)


def points_from_depth(depth_m: np.ndarray, k: Intrinsics, step: int = 1, row_step: int | None = None) -> np.ndarray:
    """(N, 3) camera-frame points of the valid pixels (every `step`-th column and `row_step`-th row, default
    `step`)."""
    row_step = step if row_step is None else row_step
    z = depth_m[::row_step, ::step]
    v, u = np.mgrid[0 : depth_m.shape[0] : row_step, 0 : depth_m.shape[1] : step]
    valid = np.isfinite(z) & (z > 0)
    z = z[valid]
    return np.stack([(u[valid] - k.cx) * z / k.fx, (v[valid] - k.cy) * z / k.fy, z], axis=1).astype(np.float32)
