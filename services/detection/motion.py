"""Seed 004's class-agnostic motion path (§3.1.1): FAST points kept on a grid by Harris response, pyramidal
Lucas-Kanade with a forward-backward check, four local homographies for the camera's own motion, and the points
that fit none of them clustered into moving regions (motion_clusters). Then §3.1.2: a distance for each region
from the sonar beam its bearing falls in, 5 m when no sensor sees it, and urgent when it approaches within 2 m."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from services.detection.motion_clusters import annulus, kmeans_labels, spatial_groups

REFERENCE_AREA_PX = 320 * 240  # the seed's frame size, where it keeps 1000 points
SHIFT_TRIES = 32


@dataclass(frozen=True)
class MotionConfig:
    width_px: int = 320
    height_px: int = 240
    points_at_320x240: int = 1000  # N_points, scaled with the frame's area so the grid cell keeps its size
    # Smoothing before everything: rendered textures alias (no mipmapping) and flicker from frame to frame.
    blur_sigma_px: float = 1.0
    fast_threshold: int = 5
    lk_window_px: int = 9
    lk_levels: int = 3
    lk_iterations: int = 10
    forward_backward_px: float = 0.5  # a point tracked back lands farther than this from its start: dropped
    other_quadrants_share: float = 0.25  # of the other quadrants' points, in each quadrant's homography
    ransac_px: float = 1.0  # Th_1: error under a homography above this is off that homography
    min_homography_points: int = 12
    # A foreground point needs this many foreground neighbours (within two grid cells) moving like it, within
    # coherence_px: lone mismatches (repeated or aliased texture fools LK both ways) are dropped before k-means.
    coherent_neighbours: int = 2
    coherence_px: float = 1.0
    coherence_share: float = 0.1
    clusters: int = 10  # k
    merge_overlap: float = 0.15
    min_region_points: int = 6
    # The camera's own motion, where the caller knows it (Ego): a quadrant's homography that moves its points
    # farther than ego_base_px from where the camera's turn alone puts them, plus what walking can shift a static
    # point nearer than ego_near_m, fits something that moves, not the background. A car filling a quadrant
    # otherwise gives that quadrant its homography, and every one of its points reads as background.
    ego_base_px: float = 3.0
    ego_near_m: float = 1.5
    approaching_per_s: float = 0.2  # growth rate (1/s) above which a region is approaching (contact in < 5 s)
    max_gap_s: float = 0.5  # frames farther apart than this are not tracked across: the path starts again
    seed: int = 0

    @property
    def points(self) -> int:
        return max(4, round(self.points_at_320x240 * self.width_px * self.height_px / REFERENCE_AREA_PX))

    @property
    def cell_px(self) -> float:
        """Side of a grid cell: the seed's Grid_cell = I_W·I_H / N_points is the cell's area."""
        return math.sqrt(self.width_px * self.height_px / self.points)


@dataclass(frozen=True)
class MovingRegion:
    box_px: tuple[int, int, int, int]  # x0, y0, x1, y1 in the current frame, x1/y1 exclusive
    points_px: np.ndarray  # (n, 2) float32: the region's points in the current frame
    motion_px: tuple[float, float]  # mean image displacement of its points since the previous frame
    growth: float  # spread of its points now / in the previous frame
    growth_per_s: float  # (growth - 1) / dt: the inverse of the time to contact
    approaching: bool
    stamp_ns: int


@dataclass(frozen=True)
class Ego:
    """The camera's motion between the previous frame and this one, from the IMU and odometry: the homography of
    its rotation (what a static point at infinity does in the image) and how far it walked."""

    rotation_homography: np.ndarray  # 3x3, previous frame's pixels to this frame's, at the configured size
    walked_m: float
    fx_px: float  # at the configured size

    def allowance_px(self, c: MotionConfig) -> float:
        return c.ego_base_px + self.fx_px * self.walked_m / c.ego_near_m


def rotation_homography(k: np.ndarray, up_camera: np.ndarray, turned_right_deg: float) -> np.ndarray:
    """K R K^-1 for a camera (intrinsics `k`) turning right by `turned_right_deg` about the world's up, which is
    `up_camera` in its frame (x right, y down, z forward)."""
    r, _ = cv2.Rodrigues(np.asarray(up_camera, float) * math.radians(turned_right_deg))
    return k @ r @ np.linalg.inv(k)


@dataclass(frozen=True)
class StepStats:
    tracked: int  # points that passed the forward-backward check
    foreground: int  # of those, off all four homographies and moving like 2 neighbours (coherent)
    homographies: int  # quadrants with a homography (of 4)
    regions: int


class MotionPath:
    """Holds the previous frame and its points; `step` gives the regions that moved between it and the new one."""

    def __init__(self, config: MotionConfig | None = None) -> None:
        self.config = config or MotionConfig()
        c = self.config
        self._fast = cv2.FastFeatureDetector.create(threshold=c.fast_threshold, nonmaxSuppression=True)
        self._cols = max(1, round(c.width_px / c.cell_px))
        self._rows = max(1, round(c.height_px / c.cell_px))
        self._rng = np.random.default_rng(c.seed)
        self._lk_criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, c.lk_iterations, 0.03)
        self._prev: tuple[np.ndarray, np.ndarray, int] | None = None  # frame, its points, stamp
        self.last = StepStats(0, 0, 0, 0)

    @property
    def previous_stamp_ns(self) -> int | None:
        """The stamp of the frame the next step is measured from."""
        return None if self._prev is None else self._prev[2]

    def step(self, gray_u8: np.ndarray, stamp_ns: int, ego: Ego | None = None) -> list[MovingRegion]:
        """The moving regions between the previous frame and `gray_u8` (HxW uint8, the configured size), with the
        camera's own motion since then if known. The first frame, one after a gap over max_gap_s or one not after
        the previous gives none and starts again."""
        c = self.config
        if gray_u8.dtype != np.uint8 or gray_u8.shape != (c.height_px, c.width_px):
            raise ValueError(
                f"motion path wants a {c.height_px}x{c.width_px} uint8 grey frame, got {gray_u8.shape} {gray_u8.dtype}"
            )
        if c.blur_sigma_px > 0:
            gray_u8 = cv2.GaussianBlur(gray_u8, (0, 0), c.blur_sigma_px)
        prev, self._prev = self._prev, (gray_u8, self.select_points(gray_u8), stamp_ns)
        self.last = StepStats(0, 0, 0, 0)
        if prev is None:
            return []
        prev_gray, prev_points, prev_stamp_ns = prev
        dt_s = (stamp_ns - prev_stamp_ns) * 1e-9
        if not 0.0 < dt_s <= c.max_gap_s or len(prev_points) < c.min_homography_points:
            return []
        p1, p2 = self._track(prev_gray, gray_u8, prev_points)
        moving, fitted = self._off_background(p1, p2, ego)
        moving = self._coherent(p2, p2 - p1, moving)
        self.last = StepStats(len(p1), int(moving.sum()), fitted, 0)
        if (fitted == 0 and ego is None) or moving.sum() < c.min_region_points:
            return []
        flow = p2 - p1
        samples = annulus(flow[moving], float(np.hypot(flow[:, 0], flow[:, 1]).max()))
        labels = kmeans_labels(samples, c.clusters, self._rng)
        half_px = round(c.cell_px)
        groups = spatial_groups(p2[moving], labels, (c.height_px, c.width_px), half_px, c.merge_overlap)
        regions = [
            self._region(p1[moving][g], p2[moving][g], dt_s, stamp_ns) for g in groups if len(g) >= c.min_region_points
        ]
        self.last = StepStats(len(p1), int(moving.sum()), fitted, len(regions))
        return regions

    def select_points(self, gray_u8: np.ndarray) -> np.ndarray:
        """FAST corners, the one with the highest Harris response kept in each grid cell: (n, 2) float32."""
        keypoints = self._fast.detect(gray_u8)
        if not keypoints:
            return np.empty((0, 2), np.float32)
        xy = np.asarray(cv2.KeyPoint.convert(keypoints), np.float32).reshape(-1, 2)
        harris = cv2.cornerHarris(gray_u8, blockSize=3, ksize=3, k=0.04)
        response = harris[xy[:, 1].astype(np.intp), xy[:, 0].astype(np.intp)]
        col = np.minimum((xy[:, 0] * self._cols / self.config.width_px).astype(np.intp), self._cols - 1)
        row = np.minimum((xy[:, 1] * self._rows / self.config.height_px).astype(np.intp), self._rows - 1)
        cell = row * self._cols + col
        order = np.lexsort((-response, cell))  # by cell, strongest first within a cell
        _, first = np.unique(cell[order], return_index=True)
        return xy[order[first]]

    def _track(self, prev: np.ndarray, cur: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pyramidal LK forward and back; the pairs whose back-tracked point returns to its start."""
        c = self.config
        win, levels, criteria = (c.lk_window_px, c.lk_window_px), c.lk_levels, self._lk_criteria
        start = points.reshape(-1, 1, 2)
        ahead, ok, _ = cv2.calcOpticalFlowPyrLK(prev, cur, start, None, winSize=win, maxLevel=levels, criteria=criteria)
        returned, ok_back, _ = cv2.calcOpticalFlowPyrLK(
            cur, prev, ahead, None, winSize=win, maxLevel=levels, criteria=criteria
        )
        p1, p2, back = start.reshape(-1, 2), np.asarray(ahead).reshape(-1, 2), np.asarray(returned).reshape(-1, 2)
        inside = (p2[:, 0] >= 0) & (p2[:, 0] <= c.width_px - 1) & (p2[:, 1] >= 0) & (p2[:, 1] <= c.height_px - 1)
        good = (ok.ravel() == 1) & (ok_back.ravel() == 1) & inside
        good &= np.hypot(*(back - p1).T) < c.forward_backward_px
        return p1[good], p2[good]

    def _off_background(self, p1: np.ndarray, p2: np.ndarray, ego: Ego | None) -> tuple[np.ndarray, int]:
        """Points off all four quadrant homographies (True = foreground), and how many quadrants had one. Each
        quadrant's homography is fitted by RANSAC to its points and a random share of the other quadrants'; with
        the camera's motion known, one that disagrees with it is left out, and the camera's turn is a model of
        its own (within the allowance)."""
        c = self.config
        allowance = 0.0
        turned = p1
        if ego is not None:
            allowance = ego.allowance_px(c)
            turned = cv2.perspectiveTransform(p1.reshape(-1, 1, 2), ego.rotation_homography).reshape(-1, 2)
            turned += self._dominant_shift(p2 - turned, allowance)
        quadrant = (p1[:, 0] >= c.width_px / 2).astype(np.intp) + 2 * (p1[:, 1] >= c.height_px / 2)
        moving = np.ones(len(p1), bool)
        fitted = 0
        for q in range(4):
            own, others = np.flatnonzero(quadrant == q), np.flatnonzero(quadrant != q)
            if len(own) < c.min_homography_points // 2:
                continue
            borrowed = self._rng.choice(others, round(c.other_quadrants_share * len(others)), replace=False)
            idx = np.concatenate([own, borrowed])
            if len(idx) < c.min_homography_points:
                continue
            h, _ = cv2.findHomography(p1[idx], p2[idx], cv2.RANSAC, c.ransac_px)
            if h is None:
                continue
            projected = cv2.perspectiveTransform(p1.reshape(-1, 1, 2), h).reshape(-1, 2)
            if ego is not None and np.median(np.hypot(*(projected[own] - turned[own]).T)) > allowance:
                continue
            fitted += 1
            moving &= np.hypot(*(projected - p2).T) > c.ransac_px
        if ego is not None:
            moving &= np.hypot(*(turned - p2).T) > allowance
        return moving, fitted

    def _dominant_shift(self, residual_px: np.ndarray, within_px: float) -> np.ndarray:
        """The shift most points share after the camera's turn is taken out (RANSAC on one point): a heading a
        few milliseconds late at a 60 deg/s head scan leaves the whole background some pixels off, which would
        read as motion everywhere; a mover, fewer points than the background, shifts otherwise."""
        if not len(residual_px):
            return np.zeros(2, np.float32)
        tries = residual_px[self._rng.choice(len(residual_px), min(len(residual_px), SHIFT_TRIES), replace=False)]
        near = np.linalg.norm(residual_px[None] - tries[:, None], axis=2) <= within_px
        best = near[int(np.argmax(near.sum(axis=1)))]
        return residual_px[best].mean(axis=0)

    def _coherent(self, points: np.ndarray, flow: np.ndarray, moving: np.ndarray) -> np.ndarray:
        c = self.config
        idx = np.flatnonzero(moving)
        near = np.linalg.norm(points[idx, None] - points[None, idx], axis=2) <= 2 * c.cell_px
        # A near object's flow changes across it with perspective: alike within a share of the flow too.
        tolerance = np.maximum(c.coherence_px, c.coherence_share * np.hypot(*flow[idx].T))
        alike = np.linalg.norm(flow[idx, None] - flow[None, idx], axis=2) <= tolerance[:, None]
        kept = moving.copy()
        kept[idx] = (near & alike).sum(axis=1) - 1 >= c.coherent_neighbours
        return kept

    def _region(self, p1: np.ndarray, p2: np.ndarray, dt_s: float, stamp_ns: int) -> MovingRegion:
        """The box reaches half a grid cell past the outermost points: each point stands for its cell."""
        c = self.config
        x0, y0 = np.floor(p2.min(axis=0) - c.cell_px / 2).astype(int)
        x1, y1 = np.ceil(p2.max(axis=0) + c.cell_px / 2).astype(int)
        spread_before = float(np.linalg.norm(p1 - p1.mean(axis=0), axis=1).mean())
        spread_now = float(np.linalg.norm(p2 - p2.mean(axis=0), axis=1).mean())
        growth = spread_now / spread_before if spread_before > 0 else 1.0
        growth_per_s = (growth - 1.0) / dt_s
        dx, dy = (p2 - p1).mean(axis=0)
        return MovingRegion(
            box_px=(max(0, int(x0)), max(0, int(y0)), min(c.width_px, int(x1)), min(c.height_px, int(y1))),
            points_px=p2,
            motion_px=(float(dx), float(dy)),
            growth=growth,
            growth_per_s=growth_per_s,
            approaching=growth_per_s > c.approaching_per_s,
            stamp_ns=stamp_ns,
        )


# -- §3.1.2: distances from the sonar belt ------------------------------------------------------------------------

DEFAULT_RANGE_M = 5.0  # the seed's distance for what only the camera sees
URGENT_RANGE_M = 2.0

SonarBeam = tuple[float, float, float]  # bearing_min_deg, bearing_max_deg, range_m (positive bearings: right)


@dataclass(frozen=True)
class CameraBearings:
    """Turns image columns into bearings (degrees, positive right of the optical axis)."""

    fx_px: float
    cx_px: float

    @classmethod
    def from_hfov(cls, width_px: int, hfov_deg: float) -> CameraBearings:
        return cls(fx_px=width_px / 2 / math.tan(math.radians(hfov_deg) / 2), cx_px=width_px / 2 - 0.5)

    def bearing_deg(self, u_px: float) -> float:
        return math.degrees(math.atan2(u_px - self.cx_px, self.fx_px))


@dataclass(frozen=True)
class RangedRegion:
    region: MovingRegion
    bearing_deg: float  # of the box's centre column, in the belt's frame
    range_m: float
    from_sonar: bool  # False: no echoing beam covers the bearing, range_m is the default
    urgent: bool  # approaching and within the urgent range


def assign_ranges(
    regions: Sequence[MovingRegion],
    beams: Sequence[SonarBeam],
    camera: CameraBearings,
    *,
    camera_yaw_deg: float = 0.0,
    default_range_m: float = DEFAULT_RANGE_M,
    urgent_range_m: float = URGENT_RANGE_M,
) -> list[RangedRegion]:
    """Each region gets the range of the nearest echoing beam whose sector holds its bearing (the seed: all objects
    in one sensor's region are at the sensor's distance), else `default_range_m`. `beams` are the belt's echoes,
    sectors in the belt's frame; a beam with no echo is left out or has a non-finite range. `camera_yaw_deg` is
    the camera's heading right of the belt's forward (a head turned to scan)."""
    out = []
    for region in regions:
        x0, _, x1, _ = region.box_px
        bearing = camera.bearing_deg((x0 + x1 - 1) / 2) + camera_yaw_deg
        ranges = [r for lo, hi, r in beams if lo <= bearing <= hi and math.isfinite(r)]
        range_m = min(ranges) if ranges else default_range_m
        out.append(
            RangedRegion(
                region=region,
                bearing_deg=bearing,
                range_m=range_m,
                from_sonar=bool(ranges),
                urgent=region.approaching and range_m <= urgent_range_m,
            )
        )
    return out
