"""CamVid's classes (the simulator's label ids too) and the scores computed from a confusion matrix."""

from __future__ import annotations

import numpy as np

CLASS_NAMES = (
    "sky", "building", "pole", "road", "pavement", "tree", "sign", "fence", "car", "pedestrian", "bicyclist",
)  # fmt: skip
POLE, ROAD, PAVEMENT = 2, 3, 4
VOID = 11  # unlabelled: ignored in training and scores


def confusion(truth: np.ndarray, prediction: np.ndarray, classes: int = len(CLASS_NAMES)) -> np.ndarray:
    """classes x classes counts, rows truth, columns prediction; void truth pixels are left out."""
    keep = truth < classes
    index = truth[keep].astype(np.int64) * classes + prediction[keep].astype(np.int64)
    return np.bincount(index, minlength=classes * classes).reshape(classes, classes)


def iou_per_class(matrix: np.ndarray) -> np.ndarray:
    """Intersection over union of each class (NaN where a class is neither present nor predicted)."""
    hit = np.diag(matrix).astype(np.float64)
    union = matrix.sum(0) + matrix.sum(1) - hit
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(union > 0, hit / union, np.nan)
