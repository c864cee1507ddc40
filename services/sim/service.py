"""The simulator on the bus: stands in for camera, sonar, gnss and imu, publishes the truth, listens
to the cues like the user would, and writes the evaluation report when the walk ends, is stopped or fails."""

from __future__ import annotations

import json
import logging
import queue
import time
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator

from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from wayfinder import registry
from wayfinder.domain.images import image_array, jpeg_preview
from wayfinder.domain.polar_grid import LayoutName
from wayfinder.msgs import audio_pb2, image_pb2, navigation_pb2, perception_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import SettingsError, StrictModel

log = logging.getLogger(__name__)
OUTPUTS = (
    "imu.sample",
    "sonar.ranges",
    "gnss.fix",
    "camera.stereo",
    "camera.rgbd",
    "camera.preview",
    "sim.truth.pose",
    "sim.truth.objects",
    "sim.truth.grid",
    "sim.truth.labels",
    "sim.event",
    "sim.clock",
)


class Settings(StrictModel):
    scenario: str = "straight_sidewalk"
    # Simulated seconds per wall-clock second; 0 runs as fast as the machine allows.
    speed: float = Field(1.0, ge=0, le=50)
    camera: Literal["stereo", "rgbd", "both"] = "stereo"
    width_px: int = Field(320, ge=32, le=1280)
    height_px: int = Field(240, ge=24, le=960)
    camera_rate_hz: float = Field(15.0, gt=0, le=60)
    camera_pitch_deg: float = Field(20.0, ge=-10, le=60)
    # The dashboard's camera panel, as the camera service sends it (0: none), on the walk's clock.
    preview_hz: float = Field(2.0, ge=0, le=30)
    preview_width_px: int = Field(320, ge=32, le=1280)
    labels: bool = True
    layout: LayoutName = "seed002_6x2"
    # Where to write the evaluation report when the walk ends, is stopped or fails (JSON); none if empty.
    report: Path | None = None
    # Run this seed of a series: sensor noise and the scenario's agent start jitter drawn from it (none: as written).
    seed: int | None = Field(None, ge=0)

    @field_validator("scenario")
    @classmethod
    def _scenario_exists(cls, name: str) -> str:
        try:
            scenarios.resolve(name)
        except SettingsError as exc:
            raise ValueError(str(exc)) from None
        return name


def main(service: Service, settings: Settings) -> None:
    scenario = scenarios.load(settings.scenario)
    if settings.seed is not None:
        scenario = scenarios.for_seed(scenario, settings.seed)
    rig = RigConfig(
        camera=settings.camera,
        width_px=settings.width_px,
        height_px=settings.height_px,
        camera_rate_hz=settings.camera_rate_hz,
        camera_pitch_deg=settings.camera_pitch_deg,
        labels=settings.labels,
        layout=settings.layout,
    )
    sim = Simulation(scenario, rig)
    pubs = {name: service.publisher(registry.topic(name)) for name in OUTPUTS}
    heard: queue.SimpleQueue[tuple[audio_pb2.Cue, int]] = queue.SimpleQueue()
    grids: queue.SimpleQueue[perception_pb2.ObstacleGrid] = queue.SimpleQueue()
    service.subscribe(registry.topic("guidance.cue"), lambda cue: heard.put((cue, time.time_ns())), required=False)
    service.subscribe(registry.topic("depth.grid"), grids.put, required=False)
    obstacles: queue.SimpleQueue[perception_pb2.ObstacleList] = queue.SimpleQueue()
    service.subscribe(registry.topic("depth.obstacles"), obstacles.put, required=False)
    tracks: queue.SimpleQueue[perception_pb2.ObstacleList] = queue.SimpleQueue()
    service.subscribe(registry.topic("detection.obstacles"), tracks.put, required=False)
    walkable: queue.SimpleQueue[perception_pb2.WalkableArea] = queue.SimpleQueue()
    service.subscribe(registry.topic("segmentation.walkable"), walkable.put, required=False)
    localization: queue.SimpleQueue[sensors_pb2.Heading | navigation_pb2.Pose] = queue.SimpleQueue()
    service.subscribe(registry.topic("localization.heading"), localization.put, required=False)
    service.subscribe(registry.topic("localization.pose"), localization.put, required=False)
    service.ready()
    log.info(
        "walking %s: %.0f m, %d obstacles and agents, speed %s",
        scenario.name,
        sim.world.walk.length_m,
        len(sim.world.things),
        settings.speed or "max",
    )
    started = time.monotonic()
    sim.origin_ns = time.monotonic_ns()
    behind = service.latency("sim_behind_ms")
    tick = service.latency("tick_ms")
    next_preview_ns = 0
    try:
        while not sim.done and not service.stop.is_set():
            # The walk's physics and rendering stand in for the world, which takes no computer's time on a rig:
            # they run beside the safety path, not ahead of it; the sensors' messages then leave as a sensor's would.
            with service.bulk_work():
                while not heard.empty():
                    cue, received_ns = heard.get()
                    # Delivery from guidance, on the wall clock: stamps are on the simulated one.
                    sim.hear(cue, (received_ns - cue.header.wall_ns) / 1e6 if cue.header.wall_ns else None)
                while not grids.empty():
                    sim.saw_grid(grids.get())
                while not obstacles.empty():
                    sim.saw_obstacles(obstacles.get())
                while not tracks.empty():
                    sim.saw_tracks(tracks.get())
                while not walkable.empty():
                    sim.saw_walkable(walkable.get())
                while not localization.empty():
                    estimate = localization.get()
                    if isinstance(estimate, sensors_pb2.Heading):
                        sim.saw_heading(estimate)
                    else:
                        sim.saw_pose(estimate)
                t0 = time.perf_counter()
                due = sim.tick()
                frame = next((m for _, m in due if isinstance(m, image_pb2.StereoPair | image_pb2.DepthFrame)), None)
                if settings.preview_hz and frame is not None and frame.header.stamp_ns >= next_preview_ns:
                    next_preview_ns = frame.header.stamp_ns + round(1e9 / settings.preview_hz)
                    due.append(("camera.preview", preview(frame, settings.preview_width_px)))
            for name, msg in due:
                pubs[name].put(msg)
            tick.observe_ms((time.perf_counter() - t0) * 1e3)
            if settings.speed:
                lag = time.monotonic() - (started + sim.t_s / settings.speed)
                behind.observe_ms(max(0.0, lag) * 1e3)
                if lag < 0:
                    service.stop.wait(-lag)
    except Exception as exc:
        # What the walk had up to the failure, for the evaluation to report as cut short.
        _report(sim, settings, started, error=f"{type(exc).__name__}: {exc}")
        raise
    report = _report(sim, settings, started)
    outcome = "arrived" if report["arrived"] else ("stopped" if service.stop.is_set() else "timeout")
    pubs["sim.event"].put(registry.topic("sim.event").msg(kind=outcome, detail=scenario.name))
    log.info(
        "%s: %s after %.1f s sim (%.1f s wall), %d collisions, %d falls",
        scenario.name,
        outcome,
        sim.t_s,
        report["wall_time_s"],
        report["collisions"],
        report["falls"],
    )
    sim.close()


def preview(frame: image_pb2.StereoPair | image_pb2.DepthFrame, width_px: int) -> image_pb2.CompressedImage:
    """The frame's colour image (a pair's left one) as the camera service previews it."""
    color = frame.left if isinstance(frame, image_pb2.StereoPair) else frame.color
    return jpeg_preview(image_array(color, image_pb2.PIXEL_FORMAT_BGR8), width_px, frame.header.stamp_ns)


def _report(sim: Simulation, settings: Settings, started: float, error: str | None = None) -> dict:
    """The evaluation of the walk so far, written to settings.report (whole or not at all: a reader never sees
    half a file)."""
    report = sim.report()
    wall_s = time.monotonic() - started
    report.update(
        speed=settings.speed,
        seed=settings.seed,
        wall_time_s=round(wall_s, 2),
        real_time_factor=round(sim.t_s / wall_s, 3) if wall_s > 0 else None,
    )
    report["error"] = error
    if settings.report:
        settings.report.parent.mkdir(parents=True, exist_ok=True)
        partial = settings.report.with_name(settings.report.name + ".partial")
        partial.write_text(json.dumps(report, indent=2) + "\n")
        partial.replace(settings.report)
    return report
