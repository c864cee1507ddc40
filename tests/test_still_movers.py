"""Far movers while the user stands: a car-sized patch creeping across a noisy, swaying view is found and ranged
where it meets the ground; the same view without it, with the head turning, or walking, gives nothing."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.detection.ground_tracks import Fix, Odometry, PointTracker
from services.detection.motion import rotation_homography
from services.detection.still_movers import StillMovers
from wayfinder.domain.ground_plane import Camera, GroundPlane
from wayfinder.domain.rig import up_from_pitch

pytestmark = pytest.mark.unit

W, H, F = 320, 240, 208.0
K = np.array([[F, 0, 159.5], [0, F, 119.5], [0, 0, 1.0]])
UP = up_from_pitch(20.0)
CAMERA = Camera(F, F, 159.5, 119.5, W, H)
GROUND = GroundPlane.level(1.7, 20.0)
NOISE = 18.0  # the simulator's per-pixel sensor noise, in grey levels
FRAME_NS = 66_666_667


def turn(a_deg: float, b_deg: float) -> np.ndarray:
    return rotation_homography(K, UP, b_deg - a_deg)


def scene(seed: int = 0) -> np.ndarray:
    """A street-like view: large flat patches with hard edges (buildings, road, sky) and a fine texture."""
    rng = np.random.default_rng(seed)
    img = np.zeros((H * 2, W * 2, 3), np.float32)
    for _ in range(40):
        x, y = rng.integers(0, W * 2, 2)
        w, h = rng.integers(20, 200, 2)
        img[y : y + h, x : x + w] = rng.uniform(40, 220, 3)
    img += cv2.GaussianBlur(rng.normal(0, 12, img.shape).astype(np.float32), (0, 0), 1.5)
    return img


def view(world: np.ndarray, heading_deg: float, rng: np.random.Generator, car_xy: tuple[float, float] | None):
    """The world seen at `heading_deg` (a pure turn of the camera), a car patch drawn at car_xy, with noise."""
    if car_xy is not None:  # where it is seen at heading 0: it stays put in the world as the head turns
        x, y = int(car_xy[0] + W / 2), int(car_xy[1] + H / 2)
        world = world.copy()
        world[y - 11 : y, x - 8 : x + 8] = (150, 40, 30)
    centre = np.array([[1, 0, -W / 2], [0, 1, -H / 2], [0, 0, 1.0]])
    frame = cv2.warpPerspective(world, turn(0.0, heading_deg) @ centre, (W, H), flags=cv2.INTER_LINEAR)
    return np.clip(frame + NOISE * rng.standard_normal(frame.shape, dtype=np.float32), 0, 255).astype(np.uint8)


def run(car_path, headings, speed_mps: float = 0.0, seed: int = 1):
    world, rng, still = scene(), np.random.default_rng(seed), StillMovers()
    found = []
    for i, heading in enumerate(headings):
        frame = view(world, heading, rng, car_path(i) if car_path else None)
        found.append(still.step(frame, i * FRAME_NS, heading, turn, speed_mps))
    return found


def car_coming(i: int) -> tuple[float, float]:
    """A car's lower edge at 30 m closing at 8 m/s, drifting 0.5 px a frame across the view."""
    range_m = 30.0 - 8.0 * i * FRAME_NS / 1e9
    row = 119.5 + F * math.tan(math.atan2(1.7, range_m) - math.radians(20.0))
    return 120.0 + 0.5 * i, row


def sway(i: int) -> float:
    return 0.4 * math.sin(i * 0.7)  # the standing head's sway, degrees


@pytest.mark.parametrize("turn_dps", [0.0, 10.0])  # 10 deg/s: 4 deg in the baseline, which only the turn's warp undoes
def test_a_car_sized_patch_closing_at_30_m_is_found_where_it_is_and_ranged_on_the_ground(turn_dps: float):
    headings = [sway(i) + turn_dps * i * FRAME_NS / 1e9 for i in range(20)]
    found = run(car_coming, headings)
    hits = 0
    for i, regions in enumerate(found[8:], start=8):
        x, row = cv2.perspectiveTransform(np.array([[car_coming(i)]], np.float64), turn(0.0, headings[i]))[0, 0]
        near = [r for r in regions if abs(r.foot_px[0] - x) < 12 and abs(r.foot_px[1] - row) <= 3]
        hits += bool(near)
        for r in near:
            _, range_m = GROUND.ground_at(CAMERA, *r.foot_px)
            assert abs(range_m - (30.0 - 8.0 * i * FRAME_NS / 1e9)) < 8.0
    assert hits >= 10, f"found in {hits} of 12 frames"


def test_nothing_changes_in_a_standing_view_that_sways_and_turns_slowly():
    headings = [sway(i) + 0.15 * i for i in range(40)]  # 2 deg/s of drift on top of the sway
    found = run(None, headings)
    assert sum(len(r) for r in found) <= 1, [r for r in found if r]


def test_walking_or_turning_fast_nothing_is_kept():
    assert not any(run(car_coming, [0.0] * 20, speed_mps=1.0))
    assert not any(run(car_coming, [3.0 * i for i in range(20)]))  # 45 deg/s


def test_a_ground_pixel_maps_back_to_its_range_and_bearing():
    for range_m, bearing_deg in ((6.0, 0.0), (30.0, -15.0), (50.0, 20.0)):
        right, fwd = range_m * math.sin(math.radians(bearing_deg)), range_m * math.cos(math.radians(bearing_deg))
        p = math.radians(20.0)
        # The ground point in the camera frame (x right, y down, z forward), the camera 1.7 m up, pitched down.
        y = 1.7 * math.cos(p) - fwd * math.sin(p)
        z = 1.7 * math.sin(p) + fwd * math.cos(p)
        col, row = 159.5 + F * right / z, 119.5 + F * y / z
        got_bearing, got_range = GROUND.ground_at(CAMERA, col, row)
        assert got_range == pytest.approx(range_m, rel=1e-6)
        assert got_bearing == pytest.approx(bearing_deg, abs=1e-6)
    assert GROUND.ground_at(CAMERA, 159.5, 0.0) is None  # above the horizon


def far_fixes(speed_mps: float, seed: int = 1) -> list[list]:
    """A thing 30 m off (15 deg left) closing at `speed_mps`, fixed at 15 Hz with its ground range's noise."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(15):
        range_m = 30.0 - speed_mps * i * FRAME_NS / 1e9
        sigma = GROUND.range_sigma_m(CAMERA, range_m)
        out.append([Fix(-15.0, range_m + rng.normal(0, sigma), i * FRAME_NS, sigma)])
    return out


def track(tracker: PointTracker, fixes: list[list]) -> list[bool]:
    moving = []
    for i, f in enumerate(fixes):
        tracker.step(f, i * FRAME_NS)
        moving.append(any(t.moving for t in tracker.tracks))
    return moving


def test_a_far_change_track_is_moving_by_its_fixes_and_a_standing_one_never():
    odometry = Odometry()
    odometry.heading(0, 0.0)
    car = far_fixes(8.0)
    assert any(track(PointTracker(odometry, moves_by_fix=True), car)[:10])
    # By the filter's velocity alone, 2.5 m of range noise at 30 m leaves a car 99 % sure to move only later.
    assert not any(track(PointTracker(odometry), car)[:10])
    for seed in range(5):
        assert not any(track(PointTracker(odometry, moves_by_fix=True), far_fixes(0.0, seed)))
