"""Seed 004's motion path: camera motion alone gives no foreground, an independently moving or growing textured
shape gives one region around it, ranges and urgency from the sonar belt; on real pedestrians (vtest.avi) and
on the simulator's renders."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from bench.motion_path import sim_sequence, vtest_frames
from services.detection.motion import (
    DEFAULT_RANGE_M,
    CameraBearings,
    Ego,
    MotionPath,
    MovingRegion,
    assign_ranges,
    rotation_homography,
)
from services.sim import textures
from tests.helpers import needs_shared

pytestmark = pytest.mark.unit

W, H = 320, 240
FRAME_NS = 66_666_667  # 15 Hz


def surface(name: str, width: int, height: int) -> np.ndarray:
    """One of the simulator's textures, grey, tiled to width x height."""
    tile = cv2.imread(str(textures.build()[name]), cv2.IMREAD_GRAYSCALE)
    assert tile is not None
    reps = (math.ceil(height / tile.shape[0]), math.ceil(width / tile.shape[1]))
    return np.ascontiguousarray(np.tile(tile, reps)[:height, :width])


def ego(t: int) -> np.ndarray:
    """The camera's motion up to frame t as a homography of the scene plane: the walker turning (pan), rolling,
    walking on (zoom) with a little perspective, about the image centre."""
    a, s = math.radians(0.4 * t), 1 + 0.006 * t
    centre = np.array([[1, 0, W / 2], [0, 1, H / 2], [0, 0, 1.0]])
    motion = np.array(
        [[s * math.cos(a), -s * math.sin(a), 2.5 * t], [s * math.sin(a), s * math.cos(a), 0.8 * t], [2e-5 * t, 0, 1]]
    )
    return centre @ motion @ np.linalg.inv(centre)


BACKGROUND = surface("pavement", 800, 600)
THING = surface("cloth", 120, 160)
BIG_THING = surface("cloth", 120, 230)


def to_background(t: int) -> np.ndarray:
    return np.array([[1, 0, 240], [0, 1, 180], [0, 0, 1.0]]) @ ego(t)


def sequence(n: int, things: str = "") -> tuple[list[np.ndarray], list[list[tuple[int, int, int, int]]]]:
    """n frames of the background under ego-motion, with textured rectangles pasted on: "move" one translating
    (6 px/frame right), "grow" one growing about its centre (5 %/frame), "pair" two moving alike, 100 px apart,
    "big" one filling most of the two left quadrants (5 px/frame right); and each frame's true boxes."""
    frames, boxes = [], []
    for t in range(n):
        f = cv2.warpPerspective(BACKGROUND, to_background(t), (W, H), flags=cv2.WARP_INVERSE_MAP | cv2.INTER_LINEAR)
        truth = []
        if things in ("move", "pair"):
            for x0 in (70, 170) if things == "pair" else (100,):
                x, y, w, h = x0 + 6 * t, 80, 50, 70
                f[y : y + h, x : x + w] = THING[:h, :w]
                truth.append((x, y, x + w, y + h))
        if things == "big":
            x, y, w, h = 5 + 5 * t, 5, 120, 230
            f[y : y + h, x : x + w] = BIG_THING
            truth.append((x, y, x + w, y + h))
        if things == "grow":
            s = 1 + 0.05 * t
            w, h = round(60 * s), round(80 * s)
            x, y = W // 2 - w // 2, H // 2 - h // 2
            f[y : y + h, x : x + w] = cv2.resize(THING[:80, :60], (w, h))
            truth.append((x, y, x + w, y + h))
        frames.append(f)
        boxes.append(truth)
    return frames, boxes


def iou(a: tuple[int, int, int, int], b: tuple[int, int, int, int]) -> float:
    w = max(0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def run(frames: list[np.ndarray], frame_ns: int = FRAME_NS) -> tuple[list[list[MovingRegion]], list]:
    path = MotionPath()
    regions, stats = [], []
    for i, f in enumerate(frames):
        regions.append(path.step(f, i * frame_ns))
        stats.append(path.last)
    return regions[1:], stats[1:]


def test_camera_motion_alone_gives_no_foreground():
    frames, _ = sequence(12)
    regions, stats = run(frames)
    assert all(r == [] for r in regions)
    for s in stats:
        assert s.homographies == 4
        assert s.tracked > 500  # the grid keeps about 1000 points at 320x240
        assert s.foreground <= 0.01 * s.tracked


def test_a_rectangle_moving_on_its_own_gives_one_region_around_it():
    frames, boxes = sequence(12, "move")
    regions, _ = run(frames)
    for found, (truth,) in zip(regions, boxes[1:], strict=True):
        assert len(found) == 1
        region = found[0]
        assert iou(region.box_px, truth) > 0.5
        assert region.motion_px[0] > 5.0  # 6 px/frame right, plus the camera's own 2.5 px
        assert not region.approaching


def test_two_rectangles_moving_alike_apart_are_two_regions():
    """k-means puts them in one motion class; their masks are disconnected, so the class is split."""
    frames, boxes = sequence(8, "pair")
    regions, _ = run(frames)
    for found, truth in zip(regions, boxes[1:], strict=True):
        assert len(found) == 2
        for box in truth:
            assert max(iou(r.box_px, box) for r in found) > 0.5


def test_a_growing_rectangle_is_approaching():
    frames, boxes = sequence(10, "grow")
    regions, _ = run(frames)
    for found, (truth,) in zip(regions, boxes[1:], strict=True):
        assert len(found) == 1
        assert iou(found[0].box_px, truth) > 0.5
        assert found[0].approaching
        assert found[0].growth_per_s == pytest.approx(15 * 0.05 / 1.3, rel=0.5)  # 5 % of the size at t=1..9


@pytest.mark.parametrize("late_px", [0.0, 7.0], ids=["exact", "turn-read-2-deg-late"])
def test_an_object_filling_two_quadrants_is_found_when_the_camera_motion_is_known(late_px):
    """Its points outnumber the background's in two quadrants, so their homographies fit the object and call it
    background; with the camera's motion known (the homography of the background between frames, what a turn read
    from the IMU gives; or that turn read a little late, the whole background some pixels off), those homographies
    are left out."""
    frames, boxes = sequence(10, "big")
    blind, _ = run(frames)
    late = np.array([[1, 0, late_px], [0, 1, 0], [0, 0, 1.0]])
    path, told = MotionPath(), []
    for t, f in enumerate(frames):
        known = Ego(late @ np.linalg.inv(to_background(t)) @ to_background(t - 1), 0.0, 208.0) if t else None
        told.append(path.step(f, t * FRAME_NS, known))
    seen_blind = [
        any(iou(r.box_px, truth) > 0.5 for r in found) for found, (truth,) in zip(blind, boxes[1:], strict=True)
    ]
    assert sum(seen_blind) <= 2
    for found, (truth,) in zip(told[1:], boxes[1:], strict=True):
        assert max((iou(r.box_px, truth) for r in found), default=0.0) > 0.5
        assert all(iou(r.box_px, truth) > 0.3 for r in found)  # nothing on the background


def test_the_camera_turning_right_moves_the_far_background_left():
    k = np.array([[208.0, 0, 159.5], [0, 208.0, 119.5], [0, 0, 1]])
    level = rotation_homography(k, np.array([0.0, -1.0, 0.0]), 5.0)
    centre = cv2.perspectiveTransform(np.array([[[159.5, 119.5]]]), level).ravel()
    assert centre[0] == pytest.approx(159.5 - 208.0 * math.tan(math.radians(5.0)), abs=0.01)
    assert centre[1] == pytest.approx(119.5, abs=0.01)


def test_the_same_frames_give_the_same_regions():
    frames, _ = sequence(6, "pair")
    a, _ = run(frames)
    b, _ = run(frames)
    assert [[r.box_px for r in f] for f in a] == [[r.box_px for r in f] for f in b]


def test_a_gap_or_a_stamp_going_back_starts_again():
    frames, _ = sequence(4, "move")
    path = MotionPath()
    assert path.step(frames[0], 0) == []
    assert len(path.step(frames[1], FRAME_NS)) == 1
    assert path.step(frames[2], FRAME_NS) == []  # not after the previous frame
    assert path.step(frames[3], FRAME_NS + 10**9) == []  # a second later: too far to track across
    assert len(path.step(frames[2], 2 * FRAME_NS + 10**9)) == 1


@pytest.mark.parametrize(
    "frame",
    [np.zeros((240, 321), np.uint8), np.zeros((240, 320), np.float32), np.zeros((240, 320, 3), np.uint8)],
    ids=["size", "dtype", "colour"],
)
def test_a_wrong_frame_raises_one_line(frame):
    with pytest.raises(ValueError) as err:
        MotionPath().step(frame, 0)
    assert "\n" not in str(err.value) and "240x320 uint8" in str(err.value)


def region_at(x0: int, x1: int, approaching: bool) -> MovingRegion:
    return MovingRegion(
        box_px=(x0, 100, x1, 140),
        points_px=np.zeros((4, 2), np.float32),
        motion_px=(0.0, 0.0),
        growth=1.05 if approaching else 1.0,
        growth_per_s=0.75 if approaching else 0.0,
        approaching=approaching,
        stamp_ns=0,
    )


CAMERA = CameraBearings.from_hfov(W, 60.0)
# The belt (wayfinder.domain.rig): four 60-degree beams about -45, -15, 15 and 45 degrees.
BEAMS = [(-75.0, -15.0, 4.0), (-45.0, 15.0, 1.6), (-15.0, 45.0, math.inf), (15.0, 75.0, 3.0)]


def test_columns_to_bearings():
    assert CAMERA.bearing_deg(CAMERA.cx_px) == 0.0
    assert CAMERA.bearing_deg(W - 0.5) == pytest.approx(30.0)
    assert CAMERA.bearing_deg(-0.5) == pytest.approx(-30.0)


def test_range_from_the_beam_the_region_falls_in_and_urgency():
    centre, right, left = region_at(150, 170, True), region_at(280, 320, True), region_at(0, 30, False)
    ranged = assign_ranges([centre, right, left], BEAMS, CAMERA)
    assert [r.range_m for r in ranged] == [1.6, 3.0, 1.6]  # nearest echoing beam holding the bearing
    assert [r.from_sonar for r in ranged] == [True, True, True]
    assert ranged[0].bearing_deg == pytest.approx(0.0, abs=0.5)
    assert ranged[1].bearing_deg == pytest.approx(math.degrees(math.atan(140 / CAMERA.fx_px)))  # column 299.5
    assert [r.urgent for r in ranged] == [True, False, False]  # approaching within 2 m; 3 m; not approaching


def test_what_no_sensor_sees_is_at_5_m_and_never_urgent():
    region = region_at(150, 170, True)
    (alone,) = assign_ranges([region], [], CAMERA)
    assert (alone.range_m, alone.from_sonar, alone.urgent) == (DEFAULT_RANGE_M, False, False)
    # The head turned 60 degrees right: the centre column now looks into the right beam only.
    (turned,) = assign_ranges([region], BEAMS, CAMERA, camera_yaw_deg=60.0)
    assert turned.bearing_deg == pytest.approx(60.0, abs=0.5)
    assert turned.range_m == 3.0
    (silent,) = assign_ranges([region], [(-15.0, 45.0, math.inf)], CAMERA)
    assert (silent.range_m, silent.from_sonar) == (DEFAULT_RANGE_M, False)


@needs_shared("video/vtest.avi")
def test_walking_people_on_a_static_camera(capsys):
    """vtest.avi at 320x240: regions lie on moving pixels (those a background model learnt over the preceding
    frames calls foreground), inside the frame, in most frame pairs."""
    frames = vtest_frames(160, start=100)
    mog = cv2.createBackgroundSubtractorMOG2(history=100, varThreshold=25, detectShadows=False)
    moving = [cv2.dilate((mog.apply(f) > 0).astype(np.uint8), np.ones((5, 5), np.uint8)) for f in frames]
    path = MotionPath()
    counts, on_people = [], []
    for i, f in enumerate(frames):
        found = path.step(f, i * 100_000_000)
        if i < 100:
            continue
        counts.append(len(found))
        for r in found:
            x0, y0, x1, y1 = r.box_px
            assert 0 <= x0 < x1 <= W and 0 <= y0 < y1 <= H
            xy = r.points_px.astype(int)
            on_people.append(moving[i][xy[:, 1], xy[:, 0]].mean())
    with capsys.disabled():
        print(f"\nvtest: regions per frame {np.mean(counts):.2f}, frames with none {counts.count(0)}/{len(counts)}")
    assert sum(c > 0 for c in counts) >= 0.6 * len(counts)
    assert np.mean(np.array(on_people) > 0.5) >= 0.9


NEAR_PERSON_SHARE = 0.15


@needs_shared("osm/monaco.osm.pbf")
def test_simulator_walk_finds_the_people_and_little_else(capsys):
    """The helmet camera walking on a sidewalk (bob, nod, sway, turning) with one person crossing ahead and one
    coming toward the walker: regions on the people, hardly any on the static street."""
    frames, ids = sim_sequence(60)
    path = MotionPath()
    on_people = elsewhere = near_steps = elsewhere_near = 0
    for i, (f, truth) in enumerate(zip(frames, ids, strict=True)):
        # A person filling much of the frame moves many of a quadrant's points: that quadrant's homography then
        # fails and its background reads as moving (the seed's own limit for near objects). Counted apart.
        near = i and np.isin(truth, (1, 2)).mean() > NEAR_PERSON_SHARE
        near_steps += bool(near)
        for r in path.step(f, i * FRAME_NS):
            xy = r.points_px.astype(int)
            if np.bincount(truth[xy[:, 1], xy[:, 0]]).argmax() in (1, 2):
                on_people += 1
            elif near:
                elsewhere_near += 1
            else:
                elsewhere += 1
    far_steps = len(frames) - 1 - near_steps
    with capsys.disabled():
        print(
            f"\nsimulator: {on_people} regions on the people, {elsewhere} elsewhere in {far_steps} steps, "
            f"{elsewhere_near} elsewhere in {near_steps} steps with a person over {NEAR_PERSON_SHARE:.0%} of the frame"
        )
    assert on_people >= 10
    assert far_steps >= 15
    assert elsewhere <= 0.5 * far_steps
