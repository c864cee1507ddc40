"""Simulator frames with the truth of what is walkable, for scoring segmentation's walkable area.

Frames are rendered along a scenario's planned walk (no walker physics: the eye on the walk's line, at the rig's
height and pitch, facing along the walk), every `step_m`. The truth: pavement in the label image, and the road
pixels whose ground point (from the render's depth) lies in the world's crossing area (the label image calls a
crossing road, as CamVid does)."""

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


def sample(name: str, step_m: float = 4.0, start_m: float = 0.0, end_m: float | None = None) -> list[SimFrame]:
    world = build(scenarios.load(name))
    scene, camera = Scene(world), CameraModel(320, 240)
    frames = []
    try:
        for along in np.arange(start_m, end_m or world.walk.length_m - 1.0, step_m):
            frames.append(render(world, scene, camera, float(along)))
    finally:
        scene.close()
    return frames


def render(world: World, scene: Scene, camera: CameraModel, along_m: float) -> SimFrame:
    x, y = world.walk.point(along_m)
    fwd2, _ = world.walk.frame_at(along_m)
    head = HeadPose(x, y, HEIGHT_M, math.degrees(math.atan2(fwd2[0], fwd2[1])) % 360, PITCH_DEG)
    fwd, right, up = head.axes()
    eye = head.eye + np.array([0, 0, world.ground_z(x, y)])
    r = scene.render(eye, fwd, up, camera, with_labels=True)
    v, u = np.mgrid[0 : camera.height_px, 0 : camera.width_px]
    depth = np.where(np.isfinite(r.depth_m), r.depth_m, 0.0)
    ground = (
        eye
        + depth[..., None] * fwd
        + (depth * (u - camera.cx_px) / camera.fx_px)[..., None] * right
        - (depth * (v - camera.cy_px) / camera.fy_px)[..., None] * up
    )
    on_crossing = shapely.contains_xy(world.crossing_area, ground[..., 0], ground[..., 1])
    crossing = (r.labels == LABEL["road"]) & on_crossing & (depth > 0)
    walkable = (r.labels == LABEL["pavement"]) | crossing
    return SimFrame(
        r.rgb[..., ::-1].copy(), r.labels, walkable, crossing, world.surface(x, y), camera_intrinsics(camera)
    )
