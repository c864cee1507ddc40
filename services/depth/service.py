"""The depth service: stereo pairs or RGB-D frames to the polar grid, the obstacle list (positive,
head-level, negative), the free direction and the ground plane state, with per-stage timings."""

from __future__ import annotations

import logging
import threading
import time
from typing import Literal

from pydantic import Field, field_validator

from services.depth import disparity_avoidance
from services.depth.pipeline import DepthConfig, Outputs, Pipeline
from wayfinder import registry
from wayfinder.domain.polar_grid import LayoutName
from wayfinder.latest import LatestWorker
from wayfinder.msgs import image_pb2, perception_pb2, sensors_pb2
from wayfinder.service import Service, wait_stopped
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)


class Settings(StrictModel):
    input: Literal["stereo", "rgbd"] = "stereo"
    layout: LayoutName = "seed002_6x2"
    height_limit_m: float = Field(1.9, gt=0.5, le=3.0)  # seed 002; raise it for a tall user
    kerb_m: float = Field(0.08, gt=0.02, le=0.5)
    method: Literal["sgbm", "bm"] = "sgbm"
    # The disparity search sees this near, from each frame's f·B (64 px at 320x240, 112 at 640x480 with 12 cm).
    nearest_m: float = Field(0.5, ge=0.2, le=3.0)
    block: int = Field(5, ge=3, le=11)
    # Rows averaged in pairs at 640x480 before the match: half the time, 1.6 points more bad-2px on a real pair.
    row_binning: bool = False
    point_columns: int = Field(160, ge=40, le=1280)  # points per image row, whatever the resolution
    camera_height_m: float = Field(1.7, gt=0.3, le=2.5)
    mount_pitch_deg: float = Field(20.0, ge=-10, le=60)
    # Which path chooses depth.free_direction: seed 002's points (every frame) or seed 000's PH-EEMD layers
    # (the newest frame, in a worker: 3-10 a second).
    free_direction: Literal["points", "disparity"] = "points"
    phemd_size_px: int = Field(128, ge=32, le=256)

    @field_validator("phemd_size_px")
    @classmethod
    def _power_of_two(cls, v: int) -> int:
        if v & (v - 1):
            raise ValueError("a Hilbert curve needs a power of two (64, 128, 256)")
        return v


def pipeline_config(settings: Settings) -> DepthConfig:
    return DepthConfig(**settings.model_dump(exclude={"input", "free_direction", "phemd_size_px"}))


def main(service: Service, settings: Settings) -> None:
    pipeline = Pipeline(pipeline_config(settings))
    pubs = {
        name: service.publisher(registry.topic(name))
        for name in ("depth.grid", "depth.obstacles", "depth.free_direction")
    }
    lock = threading.Lock()  # frames and IMU samples arrive on different threads
    total = service.latency("frame_to_outputs_ms")
    avoidance_ms = service.latency("disparity_avoidance_ms")

    def disparity_direction(job: tuple[Outputs, int]) -> None:
        out, stamp_ns = job
        if out.disparity is None or out.intrinsics is None or out.plane is None:  # offered only with all three
            return
        started = time.perf_counter()
        with service.bulk_work():  # 64 ms a frame: not under the obstacles' real-time priority
            d = disparity_avoidance.decide(
                out.disparity, out.intrinsics, out.plane, settings.height_limit_m, settings.phemd_size_px
            )
        avoidance_ms.observe_ms((time.perf_counter() - started) * 1e3)
        msg = perception_pb2.FreeDirection(
            direction=d.direction, bearing_deg=d.bearing_deg, free_range_m=d.free_range_m
        )
        msg.header.stamp_ns = stamp_ns
        pubs["depth.free_direction"].put(msg, valid=True)

    worker = (
        LatestWorker("disparity_avoidance", disparity_direction) if settings.free_direction == "disparity" else None
    )

    def publish(out: Outputs, stamp_ns: int, started: float) -> None:
        msgs: list[tuple[str, perception_pb2.ObstacleGrid | perception_pb2.ObstacleList | perception_pb2.FreeDirection]]
        msgs = [("depth.grid", out.grid), ("depth.obstacles", out.obstacles)]
        if worker is None:
            msgs.append(("depth.free_direction", out.free))
        for name, msg in msgs:
            msg.header.stamp_ns = stamp_ns  # the frame's capture time: latency is measurable downstream
            pubs[name].put(msg, valid=out.grid.ground.valid)
        if (
            worker is not None
            and out.grid.ground.valid
            and out.disparity is not None
            and out.intrinsics is not None
            and out.plane is not None
        ):
            worker.offer((out, stamp_ns))
        for stage, ms in out.timings_ms.items():
            service.latency(stage).observe_ms(ms)
        total.observe_ms((time.perf_counter() - started) * 1e3)
        if out.too_near_px:
            service.errors.add("too_near")
        if not out.grid.ground.valid:
            service.errors.add("no_ground_plane")
        elif out.plane is not None and out.plane.held:
            service.errors.add("ground_plane_held")

    def on_stereo(pair: image_pb2.StereoPair) -> None:
        started = time.perf_counter()
        with lock:
            out = pipeline.stereo(pair)
        publish(out, pair.header.stamp_ns, started)

    def on_rgbd(frame: image_pb2.DepthFrame) -> None:
        started = time.perf_counter()
        with lock:
            out = pipeline.rgbd(frame)
        publish(out, frame.header.stamp_ns, started)

    def on_imu(sample: sensors_pb2.ImuSample) -> None:
        with lock:
            pipeline.imu(sample)

    if settings.input == "stereo":
        service.subscribe(registry.topic("camera.stereo"), on_stereo)
    else:
        service.subscribe(registry.topic("camera.rgbd"), on_rgbd)
    service.subscribe(registry.topic("imu.sample"), on_imu, required=False)
    service.ready()
    wait_stopped(service.stop)
    if worker is not None:
        worker.close()
