"""Ground plane by RANSAC (seed 002 §4.2): 3-point hypotheses on height-thresholded points, inliers
within λ = 10 cm, at most 40 iterations, camera height smoothed across frames. The gravity direction
(from the IMU, or the last good plane) is the prior that picks the candidates and vets the answer:
the seed's plane was wrong in 11.3 % of frames, on walls and glossy floors. RANSAC gives the orientation; where
a kerb leaves more than one level in view, the level is that of the ground just ahead in the walking corridor."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

INLIER_M = 0.10
MAX_ITERATIONS = 40
SUBSET = 4096
MAX_TILT_FROM_GRAVITY_DEG = 12.0
CANDIDATE_BAND_M = 0.35  # candidates lie within this of where the prior puts the ground
MIN_INLIER_SHARE = 0.3
HEIGHT_EMA = 0.3
# A kerb changes the camera height by 8-15 cm; a larger jump in one frame is a car bonnet or a table top filling
# the view. Such a fit is refused and the plane held from gravity and the smoothed height, for at most this many
# frames in a row (then the new height is believed: the first guess may have been wrong). So is a frame with no
# level underfoot (a car passing close fills the corridor): RANSAC's plane then mixes the levels in view.
MAX_HEIGHT_JUMP_M = 0.2
MAX_HELD_FRAMES = 15
# The ground underfoot is the level of the ground just ahead in the walking corridor, not RANSAC's biggest plane:
# beside a wide road a narrow sidewalk shows more road than sidewalk, and on a crossing the far sidewalk fills the
# view. (With λ = 10 cm against a 12 cm kerb RANSAC may also take a plane tilted across both.) RANSAC gives the
# orientation; the level is the median height of the candidates within NEAR_SPAN_M of the nearest ones in the
# corridor, kept while KEEP_LEVEL_SHARE of them lie on the current level, and refitted in a LEVEL_BAND_M band.
CORRIDOR_HALF_M, NEAR_SPAN_M = 0.75, 1.0
LEVEL_BAND_M = 0.05
KEEP_LEVEL_SHARE = 0.35
# The camera sees the ground from about 1.4 m ahead, so another level in view is not yet underfoot: it is a kerb
# ahead (the road beyond it, a drop to warn of) or a step up until the walker steps onto it, and then it reads as
# the current level again. So another level is held, with its orientation but the current height, for up to
# LEVEL_HOLD_FRAMES (a walker waiting at a kerb to cross) before it is believed; but only while the current level
# is trusted: seen just ahead for TRUST_FRAMES running. A level believed without that (the first, one that
# outlasted the hold) gives way at once, so a wrong belief does not hold on. Where the current level comes back
# within RESUME_SPAN_M of the nearest ground (RESUME_SHARE of the corridor there), the other level is a pit or a
# box on the way: the current level is refitted there, and the hold does not count.
RESUME_SPAN_M, RESUME_SHARE = 2.5, 0.2
LEVEL_HOLD_FRAMES = 150  # 10 s at 15 Hz
TRUST_FRAMES = 15
MIN_LEVEL_POINTS = 30
# A level fit this far off gravity mixes two levels (a pit's floor and the sidewalk beyond it): RANSAC's plane
# is kept instead.
LEVEL_MAX_TILT_DEG = 5.0
MAX_REFIT_TURN_DEG = 1.0  # between frames, beyond what the IMU says the head turned
# The IMU's up starts the fit while it came within this many frames: a lost IMU's last up holds the head's tilt of
# that moment, and the head nods on.
GRAVITY_FRESH_FRAMES = 3
# The camera's height over the ground underfoot is the user's, on any level: it changes only with the bob of a step.
# So of two levels the one nearer the usual camera height (a slow average of the believed ones, from the setting) is
# underfoot: another level is held as a kerb ahead only while the current one is the nearer.
USUAL_HEIGHT_EMA = 0.005  # about 13 s at 15 Hz
# From a road the far kerb is a step up: the sidewalk beyond it lies 10-20 cm over the plane, and its stereo noise
# puts hundreds of points over the obstacle minimum. A flat level that high (STEP_FLAT_SHARE of the raised points
# within LEVEL_BAND_M of their median) is ground to step onto: heights within STEP_BAND_M of it count from it.
STEP_RANGE_M = (0.06, 0.25)
MIN_STEP_POINTS = 300
STEP_FLAT_SHARE = 0.6
# A step found in the last fitted frame stays while this share of the raised points still lies on its level: the
# share of a far kerb's sidewalk seen from a zebra swings 0.47-0.77 from frame to frame (points of the kerb's face and
# stereo noise), and in each frame under 0.6 the sidewalk 13 cm up was an obstacle ahead at 2-3 m: 18 false "obstacle
# ahead" cues on andorra_crossing_people's crossing, the walker edging about on it for 15 s.
STEP_KEEP_SHARE = 0.4
STEP_BAND_M = 0.08


@dataclass(frozen=True)
class Plane:
    """n·p + d = 0 with n the unit normal pointing up (toward the camera); height of p = n·p + d."""

    normal: np.ndarray
    offset_m: float
    inliers: int
    confidence: float
    held: bool = False  # not fitted in this frame: gravity and the smoothed height (see MAX_HEIGHT_JUMP_M)
    step_up_m: float | None = None  # a level in view this far above the plane: a kerb to step onto (STEP_RANGE_M)

    def height(self, points: np.ndarray) -> np.ndarray:
        """Over the ground, or over the step up for the points on it."""
        h = points @ self.normal + self.offset_m
        if self.step_up_m is None:
            return h
        return np.where(np.abs(h - self.step_up_m) < STEP_BAND_M, h - self.step_up_m, h)

    @property
    def camera_height_m(self) -> float:
        return self.offset_m  # the camera is at the origin

    @property
    def pitch_deg(self) -> float:
        """Camera tilt down: the angle of the optical axis (z) below the ground plane."""
        return float(np.degrees(np.arcsin(np.clip(-self.normal[2], -1, 1))))

    @property
    def roll_deg(self) -> float:
        return float(np.degrees(np.arctan2(-self.normal[0], -self.normal[1])))


class GroundEstimator:
    def __init__(self, prior_height_m: float, prior_up: np.ndarray, seed: int = 0) -> None:
        self.height_m = self.usual_height_m = prior_height_m
        self.up = prior_up / np.linalg.norm(prior_up)
        self.rng = np.random.default_rng(seed)
        self.failures = self.held = 0
        self._locked = False
        self._held_in_row = self._other_level_frames = self._seen_ahead_frames = 0
        self._last: tuple[np.ndarray, np.ndarray] | None = None  # the last fitted normal, and the up at that time
        self._step_up_m: float | None = None  # the last fitted frame's
        self._frames_since_gravity = GRAVITY_FRESH_FRAMES + 1  # since the IMU's last up; none yet

    def set_gravity(self, up: np.ndarray) -> None:
        """Up direction in the camera frame from the IMU (the opposite of gravity)."""
        self.up = up / np.linalg.norm(up)
        self._frames_since_gravity = 0

    def estimate(self, points: np.ndarray) -> Plane | None:
        """The ground plane of this frame, or None if no plane agrees with gravity (keep the last one)."""
        self._frames_since_gravity += 1
        if len(points) < 50:
            self.failures += 1
            return None
        expected = points @ self.up + self.height_m
        cand = points[np.abs(expected) < CANDIDATE_BAND_M]
        if len(cand) < 50:
            self.failures += 1
            return None
        subset = cand[self.rng.choice(len(cand), min(SUBSET, len(cand)), replace=False)]
        # All T_max hypotheses at once: one (subset x hypotheses) residual matrix instead of a Python loop.
        a, b, c = (subset[idx] for idx in self.rng.integers(0, len(subset), (3, MAX_ITERATIONS)))
        normals = np.cross(b - a, c - a)
        norms = np.linalg.norm(normals, axis=1)
        ok = norms > 1e-9
        normals = normals[ok] / norms[ok, None]
        normals *= np.where(normals @ self.up < 0, -1.0, 1.0)[:, None]
        upright = normals @ self.up >= np.cos(np.radians(MAX_TILT_FROM_GRAVITY_DEG))  # not a wall, a car's side
        normals, offsets = normals[upright], -np.einsum("ij,ij->i", normals[upright], a[ok][upright])
        counts = (np.abs(subset @ normals.T + offsets) < INLIER_M).sum(axis=0)
        if not len(counts) or counts.max() < MIN_INLIER_SHARE * len(subset):
            self.failures += 1
            return None
        best = int(np.argmax(counts))
        best_n, best_d = normals[best], float(offsets[best])
        # The level tests need a normal good to a fraction of a degree: at 2.5 m one degree is 4 cm. RANSAC's best
        # hypothesis can be 2 degrees off; the last frame's fit, turned as the IMU says the head turned, is not.
        # But a fit started from the last one keeps its error (its LEVEL_BAND_M band takes the points that agree
        # with it), and a push the same way frame after frame adds up: standing at a kerb, the far sidewalk across
        # a 4 m crossing, 12 cm up in stereo's noise, tilted it 3.5 degrees in half a second. So with a fresh IMU
        # the refit starts from gravity; which level is underfoot is still judged with the last fit's normal.
        last = best_n if self._last is None else self._predicted_normal()
        fresh = self._frames_since_gravity <= GRAVITY_FRESH_FRAMES
        underfoot = self._underfoot(cand, last, self.up if fresh else last)
        if underfoot is None:
            inliers, stepped = cand[np.abs(cand @ best_n + best_d) < INLIER_M], False
            n, d = _least_squares(inliers, best_n)
        else:
            inliers, n, d, stepped = underfoot
        refused = underfoot is None or abs(d - self.height_m) > MAX_HEIGHT_JUMP_M
        if self._locked and refused and self._held_in_row < MAX_HELD_FRAMES:
            self._held_in_row += 1
            self.held += 1
            return Plane(self.up, self.height_m, 0, 0.0, held=True)
        # The first plane, a step onto another level, or a jump that outlasted the hold is believed at once.
        believe = not self._locked or stepped or abs(d - self.height_m) > MAX_HEIGHT_JUMP_M
        self._locked, self._held_in_row = True, 0
        self.height_m = d if believe else (1 - HEIGHT_EMA) * self.height_m + HEIGHT_EMA * d
        self.usual_height_m += USUAL_HEIGHT_EMA * (self.height_m - self.usual_height_m)
        self._last = n, self.up
        plane = Plane(n, self.height_m, len(inliers), len(inliers) / len(cand))
        self._step_up_m = _step_up(plane.height(cand), self._step_up_m)
        return replace(plane, step_up_m=self._step_up_m)

    def _underfoot(
        self, cand: np.ndarray, normal: np.ndarray, start: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float, bool] | None:
        """Inliers, normal and offset of the level underfoot (see CORRIDOR_HALF_M), and whether that is a step onto
        another level: judged with `normal` (the last fit's, as predicted), refitted from `start`; None with too
        little ground ahead in the corridor."""
        forward = np.array([0.0, 0.0, 1.0]) - normal[2] * normal
        ahead = cand @ (forward / np.linalg.norm(forward))
        corridor = np.abs(cand[:, 0]) < CORRIDOR_HALF_M
        if corridor.sum() < MIN_LEVEL_POINTS:
            return None
        from_nearest = ahead - ahead[corridor].min()
        near = cand[corridor & (from_nearest < NEAR_SPAN_M)]
        d, first = float(np.median(-(near @ normal))), near
        keep = hold = False
        if self._locked:
            span = cand[corridor & (from_nearest < RESUME_SPAN_M)]
            if self._share_on_current(near, normal) >= KEEP_LEVEL_SHARE:
                keep, self._seen_ahead_frames = True, self._seen_ahead_frames + 1
            elif self._share_on_current(span, normal) >= RESUME_SHARE:
                keep, first = True, span
            elif (
                self._seen_ahead_frames >= TRUST_FRAMES
                and self._other_level_frames < LEVEL_HOLD_FRAMES
                and self._off_usual(self.height_m) <= self._off_usual(d)
            ):
                hold = True
            else:
                self._seen_ahead_frames = 0
        self._other_level_frames = self._other_level_frames + 1 if hold else 0
        n, d = start, self.height_m if keep else float(np.median(-(near @ start)))
        # Refit on the near ground first, then the corridor, then the whole level: RANSAC's normal may be tilted
        # across a kerb (in roll beside a road, in pitch facing one).
        for points in (first, cand[corridor], cand):
            level = points[np.abs(points @ n + d) < LEVEL_BAND_M]
            if len(level) < MIN_LEVEL_POINTS:
                return None
            n, d = _least_squares(level, n)
        if n @ self.up < np.cos(np.radians(LEVEL_MAX_TILT_DEG)):
            return None
        # At a corner the kerb runs across the view and the refit tilts to take in both levels: the current level
        # then keeps the last orientation and height. But a refit back toward gravity or the usual height is a
        # correction: refused, a level stepped up onto from a crossing stayed 8 cm high and 4 degrees rolled for 62 s.
        drifts = abs(d - self.height_m) > LEVEL_BAND_M and self._off_usual(d) >= self._off_usual(self.height_m)
        tilts = n @ normal < np.cos(np.radians(MAX_REFIT_TURN_DEG)) and n @ self.up <= normal @ self.up
        if keep and (drifts or tilts):
            n, d = normal, self.height_m
        return level, n, self.height_m if hold else d, not (keep or hold)

    def _predicted_normal(self) -> np.ndarray:
        normal, up_then = self._last
        turned = normal + (self.up - up_then)  # small head turns between frames
        return turned / np.linalg.norm(turned)

    def _off_usual(self, height_m: float) -> float:
        return abs(height_m - self.usual_height_m)

    def _share_on_current(self, points: np.ndarray, normal: np.ndarray) -> float:
        return float(np.mean(np.abs(-(points @ normal) - self.height_m) < LEVEL_BAND_M))


def _step_up(h: np.ndarray, previous_m: float | None = None) -> float | None:
    """The height of a flat level raised a kerb's height over the plane, among the candidates' heights over it;
    `previous_m`: the last frame's, kept at a lower share (STEP_KEEP_SHARE) while the level stays within its band."""
    raised = h[(h > STEP_RANGE_M[0]) & (h < STEP_RANGE_M[1])]
    if len(raised) < MIN_STEP_POINTS:
        return None
    level = float(np.median(raised))
    share = np.mean(np.abs(raised - level) < LEVEL_BAND_M)
    kept = previous_m is not None and abs(level - previous_m) < STEP_BAND_M and share >= STEP_KEEP_SHARE
    return level if share >= STEP_FLAT_SHARE or kept else None


def _least_squares(points: np.ndarray, normal_guess: np.ndarray) -> tuple[np.ndarray, float]:
    """Refine with a total-least-squares fit of the inliers: the normal is the scatter matrix's least axis."""
    centre = points.mean(axis=0)
    rel = points - centre
    _, axes = np.linalg.eigh(rel.T @ rel)
    n = axes[:, 0]
    if n @ normal_guess < 0:
        n = -n
    return n, -float(n @ centre)
