"""Seed 004 §3.1.1, foreground object detection: the outlier points' motion vectors on an annulus, k-means, then
clusters split where their points are spatially disconnected and merged where their masks overlap."""

from __future__ import annotations

import cv2
import numpy as np

KMEANS_CRITERIA = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_MAX_ITER, 30, 1e-4)


def annulus(flow_px: np.ndarray, max_magnitude_px: float) -> np.ndarray:
    """Eqs. 4-5: each motion vector keeps its orientation and gets the radius d = 1 + M/M_max, so that all lie
    between the circles of radii 1 and 2 and orientations 0 and 2π are the same place."""
    magnitude = np.hypot(flow_px[:, 0], flow_px[:, 1])
    angle = np.arctan2(flow_px[:, 1], flow_px[:, 0])
    d = 1.0 + magnitude / max(max_magnitude_px, 1e-9)
    return np.stack([d * np.cos(angle), d * np.sin(angle)], axis=1).astype(np.float32)


def kmeans_labels(samples: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Eq. 6 by cv2.kmeans, started from k-means++ centres drawn with `rng` (OpenCV's own seeding would draw
    from its process-wide RNG): the same samples and rng state give the same labels."""
    n = len(samples)
    k = min(k, n)
    centres = [samples[rng.integers(n)]]
    d2 = np.sum((samples - centres[0]) ** 2, axis=1)
    for _ in range(1, k):
        total = float(d2.sum())
        pick = rng.integers(n) if total <= 0.0 else rng.choice(n, p=d2 / total)
        centres.append(samples[pick])
        d2 = np.minimum(d2, np.sum((samples - samples[pick]) ** 2, axis=1))
    start = np.stack(centres)
    labels = np.argmin(((samples[:, None, :] - start[None]) ** 2).sum(axis=2), axis=1).astype(np.int32)
    _, labels, _ = cv2.kmeans(samples, k, labels.reshape(-1, 1), KMEANS_CRITERIA, 1, cv2.KMEANS_USE_INITIAL_LABELS)
    return labels.ravel()


def spatial_groups(
    points_px: np.ndarray,
    labels: np.ndarray,
    shape: tuple[int, int],
    half_px: int,
    merge_overlap: float,
) -> list[np.ndarray]:
    """Indices into `points_px`, one array per object. A cluster's mask is the union of squares of side
    2·half_px + 1 around its points (seed: twice the grid cell); a cluster whose mask has several connected
    parts is split into them; two groups are merged when their masks' common area exceeds `merge_overlap` of
    the smaller mask (the seed's "15 % of the total binary mask size")."""
    h, w = shape
    xy = np.clip(np.round(points_px).astype(np.intp), 0, [w - 1, h - 1])
    kernel = np.ones((2 * half_px + 1, 2 * half_px + 1), np.uint8)
    groups: list[np.ndarray] = []
    masks: list[_Mask] = []
    for label in np.unique(labels):
        idx = np.flatnonzero(labels == label)
        # Each cluster's mask only over its points' box (plus the squares' reach): most clusters are small.
        x0, y0 = np.maximum(xy[idx].min(axis=0) - half_px, 0)
        x1, y1 = np.minimum(xy[idx].max(axis=0) + half_px + 1, [w, h])
        seeds = np.zeros((y1 - y0, x1 - x0), np.uint8)
        seeds[xy[idx, 1] - y0, xy[idx, 0] - x0] = 1
        count, parts = cv2.connectedComponents(cv2.dilate(seeds, kernel), connectivity=8)
        part_of_point = parts[xy[idx, 1] - y0, xy[idx, 0] - x0]
        for part in range(1, count):
            groups.append(idx[part_of_point == part])
            masks.append(_Mask.of(parts == part, int(x0), int(y0)))
    return [np.concatenate([groups[i] for i in members]) for members in _merged(masks, merge_overlap)]


class _Mask:
    """A binary mask cut to its bounding box, placed at (x0, y0) in the frame."""

    def __init__(self, pixels: np.ndarray, x0: int, y0: int) -> None:
        self.pixels, self.x0, self.y0 = pixels, x0, y0
        self.x1, self.y1 = x0 + pixels.shape[1], y0 + pixels.shape[0]
        self.area = int(np.count_nonzero(pixels))

    @classmethod
    def of(cls, full: np.ndarray, x0: int, y0: int) -> _Mask:
        x, y, w, h = cv2.boundingRect(full.astype(np.uint8))
        return cls(full[y : y + h, x : x + w], x0 + x, y0 + y)

    def common(self, other: _Mask) -> int:
        x0, y0 = max(self.x0, other.x0), max(self.y0, other.y0)
        x1, y1 = min(self.x1, other.x1), min(self.y1, other.y1)
        if x0 >= x1 or y0 >= y1:
            return 0
        a = self.pixels[y0 - self.y0 : y1 - self.y0, x0 - self.x0 : x1 - self.x0]
        b = other.pixels[y0 - other.y0 : y1 - other.y0, x0 - other.x0 : x1 - other.x0]
        return int(np.count_nonzero(a & b))


def _merged(masks: list[_Mask], merge_overlap: float) -> list[list[int]]:
    """Groups of mask indices, joined (transitively) where two masks overlap above the threshold."""
    parent = list(range(len(masks)))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for i in range(len(masks)):
        for j in range(i + 1, len(masks)):
            if masks[i].common(masks[j]) > merge_overlap * min(masks[i].area, masks[j].area):
                parent[root(j)] = root(i)
    members: dict[int, list[int]] = {}
    for i in range(len(masks)):
        members.setdefault(root(i), []).append(i)
    return list(members.values())
