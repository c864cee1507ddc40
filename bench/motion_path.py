"""Seed 004's motion path (services/detection/motion.py) per 320x240 frame: on real pedestrians (vtest.avi, static
camera, resized to 320x240) and on simulator renders (the walker walking on a sidewalk with a pedestrian coming
toward it and one crossing its path). Wall-clock and CPU milliseconds, with OpenCV's default threads and with one.
Writes bench/results/motion_path.json and prints a table.

    .venv/bin/python -m bench.motion_path [--frames 150]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from bench.common import percentiles_ms, write_results
from services.detection.motion import MotionConfig, MotionPath
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation

TARGET_MS = 30.0
VTEST = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "video" / "vtest.avi"
VTEST_RATE_HZ = 10.0
SIM_RATE_HZ = 15.0
# Two people placed in the walker's frame once it walks (metres ahead, metres right, velocity forward/right):
# one crossing its path, one coming toward it. Their thing ids are 1 and 2.
SIM_PEOPLE = (((7.0, -3.0), (0.0, 1.2)), ((14.0, 0.8), (-1.3, 0.0)))
SIM_WARMUP_S = 1.0


def vtest_frames(count: int, start: int = 0) -> list[np.ndarray]:
    """Grey 320x240 frames of vtest.avi (768x576, 10 fps), from frame `start`."""
    cap = cv2.VideoCapture(str(VTEST))
    cap.set(cv2.CAP_PROP_POS_FRAMES, start)
    frames: list[np.ndarray] = []
    while len(frames) < count:
        ok, bgr = cap.read()
        if not ok:
            break
        frames.append(cv2.cvtColor(cv2.resize(bgr, (320, 240), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY))
    cap.release()
    return frames


def sim_sequence(count: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Grey 320x240 renders of the simulator's helmet camera at 15 Hz and their per-pixel thing ids: the walker
    walks along straight_sidewalk (head bob, nod and sway) with SIM_PEOPLE; nothing else on the sidewalk."""
    data = scenarios.load("straight_sidewalk").model_dump()
    agent = {"kind": "pedestrian", "along_m": 0.0, "velocity_mps": (1.0, 0.0)}  # placed below
    data.update(obstacles=[], agents=[agent] * len(SIM_PEOPLE))
    sim = Simulation(scenarios.Scenario.model_validate(data), RigConfig(camera="rgbd"))
    dt_s, steps_per_frame = 0.01, round(1 / SIM_RATE_HZ / 0.01)

    def advance() -> None:
        sim.t_s += dt_s
        for thing in sim.world.things:
            thing.advance(sim.t_s, (sim.walker.x_m, sim.walker.y_m), dt_s)
        sim.walker.step(sim.world, sim.world.things, sim.t_s, dt_s)

    while sim.t_s < SIM_WARMUP_S:
        advance()
    w, h = sim.walker, np.radians(sim.walker.heading_deg)
    fwd, right = np.array([np.sin(h), np.cos(h)]), np.array([np.cos(h), -np.sin(h)])
    for thing, ((ahead_m, right_m), (v_fwd, v_right)) in zip(sim.world.things, SIM_PEOPLE, strict=True):
        x, y = np.array([w.x_m, w.y_m]) + ahead_m * fwd + right_m * right
        vx, vy = v_fwd * fwd + v_right * right
        thing.origin, thing.velocity, thing.start_s, thing.yields = (x, y), (vx, vy), sim.t_s, False
    frames, ids = [], []
    for _ in range(count):
        for _ in range(steps_per_frame):
            advance()
        sim.scene.move(sim.world.things, sim.t_s)
        r = sim.render_eye(0.0, with_labels=True)
        frames.append(cv2.cvtColor(np.ascontiguousarray(r.rgb), cv2.COLOR_RGB2GRAY))
        ids.append(r.thing_ids)
    sim.close()
    return frames, ids


def time_motion_path(
    frames: Sequence[np.ndarray],
    rate_hz: float = SIM_RATE_HZ,
    config: MotionConfig | None = None,
    threads: int | None = None,
) -> dict:
    """MotionPath.step over `frames` (grey, the config's size) at `rate_hz`: wall and CPU ms per frame (the first
    frame, which only finds points, left out), regions and tracked points per frame. `threads` sets OpenCV's
    thread count for the run (None: leave it)."""
    before = cv2.getNumThreads()
    if threads is not None:
        cv2.setNumThreads(threads)
    try:
        path = MotionPath(config)
        wall, cpu, regions, tracked = [], [], [], []
        for i, gray in enumerate(frames):
            w0, c0 = time.perf_counter(), time.process_time()
            found = path.step(gray, round(i * 1e9 / rate_hz))
            w1, c1 = time.perf_counter(), time.process_time()
            if i:
                wall.append((w1 - w0) * 1e3)
                cpu.append((c1 - c0) * 1e3)
                regions.append(len(found))
                tracked.append(path.last.tracked)
    finally:
        cv2.setNumThreads(before)
    return {
        "frames": len(wall),
        "opencv_threads": threads if threads is not None else before,
        "wall": percentiles_ms(wall),
        "cpu_p50_ms": round(float(np.median(cpu)), 3),
        "regions_per_frame": round(float(np.mean(regions)), 2),
        "tracked_points_p50": int(np.median(tracked)),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=150)
    args = parser.parse_args()
    sequences = {
        "vtest_320x240": (vtest_frames(args.frames + 1, start=100), VTEST_RATE_HZ),
        "sim_sidewalk_320x240": (sim_sequence(args.frames + 1)[0], SIM_RATE_HZ),
    }
    rows = {
        name: [time_motion_path(frames, rate, threads=t) for t in (None, 1)]
        for name, (frames, rate) in sequences.items()
    }
    path = write_results(
        "motion_path",
        {
            "sequences": rows,
            "target_ms": TARGET_MS,
            "config": dataclasses.asdict(MotionConfig()),
            "load_average_1min": round(os.getloadavg()[0], 2),
        },
    )
    print(f"{'sequence':<22}{'threads':>8}{'p50 ms':>8}{'p95 ms':>8}{'cpu ms':>8}{'regions':>9}{'points':>8}")
    for name, results in rows.items():
        for r in results:
            print(
                f"{name:<22}{r['opencv_threads']:>8}{r['wall']['p50_ms']:>8.1f}{r['wall']['p95_ms']:>8.1f}"
                f"{r['cpu_p50_ms']:>8.1f}{r['regions_per_frame']:>9.2f}{r['tracked_points_p50']:>8}"
            )
    worst = max(r["wall"]["p50_ms"] for results in rows.values() for r in results)
    print(
        f"motion path per 320x240 frame: p50 <= {worst:.1f} ms (target <= {TARGET_MS:g}) "
        f"{'ok' if worst <= TARGET_MS else 'MISSED'}; load average {os.getloadavg()[0]:.1f}"
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
