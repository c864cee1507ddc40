"""The detection service: moves frames, depth's obstacles and the walker's motion into the pipeline and its
obstacle list onto the bus. Frames are latest-wins (a slow detector drops frames, never lags); the list is
published after every frame and every depth obstacle list, so a moving track is as fresh as depth."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import cv2
from pydantic import Field

from services.detection.detector import ModelError, load_detector
from services.detection.pipeline import Config, Perception, Seen
from wayfinder import registry
from wayfinder.domain.images import FrameError
from wayfinder.latest import LatestWorker
from wayfinder.msgs import image_pb2, navigation_pb2, perception_pb2, sensors_pb2
from wayfinder.service import Service, StartupError, wait_stopped
from wayfinder.settings import REPO_ROOT, StrictModel

log = logging.getLogger(__name__)
Frame = image_pb2.StereoPair | image_pb2.DepthFrame | image_pb2.Image


class Settings(StrictModel):
    input: Literal["stereo", "rgbd", "color"] = "stereo"
    model: Path = REPO_ROOT / "models" / "nanodet_g" / "nanodet_g.onnx"
    # Off: class-agnostic tracks only (the simulator's plain shapes are nothing a COCO detector knows).
    detect_objects: bool = True
    input_size_px: int = Field(320, ge=160, le=640)
    intra_op_threads: int = Field(1, ge=1, le=8)  # one: depth's matcher keeps the other core
    score_min: float = Field(0.35, gt=0, lt=1)
    nearest_m: float = Field(0.5, ge=0.2, le=3.0)  # the box strips' disparity range sees this near, as depth's
    motion_path: bool = True  # seed 004's moving regions (any texture, any class), ranged and tracked
    depth_tracks: bool = False  # depth's bins tracked as objects (a bin is not one: see pipeline.Config)
    mount_pitch_deg: float = Field(20.0, ge=-10, le=60)  # the camera's tilt on the helmet, as depth's
    still_movers: bool = True  # far movers while the user stands (a car 30 m off at a kerb), ranged on the ground
    camera_height_m: float = Field(1.7, gt=0.3, le=2.5)  # the camera above the ground, as depth's first guess
    corridor: bool = True  # what stands in the walking corridor beyond depth's grid, tracked (stereo only)
    view: bool = True  # compact groups standing across the view, tracked (stereo only)


def main(service: Service, settings: Settings) -> None:
    detector = None
    if settings.detect_objects:
        try:
            detector = load_detector(settings.model, settings.input_size_px, settings.intra_op_threads)
        except ModelError as exc:
            raise StartupError(str(exc)) from None
    cv2.setNumThreads(1)  # OpenCV's second thread costs more than it gives here, and depth needs the other core
    config = Config(
        settings.score_min,
        settings.nearest_m,
        motion_path=settings.motion_path,
        depth_tracks=settings.depth_tracks,
        mount_pitch_deg=settings.mount_pitch_deg,
        still_movers=settings.still_movers,
        camera_height_m=settings.camera_height_m,
        corridor=settings.corridor,
        view=settings.view,
    )
    perception = Perception(config, detector)
    pub = service.publisher(registry.topic("detection.obstacles"))
    lock = threading.Lock()  # frames, depth lists and motion arrive on different threads
    frame_ms = service.latency("frame_ms")
    # Each takes the message of the topic subscribed for its input below.
    measures: dict[str, Callable[[Any], Seen]] = {
        "stereo": perception.stereo,
        "rgbd": perception.rgbd,
        "color": perception.color,
    }
    measure = measures[settings.input]

    def publish(stamp_ns: int) -> None:
        with lock:
            msg = perception.obstacles(stamp_ns)
        pub.put(msg)

    def on_frame(frame: Frame) -> None:
        started = time.perf_counter()
        try:
            seen = measure(frame)
        except FrameError as exc:
            service.errors.add("bad_frame")
            log.warning("bad frame: %s", exc)
            return
        with lock:
            perception.track(seen)
        frame_ms.observe_ms((time.perf_counter() - started) * 1e3)
        publish(frame.header.stamp_ns)

    frames = LatestWorker("detection_frames", on_frame)

    def on_depth(msg: perception_pb2.ObstacleList) -> None:
        with lock:
            perception.depth_obstacles(msg)
        publish(msg.header.stamp_ns)

    def on_heading(msg: sensors_pb2.Heading) -> None:
        with lock:
            perception.heading(msg)

    def on_pose(msg: navigation_pb2.Pose) -> None:
        with lock:
            perception.pose(msg)

    topic = {"stereo": "camera.stereo", "rgbd": "camera.rgbd", "color": "camera.color"}[settings.input]
    service.subscribe(registry.topic(topic), frames.offer)
    if settings.depth_tracks:
        service.subscribe(registry.topic("depth.obstacles"), on_depth, required=False)
    service.subscribe(registry.topic("localization.heading"), on_heading, required=False)
    service.subscribe(registry.topic("localization.pose"), on_pose, required=False)
    service.ready()
    wait_stopped(service.stop)
    frames.close()
