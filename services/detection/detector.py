"""COCO object detection with NanoDet-g (models/nanodet_g) on onnxruntime: letterbox, run, decode, class-aware NMS.

The frame is letterboxed, not stretched: scaled by input_size_px / max(height, width) with its aspect kept, centred
on a black square; boxes are mapped back to the frame's own pixels. Each stride (8, 16, 32) gives per anchor 80
sigmoid class scores and 4 sides (left, top, right, bottom) x 11 distance bins: a softmax per side, its expectation
times the stride is the side's distance from the anchor centre ((x + 0.5) * stride, (y + 0.5) * stride).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort  # type: ignore[import-untyped]

from wayfinder.domain.images import FrameError
from wayfinder.domain.onnx import ModelError, one_line, open_session

# The model's 80 classes in output order (COCO's categories without the 11 unused ids); coco_id indexes this.
COCO_LABELS: tuple[str, ...] = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard", "cell phone",
    "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase", "scissors", "teddy bear",
    "hair drier", "toothbrush",
)  # fmt: skip
STRIDES = (8, 16, 32)
BINS = 11  # distance bins per side: 0..10 strides
INPUT = "image"
SCORES = tuple(f"cls_s{s}" for s in STRIDES)
BOXES = tuple(f"box_s{s}" for s in STRIDES)
# NanoDet's normalisation, per BGR channel.
MEAN_BGR = np.array([103.53, 116.28, 123.675], np.float32)
STD_BGR = np.array([57.375, 57.12, 58.395], np.float32)
IOU_MAX = 0.6  # NanoDet's NMS threshold
CANDIDATES_MAX = 1000  # best (anchor, class) pairs kept before NMS, as NanoDet's nms_pre
DETECTIONS_MAX = 100


@dataclass(frozen=True)
class Detection:
    """One object in the input frame's pixels; coco_id indexes COCO_LABELS."""

    x0_px: float
    y0_px: float
    x1_px: float
    y1_px: float
    score: float
    coco_id: int
    label: str


def decode(
    scores: Sequence[np.ndarray], boxes: Sequence[np.ndarray], input_size_px: int, score_min: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per stride, scores [N, 80] and box bins [N, 44] (anchors row-major on a square input) -> the (anchor, class)
    pairs at or above score_min: boxes [K, 4] (x0, y0, x1, y1 in input pixels), scores [K], class ids [K]."""
    found_boxes, found_scores, found_ids = [], [], []
    for stride, cls, box in zip(STRIDES, scores, boxes, strict=True):
        anchor, coco_id = np.nonzero(cls >= score_min)
        if anchor.size == 0:
            continue
        logits = box[anchor].reshape(-1, 4, BINS)
        e = np.exp(logits - logits.max(axis=2, keepdims=True))
        distance_px = (e @ np.arange(BINS, dtype=np.float32)) / e.sum(axis=2) * stride
        grid_w = input_size_px // stride
        cx = (anchor % grid_w + 0.5) * stride
        cy = (anchor // grid_w + 0.5) * stride
        found_boxes.append(np.stack([cx, cy, cx, cy], axis=1) + distance_px * np.array([-1, -1, 1, 1]))
        found_scores.append(cls[anchor, coco_id])
        found_ids.append(coco_id)
    if not found_boxes:
        return np.zeros((0, 4)), np.zeros(0), np.zeros(0, np.int64)
    out_boxes, out_scores, out_ids = (
        np.concatenate(found_boxes),
        np.concatenate(found_scores),
        np.concatenate(found_ids),
    )
    np.clip(out_boxes, 0, input_size_px, out=out_boxes)
    return out_boxes, out_scores, out_ids


def nms(boxes: np.ndarray, scores: np.ndarray, class_ids: np.ndarray, iou_max: float = IOU_MAX) -> np.ndarray:
    """Greedy non-maximum suppression within each class: indices of the boxes kept, best score first."""
    # Offsetting each class's boxes far apart keeps classes from suppressing each other in one pass.
    shifted = boxes + (class_ids * (float(boxes.max(initial=0.0)) + 1.0))[:, None]
    area = (shifted[:, 2] - shifted[:, 0]) * (shifted[:, 3] - shifted[:, 1])
    order = np.argsort(-scores, kind="stable")
    keep = []
    while order.size:
        i, rest = order[0], order[1:]
        keep.append(i)
        lo = np.maximum(shifted[i, :2], shifted[rest, :2])
        hi = np.minimum(shifted[i, 2:], shifted[rest, 2:])
        inter = np.prod(np.clip(hi - lo, 0, None), axis=1)
        iou = inter / np.maximum(area[i] + area[rest] - inter, 1e-9)
        order = rest[iou <= iou_max]
    return np.asarray(keep, np.int64)


class Detector:
    """A loaded model at one square input size; detect() is not thread-safe (it reuses one input buffer)."""

    def __init__(self, session: ort.InferenceSession, input_size_px: int, path: Path) -> None:
        self.session, self.input_size_px, self.path = session, input_size_px, path
        self._blob = np.empty((1, 3, input_size_px, input_size_px), np.float32)
        self._black = -MEAN_BGR / STD_BGR
        # Normalising through a per-channel table is 5x faster than the arithmetic on each pixel.
        self._lut = ((np.arange(256, dtype=np.float32)[:, None] - MEAN_BGR) / STD_BGR).reshape(1, 256, 3)

    def detect(self, bgr: np.ndarray, score_min: float = 0.3) -> list[Detection]:
        height, width = check_frame(bgr)
        s = self.input_size_px
        scale = s / max(height, width)
        w, h = min(s, round(width * scale)), min(s, round(height * scale))
        dx, dy = (s - w) // 2, (s - h) // 2
        resized = cv2.resize(bgr, (w, h), interpolation=cv2.INTER_LINEAR) if (w, h) != (width, height) else bgr
        self._blob[0] = self._black[:, None, None]
        self._blob[0, :, dy : dy + h, dx : dx + w] = cv2.LUT(resized, self._lut).transpose(2, 0, 1)
        outputs = self.session.run([*SCORES, *BOXES], {INPUT: self._blob})
        boxes, scores, ids = decode([o[0] for o in outputs[:3]], [o[0] for o in outputs[3:]], s, score_min)
        if scores.size > CANDIDATES_MAX:
            best = np.argpartition(-scores, CANDIDATES_MAX)[:CANDIDATES_MAX]
            boxes, scores, ids = boxes[best], scores[best], ids[best]
        keep = nms(boxes, scores, ids)[:DETECTIONS_MAX]
        frame = (boxes[keep] - [dx, dy, dx, dy]) / scale
        np.clip(frame, 0, [width, height, width, height], out=frame)
        return [
            Detection(float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(p), int(c), COCO_LABELS[c])
            for b, p, c in zip(frame, scores[keep], ids[keep], strict=True)
        ]


def check_frame(bgr: object) -> tuple[int, int]:
    """(height, width) of an HxWx3 uint8 image; FrameError with one line otherwise."""
    if not isinstance(bgr, np.ndarray):
        raise FrameError(f"frame is a {type(bgr).__name__}, not a numpy array")
    if bgr.dtype != np.uint8:
        raise FrameError(f"frame dtype {bgr.dtype}, expected uint8")
    if bgr.ndim != 3 or bgr.shape[2] != 3 or bgr.shape[0] < 1 or bgr.shape[1] < 1:
        raise FrameError(f"frame shape {bgr.shape}, expected (height, width, 3) BGR")
    return bgr.shape[0], bgr.shape[1]


def load_detector(path: str | Path, input_size_px: int = 320, intra_op_threads: int = 1) -> Detector:
    """The NanoDet-g ONNX model at `path`, run at input_size_px x input_size_px (a multiple of 32) on
    intra_op_threads threads (one inter-op thread, sequential execution: depth keeps the other core)."""
    path = Path(path)
    if input_size_px < 32 or input_size_px % 32:
        raise ValueError(f"input_size_px {input_size_px}: must be a positive multiple of 32")
    session = open_session(path, intra_op_threads)
    inputs = {i.name: i.shape for i in session.get_inputs()}
    outputs = {o.name for o in session.get_outputs()}
    if set(inputs) != {INPUT} or len(inputs[INPUT]) != 4 or not outputs >= {*SCORES, *BOXES}:
        raise ModelError(
            f"{path}: not the NanoDet-g detector (inputs {sorted(inputs)}, outputs {sorted(outputs)}; "
            f"expected input {INPUT!r} and outputs {', '.join((*SCORES, *BOXES))})"
        )
    detector = Detector(session, input_size_px, path)
    check_output_shapes(detector)
    return detector


def check_output_shapes(detector: Detector) -> None:
    """One run on a blank input: each stride's outputs must have one row per anchor and 80 / 44 columns."""
    s = detector.input_size_px
    blank = np.zeros((1, 3, s, s), np.float32)
    try:
        outputs = detector.session.run([*SCORES, *BOXES], {INPUT: blank})
    except Exception as exc:
        raise ModelError(f"{detector.path}: fails to run at {s}x{s} ({one_line(exc)})") from None
    want = [(1, (s // st) ** 2, 80) for st in STRIDES] + [(1, (s // st) ** 2, 4 * BINS) for st in STRIDES]
    got = [o.shape for o in outputs]
    if got != want:
        raise ModelError(f"{detector.path}: output shapes {got} at {s}x{s}, expected {want}")
