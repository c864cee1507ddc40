"""The helmet camera: mono, stereo (side-by-side or two cameras, rectified with a calibration) or
RGB-D, published latest-wins, with a small JPEG preview for the dashboard."""

from __future__ import annotations

import logging
import time
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from services.camera.calibration import CalibrationError, Rectifier, StereoCalibration
from services.camera.sources import (
    BadFrame,
    FolderSource,
    Pacer,
    Pair,
    RealSense,
    SideBySide,
    Source,
    SourceLost,
    VideoSource,
)
from wayfinder import registry
from wayfinder.backoff import Backoff
from wayfinder.domain.frames import CAMERA, depth_frame, stereo_pair
from wayfinder.domain.images import fill_bgr, jpeg_preview
from wayfinder.msgs import image_pb2
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)
REOPEN_INITIAL_S, REOPEN_MAX_S = 0.2, 2.0
# What a frame from a source becomes: a colour image, a stereo pair, or colour with depth.
Frame = image_pb2.Image | image_pb2.StereoPair | image_pb2.DepthFrame


class Settings(StrictModel):
    source: Literal["device", "file", "folder", "realsense"] = "device"
    uri: str = "0"  # device index or /dev/videoN, a video file, an image folder
    # mono: one image; side_by_side: left and right halves of one frame; pair: uri and right_uri.
    layout: Literal["mono", "side_by_side", "pair"] = "mono"
    right_uri: str = "1"
    calibration: Path | None = None  # from `wayfinder calibrate-stereo`; required for stereo
    width_px: int = Field(640, ge=16, le=4096)
    height_px: int = Field(480, ge=16, le=4096)
    rate_hz: float = Field(15.0, gt=0, le=120)
    loop: bool = True  # files and folders start over at their end
    preview_hz: float = Field(2.0, ge=0, le=30)
    preview_width_px: int = Field(320, ge=32, le=1280)

    @model_validator(mode="after")
    def _stereo_needs_calibration(self) -> Settings:
        if self.layout != "mono" and self.calibration is None:
            raise ValueError(f"layout {self.layout} needs a calibration file (wayfinder calibrate-stereo)")
        if self.calibration is not None and not self.calibration.is_file():
            raise ValueError(f"calibration file {self.calibration} not found")
        if self.source == "realsense" and self.layout != "mono":
            raise ValueError("a RealSense gives colour and depth: use layout mono")
        return self


def open_source(s: Settings) -> Source:
    def one(uri: str) -> Source:
        if s.source == "folder":
            return FolderSource(uri, s.loop)
        return VideoSource(uri, s.source == "file", s.width_px, s.height_px, s.rate_hz, s.loop)

    if s.source == "realsense":
        return RealSense(s.width_px, s.height_px, s.rate_hz)
    if s.layout == "side_by_side":
        return SideBySide(one(s.uri))
    if s.layout == "pair":
        return Pair(one(s.uri), one(s.right_uri))
    return one(s.uri)


class Framer:
    """Pure: raw images from a source into the messages to publish."""

    def __init__(self, settings: Settings, rectifier: Rectifier | None) -> None:
        self.settings, self.rectifier = settings, rectifier
        self.intrinsics: image_pb2.CameraIntrinsics | None = None
        if rectifier is not None:
            p = rectifier.p1
            self.intrinsics = image_pb2.CameraIntrinsics(
                width_px=rectifier.size[0],
                height_px=rectifier.size[1],
                fx_px=p[0, 0],
                fy_px=p[1, 1],
                cx_px=p[0, 2],
                cy_px=p[1, 2],
                baseline_m=rectifier.baseline_m,
            )

    def messages(self, images: list[np.ndarray], source: Source) -> tuple[str, Frame, np.ndarray]:
        """(registry topic name, message, the image to preview)."""
        if isinstance(source, RealSense):
            color, depth = images
            fx, fy, cx, cy = source.intrinsics
            k = image_pb2.CameraIntrinsics(
                width_px=color.shape[1], height_px=color.shape[0], fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy
            )
            rgbd = depth_frame(depth, color, k, depth_scale_m=source.depth_scale_m, min_range_m=0.2, max_range_m=10.0)
            return "camera.rgbd", rgbd, color
        if len(images) == 1:
            return "camera.color", fill_bgr(image_pb2.Image(), images[0], CAMERA), images[0]
        left, right = images
        if self.rectifier is not None:
            size = self.rectifier.size
            if (left.shape[1], left.shape[0]) != size:
                raise BadFrame(f"frame {left.shape[1]}x{left.shape[0]} but calibrated for {size[0]}x{size[1]}")
            left, right = self.rectifier.rectify(left, right)
        return "camera.stereo", stereo_pair(left, right, self.intrinsics), left


def _open_with_backoff(service: Service, settings: Settings) -> Source | None:
    backoff = Backoff(REOPEN_INITIAL_S, REOPEN_MAX_S)
    while not service.stop.is_set():
        try:
            source = open_source(settings)
        except SourceLost as exc:
            service.condition("source", str(exc))
            service.errors.add("open_failed")
            delay = backoff.next()
            log.warning("%s; retrying in %.1f s", exc, delay)
            service.stop.wait(delay)
            continue
        service.condition("source", None)
        return source
    return None


def main(service: Service, settings: Settings) -> None:
    try:
        rectifier = (
            Rectifier.from_calibration(StereoCalibration.load(settings.calibration)) if settings.calibration else None
        )
    except CalibrationError as exc:
        service.condition("calibration", str(exc))
        raise
    framer = Framer(settings, rectifier)
    pubs = {
        name: service.publisher(registry.topic(name))
        for name in ("camera.color", "camera.stereo", "camera.rgbd", "camera.preview")
    }
    publish_cost = service.latency("publish_ms")
    pacer = Pacer(settings.rate_hz) if settings.source in ("file", "folder") else None
    next_preview = 0.0
    service.ready()
    source = _open_with_backoff(service, settings)
    while source is not None and not service.stop.is_set():
        try:
            stamp = time.monotonic_ns()
            images = source.read()
            name, msg, shown = framer.messages(images, source)
        except BadFrame as exc:
            service.errors.add("bad_frame")
            log.warning("%s", exc)
            continue
        except SourceLost as exc:
            service.errors.add("source_lost")
            service.condition("source", str(exc))
            log.warning("%s; re-opening", exc)
            source.close()
            source = _open_with_backoff(service, settings)
            continue
        t0 = time.perf_counter()
        msg.header.stamp_ns = stamp
        pubs[name].put(msg)
        publish_cost.observe_ms((time.perf_counter() - t0) * 1e3)
        if settings.preview_hz and time.monotonic() >= next_preview:
            next_preview = time.monotonic() + 1.0 / settings.preview_hz
            pubs["camera.preview"].put(jpeg_preview(shown, settings.preview_width_px, stamp))
        if pacer is not None:
            service.stop.wait(pacer.delay())
    if source is not None:
        source.close()
