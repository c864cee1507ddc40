"""SORT on real pedestrians: the detector (NanoDet-g, 320) and SORT over vtest.avi (768x576, 10 fps, a static camera
over a square with people walking). There is no ground truth, so what is reported is what a user would feel: how
many tracks, how long they last, and how often an id changes on a person, counted as a track born overlapping
(IoU >= 0.3) the last box of a track that ended within the previous 5 frames. Writes bench/results/tracking_vtest.json.

    .venv/bin/python -m bench.tracking_vtest [--frames 795]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from bench.common import percentiles_ms, write_results
from services.detection.detector import load_detector
from services.detection.sort import Sort, iou_matrix
from wayfinder.settings import REPO_ROOT

VTEST = REPO_ROOT.parent / "shared" / "data" / "video" / "vtest.avi"
MODEL = REPO_ROOT / "models" / "nanodet_g" / "nanodet_g.onnx"
FPS = 10.0
SCORE_MIN = 0.35
SWITCH_GAP_FRAMES, SWITCH_IOU = 5, 0.3
MIN_TRACK_FRAMES = 3  # SORT reports a track only after 3 matches


def run(path: Path, max_frames: int) -> dict:
    detector = load_detector(MODEL, 320, intra_op_threads=1)
    sort = Sort()
    cap = cv2.VideoCapture(str(path))
    seen: dict[int, list[int]] = {}  # track id -> frames it was reported in
    last_box: dict[int, np.ndarray] = {}
    ended: list[tuple[int, np.ndarray]] = []  # (frame it ended, its last box)
    switches = frames = 0
    step_ms = []
    while frames < max_frames:
        ok, bgr = cap.read()
        if not ok:
            break
        people = [d for d in detector.detect(bgr, SCORE_MIN) if d.label == "person"]
        t0 = time.perf_counter()
        tracks = sort.step([(d.x0_px, d.y0_px, d.x1_px, d.y1_px) for d in people])
        step_ms.append((time.perf_counter() - t0) * 1e3)
        now = {t.track_id for t in tracks}
        for tid in [tid for tid in last_box if tid not in now and seen[tid][-1] < frames - 1]:
            ended.append((seen[tid][-1], last_box.pop(tid)))
        ended = [(f, b) for f, b in ended if frames - f <= SWITCH_GAP_FRAMES]
        for t in tracks:
            if t.track_id not in seen and ended:
                overlap = iou_matrix(t.box[None, :], np.array([b for _, b in ended]))[0]
                if overlap.max() >= SWITCH_IOU:
                    switches += 1
                    ended.pop(int(overlap.argmax()))
            seen.setdefault(t.track_id, []).append(frames)
            last_box[t.track_id] = t.box.copy()
        frames += 1
    lengths = [len(v) for v in seen.values()]
    minutes = frames / FPS / 60
    return {
        "frames": frames,
        "seconds": round(frames / FPS, 1),
        "tracks": len(seen),
        "mean_track_frames": round(float(np.mean(lengths)), 1) if lengths else 0.0,
        "mean_track_s": round(float(np.mean(lengths)) / FPS, 2) if lengths else 0.0,
        "tracks_over_3_s": sum(n >= 3 * FPS for n in lengths),
        "id_switches": switches,
        "id_switches_per_minute": round(switches / minutes, 1) if minutes else 0.0,
        "sort_step": percentiles_ms(step_ms),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=10_000)
    args = parser.parse_args()
    results = {"video": "vtest.avi", "detector": "nanodet_g 320", "score_min": SCORE_MIN, **run(VTEST, args.frames)}
    path = write_results("tracking_vtest", results)
    for key in ("frames", "tracks", "mean_track_s", "tracks_over_3_s", "id_switches", "id_switches_per_minute"):
        print(f"{key:<24}{results[key]}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
