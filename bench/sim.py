"""Simulator rendering speed: frames per second for a stereo pair and an RGB-D frame at 320x240 and
640x480, along the straight-sidewalk scenario. Writes bench/results/sim.json and prints a table.

    .venv/bin/python -m bench.sim [--frames 40]
"""

from __future__ import annotations

import argparse
import time

from bench.common import percentiles_ms, write_results
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from services.sim.world import build

TARGET_STEREO_320_HZ = 15.0


def measure(world, camera: str, width: int, height: int, frames: int) -> dict:
    sim = Simulation(
        scenarios.load("straight_sidewalk"), RigConfig(camera=camera, width_px=width, height_px=height), world
    )
    times = []
    for _ in range(frames):
        for _ in range(7):  # walk on between frames, as at 15 Hz
            sim.walker.step(sim.world, sim.world.things, sim.t_s, 0.01)
            sim.t_s += 0.01
        t0 = time.perf_counter()
        msgs = sim._frames()
        for _, msg in msgs:
            msg.SerializeToString()
        times.append((time.perf_counter() - t0) * 1e3)
    sim.close()
    stats = percentiles_ms(times[3:])
    return {
        "camera": camera,
        "width_px": width,
        "height_px": height,
        **stats,
        "fps_median": round(1000 / stats["p50_ms"], 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    world = build(scenarios.load("straight_sidewalk"))
    rows = [measure(world, cam, w, h, args.frames) for cam in ("stereo", "rgbd") for w, h in ((320, 240), (640, 480))]
    stereo_320 = next(r for r in rows if r["camera"] == "stereo" and r["width_px"] == 320)
    path = write_results(
        "sim",
        {
            "renders": rows,
            "target": {"stereo_320x240_hz": TARGET_STEREO_320_HZ},
            "labels": "left image with CamVid labels, right without",
        },
    )
    print(f"{'camera':<8}{'size':>10}{'p50 ms':>9}{'p95 ms':>9}{'fps':>7}")
    for r in rows:
        print(
            f"{r['camera']:<8}{r['width_px']:>5}x{r['height_px']:<4}{r['p50_ms']:>9.1f}{r['p95_ms']:>9.1f}"
            f"{r['fps_median']:>7.1f}"
        )
    ok = stereo_320["fps_median"] >= TARGET_STEREO_320_HZ
    print(
        f"320x240 stereo pair: {stereo_320['fps_median']:.1f} Hz (target >= {TARGET_STEREO_320_HZ:g}) "
        f"{'ok' if ok else 'MISSED'}"
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
