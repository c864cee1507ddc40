"""Depth from a rectified stereo pair (OpenCV SGBM, 3-way mode, or BM), and 3D points (seed 002 eqs. 1-3):
Z = f·B/d, X = (u - cx)·Z/f, Y = (v - cy)·Z/f in the camera frame (x right, y down, z forward).
Invalid disparities stay invalid (NaN), never zero-depth points."""

from __future__ import annotations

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

    def __init__(self, method: str = "sgbm", num_disparities: int = 64, block: int = 5) -> None:
        self.num_disparities = max(16, int(np.ceil(num_disparities / 16)) * 16)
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
                speckleWindowSize=100,
                speckleRange=2,
                mode=cv2.STEREO_SGBM_MODE_SGBM_3WAY,
            )

    def disparity(self, left: np.ndarray, right: np.ndarray) -> np.ndarray:
        """Disparity in pixels (float32), NaN where there is no match."""
        if left.ndim == 3:
            left, right = cv2.cvtColor(left, cv2.COLOR_BGR2GRAY), cv2.cvtColor(right, cv2.COLOR_BGR2GRAY)
        raw = self._m.compute(left, right)
        disp = raw.astype(np.float32) / 16.0
        disp[raw <= 0] = np.nan
        return disp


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
