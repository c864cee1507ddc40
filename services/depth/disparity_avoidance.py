"""The avoidance direction from the disparity image: seed 000's path, beside the one from seed 002's points
(avoidance.py chooses among the five directions for both). The disparity image with the ground (and what is above
the height limit) taken out using the RANSAC plane, shrunk to a square power of two keeping each block's nearest
disparity, filtered by Peano-Hilbert EEMD (phemd.py), cut into the critical (1 m) and general (2 m) layers
(layers.py), and turned into one of five directions. It costs 60-100 ms at 128 px, so the service runs it on the
newest frame in a worker thread.

Seed 000: P. Costa, H. Fernandes, J. Barroso, H. Paredes and L. J. Hadjileontiadis, "Obstacle detection and
avoidance module for the blind" (the Blavigator computer-vision module; ../shared/seeds/000_0c4cfeb095b7ce4d.txt).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from services.depth import avoidance, phemd
from services.depth.grid import OBSTACLE_HEIGHT_PER_M, OBSTACLE_MIN_HEIGHT_M
from services.depth.ground import Plane
from services.depth.layers import GENERAL_M, Region, layers
from wayfinder.domain.stereo import Intrinsics
from wayfinder.msgs import perception_pb2

SIZE_PX = 128


@dataclass(frozen=True)
class Decision:
    direction: perception_pb2.AvoidDirection
    bearing_deg: float
    free_range_m: float
    regions: list[Region]


def obstacle_disparity(disp: np.ndarray, k: Intrinsics, plane: Plane, height_limit_m: float) -> np.ndarray:
    """Disparity of obstacle pixels; ground, sky and what is above the height limit become 0 (infinitely far)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        z = k.fx * k.baseline_m / disp
    v, u = np.mgrid[0 : disp.shape[0], 0 : disp.shape[1]]
    pts = np.stack([(u - k.cx) * z / k.fx, (v - k.cy) * z / k.fy, z], axis=-1)
    height = plane.height(pts.reshape(-1, 3)).reshape(disp.shape)
    with np.errstate(invalid="ignore"):
        keep = np.isfinite(z) & (height > OBSTACLE_MIN_HEIGHT_M + OBSTACLE_HEIGHT_PER_M * z) & (height < height_limit_m)
    return np.where(keep, disp, 0.0).astype(np.float32)


def shrink(img: np.ndarray, size_px: int) -> np.ndarray:
    """To size x size, each output pixel the largest (nearest) disparity of its block: thin poles survive."""
    h, w = img.shape
    kernel = np.ones((math.ceil(h / size_px), math.ceil(w / size_px)), np.uint8)
    return cv2.resize(cv2.dilate(img, kernel), (size_px, size_px), interpolation=cv2.INTER_NEAREST)


def decide(
    disp: np.ndarray,
    k: Intrinsics,
    plane: Plane,
    height_limit_m: float,
    size_px: int = SIZE_PX,
    trials: int = phemd.TRIALS,
) -> Decision:
    width = disp.shape[1]
    filtered = phemd.filter_disparity(
        shrink(obstacle_disparity(disp, k, plane, height_limit_m), size_px), trials=trials
    )
    regions = layers(filtered, k.fx, k.baseline_m)
    free = np.full(len(avoidance.DIRECTIONS), GENERAL_M)  # seed 000 looks no farther than its general layer
    half_view = avoidance.view_half_deg(width, k.cx, k.fx)
    for i, (_, centre) in enumerate(avoidance.DIRECTIONS):
        if abs(centre) > half_view:
            free[i] = 0.0  # unseen is not free
    for r in regions:
        lo, hi = (
            math.degrees(math.atan(((c + 0.5) * width / size_px - k.cx) / k.fx))
            for c in (r.left_px - 0.5, r.right_px + 0.5)
        )
        for i, (_, centre) in enumerate(avoidance.DIRECTIONS):
            if lo < centre + avoidance.HALF_WIDTH_DEG and hi > centre - avoidance.HALF_WIDTH_DEG:
                free[i] = min(free[i], r.nearest_m)
    direction, bearing, free_m = avoidance.choose(free)
    return Decision(direction, bearing, free_m, regions)
