"""The COCO detector (services/detection/detector.py) on the shared images, its model checks and frame checks,
decode and NMS on hand-built outputs, and the hazard table (services/detection/coco_hazards.py)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from services.detection import coco_hazards
from services.detection.coco_hazards import COCO_HAZARDS, HIGH, LOW, MEDIUM, SEED001_CLASSES
from services.detection.detector import (
    BINS,
    COCO_LABELS,
    Detection,
    Detector,
    FrameError,
    ModelError,
    decode,
    load_detector,
    nms,
)
from tests.helpers import SHARED_DATA, needs_shared
from wayfinder.settings import REPO_ROOT

pytestmark = pytest.mark.unit

MODEL = REPO_ROOT / "models" / "nanodet_g" / "nanodet_g.onnx"
IMAGES = SHARED_DATA / "images"


@pytest.fixture(scope="module")
def detector() -> Detector:
    return load_detector(MODEL)


def labels(found: list[Detection]) -> list[str]:
    return [d.label for d in found]


def image(name: str) -> np.ndarray:
    bgr = cv2.imread(str(IMAGES / name))
    assert bgr is not None, name
    return bgr


@needs_shared("images/bus.jpg")
def test_bus_and_its_people(detector: Detector) -> None:
    bgr = image("bus.jpg")
    found = detector.detect(bgr)
    assert labels(found).count("person") >= 3, found
    (bus,) = (d for d in found if d.label == "bus")
    height, width = bgr.shape[:2]
    # The bus spans the frame's width, from about a fifth of its height to about 70 %.
    assert bus.x1_px - bus.x0_px > 0.85 * width and 0.15 * height < bus.y0_px < 0.3 * height < 0.65 * height < bus.y1_px
    for d in found:
        assert 0 <= d.x0_px < d.x1_px <= width and 0 <= d.y0_px < d.y1_px <= height
        assert 0.3 <= d.score <= 1 and COCO_LABELS[d.coco_id] == d.label


@needs_shared("images/bus.jpg")
def test_mirrored_frame_gives_mirrored_boxes(detector: Detector) -> None:
    bgr = image("bus.jpg")
    (bus,) = (d for d in detector.detect(bgr) if d.label == "bus")
    (mirrored,) = (d for d in detector.detect(np.ascontiguousarray(bgr[:, ::-1])) if d.label == "bus")
    height, width = bgr.shape[:2]
    # The network is not exactly mirror-symmetric: 2.5 % of the frame (8 px of the 320 input); a box mapped
    # back without the letterbox's margin would be 135 px off.
    tolerance_px = 0.025 * height
    assert mirrored.x0_px == pytest.approx(width - bus.x1_px, abs=tolerance_px)
    assert mirrored.x1_px == pytest.approx(width - bus.x0_px, abs=tolerance_px)
    assert mirrored.y0_px == pytest.approx(bus.y0_px, abs=tolerance_px)


@needs_shared("images/person.jpg", "images/dog.jpg")
def test_person_and_dog_images(detector: Detector) -> None:
    found = detector.detect(image("person.jpg"))  # a woman, her dog on the left and a horse on the right
    person = max((d for d in found if d.label == "person"), key=lambda d: d.score)
    dog = max((d for d in found if d.label == "dog"), key=lambda d: d.score)
    assert dog.x1_px < person.x1_px
    assert any(d.label in {"horse", "cow", "sheep"} and d.x0_px > person.x1_px for d in found), found
    assert {"dog", "bicycle", "car"} <= set(labels(detector.detect(image("dog.jpg"))))


@needs_shared("images/bus.jpg")
def test_runs_at_416() -> None:
    found = load_detector(MODEL, input_size_px=416, intra_op_threads=2).detect(image("bus.jpg"))
    assert "bus" in labels(found) and labels(found).count("person") >= 3


def assert_one_line_naming(exc: pytest.ExceptionInfo[ModelError], path: Path) -> None:
    message = str(exc.value)
    assert str(path) in message and "\n" not in message


def test_missing_model(tmp_path: Path) -> None:
    path = tmp_path / "absent.onnx"
    with pytest.raises(ModelError) as exc:
        load_detector(path)
    assert_one_line_naming(exc, path)


def test_corrupt_model(tmp_path: Path) -> None:
    path = tmp_path / "corrupt.onnx"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ModelError) as exc:
        load_detector(path)
    assert_one_line_naming(exc, path)


def proto_field(number: int, payload: bytes | int) -> bytes:
    """One protobuf field: a varint, or length-delimited bytes."""

    def varint(v: int) -> bytes:
        out = bytearray()
        while True:
            out.append((v & 0x7F) | (0x80 if v > 0x7F else 0))
            v >>= 7
            if not v:
                return bytes(out)

    if isinstance(payload, int):
        return varint(number << 3) + varint(payload)
    return varint(number << 3 | 2) + varint(len(payload)) + payload


def identity_onnx() -> bytes:
    """A valid ONNX model, y = Identity(x) on a float [1] tensor, written field by field (onnx is not installed)."""
    tensor_1 = proto_field(1, proto_field(1, 1) + proto_field(2, proto_field(1, proto_field(1, 1))))
    value = {name: proto_field(1, name.encode()) + proto_field(2, tensor_1) for name in ("x", "y")}
    node = proto_field(1, b"x") + proto_field(2, b"y") + proto_field(4, b"Identity")
    graph = proto_field(1, node) + proto_field(2, b"g") + proto_field(11, value["x"]) + proto_field(12, value["y"])
    return proto_field(1, 7) + proto_field(7, graph) + proto_field(8, proto_field(2, 13))


def test_wrong_model(tmp_path: Path) -> None:
    path = tmp_path / "identity.onnx"
    path.write_bytes(identity_onnx())
    with pytest.raises(ModelError, match="not the NanoDet-g detector") as exc:
        load_detector(path)
    assert_one_line_naming(exc, path)


@pytest.mark.parametrize(
    "frame",
    [
        np.zeros((240, 320), np.uint8),
        np.zeros((240, 320, 4), np.uint8),
        np.zeros((0, 320, 3), np.uint8),
        np.zeros((240, 320, 3), np.float32),
        [[0, 0, 0]],
    ],
    ids=["gray", "bgra", "empty", "float32", "list"],
)
def test_wrong_frame(detector: Detector, frame: object) -> None:
    with pytest.raises(FrameError) as exc:
        detector.detect(frame)  # type: ignore[arg-type]
    assert "\n" not in str(exc.value)


def test_decode_one_anchor() -> None:
    size = 64  # grids 8x8, 4x4, 2x2
    scores = [np.zeros(((size // s) ** 2, 80), np.float32) for s in (8, 16, 32)]
    boxes = [np.zeros(((size // s) ** 2, 4 * BINS), np.float32) for s in (8, 16, 32)]
    anchor = 2 * 4 + 3  # stride 16, column 3, row 2: centre (56, 40)
    scores[1][anchor, 2] = 0.9
    # Per side (left, top, right, bottom) a distribution over the 11 bins with a known mean, in strides.
    means = []
    for side, (bins, weights) in enumerate(
        [((1,), (1.0,)), ((0, 2), (0.5, 0.5)), ((0,), (1.0,)), ((1, 3), (0.75, 0.25))]
    ):
        p = np.full(BINS, 1e-12)
        p[list(bins)] = weights
        boxes[1][anchor, side * BINS : (side + 1) * BINS] = np.log(p)
        means.append(float(np.dot(bins, weights)))
    found, found_scores, ids = decode(scores, boxes, size, score_min=0.3)
    left, top, right, bottom = (16 * m for m in means)  # 16, 16, 0, 24
    np.testing.assert_allclose(found, [[56 - left, 40 - top, 56 + right, min(40 + bottom, size)]], atol=1e-3)
    assert found_scores.tolist() == pytest.approx([0.9]) and ids.tolist() == [2]
    assert decode(scores, boxes, size, score_min=0.95)[0].shape == (0, 4)


def test_nms_removes_the_duplicate_within_a_class() -> None:
    boxes = np.array([[10, 10, 50, 90], [12, 11, 52, 88], [10, 10, 50, 90], [100, 10, 140, 90]], float)
    scores = np.array([0.8, 0.9, 0.7, 0.5])
    ids = np.array([0, 0, 2, 0])  # the third is a car on the person: another class, kept
    assert nms(boxes, scores, ids).tolist() == [1, 2, 3]


def test_seed001_classes() -> None:
    levels = list(SEED001_CLASSES.values())
    assert (len(levels), levels.count(LOW), levels.count(MEDIUM), levels.count(HIGH)) == (22, 15, 1, 6)
    assert {"car", "truck", "bus", "motorcycle", "scooter", "bicycle"} == {
        c for c, h in SEED001_CLASSES.items() if h == HIGH
    }


def test_every_coco_label_is_mapped_or_dropped() -> None:
    assert set(COCO_HAZARDS) | set(coco_hazards.DROPPED_COCO) == set(COCO_LABELS)
    assert not set(COCO_HAZARDS) & set(coco_hazards.DROPPED_COCO)
    assert "cell phone" in coco_hazards.DROPPED_COCO
    for label, h in COCO_HAZARDS.items():
        if h.seed_class in SEED001_CLASSES:
            assert h.hazard_level == SEED001_CLASSES[h.seed_class], label
    assert set(coco_hazards.UNSEEN_BY_COCO) >= {"pole", "bollard", "tree trunk", "scooter"}
    assert not set(coco_hazards.UNSEEN_BY_COCO) & {"car", "person", "bicycle", "bench"}


def test_low_and_medium_only_when_near() -> None:
    near, far = coco_hazards.NEAR_RANGE_M - 0.1, coco_hazards.NEAR_RANGE_M + 0.1
    bench, person, car = COCO_HAZARDS["bench"], COCO_HAZARDS["person"], COCO_HAZARDS["car"]
    assert [coco_hazards.reported(h, near) for h in (bench, person, car)] == [True, True, True]
    assert [coco_hazards.reported(h, far) for h in (bench, person, car)] == [False, False, True]
