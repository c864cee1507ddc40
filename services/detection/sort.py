"""SORT (Bewley et al. 2016, seed 001 [43]) on image boxes: a constant-velocity Kalman filter per track on
(centre u, v, area s, aspect r), Hungarian assignment on 1 - IoU (scipy), a track confirmed after `min_hits`
matches and dropped after `max_age` frames without one. The matrices are the paper's reference implementation's."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

_F = np.eye(7)
_F[0, 4] = _F[1, 5] = _F[2, 6] = 1.0
_H = np.eye(4, 7)
_R = np.diag([1.0, 1.0, 10.0, 10.0])
_Q = np.diag([1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 1e-4])
_P0 = np.diag([10.0, 10.0, 10.0, 10.0, 1e4, 1e4, 1e4])


def _to_z(box: np.ndarray) -> np.ndarray:
    w, h = box[2] - box[0], box[3] - box[1]
    return np.array([box[0] + w / 2, box[1] + h / 2, w * h, w / max(h, 1e-6)])


def _to_box(x: np.ndarray) -> np.ndarray:
    s, r = max(x[2], 1e-6), max(x[3], 1e-6)
    w = np.sqrt(s * r)
    h = s / w
    return np.array([x[0] - w / 2, x[1] - h / 2, x[0] + w / 2, x[1] + h / 2])


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of every box in `a` (N, 4: x0, y0, x1, y1) with every box in `b` (M, 4)."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)))
    x0 = np.maximum(a[:, None, 0], b[None, :, 0])
    y0 = np.maximum(a[:, None, 1], b[None, :, 1])
    x1 = np.minimum(a[:, None, 2], b[None, :, 2])
    y1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x1 - x0, 0, None) * np.clip(y1 - y0, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)


def assign(cost: np.ndarray, max_cost: float) -> list[tuple[int, int]]:
    """Minimum-cost one-to-one pairs (row, column) with cost <= max_cost (Hungarian, scipy)."""
    if cost.size == 0:
        return []
    rows, cols = linear_sum_assignment(cost)
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if cost[r, c] <= max_cost]


class _BoxFilter:
    def __init__(self, box: np.ndarray) -> None:
        self.x = np.zeros(7)
        self.x[:4] = _to_z(box)
        self.p = _P0.copy()

    def predict(self) -> np.ndarray:
        if self.x[2] + self.x[6] <= 0:  # the area may not go negative
            self.x[6] = 0.0
        self.x = _F @ self.x
        self.p = _F @ self.p @ _F.T + _Q
        return _to_box(self.x)

    def update(self, box: np.ndarray) -> None:
        y = _to_z(box) - _H @ self.x
        s = _H @ self.p @ _H.T + _R
        k = self.p @ _H.T @ np.linalg.inv(s)
        self.x = self.x + k @ y
        self.p = (np.eye(7) - k @ _H) @ self.p

    @property
    def box(self) -> np.ndarray:
        return _to_box(self.x)


@dataclass
class BoxTrack:
    track_id: int
    box: np.ndarray  # x0, y0, x1, y1 in pixels: the filter's estimate
    hits: int = 1  # consecutive frames matched
    age_frames: int = 0  # frames since the last match
    detection: int = -1  # index of this frame's matched detection, -1 when coasting


class Sort:
    """`step` once per frame with that frame's boxes; returns the tracks confirmed and matched in it."""

    def __init__(self, max_age_frames: int = 3, min_hits: int = 3, iou_min: float = 0.3) -> None:
        self.max_age_frames, self.min_hits, self.iou_min = max_age_frames, min_hits, iou_min
        self._tracks: list[tuple[BoxTrack, _BoxFilter]] = []
        self._next_id = 1
        self._frames = 0

    def step(self, boxes: Sequence[Sequence[float]] | np.ndarray) -> list[BoxTrack]:
        self._frames += 1
        dets = np.asarray(boxes, dtype=float).reshape(-1, 4)
        predicted = np.array([f.predict() for _, f in self._tracks]).reshape(-1, 4)
        pairs = assign(1.0 - iou_matrix(dets, predicted), 1.0 - self.iou_min)
        matched_tracks = set()
        for t, _ in self._tracks:
            t.detection = -1
        for d, ti in pairs:
            track, kf = self._tracks[ti]
            kf.update(dets[d])
            track.hits += 1
            track.age_frames = 0
            track.detection = d
            matched_tracks.add(ti)
        for ti, (track, _) in enumerate(self._tracks):
            if ti not in matched_tracks:
                track.age_frames += 1
                track.hits = 0
        for d in set(range(len(dets))) - {d for d, _ in pairs}:
            kf = _BoxFilter(dets[d])
            self._tracks.append((BoxTrack(self._next_id, kf.box, detection=d), kf))
            self._next_id += 1
        self._tracks = [(t, f) for t, f in self._tracks if t.age_frames <= self.max_age_frames]
        out = []
        for track, kf in self._tracks:
            track.box = kf.box
            # As SORT: a track reports once it has min_hits matches in a row, or in the first frames of a run.
            if track.age_frames == 0 and (track.hits >= self.min_hits or self._frames <= self.min_hits):
                out.append(track)
        return out
