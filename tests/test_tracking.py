"""SORT on boxes, world-frame ground tracks with the walker's motion taken out, and ranging boxes from stereo."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from services.detection.ground_tracks import (
    Fix,
    GroundFilter,
    Odometry,
    PointTracker,
    range_sigma_m,
    relative,
    steady_toward_walker_mps,
    toward_walker_mps,
)
from services.detection.ranging import StereoRanger, depth_from_image, place
from services.detection.sort import Sort, iou_matrix
from wayfinder.domain.images import FrameError, image_array
from wayfinder.domain.stereo import Intrinsics
from wayfinder.msgs import image_pb2

pytestmark = pytest.mark.unit

NS = 1_000_000_000
K = Intrinsics(228.0, 228.0, 160.0, 120.0, 0.12)


def test_iou_of_identical_disjoint_and_half_overlapping_boxes():
    a = np.array([[0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10]], float)
    b = np.array([[0, 0, 10, 10], [20, 20, 30, 30], [5, 0, 15, 10]], float)
    m = iou_matrix(a, b)
    assert m[0, 0] == pytest.approx(1.0)
    assert m[1, 1] == 0.0
    assert m[2, 2] == pytest.approx(50 / 150)


def test_sort_keeps_ids_of_two_crossing_boxes_and_confirms_after_three_hits():
    sort = Sort(max_age_frames=2, min_hits=3)
    ids_by_side: dict[str, set[int]] = {"left": set(), "right": set()}
    for f in range(12):
        left = [10 + 4 * f, 50, 50 + 4 * f, 130]  # moving right
        right = [200 - 4 * f, 60, 240 - 4 * f, 140]  # moving left, never overlapping much with `left`
        tracks = sort.step([left, right])
        for t in tracks:
            side = "left" if t.detection == 0 else "right"
            ids_by_side[side].add(t.track_id)
    assert len(ids_by_side["left"]) == 1 and len(ids_by_side["right"]) == 1
    assert ids_by_side["left"] != ids_by_side["right"]


def test_sort_coasts_through_a_missed_frame_then_drops_the_track():
    sort = Sort(max_age_frames=1, min_hits=1)
    box = [100, 100, 140, 180]
    first = sort.step([box])[0].track_id
    for _ in range(3):
        sort.step([box])
    assert sort.step([]) == []  # coasting: not reported
    assert sort.step([box])[0].track_id == first  # one missed frame: the same track
    sort.step([])
    sort.step([])
    assert sort.step([box])[0].track_id != first  # two missed frames > max_age: a new track


def test_a_standing_object_has_no_velocity_while_the_walker_walks_and_turns_its_head():
    odo = Odometry()
    tracker = PointTracker(odo)
    post = (3.0, 10.0)  # east, north of the start
    for i in range(40):
        t = i * NS // 10
        odo.motion(t, 1.0, 0.0)  # walking north at 1 m/s
        odo.heading(t, 30.0 * math.sin(i / 5))  # looking left and right
        wx, wy = odo.position_at(t)
        dx, dy = post[0] - wx, post[1] - wy
        bearing = math.degrees(math.atan2(dx, dy)) - odo.camera_heading_deg
        tracks = tracker.step([Fix(bearing, math.hypot(dx, dy), t, 0.05)], t)
    assert len(tracks) == 1
    assert tracks[0].filter.speed_mps < 0.2
    assert not tracks[0].moving
    rel = relative(odo, tracks[0].filter, 39 * NS // 10)
    assert rel.approaching  # the walker walks toward it
    assert rel.closest_m == pytest.approx(3.0, abs=0.3)


def test_a_car_from_the_left_is_moving_approaching_with_its_time_to_closest_approach():
    odo = Odometry()
    odo.heading(0, 0.0)
    odo.motion(0, 0.0, 0.0)  # standing at the kerb, facing north
    tracker = PointTracker(odo)
    for i in range(20):
        t = i * NS // 10
        car = (-30.0 + 10.0 * i / 10, 2.0)  # 10 m/s eastward, 2 m ahead
        bearing = math.degrees(math.atan2(car[0], car[1]))
        tracks = tracker.step([Fix(bearing, math.hypot(*car), t, 0.3)], t)
    (track,) = tracks
    assert track.moving
    assert track.filter.x[2] == pytest.approx(10.0, abs=1.0)
    rel = relative(odo, track.filter, 19 * NS // 10)
    assert rel.approaching
    assert rel.closest_s == pytest.approx(1.1, abs=0.2)  # 11 m left to go at 10 m/s
    assert rel.closest_m == pytest.approx(2.0, abs=0.5)
    assert rel.velocity_right_mps == pytest.approx(10.0, abs=1.0)


def _walk_toward(thing_at, misread_m: float, frames: int, seed: int = 0):
    """The walker walks north at 1 m/s; each 15 Hz frame a corridor fix of the thing at `thing_at(t_s)` (east,
    north), ranged with stereo noise (0.1 px at f B = 33 px m) and every 4th frame `misread_m` farther."""
    rng = np.random.default_rng(seed)
    odo = Odometry()
    tracker = PointTracker(odo, moves_by_fix=True)
    for i in range(frames):
        t = i * NS // 15
        odo.heading(t, 0.0)
        odo.motion(t, 1.0, 0.0)
        wx, wy = odo.position_at(t)
        tx, ty = thing_at(t / NS)
        r = math.hypot(tx - wx, ty - wy)
        r += rng.normal(0.0, r * r * 0.1 / 33.0) + (misread_m if i % 4 == 1 else 0.0)
        tracker.step([Fix(math.degrees(math.atan2(tx - wx, ty - wy)), r, t, range_sigma_m(r, 33.0))], t)
        yield odo, tracker, t


def test_a_thin_thing_read_a_pixel_off_now_and_then_is_not_coming_by_the_line_through_its_fixes():
    """A bollard at 5-6 m read 1.2 m far one frame in four (on straight_sidewalk: "obstacle approaching ahead, step
    right" for it). A straight line through its fixes does not fit them; a person coming at 1.4 m/s does."""
    filter_coming = False
    for odo, tracker, t in _walk_toward(lambda t_s: (0.0, 7.5), 1.2, 30):
        for track in tracker.tracks:
            steady = steady_toward_walker_mps(odo, track, t)
            assert steady is None or steady < 0.6
            filter_coming |= track.confirmed and toward_walker_mps(odo, track.filter, t) > 1.0
    assert filter_coming  # what the filter alone makes of it
    *_, (odo, tracker, t) = _walk_toward(lambda t_s: (0.0, 9.0 - 1.4 * t_s), 0.0, 20)
    (track,) = tracker.tracks
    assert steady_toward_walker_mps(odo, track, t) == pytest.approx(1.4, abs=0.3)


def test_a_departing_object_is_not_approaching():
    odo = Odometry()
    cov = np.eye(2) * 0.01
    f = GroundFilter(0.0, 5.0, cov, 0)
    for i in range(1, 10):
        f.update(0.0, 5.0 + 0.2 * i, cov, i * NS // 10)
    rel = relative(odo, f, 9 * NS // 10)
    assert not rel.approaching and rel.closest_s == 0.0


def _pair(disparity_px: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    texture = cv2.GaussianBlur((rng.random((240, 400)) * 255).astype(np.uint8), (3, 3), 0)
    shift = np.float32([[1, 0, -disparity_px], [0, 1, 0]])
    right = cv2.warpAffine(texture, shift, (400, 240), flags=cv2.INTER_LINEAR)
    return texture[:, 40:360], right[:, 40:360]


@pytest.mark.parametrize("disparity_px", [2.5, 5.0, 20.0])
def test_stereo_range_of_a_box_on_a_textured_plane(disparity_px):
    left, right = _pair(disparity_px)
    ranger = StereoRanger(K, 48)
    truth = K.fx * K.baseline_m / disparity_px
    assert ranger.forward_m((100, 50, 200, 200), left, right) == pytest.approx(truth, rel=0.05)


def test_a_box_at_the_left_edge_has_no_stereo_range_and_never_crashes():
    left, right = _pair(5.0)
    ranger = StereoRanger(K, 48)
    assert ranger.forward_m((0, 50, 40, 200), left, right) == 0.0
    assert ranger.forward_m((0, 0, 2, 2), left, right) == 0.0


def test_range_from_a_depth_image_is_the_median_of_the_lower_middle_not_the_centre():
    depth = np.full((240, 320), 9.0, np.float32)  # background seen through the middle of the box
    depth[150:200, 120:200] = 3.0  # the object's lower part
    assert depth_from_image((100, 60, 220, 210), depth) == pytest.approx(3.0)
    depth[:] = 0.0
    assert depth_from_image((100, 60, 220, 210), depth) == 0.0


def test_place_gives_bearing_range_and_size_from_the_calibration():
    p = place((160 + 228 - 10, 100, 160 + 228 + 10, 140), 4.0, K)  # centred 45 degrees right
    assert p.bearing_deg == pytest.approx(45.0)
    assert p.range_m == pytest.approx(4.0 * math.sqrt(2))
    assert p.width_m == pytest.approx(20 * 4.0 / 228)
    assert place((0, 0, 10, 10), 0.0, K).range_m == 0.0


def test_image_array_refuses_a_frame_of_the_wrong_size_or_format():
    img = image_pb2.Image(width_px=4, height_px=2, format=image_pb2.PIXEL_FORMAT_BGR8, data=bytes(24))
    assert image_array(img, image_pb2.PIXEL_FORMAT_BGR8).shape == (2, 4, 3)
    with pytest.raises(FrameError, match="has 23 bytes, expected 24"):
        image_array(image_pb2.Image(width_px=4, height_px=2, format=1, data=bytes(23)), image_pb2.PIXEL_FORMAT_BGR8)
    with pytest.raises(FrameError, match="expected PIXEL_FORMAT_BGR8"):
        image_array(image_pb2.Image(width_px=4, height_px=2, format=4, data=bytes(16)), image_pb2.PIXEL_FORMAT_BGR8)


def test_a_standing_object_whose_depth_bin_flips_between_sector_centres_is_not_moving():
    odo = Odometry()
    odo.heading(0, 0.0)
    odo.motion(0, 1.0, 0.0)  # walking toward it
    tracker = PointTracker(odo)
    for i in range(30):
        t = i * NS // 15
        fwd = 4.0 - i / 15
        bearing = -12.5 if (i // 3) % 2 else 12.5  # depth's sectors either side of 0: the centres jump
        tracks = tracker.step([Fix(bearing, fwd, t, 0.05, bearing_sigma_deg=8.0)], t)
    assert len(tracks) == 1
    assert not tracks[0].moving, tracks[0].filter.speed_mps


def test_regions_that_come_and_go_on_a_static_street_are_strung_into_no_moving_track():
    """Standing at a kerb: each frame, seed 004's path may find a spurious region anywhere 2-4 m ahead. The tracker
    strings some into tracks whose speed is real enough, but whose fixes no constant velocity explains."""
    odo = Odometry()
    odo.heading(0, 0.0)
    odo.motion(0, 0.0, 0.0)
    tracker = PointTracker(odo)
    rng = np.random.default_rng(3)
    moving, confirmed = 0, 0
    for i in range(300):  # 20 s at 15 frames a second
        t = i * NS // 15
        fixes = [Fix(float(rng.uniform(-20, 20)), float(rng.uniform(2.0, 4.0)), t, 0.05) for _ in range(2)]
        tracks = tracker.step(fixes, t)
        confirmed += len(tracks)
        moving += sum(tr.moving for tr in tracks)
    assert confirmed > 0  # the tracker is fooled that far ...
    assert moving == 0  # ... and no further


def test_a_frame_is_placed_with_the_heading_at_its_capture_while_the_head_turns():
    """Scanning at 60 deg/s, headings at 20 Hz arrive 100 ms ahead of the frame being placed: the newest one would
    put a post 3 m ahead 6 degrees (0.3 m) off."""
    odo = Odometry()
    odo.motion(0, 0.0, 0.0)
    tracker = PointTracker(odo)
    sent = 0
    for i in range(40):
        t = i * NS // 15
        while sent * NS // 20 <= t + NS // 10:
            odo.heading(sent * NS // 20, (-80.0 + 60.0 * sent / 20) % 360)  # through north, wrapping at 360
            sent += 1
        facing = -80.0 + 60.0 * t / NS
        tracks = tracker.step([Fix(-facing, 3.0, t, 0.05)], t)  # the post, due north
    (track,) = tracks
    assert track.filter.x[:2] == pytest.approx([0.0, 3.0], abs=0.05)
    assert not track.moving


def test_a_moving_regions_nearest_part_is_its_column_of_largest_disparity():
    """A box over a far plane (5 px) with a near object (20 px) in its right quarter: its nearest part is that
    object's column and depth, not the box centre at the plane's."""
    left, right = _pair(5.0)
    near_left, near_right = _pair(20.0)
    left[:, 170:200], right[:, 150:180] = near_left[:, 170:200], near_right[:, 150:180]
    ranger = StereoRanger(K, 48)
    column, forward = ranger.nearest((100, 50, 200, 200), left, right)
    assert 168 <= column <= 200
    assert forward == pytest.approx(K.fx * K.baseline_m / 20.0, rel=0.1)
    assert ranger.forward_m((100, 50, 200, 200), left, right) == pytest.approx(K.fx * K.baseline_m / 5.0, rel=0.1)
    assert ranger.nearest((0, 0, 2, 2), left, right) == (1.0, 0.0)
