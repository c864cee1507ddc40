"""The segmentation network (models/segmentation) on onnxruntime: a BGR frame in, per-pixel CamVid labels and
the winning class's probability out, at the network's input size (240x320).

The graph ends at 1/2 of its input (120x160 logits): the bilinear upsampling (OpenCV's half-pixel rule, the same as
the training's align_corners=False) and the softmax are done here, where they cost a fraction of what
onnxruntime's full-size Resize and channel Softmax do."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
import onnxruntime as ort  # type: ignore[import-untyped]

from services.segmentation.labels import CLASS_NAMES
from wayfinder.domain.images import FrameError
from wayfinder.domain.onnx import ModelError, one_line, open_session

INPUT, OUTPUT = "rgb", "logits"
INPUT_HW = (240, 320)
OUTPUT_STRIDE = 2


@dataclass(frozen=True)
class Segmentation:
    labels: np.ndarray  # HxW uint8 CamVid ids at the input size
    probability: np.ndarray  # HxW float32, the winning class's softmax probability


class Segmenter:
    """A loaded model; segment() is not thread-safe (it reuses one input buffer)."""

    def __init__(self, session: ort.InferenceSession, path: Path) -> None:
        self.session, self.path = session, path
        self._blob = np.empty((1, 3, *INPUT_HW), np.float32)

    def logits(self, bgr: np.ndarray) -> np.ndarray:
        """11 x 120 x 160 logits of a frame of any size (resized to the input, so it should be 4:3)."""
        check_frame(bgr)
        h, w = INPUT_HW
        small = bgr if bgr.shape[:2] == INPUT_HW else cv2.resize(bgr, (w, h), interpolation=cv2.INTER_AREA)
        np.multiply(small.transpose(2, 0, 1)[::-1], np.float32(1 / 255), out=self._blob[0])
        out: np.ndarray = self.session.run([OUTPUT], {INPUT: self._blob})[0][0]
        return out

    def segment(self, bgr: np.ndarray) -> Segmentation:
        return decode(self.logits(bgr), INPUT_HW)


def decode(logits: np.ndarray, size_hw: tuple[int, int]) -> Segmentation:
    """C x h x w logits to labels at size_hw (argmax of the bilinearly upsampled logits) and the winner's softmax
    probability (computed at the network's own 1/2 resolution, then upsampled: its exp on every class and
    full-size pixel would cost more than the network)."""
    size = (size_hw[1], size_hw[0])
    best = cv2.resize(logits[0], size, interpolation=cv2.INTER_LINEAR)
    labels = np.zeros(best.shape, np.uint8)
    for c in range(1, logits.shape[0]):  # numpy's argmax over a last axis of 11 is 5x slower
        channel = cv2.resize(logits[c], size, interpolation=cv2.INTER_LINEAR)
        labels[channel > best] = c
        np.maximum(best, channel, out=best)
    probability = 1.0 / np.exp(logits - logits.max(axis=0)).sum(axis=0)
    return Segmentation(labels, cv2.resize(probability.astype(np.float32), size, interpolation=cv2.INTER_LINEAR))


def check_frame(bgr: object) -> None:
    if not isinstance(bgr, np.ndarray) or bgr.dtype != np.uint8 or bgr.ndim != 3 or bgr.shape[2] != 3:
        shape = getattr(bgr, "shape", None)
        raise FrameError(f"frame {type(bgr).__name__} {shape}: expected an HxWx3 uint8 BGR array")
    if bgr.shape[0] < 8 or bgr.shape[1] < 8:
        raise FrameError(f"frame shape {bgr.shape}: too small")


def load_segmenter(path: str | Path, intra_op_threads: int = 1, cuda: bool = False) -> Segmenter:
    """The ONNX model at `path` on intra_op_threads threads (one inter-op thread: depth keeps the other core);
    with `cuda` the CUDA provider first where onnxruntime has it."""
    path = Path(path)
    providers = ["CPUExecutionProvider"]
    if cuda and "CUDAExecutionProvider" in ort.get_available_providers():
        providers.insert(0, "CUDAExecutionProvider")
    session = open_session(path, intra_op_threads, providers)
    inputs = {i.name: i.shape for i in session.get_inputs()}
    outputs = {o.name for o in session.get_outputs()}
    if set(inputs) != {INPUT} or OUTPUT not in outputs:
        raise ModelError(f"{path}: not the segmentation model (inputs {sorted(inputs)}, outputs {sorted(outputs)})")
    segmenter = Segmenter(session, path)
    try:
        got = segmenter.logits(np.zeros((*INPUT_HW, 3), np.uint8)).shape
    except Exception as exc:
        raise ModelError(f"{path}: fails to run at {INPUT_HW} ({one_line(exc)})") from None
    want = (len(CLASS_NAMES), INPUT_HW[0] // OUTPUT_STRIDE, INPUT_HW[1] // OUTPUT_STRIDE)
    if got != want:
        raise ModelError(f"{path}: output shape {got}, expected {want}")
    return segmenter
