"""Seed 000's two-layer segmentation of a disparity image: everything closer than 1 m (critical) and
closer than 2 m (general), the disparity thresholds from the camera's f and B, as connected regions."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage

CRITICAL_M, GENERAL_M = 1.0, 2.0
MIN_REGION_SHARE = 0.002  # regions smaller than this share of the image are noise


@dataclass(frozen=True)
class Region:
    layer: str  # "critical" or "general"
    left_px: int
    right_px: int
    area_px: int
    nearest_m: float


def disparity_for(distance_m: float, fx_px: float, baseline_m: float) -> float:
    return fx_px * baseline_m / distance_m


def layers(disp: np.ndarray, fx_px: float, baseline_m: float) -> list[Region]:
    """Connected regions nearer than each layer's distance, largest first."""
    min_area = max(1, int(MIN_REGION_SHARE * disp.size))
    out: list[Region] = []
    valid = np.isfinite(disp)
    for name, distance in (("critical", CRITICAL_M), ("general", GENERAL_M)):
        mask = (valid & (np.nan_to_num(disp) >= disparity_for(distance, fx_px, baseline_m))).astype(np.uint8)
        count, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        if count < 2:
            continue
        peak = ndimage.maximum(disp, labels, np.arange(1, count))
        for i in range(1, count):
            x, _, w, _, area = stats[i]
            if area >= min_area:
                out.append(Region(name, int(x), int(x + w - 1), int(area), fx_px * baseline_m / float(peak[i - 1])))
    return sorted(out, key=lambda r: (r.layer != "critical", -r.area_px))
