"""Simulator frames with their label image and the truth of what is walkable: for scoring segmentation, and for
mixing renders into its training.

`sample` renders along a scenario's planned walk (no walker physics: the eye on the walk's line, at the rig's
height and pitch, facing along the walk), every `step_m`. `sample_varied` renders from poses drawn around the walk
(off its line, turned, pitched, higher or lower, movers somewhere on their course), as a head on a walking user sees
the street. The walkable truth: pavement in the label image, and the road pixels whose ground point (from the
render's depth) lies in the world's crossing area (the label image calls a crossing road, as CamVid does)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from services.sim import scenario as scenarios
from services.sim.scene import LABEL, CameraModel, Scene
from services.sim.sensors import HeadPose
from services.sim.world import World, build
from wayfinder.msgs import image_pb2

HEIGHT_M, PITCH_DEG = 1.7, 20.0
# Poses of `sample_varied`, around the walk: off its line, the head turned, tilted and rolled, users' heights.
LATERAL_M, YAW_DEG, PITCH_RANGE_DEG, HEIGHT_RANGE_M, ROLL_DEG = 1.5, 40.0, (8.0, 30.0), (1.5, 1.9), 4.0


@dataclass(frozen=True)
class SimFrame:
    bgr: np.ndarray  # HxWx3 uint8
    labels: np.ndarray  # HxW CamVid ids
    walkable: np.ndarray  # HxW bool, the truth
    crossing: np.ndarray  # HxW bool, crossing pixels of the truth
    surface: str  # where the eye stands: sidewalk, crossing, road, footway, ...
    intrinsics: image_pb2.CameraIntrinsics


def camera_intrinsics(c: CameraModel) -> image_pb2.CameraIntrinsics:
    return image_pb2.CameraIntrinsics(
        width_px=c.width_px, height_px=c.height_px, fx_px=c.fx_px, fy_px=c.fy_px, cx_px=c.cx_px, cy_px=c.cy_px
    )


def walk_heading_deg(world: World, along_m: float) -> float:
    fwd, _ = world.walk.frame_at(along_m)
    return math.degrees(math.atan2(fwd[0], fwd[1])) % 360


def sample(name: str, step_m: float = 4.0, start_m: float = 0.0, end_m: float | None = None) -> list[SimFrame]:
    world = build(scenarios.load(name))
    scene, camera = Scene(world), CameraModel(320, 240)
    frames = []
    try:
        for along in np.arange(start_m, end_m or world.walk.length_m - 1.0, step_m):
            x, y = world.walk.point(float(along))
            head = HeadPose(x, y, HEIGHT_M, walk_heading_deg(world, float(along)), PITCH_DEG)
            frames.append(render(world, scene, camera, head))
    finally:
        scene.close()
    return frames


def sample_varied(name: str, count: int, rng: np.random.Generator) -> list[SimFrame]:
    """`count` frames from poses drawn around the scenario's walk; only eyes over pedestrian surfaces or the road
    (never inside a building)."""
    world = build(scenarios.load(name))
    scene, camera = Scene(world), CameraModel(320, 240)
    frames: list[SimFrame] = []
    try:
        while len(frames) < count:
            along = float(rng.uniform(0.0, world.walk.length_m))
            _, right = world.walk.frame_at(along)
            x, y = np.array(world.walk.point(along)) + right * rng.uniform(-LATERAL_M, LATERAL_M)
            if world.surface(float(x), float(y)) in ("building", "drop", "ground"):
                continue
            for thing in world.things:
                if thing.moving and thing.speed_mps > 0:  # somewhere on its course, at a time of its own
                    thing.start_s = -float(rng.uniform(0.0, thing.travel_m / thing.speed_mps))
                    thing.advance(0.0)
            scene.move(world.things, 0.0)
            head = HeadPose(
                float(x),
                float(y),
                float(rng.uniform(*HEIGHT_RANGE_M)),
                (walk_heading_deg(world, along) + rng.uniform(-YAW_DEG, YAW_DEG)) % 360,
                float(rng.uniform(*PITCH_RANGE_DEG)),
                float(rng.uniform(-ROLL_DEG, ROLL_DEG)),
            )
            frames.append(render(world, scene, camera, head))
    finally:
        scene.close()
    return frames


def walkable_truth(
    world: World,
    eye: np.ndarray,
    head: HeadPose,
    camera: CameraModel,
    labels: np.ndarray,
    depth_m: np.ndarray,
    stride: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """(walkable, crossing) truth of a render seen from `eye`, at every `stride`-th pixel of each axis (sampled at
    the centre of each stride x stride cell): pavement, and the road pixels whose ground point lies on a crossing."""
    fwd, right, up = head.axes()
    half = (stride - 1) / 2
    rows = np.arange(camera.height_px // stride) * stride + int(half)
    cols = np.arange(camera.width_px // stride) * stride + int(half)
    labels, depth_m = labels[np.ix_(rows, cols)], depth_m[np.ix_(rows, cols)]
    v, u = np.meshgrid(rows + (half - int(half)), cols + (half - int(half)), indexing="ij")
    depth = np.where(np.isfinite(depth_m), depth_m, 0.0)
    ground = (
        eye
        + depth[..., None] * fwd
        + (depth * (u - camera.cx_px) / camera.fx_px)[..., None] * right
        - (depth * (v - camera.cy_px) / camera.fy_px)[..., None] * up
    )
    on_crossing = shapely.contains_xy(world.crossing_area, ground[..., 0], ground[..., 1])
    crossing = (labels == LABEL["road"]) & on_crossing & (depth > 0)
    return (labels == LABEL["pavement"]) | crossing, crossing


def render(world: World, scene: Scene, camera: CameraModel, head: HeadPose) -> SimFrame:
    fwd, _, up = head.axes()
    eye = head.eye + np.array([0, 0, world.ground_z(head.x_m, head.y_m)])
    r = scene.render(eye, fwd, up, camera, with_labels=True)
    walkable, crossing = walkable_truth(world, eye, head, camera, r.labels, r.depth_m)
    return SimFrame(
        r.rgb[..., ::-1].copy(),
        r.labels,
        walkable,
        crossing,
        world.surface(head.x_m, head.y_m),
        camera_intrinsics(camera),
    )
