"""The segmentation network (models/segmentation, services/segmentation) on CamVid and on the simulator:
per-class IoU, mIoU and the confusion matrix on CamVid val (101 real 480x360 frames, scored at the labels' full
size: the network's 1/2-size logits upsampled bilinearly), ms per frame at 240x320 on one onnxruntime thread (the
network alone, and the whole frame: network, crossings, walkable area), and walkable-vs-not IoU on simulator
frames: once from the simulator's own label images (the walkable logic alone), once from the network on the
renders: on a city whose renders it never trained on, and on streets it saw from other poses. Writes
bench/results/<name>.json and prints a table.

    .venv/bin/python -m bench.segmentation [--model FILE] [--frames val | train:0006R0] [--name segmentation]

`--frames train:0006R0` scores a training sequence instead (for a model trained with `--hold-out 0006R0`).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import cv2
import numpy as np

from bench.common import percentiles_ms, write_results
from services.detection.camvid_crops import split_frames
from services.segmentation.labels import CLASS_NAMES, confusion, iou_per_class
from services.segmentation.model import INPUT_HW, Segmenter, decode, load_segmenter
from services.segmentation.walkable import analyse
from services.sim.label_frames import SimFrame, sample
from wayfinder.domain.ground_plane import Camera, GroundPlane

REPO = Path(__file__).resolve().parents[1]
CAMVID = REPO.parent / "shared" / "data" / "camvid"
MODEL = REPO / "models" / "segmentation" / "fast_scnn_camvid.onnx"
FLOORS = {"miou": 0.60, "road": 0.93, "pavement": 0.80, "sim_walkable_iou": 0.85, "frame_ms": 15.0}
# Renders along the walks (every step_m): Helsinki's, a city whose renders the network never trained on (the floor
# is judged there), and Monaco's, whose streets it saw from other poses (models/segmentation/train.py --renders).
SIM_SCENARIOS = {
    "unseen_city": (("helsinki_esplanadi_crossing", 2.0), ("helsinki_sidewalk_furniture", 3.0)),
    "seen_streets": (("crossing_car", 2.0), ("straight_sidewalk", 4.0)),
}
TIMING_ROUNDS = 3


def camvid_scores(segmenter: Segmenter, frames: str) -> tuple[dict, list[np.ndarray]]:
    split, _, prefix = frames.partition(":")
    pairs = [p for p in split_frames(CAMVID, split) if p[0].name.startswith(prefix)]
    matrix = np.zeros((len(CLASS_NAMES),) * 2, np.int64)
    images = []
    for image_path, label_path in pairs:
        bgr, labels = cv2.imread(str(image_path)), cv2.imread(str(label_path), cv2.IMREAD_UNCHANGED)
        if bgr is None or labels is None:
            raise SystemExit(f"{image_path} or {label_path}: unreadable")
        small = cv2.resize(bgr, INPUT_HW[::-1], interpolation=cv2.INTER_AREA)
        images.append(small)
        matrix += confusion(labels, decode(segmenter.logits(small), labels.shape).labels)
    iou = iou_per_class(matrix)
    return {
        "frames": f"{frames} ({len(pairs)})",
        "miou": round(float(np.nanmean(iou)), 4),
        "iou": {n: round(float(v), 4) for n, v in zip(CLASS_NAMES, iou, strict=True)},
        "pixel_accuracy": round(float(np.trace(matrix) / matrix.sum()), 4),
        "confusion_rows_truth": matrix.tolist(),
    }, images


def timings(segmenter: Segmenter, images: list[np.ndarray]) -> dict:
    camera = Camera(277.0, 277.0, 159.5, 119.5, *INPUT_HW[::-1])
    plane = GroundPlane.level(1.7, 20.0)
    network, frame = [], []
    for _ in range(TIMING_ROUNDS):
        for bgr in images:
            t0 = time.perf_counter()
            segmenter.logits(bgr)
            t1 = time.perf_counter()
            seg = segmenter.segment(bgr)
            analyse(bgr, seg.labels, seg.probability, camera, plane)
            t2 = time.perf_counter()
            network.append((t1 - t0) * 1e3)
            frame.append((t2 - t1) * 1e3)
    return {"network": percentiles_ms(network), "frame": percentiles_ms(frame)}


def walkable_iou(found: np.ndarray, truth: np.ndarray) -> float:
    union = int((found | truth).sum())
    return float((found & truth).sum() / union) if union else 1.0


def sim_scores(segmenter: Segmenter, scenarios: tuple[tuple[str, float], ...]) -> dict:
    """Walkable-vs-not IoU over all frames' pixels (and the share of frames at >= the floor), from the labels and
    from the network; the network's 11-class mIoU against the simulator's labels."""
    frames: list[SimFrame] = [f for name, step in scenarios for f in sample(name, step)]
    sums = {"labels": [0, 0], "network": [0, 0]}
    per_frame: dict[str, list[float]] = {"labels": [], "network": []}
    matrix = np.zeros((len(CLASS_NAMES),) * 2, np.int64)
    plane = GroundPlane.level(1.7, 20.0)
    for f in frames:
        k = f.intrinsics
        camera = Camera(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.width_px, k.height_px)
        seg = segmenter.segment(f.bgr)
        matrix += confusion(f.labels, seg.labels)
        sources = {"labels": (f.labels, np.ones(f.labels.shape, np.float32)), "network": (seg.labels, seg.probability)}
        for source, (labels, probability) in sources.items():
            w = analyse(f.bgr, labels, probability, camera, plane)
            found = w.walkable
            sums[source][0] += int((found & f.walkable).sum())
            sums[source][1] += int((found | f.walkable).sum())
            per_frame[source].append(walkable_iou(found, f.walkable))
    out: dict = {"frames": len(frames), "scenarios": [n for n, _ in scenarios]}
    for source in sums:
        out[f"walkable_iou_{source}"] = round(sums[source][0] / max(sums[source][1], 1), 4)
        out[f"frames_at_floor_{source}"] = round(
            float(np.mean(np.array(per_frame[source]) >= FLOORS["sim_walkable_iou"])), 3
        )
    iou = iou_per_class(matrix)
    out["network_miou_on_renders"] = round(float(np.nanmean(iou)), 4)
    out["network_iou_on_renders"] = {n: round(float(v), 4) for n, v in zip(CLASS_NAMES, iou, strict=True)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--model", type=Path, default=MODEL)
    parser.add_argument("--frames", default="val")
    parser.add_argument("--name", default="segmentation")
    parser.add_argument("--no-sim", action="store_true", help="CamVid only")
    args = parser.parse_args()
    cv2.setNumThreads(1)
    segmenter = load_segmenter(args.model, intra_op_threads=1)
    camvid, images = camvid_scores(segmenter, args.frames)
    results = {"model": str(args.model.relative_to(REPO) if args.model.is_relative_to(REPO) else args.model)}
    results["camvid"] = camvid
    results["ms_per_frame_240x320_one_thread"] = timings(segmenter, images)
    results["load_average_1m"] = round(os.getloadavg()[0], 2)
    if not args.no_sim:
        results["sim"] = {group: sim_scores(segmenter, names) for group, names in SIM_SCENARIOS.items()}
    results["floors"] = FLOORS
    path = write_results(args.name, results)
    print(f"{'class':<12} IoU")
    for name, value in camvid["iou"].items():
        print(f"{name:<12} {value:.3f}")
    print(
        f"{'mIoU':<12} {camvid['miou']:.3f}  (floors: mIoU {FLOORS['miou']}, road {FLOORS['road']}, "
        f"pavement {FLOORS['pavement']})"
    )
    t = results["ms_per_frame_240x320_one_thread"]
    print(
        f"network {t['network']['p50_ms']:.1f} ms median, whole frame {t['frame']['p50_ms']:.1f} ms "
        f"(p95 {t['frame']['p95_ms']:.1f})"
    )
    for group, s in results.get("sim", {}).items():
        print(
            f"sim {group}: walkable IoU labels {s['walkable_iou_labels']:.3f}, network {s['walkable_iou_network']:.3f}"
            f" ({s['frames']} frames, {s['frames_at_floor_network']:.0%} at the floor); network mIoU on renders "
            f"{s['network_miou_on_renders']:.3f}"
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
