"""The walking corridor beyond depth's grid (services/detection/corridor.py): what stands in it, nearest first, from
a disparity image, and the half-pixel-shifted match that keeps SGBM from locking its range to whole pixels."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.detection.corridor import CorridorConfig, groups_in_corridor, strip_bounds
from services.detection.ranging import StereoRanger
from wayfinder.domain.ground_plane import GroundPlane
from wayfinder.domain.stereo import Intrinsics

pytestmark = pytest.mark.unit

W, H = 320, 240
K = Intrinsics(208.0, 208.0, 159.5, 119.5, 0.12)
PLANE = GroundPlane.level(1.7, 20.0)
C = CorridorConfig()


def disparity_of(things: list[tuple[float, float, float, float]], plane: GroundPlane = PLANE) -> np.ndarray:
    """A disparity image of the ground (`plane`, level by default), with upright boards (right_m, forward_m,
    width_m, height_m) facing the camera; NaN above the horizon."""
    v, u = np.mgrid[0:H, 0:W].astype(float)
    rays = np.stack([(u - K.cx) / K.fx, (v - K.cy) / K.fy, np.ones_like(u)], axis=-1)
    n = np.asarray(plane.normal)
    forward_axis, right_axis = plane.axes()
    down = -(rays @ n)
    depth = np.where(down > 1e-3, plane.height_m / np.maximum(down, 1e-3), np.inf)  # along the axis, to the ground
    for right, fwd, width, height in things:
        # The board's plane: forward_axis . p = fwd; where a ray meets it, within its extent, it is nearer.
        along = rays @ forward_axis
        t = fwd / np.maximum(along, 1e-6)
        p = rays * t[..., None]
        lateral = p @ right_axis
        up = p @ n + plane.height_m
        on = (np.abs(lateral - right) <= width / 2) & (up >= 0) & (up <= height) & (t < depth)
        depth = np.where(on, t, depth)
    disp = K.fx * K.baseline_m / depth
    disp[~np.isfinite(depth)] = np.nan
    return disp


def groups_of(disp: np.ndarray):
    x0, y0, x1, y1 = bounds = strip_bounds(K, W, H, PLANE, C)
    return groups_in_corridor(disp[y0:y1, x0:x1], bounds, K, PLANE, C)


def fix_of(disp: np.ndarray):
    """The nearest group, or None."""
    return next(iter(groups_of(disp)), None)


def test_a_person_in_the_corridor_is_found_at_their_range_and_bearing_the_ground_is_not():
    assert fix_of(disparity_of([])) is None
    fix = fix_of(disparity_of([(0.2, 6.0, 0.5, 1.75)]))
    assert fix is not None
    assert fix.range_m == pytest.approx(math.hypot(0.2, 6.0), abs=0.1)
    assert fix.bearing_deg == pytest.approx(math.degrees(math.atan2(0.2, 6.0)), abs=1.0)


def test_each_of_two_in_the_corridor_is_a_group_nearest_first_and_what_stands_beside_it_is_left_out():
    """Both, not the nearest alone: when the nearer one leaves the corridor, the farther must not read as the same
    thing jumping 2 m toward the walker."""
    beside = (1.6, 4.0, 0.6, 1.0)  # a bin by the kerb, outside the corridor's 0.75 m
    groups = groups_of(disparity_of([beside, (0.0, 7.0, 0.5, 1.75), (-0.3, 5.0, 0.5, 1.75)]))
    assert [round(g.range_m, 1) for g in groups] == pytest.approx([math.hypot(0.3, 5.0), 7.0], abs=0.1)
    assert fix_of(disparity_of([beside])) is None


def test_a_bench_across_the_corridor_is_no_fix_a_person_in_front_of_a_wall_is():
    """What fills the corridor's width is cut by its edges, and its middle slides as the head sweeps across it."""
    assert fix_of(disparity_of([(0.3, 5.0, 1.6, 0.85)])) is None  # a bench, seen along its length
    fix = fix_of(disparity_of([(0.0, 5.0, 0.5, 1.75), (0.0, 7.5, 6.0, 3.0)]))  # and a wall behind
    assert fix is not None and fix.range_m == pytest.approx(5.0, abs=0.1)


def test_what_is_beyond_far_or_too_small_gives_no_fix():
    assert fix_of(disparity_of([(0.0, C.far_m + 1.0, 0.5, 1.75)])) is None
    assert fix_of(disparity_of([(0.0, 5.0, 0.1, 0.9)])) is None  # 0.05 m2 over 0.4 m, under min_area_m2


def test_a_person_just_inside_far_reads_at_their_range_not_nearer():
    """Points beyond `far_m` still count for the group's statistic: cut there, a group keeps its near noise only."""
    disp = disparity_of([(0.0, C.far_m - 0.2, 0.5, 1.75)])
    noisy = disp + np.random.default_rng(0).normal(0, 0.3, disp.shape)  # cut at far_m: 7.4 m
    fix = fix_of(noisy.astype(np.float32))
    assert fix is not None and fix.range_m == pytest.approx(C.far_m - 0.2, abs=0.2)


def test_the_half_pixel_shifted_match_does_not_lock_a_fractional_disparity_to_whole_pixels():
    rng = np.random.default_rng(1)
    texture = cv2.GaussianBlur(rng.uniform(0, 255, (H, W + 40)).astype(np.float32), (0, 0), 1.5)
    texture = cv2.normalize(texture, None, 0, 255, cv2.NORM_MINMAX)
    left = cv2.cvtColor(texture[:, 20 : 20 + W].astype(np.uint8), cv2.COLOR_GRAY2BGR)
    ranger, bounds = StereoRanger(K, 64), (100, 40, 220, 200)
    fine_err, plain_err = [], []
    for true_px in np.arange(3.0, 4.0, 0.1):  # the right eye sees the texture true_px to the left
        moved = cv2.warpAffine(texture, np.float32([[1, 0, -true_px], [0, 1, 0]]), (W + 40, H))
        right = cv2.cvtColor(moved[:, 20 : 20 + W].astype(np.uint8), cv2.COLOR_GRAY2BGR)
        fine_err.append(abs(float(np.nanmedian(ranger.fine_disparity_in(bounds, left, right))) - true_px))
        plain_err.append(abs(float(np.nanmedian(ranger.disparity_in(bounds, left, right))) - true_px))
    assert max(plain_err) > 0.3  # SGBM alone: 3.6 px reads 3.94, 3.4 reads 3.12
    assert max(fine_err) < 0.15 and np.mean(fine_err) < np.mean(plain_err) / 2
