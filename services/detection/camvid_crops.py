"""Object crops cut from CamVid's label images, for training and judging seed 004's recogniser (§3.2).

Objects (car, pedestrian, bicyclist, pole, sign) are connected components of one label (8-connected, at least
MIN_AREA_PX pixels), boxed with a margin; touching objects of one label form one component and give one crop (a
row of parked cars, a group of pedestrians), as a motion-based detector would also see them. Poles are thin: the
narrow side of a box is widened to at least a third of the long side, so that a crop has room for keypoints.
Tree and fence are regions, not objects, and one component often spans half the frame: a component larger than
WINDOW_FROM_PX on a side gives up to WINDOWS_PER_REGION square windows instead, of an object's size (the
region's short side clamped to WINDOW_SIDE_PX), the ones the label covers most. Background crops (sky, building,
road, pavement: nothing the recogniser knows) measure what its outlier rejection does.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

# CamVid label ids (../shared/data/camvid/README.md) and the recogniser's category for each.
CATEGORY_OF_ID = {8: "vehicle", 10: "bicycle", 9: "pedestrian", 2: "static", 6: "static", 5: "static", 7: "static"}
NAME_OF_ID = {2: "pole", 5: "tree", 6: "sign", 7: "fence", 8: "car", 9: "pedestrian", 10: "bicyclist"}
REGION_IDS = (5, 7)  # tree, fence: cut into windows when large
BACKGROUND_IDS = (0, 1, 3, 4)  # sky, building, road, pavement
BACKGROUND = "background"

MIN_AREA_PX = 200
MIN_SIDE_PX = 16
MARGIN = 0.1  # of the box's side, on each side
MAX_ASPECT = 3.0
WINDOW_FROM_PX = 128
WINDOW_SIDE_PX = (48, 112)
WINDOW_MIN_COVER = 0.5
WINDOWS_PER_REGION = 4
BACKGROUND_PER_FRAME = 3
BACKGROUND_MIN_COVER = 0.95


@dataclass(frozen=True)
class Crop:
    frame: str  # image file name, e.g. 0016E5_07959.png
    camvid_id: int  # the label the crop was cut for; -1 for background
    category: str  # "vehicle", "bicycle", "pedestrian", "static" or "background"
    box: tuple[int, int, int, int]  # x0, y0, x1, y1 in frame pixels, x1 and y1 exclusive

    def cut(self, image: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = self.box
        return image[y0:y1, x0:x1]


def split_frames(camvid_root: Path, split: str) -> list[tuple[Path, Path]]:
    """(image, label image) paths of a split ("train" or "val"), from its list file."""
    pairs = []
    for line in (camvid_root / f"{split}.txt").read_text().split("\n"):
        if line.strip():
            image, label = (camvid_root / p.removeprefix("/SegNet/CamVid/") for p in line.split())
            pairs.append((image, label))
    return pairs


def _grow(box: tuple[int, int, int, int], width_px: int, height_px: int) -> tuple[int, int, int, int]:
    """The box with MARGIN on every side and its narrow side widened to 1/MAX_ASPECT of the long one, clipped."""
    x0, y0, x1, y1 = box
    w, h = x1 - x0, y1 - y0
    half_w = max(w * (0.5 + MARGIN), max(w, h) / MAX_ASPECT / 2)
    half_h = max(h * (0.5 + MARGIN), max(w, h) / MAX_ASPECT / 2)
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return (
        max(0, round(cx - half_w)),
        max(0, round(cy - half_h)),
        min(width_px, round(cx + half_w)),
        min(height_px, round(cy + half_h)),
    )


def _windows(component: np.ndarray, box: tuple[int, int, int, int]) -> list[tuple[int, int, int, int]]:
    """Square windows tiling a large region's box, the ones the region covers most (at least WINDOW_MIN_COVER)."""
    x0, y0, x1, y1 = box
    side = int(np.clip(min(x1 - x0, y1 - y0), *WINDOW_SIDE_PX))
    integral = cv2.integral(component.astype(np.uint8))
    scored = []
    for wy in range(y0, max(y0, y1 - side) + 1, side):
        for wx in range(x0, max(x0, x1 - side) + 1, side):
            ey, ex = min(wy + side, component.shape[0]), min(wx + side, component.shape[1])
            inside = integral[ey, ex] - integral[wy, ex] - integral[ey, wx] + integral[wy, wx]
            cover = inside / ((ey - wy) * (ex - wx))
            if cover >= WINDOW_MIN_COVER:
                scored.append((-cover, wy, wx, (wx, wy, ex, ey)))
    return [w for *_, w in sorted(scored)[:WINDOWS_PER_REGION]]


def object_crops(frame: str, labels: np.ndarray) -> list[Crop]:
    """Crops of every known object in one label image (ids as CamVid's), in label id then component order."""
    height, width = labels.shape
    crops = []
    for camvid_id, category in sorted(CATEGORY_OF_ID.items()):
        mask = labels == camvid_id
        n, component_of, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
        for k in range(1, n):
            x, y, w, h, area = (int(v) for v in stats[k])
            if area < MIN_AREA_PX:
                continue
            if camvid_id in REGION_IDS and max(w, h) > WINDOW_FROM_PX:
                boxes = _windows(component_of == k, (x, y, x + w, y + h))
            else:
                boxes = [_grow((x, y, x + w, y + h), width, height)]
            for box in boxes:
                if box[2] - box[0] >= MIN_SIDE_PX and box[3] - box[1] >= MIN_SIDE_PX:
                    crops.append(Crop(frame, camvid_id, category, box))
    return crops


def background_crops(frame: str, labels: np.ndarray, rng: np.random.Generator) -> list[Crop]:
    """Up to BACKGROUND_PER_FRAME windows of object-like size and shape (32-128 px, aspect 1:2 to 2:1) that are
    almost all sky, building, road or pavement: crops of nothing the recogniser knows."""
    height, width = labels.shape
    integral = cv2.integral(np.isin(labels, BACKGROUND_IDS).astype(np.uint8))
    crops: list[Crop] = []
    for _ in range(40):
        side = rng.uniform(32, 128)
        aspect = 2.0 ** rng.uniform(-1, 1)
        w, h = min(width, round(side * np.sqrt(aspect))), min(height, round(side / np.sqrt(aspect)))
        x0, y0 = int(rng.integers(0, width - w + 1)), int(rng.integers(0, height - h + 1))
        x1, y1 = x0 + w, y0 + h
        inside = integral[y1, x1] - integral[y0, x1] - integral[y1, x0] + integral[y0, x0]
        if inside >= BACKGROUND_MIN_COVER * w * h:
            crops.append(Crop(frame, -1, BACKGROUND, (x0, y0, x1, y1)))
            if len(crops) == BACKGROUND_PER_FRAME:
                break
    return crops


def split_crops(camvid_root: Path, split: str, seed: int = 0) -> tuple[list[Crop], dict[str, np.ndarray]]:
    """Every object and background crop of a split and its frames' BGR images by file name; background windows
    are drawn with `seed` (the same crops on every run)."""
    rng = np.random.default_rng(seed)
    crops, images = [], {}
    for image_path, label_path in split_frames(camvid_root, split):
        labels = cv2.imread(str(label_path), cv2.IMREAD_GRAYSCALE)
        image = cv2.imread(str(image_path), cv2.IMREAD_COLOR)
        if labels is None or image is None:
            raise FileNotFoundError(f"{image_path} or {label_path}: cannot be read")
        images[image_path.name] = image
        crops += object_crops(image_path.name, labels)
        crops += background_crops(image_path.name, labels, rng)
    return crops, images


def frame_folds(crops: list[Crop], folds: int) -> np.ndarray:
    """A fold index per crop for cross-validation within a split: each sequence's frames (the name's prefix, e.g.
    0016E5) cut into `folds` runs of consecutive frames, so that a fold's neighbours in time sit in the same fold
    (CamVid frames 1 s apart share their objects)."""
    sequence = [c.frame.split("_")[0] for c in crops]
    number = [int("".join(ch for ch in c.frame.split("_")[1] if ch.isdigit())) for c in crops]
    fold = np.zeros(len(crops), int)
    for s in set(sequence):
        mine = np.array([q == s for q in sequence])
        frames = np.unique(np.array(number)[mine])
        edges = frames[[len(frames) * k // folds for k in range(1, folds)]]
        fold[mine] = np.searchsorted(edges, np.array(number)[mine], side="right")
    return fold
