"""Seed 000's five avoidance directions: left, left-diagonal, straight, right-diagonal, right, toward the
freest sector, with its two layers: a critical one at 1 m and a general one at 2 m."""

from __future__ import annotations

import numpy as np

from wayfinder.msgs import perception_pb2

CRITICAL_M, GENERAL_M = 1.0, 2.0
DIRECTIONS = (  # (direction, centre bearing): five 24-degree sectors across -60..60
    (perception_pb2.AVOID_DIRECTION_LEFT, -48.0),
    (perception_pb2.AVOID_DIRECTION_LEFT_DIAGONAL, -24.0),
    (perception_pb2.AVOID_DIRECTION_STRAIGHT, 0.0),
    (perception_pb2.AVOID_DIRECTION_RIGHT_DIAGONAL, 24.0),
    (perception_pb2.AVOID_DIRECTION_RIGHT, 48.0),
)
HALF_WIDTH_DEG = 12.0
HORIZON_M = 4.0


def free_ranges(azimuth_deg: np.ndarray, range_m: np.ndarray, view_half_deg: float = 90.0) -> np.ndarray:
    """Distance to the nearest obstacle point in each of the five sectors (HORIZON_M if none). A sector whose
    centre the camera does not see (outside +-view_half_deg) is not free but unknown: 0."""
    out = np.full(len(DIRECTIONS), HORIZON_M)
    for i, (_, centre) in enumerate(DIRECTIONS):
        if abs(centre) > view_half_deg:
            out[i] = 0.0
            continue
        sel = np.abs(azimuth_deg - centre) < HALF_WIDTH_DEG
        if sel.any():
            out[i] = min(HORIZON_M, float(range_m[sel].min()))
    return out


def view_half_deg(width_px: int, cx_px: float, fx_px: float) -> float:
    """Half the camera's horizontal field of view (the narrower side)."""
    return float(np.degrees(np.arctan(min(cx_px, width_px - cx_px) / fx_px)))


def choose(free: np.ndarray) -> tuple[perception_pb2.AvoidDirection, float, float]:
    """(direction, bearing, free range): straight while its general layer is clear, else the freest
    sector that clears the critical layer (the nearer to straight on a tie), else stop."""
    straight = 2
    if free[straight] >= GENERAL_M:
        return DIRECTIONS[straight][0], 0.0, float(free[straight])
    order = sorted(range(len(DIRECTIONS)), key=lambda i: (-free[i], abs(DIRECTIONS[i][1])))
    best = order[0]
    if free[best] < CRITICAL_M:
        return perception_pb2.AVOID_DIRECTION_NONE, 0.0, float(free[best])
    return DIRECTIONS[best][0], DIRECTIONS[best][1], float(free[best])
