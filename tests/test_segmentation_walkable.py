"""Seed 001's walkable area (services/segmentation): zebra crossings by their stripes on CamVid frames and on the
simulator's crossings, the region reachable from the feet, the ground projection, the polar ranges and the
rectified bearing; the trained network on real CamVid val frames; its model checks; the pipeline's inputs."""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from services.detection.camvid_crops import split_frames
from services.segmentation.crossings import crossing_mask
from services.segmentation.labels import CLASS_NAMES, PAVEMENT, POLE, ROAD, confusion, iou_per_class
from services.segmentation.model import INPUT_HW, ModelError, Segmenter, load_segmenter
from services.segmentation.pipeline import FrameSizeError, Pipeline
from services.segmentation.walkable import analyse, nearest_region, rectify
from services.sim import scenario as scenarios
from services.sim.label_frames import HEIGHT_M, PITCH_DEG, SimFrame, sample, walk_heading_deg, walkable_truth
from services.sim.scene import CameraModel, Scene
from services.sim.segmentation_score import SegmentationScore
from services.sim.sensors import HeadPose
from services.sim.world import build
from tests.helpers import SHARED_DATA, needs_shared
from wayfinder.domain.ground_plane import Camera, GroundPlane, PolarSamples, ground_to_pixels
from wayfinder.domain.images import fill_bgr
from wayfinder.msgs import image_pb2, navigation_pb2, perception_pb2, sensors_pb2
from wayfinder.settings import REPO_ROOT

pytestmark = pytest.mark.unit

MODEL = REPO_ROOT / "models" / "segmentation" / "fast_scnn_camvid.onnx"
CAMVID = SHARED_DATA / "camvid"
SIM_CAMERA = Camera(207.8, 207.8, 159.5, 119.5, 320, 240)  # the simulator's 60 degree vertical view at 320x240
LEVEL = GroundPlane.level(1.7, 20.0)


def camvid(split: str, name: str) -> tuple[np.ndarray, np.ndarray]:
    """A CamVid frame and its labels at the network's 320x240."""
    w, h = INPUT_HW[1], INPUT_HW[0]
    bgr = cv2.resize(cv2.imread(str(CAMVID / split / name)), (w, h), interpolation=cv2.INTER_AREA)
    labels = cv2.imread(str(CAMVID / f"{split}annot" / name), cv2.IMREAD_UNCHANGED)
    return bgr, cv2.resize(labels, (w, h), interpolation=cv2.INTER_NEAREST)


@pytest.fixture(scope="module")
def segmenter() -> Segmenter:
    return load_segmenter(MODEL)


@pytest.fixture(scope="module")
def sim_crossing() -> list[SimFrame]:
    """Esplanadi's marked crossing in the simulator: from the kerb's approach to the far side."""
    return sample("helsinki_esplanadi_crossing", step_m=3.0, start_m=45.0, end_m=62.0)


@needs_shared("camvid/train/0006R0_f03570.png")
def test_a_zebra_crossing_on_camvid_is_found_by_its_stripes_and_road_markings_are_not_one():
    bgr, labels = camvid("train", "0006R0_f03570.png")
    found = crossing_mask(bgr, labels == ROAD)
    ys, xs = np.nonzero(found)
    assert found.sum() > 1000
    # The zebra lies across the road ahead, right of the middle, below the horizon (rows 150-176 at 320x240).
    assert 140 < ys.mean() < 185 and 150 < xs.mean() < 260 and ys.min() > 130
    for split, name in [("train", "0006R0_f03480.png"), ("val", "0016E5_07959.png"), ("val", "0016E5_08085.png")]:
        bgr, labels = camvid(split, name)  # hatching and parking bays; lane lines, arrows and a cycle lane
        assert crossing_mask(bgr, labels == ROAD).sum() == 0, name


@needs_shared("osm/helsinki.osm.pbf")
def test_the_simulators_crossing_is_found_and_walkable_matches_the_truth(sim_crossing: list[SimFrame]):
    hit = union = 0
    for f in sim_crossing:
        w = analyse(f.bgr, f.labels, np.ones(f.labels.shape, np.float32), SIM_CAMERA, LEVEL)
        hit += int((w.walkable & f.walkable).sum())
        union += int((w.walkable | f.walkable).sum())
        if f.crossing.sum() > 5000:  # the crossing near: most of it found
            assert (w.crossing & f.crossing).sum() > 0.6 * f.crossing.sum()
        assert (w.crossing & ~f.crossing).sum() < 0.05 * max(int(w.crossing.sum()), 1)
    assert hit / union >= 0.85
    on_it = [f for f in sim_crossing if f.surface == "crossing"]
    assert on_it
    for f in on_it:  # the walker on the crossing stands on a pedestrian surface, and the crossing is in view
        w = analyse(f.bgr, f.labels, np.ones(f.labels.shape, np.float32), SIM_CAMERA, LEVEL)
        assert w.on_pedestrian_surface and w.crossing_in_view


def test_only_the_cluster_under_the_feet_is_the_region():
    mask = np.zeros((60, 80), bool)
    mask[30:, 30:50] = True  # under the feet
    mask[40:, 0:10] = True  # touching the bottom too, further from the centre
    mask[5:20, 60:75] = True  # across the road: not touching the bottom
    region = nearest_region(mask)
    assert region[59, 40] and not region[59, 5] and not region[10, 70]
    assert not nearest_region(np.zeros((60, 80), bool)).any()


def test_ground_points_project_where_the_camera_sees_them():
    # The bottom row of a 60 degree view pitched 20 degrees down, 1.7 m up, sees the ground 1.7 / tan(50) ahead.
    near_m = 1.7 / math.tan(math.radians(50.0))
    u, v, inside = ground_to_pixels(SIM_CAMERA, LEVEL, np.array([near_m + 0.01, 5.0, 0.5]), np.array([0.0, 1.0, 0.0]))
    assert inside.tolist() == [True, True, False]
    assert v[0] == 239 and u[0] == 160
    assert u[1] > 160  # to the right
    # Tilted: a plane with a roll sees a point on its right nearer the bottom than the same on its left.
    roll = math.radians(5.0)
    n = LEVEL.normal
    tilted = GroundPlane(
        (n[0] * math.cos(roll) - n[1] * math.sin(roll), n[0] * math.sin(roll) + n[1] * math.cos(roll), n[2]), 1.7
    )
    _, v2, _ = ground_to_pixels(SIM_CAMERA, tilted, np.array([3.0, 3.0]), np.array([-1.0, 1.0]))
    assert v2[0] != v2[1]


def level_ground(h: int = 240, w: int = 320) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per pixel of the simulator's camera over LEVEL: whether it sees the ground, and where (forward, right m)."""
    rows, cols = np.mgrid[0:h, 0:w]
    c = SIM_CAMERA
    rays = np.stack([(cols - c.cx_px) / c.fx_px, (rows - c.cy_px) / c.fy_px, np.ones((h, w))], axis=-1)
    n = np.asarray(LEVEL.normal)
    down = rays @ n < 0
    points = rays * np.where(down, -LEVEL.height_m / np.where(down, rays @ n, -1.0), 0.0)[..., None]
    forward_axis, right_axis = LEVEL.axes()
    return down, points @ forward_axis, points @ right_axis


def test_polar_ranges_end_at_the_kerb_and_the_rectified_bearing_stays_on_the_sidewalk():
    # A sidewalk 2 m wide to the right of the walker (the road beyond 1 m to the right), built on the ground.
    samples = PolarSamples.of(SIM_CAMERA, LEVEL, 5.0, 0.25, 10.0)
    h, w = 240, 320
    down, forward, right = level_ground()
    labels = np.where(down & (right < 1.0), PAVEMENT, ROAD).astype(np.uint8)
    pole_deg = np.degrees(np.arctan2(-1.0, 3.0))  # a pole 3 m ahead, 1 m left: it hides what lies behind its foot
    behind = ~down | (forward > 3.0)
    labels[behind & (np.abs(np.degrees(np.arctan2(right, np.maximum(forward, 1e-3))) - pole_deg) < 3.0)] = POLE
    bgr = np.full((h, w, 3), 90, np.uint8)
    result = analyse(bgr, labels, np.ones((h, w), np.float32), SIM_CAMERA, LEVEL, route_bearing_deg=20.0)
    # What each ray's walkable surface ends at: the pole where it stands, the road to the right.
    at_pole = int(np.argmin(np.abs(result.bearings_deg - pole_deg)))
    assert result.end_labels[at_pole] == POLE and 2.8 < result.ranges_m[at_pole] < 3.5
    assert result.end_labels[np.argmin(np.abs(result.bearings_deg - 20.0))] == ROAD
    assert result.range_at(0.0) >= 9.5  # straight on along the sidewalk
    at_20 = result.range_at(20.0)
    assert 1.0 / math.sin(math.radians(20)) * 0.8 < at_20 < 1.0 / math.sin(math.radians(20)) * 1.25
    assert result.rectified_bearing_deg < 20.0 and result.range_at(result.rectified_bearing_deg) >= 4.0
    # A ray's width of margin: the neighbour toward the kerb is clear too, not the kerb's very edge.
    assert result.range_at(result.rectified_bearing_deg + 5.0) >= 4.0
    assert result.on_pedestrian_surface and not result.crossing_in_view
    assert 0 < result.road_edge_range_m < 4 and result.road_edge_bearing_deg > 0
    assert rectify(samples.bearings_deg, np.zeros(len(samples.bearings_deg)), 10.0, 4.0) == 10.0  # nothing clear
    assert rectify(samples.bearings_deg, np.full(len(samples.bearings_deg), 9.0), 80.0, 4.0) == 80.0  # not in view


@pytest.mark.parametrize(
    ("road", "expected_m"),
    [
        (lambda f, r: r > 0.45, None),  # alongside, 0.45 m right: inside the corridor's edge
        (lambda f, r: r > 1.12 - 0.21 * f, None),  # 1.1 m to the side, the head turned 12 degrees toward it
        (lambda f, r: f > 2.5, 2.5),  # across the way
        (lambda f, r: r > 0.8 - 0.2 * f, 4.0),  # met at an angle: under the feet 4 m on
    ],
)
def test_road_ahead_is_a_road_across_the_way_not_one_alongside(road, expected_m):
    # straight_sidewalk: "road ahead, 3 metres" with the road 1.1 m to the side, walking along it (issue 16)
    down, forward, right = level_ground()
    labels = np.where(down, np.where(road(forward, right), ROAD, PAVEMENT), 0).astype(np.uint8)
    result = analyse(np.full((240, 320, 3), 90, np.uint8), labels, np.ones((240, 320), np.float32), SIM_CAMERA, LEVEL)
    if expected_m is None:
        assert result.road_ahead_range_m == 0
    else:
        assert result.road_ahead_range_m == pytest.approx(expected_m, abs=0.3)


@needs_shared("camvid/val.txt")
def test_the_network_tells_road_from_pavement_on_real_val_frames(segmenter: Segmenter):
    matrix = np.zeros((11, 11), np.int64)
    for image, _ in split_frames(CAMVID, "val")[::10]:
        bgr, labels = camvid("val", image.name)
        matrix += confusion(labels, segmenter.segment(bgr).labels)
    iou = iou_per_class(matrix)
    assert iou[ROAD] >= 0.9 and iou[PAVEMENT] >= 0.7, iou


@needs_shared("camvid/val/0016E5_07959.png")
def test_on_a_real_sidewalk_the_walker_is_on_pavement_and_the_road_is_to_one_side(segmenter: Segmenter):
    # Val frames are from the road: the pavement on the left is not under the camera, so nothing is reachable.
    bgr, _ = camvid("val", "0016E5_07959.png")
    seg = segmenter.segment(bgr)
    result = analyse(bgr, seg.labels, seg.probability, SIM_CAMERA, LEVEL)
    assert not result.on_pedestrian_surface
    assert result.road_ahead_range_m > 0
    assert (seg.labels == PAVEMENT).sum() > 2000


@pytest.mark.parametrize("content", [None, b"not an onnx model"])
def test_a_missing_or_corrupt_model_is_one_line_naming_the_file(tmp_path: Path, content: bytes | None):
    path = tmp_path / "segmentation.onnx"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(ModelError) as err:
        load_segmenter(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def test_the_pipeline_takes_depths_plane_while_fresh_and_the_route_relative_to_the_heading(segmenter: Segmenter):
    pipeline = Pipeline(segmenter)
    grid = perception_pb2.ObstacleGrid()
    grid.header.stamp_ns = 1_000_000_000
    g = grid.ground
    g.normal_x, g.normal_y, g.normal_z = LEVEL.normal
    g.camera_height_m, g.valid = 1.5, True
    pipeline.depth_grid(grid)
    plane, from_depth = pipeline.plane(1_500_000_000)
    assert from_depth and plane.height_m == 1.5
    plane, from_depth = pipeline.plane(3_000_000_000)  # 2 s later: the configured height and pitch
    assert not from_depth and plane.height_m == 1.7
    assert pipeline.route_bearing_deg(1) == 0.0  # no route: straight on
    state = navigation_pb2.GuidanceState(bearing_to_waypoint_deg=350.0, relative_bearing_deg=-5.0)
    state.header.stamp_ns = 1_000_000_000
    pipeline.guidance(state)
    assert pipeline.route_bearing_deg(1_000_000_000) == -5.0  # no heading yet: routing's own relative bearing
    pipeline.heading(sensors_pb2.Heading(heading_deg=20.0))
    assert pipeline.route_bearing_deg(1_000_000_000) == -30.0
    assert pipeline.route_bearing_deg(9_000_000_000) == 0.0  # stale route


@needs_shared("camvid/val/0016E5_07959.png")
def test_a_frame_message_carries_the_rays_and_a_wrong_aspect_is_refused(segmenter: Segmenter):
    pipeline = Pipeline(segmenter)
    bgr = cv2.imread(str(CAMVID / "val" / "0016E5_07959.png"))
    k = image_pb2.CameraIntrinsics(width_px=480, height_px=360, fx_px=430.0, fy_px=430.0, cx_px=240, cy_px=180)
    image = fill_bgr(image_pb2.Image(), bgr, "left", k)
    result = pipeline.frame(image, 7, k)
    msg = pipeline.message(result, 7)
    assert msg.header.stamp_ns == 7 and len(msg.rays) >= 9 and not msg.plane_from_depth
    assert {r.end_class for r in msg.rays} <= {"", *CLASS_NAMES}
    mask = np.frombuffer(msg.walkable_mask, np.uint8).reshape(msg.mask_height_px, msg.mask_width_px)
    assert mask.shape == (INPUT_HW[0] // 4, INPUT_HW[1] // 4)
    assert mask.mean() == pytest.approx(result.walkable.mean(), abs=0.02) and 0.05 < mask.mean() < 0.6
    square = fill_bgr(image_pb2.Image(), bgr[:, :360].copy(), "left", k)
    with pytest.raises(FrameSizeError):
        pipeline.frame(square, 8, k)


@needs_shared("osm/helsinki.osm.pbf")
def test_the_evaluation_scores_each_frames_mask_against_its_truth_at_a_quarter_size():
    world = build(scenarios.load("helsinki_esplanadi_crossing"))
    scene, camera = Scene(world), CameraModel(320, 240)
    try:
        x, y = world.walk.point(50.0)
        head = HeadPose(x, y, HEIGHT_M, walk_heading_deg(world, 50.0), PITCH_DEG)
        eye = head.eye + np.array([0, 0, world.ground_z(x, y)])
        r = scene.render(eye, *head.axes()[::2], camera)
    finally:
        scene.close()
    full, crossing = walkable_truth(world, eye, head, camera, r.labels, r.depth_m)
    quarter, _ = walkable_truth(world, eye, head, camera, r.labels, r.depth_m, stride=4)
    assert quarter.shape == (60, 80) and crossing.any()
    assert np.mean(quarter == full[1::4, 1::4]) > 0.99
    score = SegmentationScore()
    score.frame(10, quarter, True, 1.0)
    score.frame(20, quarter, True, 1.1)
    half = quarter.copy()
    half[:, :40] = False
    for stamp, mask in ((10, quarter), (20, half), (30, quarter)):  # 30: no frame of that stamp
        score.area(
            perception_pb2.WalkableArea(
                mask_width_px=80, mask_height_px=60, walkable_mask=mask.astype(np.uint8).tobytes(),
                on_pedestrian_surface=True, header={"stamp_ns": stamp},
            )
        )  # fmt: skip
    report = score.report()
    assert report is not None and report["frames"] == 2 and report["unmatched"] == 1
    assert report["walkable_iou_mean"] == pytest.approx((1 + half.sum() / quarter.sum()) / 2, abs=1e-3)
    assert report["frames_at_floor"] == 0.5 and report["on_pedestrian_surface_right"] == 1.0
