"""Perception's costs on this machine: the detector per frame at its input size (CamVid val), seed 004's motion path
per 320x240 frame (vtest.avi), a SORT step at 10 and 100 tracks, and frame-to-sound through the running services
with detection beside depth. Writes bench/results/perception.json and prints a table.

    .venv/bin/python -m bench.perception [--seconds 20]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench import detector_camvid, guidance_audio, motion_path
from bench.common import percentiles_ms, write_results
from services.detection.sort import Sort

TARGETS_MS = {"detector_p50": 60.0, "motion_path_p50": 30.0, "frame_to_sound_with_detection_p95": 50.0}
DETECTOR_SIZE_PX, DETECTOR_FRAMES = 320, 40
SORT_STEPS = 200


def sort_step(tracks: int) -> dict:
    """One SORT step with `tracks` boxes drifting across a 640x480 image, each matched every frame."""
    rng = np.random.default_rng(0)
    start = rng.uniform([0, 0], [600, 400], (tracks, 2))
    velocity = rng.uniform(-2, 2, (tracks, 2))
    sort, ms = Sort(), []
    for k in range(SORT_STEPS):
        xy = start + velocity * k
        boxes = np.hstack([xy, xy + 30.0])
        t0 = time.perf_counter()
        sort.step(boxes)
        ms.append((time.perf_counter() - t0) * 1e3)
    return percentiles_ms(ms[10:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="length of the frame-to-sound run")
    args = parser.parse_args()
    camvid = detector_camvid.frames()[:DETECTOR_FRAMES]
    results = {
        "detector_320_1_thread": detector_camvid.timing(camvid, DETECTOR_SIZE_PX, 1),
        "motion_path_320x240": motion_path.time_motion_path(motion_path.vtest_frames(150), threads=1)["wall"],
        "sort_step_10_tracks": sort_step(10),
        "sort_step_100_tracks": sort_step(100),
        "with_detection": guidance_audio.measure(args.seconds, with_detection=True),
        "targets_ms": TARGETS_MS,
    }
    path = write_results("perception", results)
    print(f"{'stage':<28}{'count':>6}{'p50 ms':>9}{'p95 ms':>9}")
    rows = {k: v for k, v in results.items() if k not in ("with_detection", "targets_ms")}
    rows["frame_to_sound (detection on)"] = results["with_detection"]["frame_to_sound_320x240"]
    rows["sonar_to_sound (detection on)"] = results["with_detection"]["sonar_to_sound"]
    for name, r in rows.items():
        if r.get("count"):
            print(f"{name:<28}{r['count']:>6}{r['p50_ms']:>9.1f}{r['p95_ms']:>9.1f}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
