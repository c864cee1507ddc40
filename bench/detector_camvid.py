"""The COCO detector (models/nanodet_g, services/detection/detector.py) on CamVid val (101 real 480x360 street frames,
../shared/data/camvid): AP50 per class at 320 and 416 input, and ms per frame with 1 and 2 intra-op threads.
Writes bench/results/detector_camvid.json and prints a table.

    .venv/bin/python -m bench.detector_camvid

Ground truth: CamVid has per-pixel labels, no instances. A class's objects are the 8-connected components of its
label; components under 200 px are don't-care. Touching objects merge into one component (a row of parked cars,
a group of pedestrians): the component is one object that a box must match at IoU >= 0.5 or it is missed, and a
detection that matches no object but lies mostly (IoA >= 0.5: the share of its own area) inside a component's box
is ignored, neither true nor false, as COCO treats detections in crowd regions. That also ignores a second box on
a single object, so precision is slightly generous; the count ignored is reported. Per class:
  car: COCO car, truck or bus against the car label (8);
  pedestrian: COCO person against the pedestrian label (9); bicyclist regions (10) are don't-care, since a rider
    is a person to COCO;
  bicyclist: COCO bicycle or person against the bicyclist label (10, rider and bike together); pedestrian regions
    are don't-care (a person there is the pedestrian class's business).
AP is the all-point interpolated area under precision-recall (VOC 2010+) from detections at score >= 0.05; the
precision and recall at the service's score_min 0.3 are given too. The 101 frames are one sequence at 1 Hz, so
differences of about 0.05 are noise.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from bench.common import percentiles_ms, write_results
from services.detection.detector import Detection, load_detector

REPO = Path(__file__).resolve().parents[1]
CAMVID = REPO.parent / "shared" / "data" / "camvid"
MODEL = REPO / "models" / "nanodet_g" / "nanodet_g.onnx"
MIN_AREA_PX = 200
IOU_MIN = 0.5
IGNORE_IOA = 0.5
SCORE_MIN_AP = 0.05
SCORE_MIN_SERVICE = 0.3
SIZES_PX = (320, 416)


@dataclass(frozen=True)
class EvalClass:
    label_id: int  # CamVid label
    coco: frozenset[str]  # detector labels that count as this class
    dont_care_ids: tuple[int, ...]  # other CamVid labels whose regions are don't-care
    floor: float  # issue 15's AP50 floor


CLASSES = {
    "car": EvalClass(8, frozenset({"car", "truck", "bus"}), (), 0.55),
    "pedestrian": EvalClass(9, frozenset({"person"}), (10,), 0.40),
    "bicyclist": EvalClass(10, frozenset({"bicycle", "person"}), (9,), 0.30),
}


def component_boxes(labels: np.ndarray, label_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (x0, y0, x1, y1, exclusive ends) of the label's 8-connected components: (>= MIN_AREA_PX, smaller)."""
    n, _, stats, _ = cv2.connectedComponentsWithStats((labels == label_id).astype(np.uint8), connectivity=8)
    x, y, w, h, area = (stats[1:n, k].astype(float) for k in range(5))
    boxes = np.stack([x, y, x + w, y + h], axis=1)
    return boxes[area >= MIN_AREA_PX], boxes[area < MIN_AREA_PX]


def iou(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    inter = overlap(box, others)
    area = lambda b: (b[..., 2] - b[..., 0]) * (b[..., 3] - b[..., 1])  # noqa: E731
    return inter / np.maximum(area(box) + area(others) - inter, 1e-9)


def overlap(box: np.ndarray, others: np.ndarray) -> np.ndarray:
    lo = np.maximum(box[:2], others[:, :2])
    hi = np.minimum(box[2:], others[:, 2:])
    return np.prod(np.clip(hi - lo, 0, None), axis=1)


def match_frame(
    boxes: np.ndarray, scores: np.ndarray, truth: np.ndarray, ignore: np.ndarray, merged_ignored: bool = True
) -> list[tuple]:
    """Per detection, best score first: (score, "tp" | "fp" | "ignored"). merged_ignored False: a detection inside
    an object's component that does not match it is false (only don't-care regions absorb detections)."""
    matched = np.zeros(len(truth), bool)
    out = []
    for i in np.argsort(-scores, kind="stable"):
        box = boxes[i]
        if len(truth):
            ious = np.where(matched, -1.0, iou(box, truth))
            j = int(np.argmax(ious))
            if ious[j] >= IOU_MIN:
                matched[j] = True
                out.append((float(scores[i]), "tp"))
                continue
        area = max((box[2] - box[0]) * (box[3] - box[1]), 1e-9)
        regions = np.concatenate([truth, ignore]) if merged_ignored else ignore
        inside = len(regions) > 0 and float(overlap(box, regions).max()) / area >= IGNORE_IOA
        out.append((float(scores[i]), "ignored" if inside else "fp"))
    return out


def average_precision(records: list[tuple], n_truth: int) -> float:
    """All-point interpolated AP from (score, outcome) records, ignored ones left out."""
    kept = sorted((r for r in records if r[1] != "ignored"), key=lambda r: -r[0])
    if n_truth == 0 or not kept:
        return 0.0
    tp = np.cumsum([r[1] == "tp" for r in kept])
    precision = tp / np.arange(1, len(kept) + 1)
    recall = tp / n_truth
    envelope = np.maximum.accumulate(precision[::-1])[::-1]
    steps = np.diff(np.concatenate([[0.0], recall]))
    return float(np.sum(steps * envelope))


def frames() -> list[tuple[str, np.ndarray, np.ndarray]]:
    out = []
    for line in (CAMVID / "val.txt").read_text().split("\n"):
        if line.strip():
            image, label = (CAMVID / p.removeprefix("/SegNet/CamVid/") for p in line.split())
            bgr, labels = cv2.imread(str(image)), cv2.imread(str(label), cv2.IMREAD_UNCHANGED)
            if bgr is None or labels is None:
                raise SystemExit(f"{image} or {label}: unreadable")
            out.append((image.name, bgr, labels))
    return out


def evaluate(data: list, size_px: int) -> dict:
    detector = load_detector(MODEL, size_px, intra_op_threads=1)
    records: dict[str, list] = {name: [] for name in CLASSES}
    strict: dict[str, list] = {name: [] for name in CLASSES}
    n_truth = dict.fromkeys(CLASSES, 0)
    for _, bgr, labels in data:
        found = detector.detect(bgr, score_min=SCORE_MIN_AP)
        for name, c in CLASSES.items():
            truth, small = component_boxes(labels, c.label_id)
            ignore = [small, *(np.concatenate(component_boxes(labels, k)) for k in c.dont_care_ids)]
            mine = [d for d in found if d.label in c.coco]
            boxes, scores, dont_care = as_boxes(mine), np.array([d.score for d in mine]), np.concatenate(ignore)
            records[name] += match_frame(boxes, scores, truth, dont_care)
            strict[name] += match_frame(boxes, scores, truth, dont_care, merged_ignored=False)
            n_truth[name] += len(truth)
    out = {}
    for name, c in CLASSES.items():
        rec = records[name]
        at_service = [r for r in rec if r[0] >= SCORE_MIN_SERVICE and r[1] != "ignored"]
        tp = sum(r[1] == "tp" for r in at_service)
        out[name] = {
            "ap50": round(average_precision(rec, n_truth[name]), 3),
            "floor": c.floor,
            "ap50_strict": round(average_precision(strict[name], n_truth[name]), 3),
            "objects": n_truth[name],
            "ignored_detections": sum(r[1] == "ignored" for r in rec),
            f"precision_at_{SCORE_MIN_SERVICE}": round(tp / max(len(at_service), 1), 3),
            f"recall_at_{SCORE_MIN_SERVICE}": round(tp / max(n_truth[name], 1), 3),
        }
    return out


def as_boxes(found: list[Detection]) -> np.ndarray:
    return np.array([[d.x0_px, d.y0_px, d.x1_px, d.y1_px] for d in found]).reshape(-1, 4)


def timing(data: list, size_px: int, threads: int) -> dict:
    """detect() per frame at the service's score_min, whole call (letterbox, inference, decode, NMS): wall time,
    and the process's CPU time, which other load on the machine barely changes (with 1 thread, the time the call
    needs on an idle core; with 2, both threads' time together)."""
    detector = load_detector(MODEL, size_px, intra_op_threads=threads)
    wall_ms, cpu_ms = [], []
    for _, bgr, _ in data[:3] + data:
        t0, c0 = time.perf_counter(), time.process_time()
        detector.detect(bgr, score_min=SCORE_MIN_SERVICE)
        wall_ms.append((time.perf_counter() - t0) * 1e3)
        cpu_ms.append((time.process_time() - c0) * 1e3)
    return {**percentiles_ms(wall_ms[3:]), "cpu_p50_ms": round(float(np.median(cpu_ms[3:])), 3)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=0, help="first N val frames only (0: all 101)")
    args = parser.parse_args()
    data = frames()[: args.frames or None]
    results: dict = {
        "model": str(MODEL.relative_to(REPO)),
        "frames": len(data),
        "letterbox": "scaled by size / max(h, w), aspect kept, centred on black",
        "score_min_ap": SCORE_MIN_AP,
        "load_avg_before": [round(v, 2) for v in os.getloadavg()],
        "sizes": {},
    }
    for size in SIZES_PX:
        results["sizes"][str(size)] = {
            "ap50": evaluate(data, size),
            "ms_per_frame": {f"{t}_threads": timing(data, size, t) for t in (1, 2)},
        }
    results["load_avg_after"] = [round(v, 2) for v in os.getloadavg()]
    path = write_results("detector_camvid", results)
    print(f"{len(data)} CamVid val frames; AP50 (floor) | ms per frame p50 / p95 wall (p50 CPU), 1 and 2 threads")
    print("size | " + " | ".join(CLASSES) + " | 1 thread | 2 threads")
    strict_aps = {s: {n: r["ap50"][n]["ap50_strict"] for n in CLASSES} for s, r in results["sizes"].items()}
    for size, r in results["sizes"].items():
        aps = [f"{r['ap50'][n]['ap50']:.3f} ({CLASSES[n].floor})" for n in CLASSES]
        ms = [f"{m['p50_ms']:.1f} / {m['p95_ms']:.1f} ({m['cpu_p50_ms']:.1f})" for m in r["ms_per_frame"].values()]
        print(f"{size} | " + " | ".join(aps + ms))
    print(f"AP50 strict (a detection inside an object's component that does not match it is false): {strict_aps}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
