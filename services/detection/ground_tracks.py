"""Tracks over the ground in a frame fixed to the world, so that what stands still keeps no velocity when the walker
walks or turns their head, and what moves has its velocity over ground (issue 15: the walker's own motion
subtracted).

The world frame is odometry: x east, y north, metres, from an arbitrary origin; the walker's position integrates
localization's speed along its course, the camera's direction is the helmet IMU's heading. Each track is a
constant-velocity Kalman filter on (x, y, vx, vy) with white-acceleration process noise; class-agnostic tracks
(depth's obstacles, moving image regions) are associated by Hungarian assignment on the distance between
prediction and measurement, gated.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from services.detection.sort import assign
from wayfinder.domain.geo import wrap_deg

NS = 1_000_000_000
GATE_M = 1.5  # a measurement farther than this (plus the track's uncertainty) from a track's prediction is another
CAR_SPEED_SIGMA_MPS = 10.0  # a new track's velocity prior: a car at 36 km/h is 1 sigma
# Matched this many times before it counts: on a static street, seed 004's regions come and go for a few frames
# (moving regions in 54 of 200 frames with 3, in 4 with 10).
MIN_HITS = 5
MAX_AGE_S = 0.6
ACCEL_MPS2 = 3.0  # a car braking or a walker turning: the process noise
MOVING_MPS = 0.6  # slower over ground than this is standing (a walker's steps and stereo noise stay below)
HEADING_HISTORY = 64  # 3 s of localization's heading at 20 Hz
NIS_WEIGHT = 0.2
# A track whose fixes the constant-velocity model does not explain (their normalised innovation squared, 2 on average
# when it does) is no moving thing: seed 004's regions that come and go on a static street, strung into one track,
# run at 20-57 while standing at a kerb; a car passing there at 2-8.
MOVING_NIS_MAX = 12.0
MOVING_CHI2 = 9.21  # chi-square, 2 degrees of freedom, 99 %: a standing thing is called moving 1 time in 100
MOVING_BY_FIX_CHI2 = 4.61  # 90 %
# Stereo range noise grows with the square of the range (sigma_z = z^2 sigma_d / (f B)); 0.25 px of disparity.
DISPARITY_SIGMA_PX = 0.25
FIX_HISTORY = 32  # each track's last matched fixes (2 s at 15 Hz), for the straight-line test of its motion


@dataclass
class Odometry:
    """The walker in the world frame: position (east, north), velocity, and the camera's heading."""

    x_m: float = 0.0
    y_m: float = 0.0
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    camera_heading_deg: float = 0.0  # the latest
    stamp_ns: int | None = None  # of the last motion or heading taken
    # (stamp, unwrapped heading) of the last second or so: a frame is placed with the heading when it was captured,
    # not the newest (at 60 deg/s of head scan, 100 ms late is 6 degrees, 0.3 m sideways at 3 m).
    _headings: deque[tuple[int, float]] = field(default_factory=lambda: deque(maxlen=HEADING_HISTORY))

    def motion(self, stamp_ns: int, speed_mps: float, course_deg: float) -> None:
        self._advance(stamp_ns)
        c = math.radians(course_deg)
        self.vx_mps, self.vy_mps = speed_mps * math.sin(c), speed_mps * math.cos(c)

    def heading(self, stamp_ns: int, heading_deg: float) -> None:
        self._advance(stamp_ns)
        self.camera_heading_deg = heading_deg
        if self._headings:
            last_ns, last_deg = self._headings[-1]
            if stamp_ns <= last_ns:
                return  # late or repeated: the history stays in order
            heading_deg = last_deg + wrap_deg(heading_deg - last_deg)
        self._headings.append((stamp_ns, heading_deg))

    @property
    def has_headings(self) -> bool:
        return bool(self._headings)

    def heading_at(self, stamp_ns: int) -> float:
        """The camera's heading at `stamp_ns`, interpolated; the oldest or newest one outside the history."""
        if not self._headings:
            return self.camera_heading_deg
        stamps, values = zip(*self._headings, strict=True)
        return float(np.interp(stamp_ns, stamps, values))

    def _advance(self, stamp_ns: int) -> None:
        if self.stamp_ns is not None and stamp_ns > self.stamp_ns:
            dt = (stamp_ns - self.stamp_ns) / NS
            self.x_m += self.vx_mps * dt
            self.y_m += self.vy_mps * dt
        self.stamp_ns = stamp_ns if self.stamp_ns is None else max(self.stamp_ns, stamp_ns)

    def position_at(self, stamp_ns: int) -> tuple[float, float]:
        dt = 0.0 if self.stamp_ns is None else (stamp_ns - self.stamp_ns) / NS
        return self.x_m + self.vx_mps * dt, self.y_m + self.vy_mps * dt

    def to_world(self, bearing_deg: float, range_m: float, stamp_ns: int) -> tuple[float, float]:
        """A camera-relative bearing (positive right) and ground range, in the world frame."""
        x, y = self.position_at(stamp_ns)
        a = math.radians(self.heading_at(stamp_ns) + bearing_deg)
        return x + range_m * math.sin(a), y + range_m * math.cos(a)

    def covariance(self, bearing_deg: float, range_sigma_m: float, lateral_sigma_m: float, stamp_ns: int) -> np.ndarray:
        """The world-frame covariance of a fix at `bearing_deg` from the camera: `range_sigma_m` along the line of
        sight, `lateral_sigma_m` across it."""
        a = math.radians(self.heading_at(stamp_ns) + bearing_deg)
        along, across = np.array([math.sin(a), math.cos(a)]), np.array([math.cos(a), -math.sin(a)])
        return range_sigma_m**2 * np.outer(along, along) + lateral_sigma_m**2 * np.outer(across, across)

    def to_camera(self, dx_m: float, dy_m: float, stamp_ns: int) -> tuple[float, float]:
        """A world-frame vector in the camera's frame at `stamp_ns`: (right, forward)."""
        a = math.radians(self.heading_at(stamp_ns))
        return dx_m * math.cos(a) - dy_m * math.sin(a), dx_m * math.sin(a) + dy_m * math.cos(a)


def range_sigma_m(range_m: float, f_b_px_m: float) -> float:
    """1-sigma of a stereo range: 5 cm at least, growing as z^2 / (f B)."""
    return max(0.05, range_m * range_m * DISPARITY_SIGMA_PX / max(f_b_px_m, 1e-6))


class GroundFilter:
    """Constant-velocity Kalman filter on (x, y, vx, vy) in the world frame."""

    def __init__(
        self, x_m: float, y_m: float, cov: np.ndarray, stamp_ns: int, speed_sigma_mps: float = CAR_SPEED_SIGMA_MPS
    ) -> None:
        self.x = np.array([x_m, y_m, 0.0, 0.0])
        self.p = np.diag([0.0, 0.0, speed_sigma_mps**2, speed_sigma_mps**2])  # no velocity known yet
        self.p[:2, :2] = cov
        self.stamp_ns = stamp_ns
        self.nis: float | None = None  # running mean of the normalised innovation squared (2 on average if the
        # measurements fit the model)

    def predicted(self, stamp_ns: int) -> tuple[np.ndarray, np.ndarray]:
        dt = max(0.0, (stamp_ns - self.stamp_ns) / NS)
        f = np.eye(4)
        f[0, 2] = f[1, 3] = dt
        g = np.array([[dt * dt / 2, 0], [0, dt * dt / 2], [dt, 0], [0, dt]])
        return f @ self.x, f @ self.p @ f.T + (ACCEL_MPS2**2) * (g @ g.T)

    def update(self, x_m: float, y_m: float, cov: np.ndarray, stamp_ns: int) -> None:
        """A measured position with its 2x2 covariance (east, north)."""
        self.x, self.p = self.predicted(stamp_ns)
        self.stamp_ns = max(self.stamp_ns, stamp_ns)
        h = np.eye(2, 4)
        s = h @ self.p @ h.T + cov
        s_inv = np.linalg.inv(s)
        innovation = np.array([x_m, y_m]) - h @ self.x
        nis = float(innovation @ s_inv @ innovation)
        self.nis = nis if self.nis is None else self.nis + NIS_WEIGHT * (nis - self.nis)
        k = self.p @ h.T @ s_inv
        self.x = self.x + k @ innovation
        self.p = (np.eye(4) - k @ h) @ self.p

    @property
    def speed_mps(self) -> float:
        return float(math.hypot(self.x[2], self.x[3]))

    @property
    def fits(self) -> bool:
        """Its fixes fit its constant-velocity motion."""
        return self.nis is None or self.nis <= MOVING_NIS_MAX

    @property
    def moving(self) -> bool:
        return self.moving_beyond(MOVING_CHI2)

    def moving_beyond(self, chi2: float) -> bool:
        """Faster over ground than a standing thing, beyond the filter's own doubt (the velocity's Mahalanobis
        distance from zero above `chi2`: a range rate is well measured when the bearing is not, and vice versa), and
        with fixes that fit its motion."""
        v = self.x[2:]
        return self.fits and self.speed_mps > MOVING_MPS and float(v @ np.linalg.solve(self.p[2:, 2:], v)) > chi2


@dataclass(frozen=True)
class Relative:
    """An object relative to the walker: where it is and how it moves, in the camera's frame."""

    right_m: float
    forward_m: float
    velocity_right_mps: float  # relative to the walker
    velocity_forward_mps: float
    closest_s: float  # time to closest approach (0 when it is not closing in)
    closest_m: float  # distance at closest approach
    approaching: bool

    @property
    def range_m(self) -> float:
        return math.hypot(self.right_m, self.forward_m)

    @property
    def bearing_deg(self) -> float:
        return math.degrees(math.atan2(self.right_m, self.forward_m))


APPROACH_MPS = 0.3  # closing faster than this is approaching


def relative(odo: Odometry, f: GroundFilter, stamp_ns: int) -> Relative:
    """Constant-velocity closest approach of the object to the walker (seed 004's time to collision, made to hold
    for an object that will pass beside as well)."""
    x, _ = f.predicted(stamp_ns)
    wx, wy = odo.position_at(stamp_ns)
    px, py = x[0] - wx, x[1] - wy
    vx, vy = x[2] - odo.vx_mps, x[3] - odo.vy_mps
    v2 = vx * vx + vy * vy
    dist = math.hypot(px, py)
    closing = -(px * vx + py * vy) / max(dist, 1e-6)
    t = max(0.0, -(px * vx + py * vy) / v2) if v2 > 1e-6 else 0.0
    right, fwd = odo.to_camera(px, py, stamp_ns)
    v_right, v_fwd = odo.to_camera(vx, vy, stamp_ns)
    approaching = closing > APPROACH_MPS
    return Relative(
        right,
        fwd,
        v_right,
        v_fwd,
        t if approaching else 0.0,
        math.hypot(px + vx * t, py + vy * t) if approaching else dist,
        approaching,
    )


def toward_walker_mps(odo: Odometry, f: GroundFilter, stamp_ns: int) -> float:
    """The object's own speed over the ground toward the walker: its velocity along the line from it to them."""
    return _toward(odo, f.predicted(stamp_ns)[0], stamp_ns)


def _toward(odo: Odometry, state: np.ndarray, stamp_ns: int) -> float:
    """`toward_walker_mps` of a state (x, y, vx, vy) at `stamp_ns`."""
    wx, wy = odo.position_at(stamp_ns)
    px, py = state[0] - wx, state[1] - wy
    return float(-(px * state[2] + py * state[3]) / max(math.hypot(px, py), 1e-6))


def steady_motion(t: GroundTrack, stamp_ns: int, window_s: float = 1.0, min_fixes: int = 6) -> np.ndarray | None:
    """Position and velocity now, (x, y, vx, vy), of a straight line through the track's fixes of the last
    `window_s`, or None when they are fewer than `min_fixes`, span less than half the window, or scatter about that
    line more than their noise explains. The filter takes a jump between two things (or a thin thing's one read a
    pixel off) as motion: on straight_sidewalk a bollard at 5.2 m, read once at 6.4 m, became a track coming at
    2.6 m/s, and "obstacle approaching ahead, step right" was said."""
    recent = [f for f in t.fixes if stamp_ns - f.stamp_ns <= window_s * NS]
    if len(recent) < min_fixes or (recent[-1].stamp_ns - recent[0].stamp_ns) < window_s * NS / 2:
        return None
    ts = np.array([(f.stamp_ns - stamp_ns) / NS for f in recent])
    xy = np.array([(f.x_m, f.y_m) for f in recent])
    design = np.stack([np.ones_like(ts), ts], axis=1)
    coef, *_ = np.linalg.lstsq(design, xy, rcond=None)  # rows: position now, velocity
    residual = xy - design @ coef
    rms_m = math.sqrt(float(np.mean(np.sum(residual * residual, axis=1))))
    if rms_m > float(np.mean([f.sigma_m for f in recent])):
        return None
    return coef.reshape(4)


def steady_toward_walker_mps(odo: Odometry, t: GroundTrack, stamp_ns: int) -> float | None:
    """`toward_walker_mps` of the track's `steady_motion`."""
    line = steady_motion(t, stamp_ns)
    return None if line is None else _toward(odo, line, stamp_ns)


@dataclass(frozen=True)
class Fix:
    """One class-agnostic measurement: where the camera saw something, and when."""

    bearing_deg: float
    range_m: float
    stamp_ns: int
    sigma_m: float  # of the range
    # Of the bearing: a box's or region's centre column is good to about a degree; depth's bins report their
    # sector's centre, 20-30 degrees wide, so an object moving across them would seem to jump sideways.
    bearing_sigma_deg: float = 1.0

    def lateral_sigma_m(self) -> float:
        return max(0.05, self.range_m * math.radians(self.bearing_sigma_deg))


@dataclass(frozen=True)
class WorldFix:
    """A matched fix in the world frame."""

    stamp_ns: int
    x_m: float
    y_m: float
    sigma_m: float  # its position's 1-sigma (range and bearing together)


@dataclass
class GroundTrack:
    track_id: int
    filter: GroundFilter
    hits: int = 1
    last_ns: int = 0
    fixes: deque[WorldFix] = field(default_factory=lambda: deque(maxlen=FIX_HISTORY))

    @property
    def confirmed(self) -> bool:
        return self.hits >= MIN_HITS

    # Its fixes are changes in a view that stood still: the image says something moves there, so its velocity
    # need be only 90 % sure not zero (a car 30 m off, ranged on the ground to +-2.5 m, is 99 % sure 0.3 s later).
    moves_by_fix: bool = False

    @property
    def moving(self) -> bool:
        return self.confirmed and self.filter.moving_beyond(MOVING_BY_FIX_CHI2 if self.moves_by_fix else MOVING_CHI2)


class PointTracker:
    """Class-agnostic tracks of ground positions; `step` with one frame's fixes."""

    def __init__(
        self,
        odometry: Odometry,
        moves_by_fix: bool = False,
        gate_m: float = GATE_M,
        speed_sigma_mps: float = CAR_SPEED_SIGMA_MPS,
    ) -> None:
        """`gate_m` and `speed_sigma_mps`: tighter for what walks or rides on a sidewalk, so that a new track does
        not take the next thing a metre or two away as its own motion."""
        self.odometry = odometry
        self.moves_by_fix = moves_by_fix
        self.gate_m = gate_m
        self.speed_sigma_mps = speed_sigma_mps
        self.tracks: list[GroundTrack] = []
        self._next_id = 1

    def step(self, fixes: Sequence[Fix], stamp_ns: int) -> list[GroundTrack]:
        points = [self.odometry.to_world(f.bearing_deg, f.range_m, f.stamp_ns) for f in fixes]
        covs = [self.odometry.covariance(f.bearing_deg, f.sigma_m, f.lateral_sigma_m(), f.stamp_ns) for f in fixes]
        cost = np.full((len(fixes), len(self.tracks)), np.inf)
        for j, t in enumerate(self.tracks):
            x, p = t.filter.predicted(stamp_ns)
            spread = math.sqrt(max(p[0, 0], p[1, 1]))
            for i, (fx, fy) in enumerate(points):
                d = math.hypot(fx - x[0], fy - x[1])
                if d <= self.gate_m + 2.0 * spread + 2.0 * max(fixes[i].sigma_m, fixes[i].lateral_sigma_m()):
                    cost[i, j] = d
        pairs = assign(np.where(np.isfinite(cost), cost, 1e9), 1e8)
        placed = [
            WorldFix(f.stamp_ns, x, y, math.hypot(f.sigma_m, f.lateral_sigma_m()))
            for f, (x, y) in zip(fixes, points, strict=True)
        ]
        for i, j in pairs:
            t = self.tracks[j]
            t.filter.update(*points[i], covs[i], fixes[i].stamp_ns)
            t.hits += 1
            t.last_ns = fixes[i].stamp_ns
            t.fixes.append(placed[i])
        for i in set(range(len(fixes))) - {i for i, _ in pairs}:
            f = fixes[i]
            track = GroundTrack(
                self._next_id,
                GroundFilter(*points[i], covs[i], f.stamp_ns, self.speed_sigma_mps),
                last_ns=f.stamp_ns,
                moves_by_fix=self.moves_by_fix,
            )
            track.fixes.append(placed[i])
            self.tracks.append(track)
            self._next_id += 1
        self.tracks = [t for t in self.tracks if stamp_ns - t.last_ns <= MAX_AGE_S * NS]
        return [t for t in self.tracks if t.confirmed]
