"""Stereo calibration from chessboard pairs (OpenCV), and the rectification the camera service applies."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-5)


class CalibrationError(ValueError):
    pass


@dataclass(frozen=True)
class StereoCalibration:
    image_size: tuple[int, int]  # width, height
    k1: np.ndarray
    d1: np.ndarray
    k2: np.ndarray
    d2: np.ndarray
    r: np.ndarray
    t: np.ndarray  # metres
    rms_px: float
    pairs_used: int

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.t))

    def save(self, path: Path) -> None:
        doc = {
            "image_size": list(self.image_size),
            "rms_px": self.rms_px,
            "pairs_used": self.pairs_used,
            **{k: getattr(self, k).tolist() for k in ("k1", "d1", "k2", "d2", "r", "t")},
        }
        path.write_text(json.dumps(doc, indent=2) + "\n")

    @classmethod
    def load(cls, path: Path) -> StereoCalibration:
        try:
            doc = json.loads(path.read_text())
            arrays = (np.array(doc[k], dtype=float) for k in ("k1", "d1", "k2", "d2", "r", "t"))
            return cls(tuple(doc["image_size"]), *arrays, float(doc["rms_px"]), int(doc["pairs_used"]))
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise CalibrationError(f"cannot read calibration {path}: {exc}") from None


def find_corners(image: np.ndarray, board: tuple[int, int]) -> np.ndarray | None:
    gray = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
    found, corners = cv2.findChessboardCorners(gray, board, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if not found:
        return None
    return cv2.cornerSubPix(gray, corners, (11, 11), (-1, -1), CRITERIA)


def calibrate(lefts: list[Path], rights: list[Path], board: tuple[int, int], square_m: float) -> StereoCalibration:
    """Intrinsics of both cameras, then their relative pose, from pairs where the board is found in both."""
    if len(lefts) != len(rights) or not lefts:
        raise CalibrationError(f"{len(lefts)} left and {len(rights)} right images: need equal, non-zero counts")
    grid = np.zeros((board[0] * board[1], 3), np.float32)
    grid[:, :2] = np.mgrid[0 : board[0], 0 : board[1]].T.reshape(-1, 2) * square_m
    obj, pts1, pts2, size = [], [], [], None
    for lp, rp in zip(lefts, rights, strict=True):
        left, right = cv2.imread(str(lp)), cv2.imread(str(rp))
        if left is None or right is None:
            raise CalibrationError(f"cannot read {lp if left is None else rp}")
        size = (left.shape[1], left.shape[0])
        c1, c2 = find_corners(left, board), find_corners(right, board)
        if c1 is not None and c2 is not None:
            obj.append(grid)
            pts1.append(c1)
            pts2.append(c2)
    if len(obj) < 5:
        raise CalibrationError(f"board {board[0]}x{board[1]} found in only {len(obj)} pairs (need 5)")
    _, k1, d1, _, _ = cv2.calibrateCamera(obj, pts1, size, None, None)
    _, k2, d2, _, _ = cv2.calibrateCamera(obj, pts2, size, None, None)
    rms, k1, d1, k2, d2, r, t, _, _ = cv2.stereoCalibrate(
        obj, pts1, pts2, k1, d1, k2, d2, size, criteria=CRITERIA, flags=cv2.CALIB_USE_INTRINSIC_GUESS
    )
    return StereoCalibration(size, k1, d1, k2, d2, r, t.ravel(), float(rms), len(obj))


@dataclass(frozen=True)
class Rectifier:
    """Remap tables that turn a raw pair into a row-aligned pair, and the rectified intrinsics."""

    map1: tuple[np.ndarray, np.ndarray]
    map2: tuple[np.ndarray, np.ndarray]
    p1: np.ndarray
    baseline_m: float
    size: tuple[int, int]

    @classmethod
    def from_calibration(cls, c: StereoCalibration) -> Rectifier:
        r1, r2, p1, p2, _, _, _ = cv2.stereoRectify(
            c.k1, c.d1, c.k2, c.d2, c.image_size, c.r, c.t.reshape(3, 1), flags=cv2.CALIB_ZERO_DISPARITY, alpha=0
        )
        m1 = cv2.initUndistortRectifyMap(c.k1, c.d1, r1, p1, c.image_size, cv2.CV_16SC2)
        m2 = cv2.initUndistortRectifyMap(c.k2, c.d2, r2, p2, c.image_size, cv2.CV_16SC2)
        return cls(m1, m2, p1, abs(float(p2[0, 3] / p2[0, 0])), c.image_size)

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return (cv2.remap(left, *self.map1, cv2.INTER_LINEAR), cv2.remap(right, *self.map2, cv2.INTER_LINEAR))


def rectified_row_error(rectifier: Rectifier, lefts: list[Path], rights: list[Path], board: tuple[int, int]) -> float:
    """Mean |row difference| of the board's corners found in both rectified images of each pair."""
    errors = []
    for lp, rp in zip(lefts, rights, strict=True):
        left, right = rectifier.rectify(cv2.imread(str(lp)), cv2.imread(str(rp)))
        a, b = find_corners(left, board), find_corners(right, board)
        if a is not None and b is not None:
            errors.append(float(np.abs(a.reshape(-1, 2)[:, 1] - b.reshape(-1, 2)[:, 1]).mean()))
    if not errors:
        raise CalibrationError("the board is found in no rectified pair")
    return float(np.mean(errors))
