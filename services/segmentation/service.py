"""The segmentation service: moves frames, depth's ground plane, the route's bearing and the heading into the
pipeline and the walkable area onto the bus. Frames are latest-wins: a slow network drops frames, never lags; and at
most `rate_hz` of them a second are segmented (by their capture stamps), the rest skipped unread."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Literal

import cv2
from pydantic import Field

from services.segmentation.model import ModelError, load_segmenter
from services.segmentation.pipeline import (
    FrameSizeError,
    Pipeline,
    PipelineConfig,
    color_image,
    rgbd_color,
    stereo_left,
)
from services.segmentation.walkable import WalkableConfig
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
    model: Path = REPO_ROOT / "models" / "segmentation" / "fast_scnn_camvid.onnx"
    intra_op_threads: int = Field(1, ge=1, le=8)  # one: depth's matcher keeps the other core
    cuda: bool = False  # onnxruntime's CUDA provider first, where it has one
    probability_min: float = Field(0.5, ge=0, lt=1)
    opening_px: int = Field(5, ge=1, le=31)
    clear_m: float = Field(4.0, gt=0, le=20)
    max_range_m: float = Field(10.0, gt=1, le=30)
    # Frames segmented per second at most (by capture stamp; the rest are skipped): the registry's rate.
    rate_hz: float = Field(float(registry.topic("segmentation.walkable").rate_hz), gt=0, le=60)
    camera_height_m: float = Field(1.7, gt=0.3, le=2.5)  # until depth's plane arrives, as depth's
    mount_pitch_deg: float = Field(20.0, ge=-10, le=60)


def main(service: Service, settings: Settings) -> None:
    try:
        segmenter = load_segmenter(settings.model, settings.intra_op_threads, settings.cuda)
    except ModelError as exc:
        raise StartupError(str(exc)) from None
    cv2.setNumThreads(1)  # depth and detection need the other core
    walkable = WalkableConfig(
        probability_min=settings.probability_min,
        opening_px=settings.opening_px,
        clear_m=settings.clear_m,
        max_range_m=settings.max_range_m,
    )
    pipeline = Pipeline(segmenter, PipelineConfig(walkable, settings.camera_height_m, settings.mount_pitch_deg))
    pub = service.publisher(registry.topic("segmentation.walkable"))
    lock = threading.Lock()  # frames and the other inputs arrive on different threads
    frame_ms = service.latency("frame_ms")
    images: dict[str, Callable[[Any], tuple[image_pb2.Image, image_pb2.CameraIntrinsics]]] = {
        "stereo": stereo_left,
        "rgbd": rgbd_color,
        "color": color_image,
    }
    image_of = images[settings.input]
    interval_ns = int(1e9 / settings.rate_hz)
    last_ns = [-interval_ns]

    def on_frame(frame: Frame) -> None:
        started = time.perf_counter()
        stamp_ns = frame.header.stamp_ns
        if 0 <= stamp_ns - last_ns[0] < interval_ns:
            return
        try:
            image, intrinsics = image_of(frame)
            with lock:
                result = pipeline.frame(image, stamp_ns, intrinsics)
                msg = pipeline.message(result, stamp_ns)
        except FrameSizeError as exc:
            service.errors.add("frame_size")
            log.warning("frame of the wrong size: %s", exc)
            return
        except FrameError as exc:
            service.errors.add("bad_frame")
            log.warning("bad frame: %s", exc)
            return
        last_ns[0] = stamp_ns
        frame_ms.observe_ms((time.perf_counter() - started) * 1e3)
        pub.put(msg)

    frames = LatestWorker("segmentation_frames", on_frame)

    def on_grid(msg: perception_pb2.ObstacleGrid) -> None:
        with lock:
            pipeline.depth_grid(msg)

    def on_guidance(msg: navigation_pb2.GuidanceState) -> None:
        with lock:
            pipeline.guidance(msg)

    def on_heading(msg: sensors_pb2.Heading) -> None:
        with lock:
            pipeline.heading(msg)

    topic = {"stereo": "camera.stereo", "rgbd": "camera.rgbd", "color": "camera.color"}[settings.input]
    service.subscribe(registry.topic(topic), frames.offer)
    service.subscribe(registry.topic("depth.grid"), on_grid, required=False)
    service.subscribe(registry.topic("routing.guidance"), on_guidance, required=False)
    service.subscribe(registry.topic("localization.heading"), on_heading, required=False)
    service.ready()
    wait_stopped(service.stop)
    frames.close()
