"""Frames, depth's obstacles and the walker's own motion in; `detection.obstacles` out. Pure: every stamp comes
from the messages, no clock is read, so a recording replays identically.

Two paths meet here. Classified: the detector's boxes, tracked by SORT, ranged from the depth under each box and
given a ground track each. Class-agnostic: depth's obstacles tracked over the ground, so whatever moves toward the
user is known to move although no detector knows its class. Only what the user needs leaves: classified objects
(Low hazards only when near), and class-agnostic tracks only while they move (a standing one is already in depth's
own list).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from services.detection.coco_hazards import COCO_HAZARDS, reported
from services.detection.corridor import CorridorConfig, CorridorFix, groups_in_corridor, strip_bounds
from services.detection.detector import Detection, Detector
from services.detection.ground_tracks import (
    NS,
    Fix,
    GroundFilter,
    GroundTrack,
    Odometry,
    PointTracker,
    range_sigma_m,
    relative,
    steady_motion,
    steady_toward_walker_mps,
    toward_walker_mps,
)
from services.detection.motion import Ego, MotionConfig, MotionPath, rotation_homography
from services.detection.ranging import Placed, StereoRanger, depth_from_image, place
from services.detection.sort import Sort
from services.detection.still_movers import StillMovers
from services.detection.view_groups import ViewConfig, ViewGroup, groups_in_view, view_bounds
from wayfinder.domain.ground_plane import Camera as GroundCamera
from wayfinder.domain.ground_plane import GroundPlane
from wayfinder.domain.images import FrameError, image_array
from wayfinder.domain.rig import STEREO_BASELINE_M, up_from_pitch
from wayfinder.domain.stereo import Intrinsics, disparity_range
from wayfinder.msgs import image_pb2, navigation_pb2, perception_pb2, sensors_pb2

BGR8 = image_pb2.PIXEL_FORMAT_BGR8
# Ids of class-agnostic tracks start here, so they never meet the detector's: depth's obstacles, moving regions.
DEPTH_ID0, MOTION_ID0, FAR_ID0, CORRIDOR_ID0, VIEW_ID0 = 1_000_000, 2_000_000, 3_000_000, 4_000_000, 5_000_000
DEFAULT_F_B_PX_M = 208.0 * STEREO_BASELINE_M  # the simulator's 320x240 camera, 60 degrees vertical
NO_BASELINE_SIGMA_M = 0.3  # an RGB-D range: a D435's error at a few metres
SAME_OBJECT_M = 1.5
DEPTH_BIN_BEARING_SIGMA_DEG = 8.0  # a 25-degree sector's centre: its width / sqrt(12)
FRESH_NS = 300_000_000  # a class-agnostic track not measured for this long is not published
# A track passing farther than this from the user is not on a collision course: no time to collision.
COLLISION_M = 1.5
# A far mover's foot row: the horizontal edge at or just below its lowest changed pixels.
FOOT_ROW_SIGMA_PX = 1.0
# Taller than a bus at the range where it meets the ground: the edge of a building against the sky, not a mover.
FAR_MOVER_HEIGHT_MAX_M = 4.0
# A person looking at their phone walks at 1.1-1.4 m/s; the walker's own pace changes by 0.6 m/s (0.4 edging round,
# 1.0 walking), which localization's step speed follows a step or two late.
CORRIDOR_COMING_MPS = 1.0
# Slower over the ground than this is no mover of the view's: a slow walker's pace, above what localization's step
# speed gets wrong for a while when the walker slows down or speeds up (p95 0.6 m/s on straight_sidewalk).
VIEW_MOVING_MPS = 0.8
VIEW_RELATIVE_MPS = 0.3
# The view's tracks are of people and cyclists: a new one's velocity prior, and its gate (the fix's own noise and the
# prediction's spread are added).
SIDEWALK_SPEED_SIGMA_MPS, VIEW_GATE_M = 3.0, 0.6
# Their straight line is drawn through this long a stretch of fixes, and needs this many: a group of the view is a
# whole thing's silhouette, whose range wanders more than the corridor's (the near side of a bin, then its middle).
VIEW_STEADY_S, VIEW_STEADY_FIXES = 1.5, 10
# The corridor is matched only while the camera turned less than this over the last STEADY_S (a walking head's sway is
# 2 deg at 0.4 Hz, 5 deg/s at most).
STEADY_DEG, STEADY_S = 4.0, 0.5
# Depth's bins that are not for tracking: drop-offs and head-level hazards are static by nature.
_TRACKED_BANDS = (perception_pb2.HEIGHT_BAND_BODY, perception_pb2.HEIGHT_BAND_FULL)


@dataclass(frozen=True)
class Config:
    score_min: float = 0.35
    nearest_m: float = 0.5  # the box strips' disparity range sees this near (as depth's), from each calibration
    max_ranged: int = 8  # boxes ranged per frame, largest first (each strip costs a few ms)
    motion_path: bool = True  # seed 004's moving regions, ranged and tracked over the ground
    # Depth's bins tracked as objects: off, because a bin is not an object. Its nearest point slides along a wall
    # or a row of parked cars as the walker passes, which reads as something moving at the walker's speed (on the
    # static straight_sidewalk walk, a "mover" in half of the frames).
    depth_tracks: bool = False
    mount_pitch_deg: float = 20.0  # the camera's tilt down on the helmet (as depth's): the axis the head turns about
    # Far movers while the user stands (a car 30 m off at a kerb), ranged where they meet the ground: the camera's
    # height above it (as depth's first guess) and the pitch above.
    still_movers: bool = True
    camera_height_m: float = 1.7
    # What stands in the walking corridor beyond depth's grid, from a stereo pair (corridor.py): a person
    # walking head-on is known to move seconds before the grid reaches them.
    corridor: bool = True
    # What stands across the whole view, 2-10 m, as compact groups (view_groups.py): people passing beside the
    # walker or crossing their path, tracked over the ground.
    view: bool = True


@dataclass(frozen=True)
class Seen:
    """One frame's detections, each placed (bearing, range) with its range's 1-sigma."""

    stamp_ns: int
    boxes: Sequence[Detection]
    placed: Sequence[Placed]
    sigma_m: Sequence[float]
    f_b_px_m: float  # the camera's focal length x baseline; 0 for a mono camera
    moving: Sequence[Fix] = ()  # seed 004's moving regions that have a range
    far: Sequence[Fix] = ()  # far movers seen while standing, ranged on the ground
    corridor: Sequence[Fix] = ()  # what stands in the walking corridor beyond depth's grid, nearest first
    view: Sequence[Fix] = ()  # the compact groups standing across the view, nearest first


@dataclass
class _Classified:
    label: str
    score: float
    placed: Placed
    box: tuple[float, float, float, float]
    ground: GroundFilter | None = None
    stamp_ns: int = 0


class Perception:
    def __init__(self, config: Config, detector: Detector | None) -> None:
        self.config = config
        self.detector = detector
        self.odometry = Odometry()
        self.sort = Sort()
        self.depth_tracks = PointTracker(self.odometry)
        self.motion_tracks = PointTracker(self.odometry)
        self.far_tracks = PointTracker(self.odometry, moves_by_fix=True)
        self.corridor_tracks = PointTracker(self.odometry, moves_by_fix=True)
        self._corridor = CorridorConfig()
        self.view_tracks = PointTracker(
            self.odometry, moves_by_fix=True, gate_m=VIEW_GATE_M, speed_sigma_mps=SIDEWALK_SPEED_SIGMA_MPS
        )
        self._view = ViewConfig()
        self._motion_path: MotionPath | None = None
        self._still = StillMovers()
        self._level_ground = GroundPlane.level(config.camera_height_m, config.mount_pitch_deg)  # the far movers'
        self._classified: dict[int, _Classified] = {}
        self._rangers: dict[tuple[float, float, float], StereoRanger] = {}
        self._f_b_px_m = DEFAULT_F_B_PX_M  # the stereo camera's, once a pair has come
        self._up = up_from_pitch(config.mount_pitch_deg)  # the world's up in the camera, the axis of head turns

    def heading(self, msg: sensors_pb2.Heading) -> None:
        self.odometry.heading(msg.header.stamp_ns, msg.heading_deg)

    def pose(self, msg: navigation_pb2.Pose) -> None:
        self.odometry.motion(msg.header.stamp_ns, msg.speed_mps, msg.heading_deg)

    def depth_obstacles(self, msg: perception_pb2.ObstacleList) -> None:
        if not self.config.depth_tracks:
            return
        fixes = [
            Fix(
                o.bearing_deg,
                o.range_m,
                msg.header.stamp_ns,
                range_sigma_m(o.range_m, self._f_b_px_m),
                DEPTH_BIN_BEARING_SIGMA_DEG,
            )
            for o in msg.obstacles
            if o.range_m > 0
            and o.height_band in _TRACKED_BANDS
            and o.obstacle_class
            in (perception_pb2.OBSTACLE_CLASS_UNSPECIFIED, perception_pb2.OBSTACLE_CLASS_OBSTRUCTION)
        ]
        self.depth_tracks.step(fixes, msg.header.stamp_ns)

    # Measuring a frame (detection, ranging) touches no track, so it may run beside `depth_obstacles`; `track`
    # then takes the result.
    def stereo(self, pair: image_pb2.StereoPair) -> Seen:
        left, right = image_array(pair.left, BGR8), image_array(pair.right, BGR8)
        k = _intrinsics(pair.intrinsics)
        key = (k.fx, k.baseline_m, float(left.shape[1]))
        ranger = self._rangers.get(key) or self._rangers.setdefault(
            key, StereoRanger(k, disparity_range(k.fx, k.baseline_m, self.config.nearest_m))
        )
        seen = self._measure(
            left,
            k,
            pair.header.stamp_ns,
            lambda box: ranger.forward_m(box, left, right),
            lambda box: ranger.nearest(box, left, right),
        )
        if not self._head_steady(pair.header.stamp_ns):
            return seen
        h, w = left.shape[:2]
        strip = strip_bounds(k, w, h, self._level_ground, self._corridor) if self.config.corridor else None
        view = view_bounds(k, w, h, self._level_ground, self._view) if self.config.view else None
        parts = [b for b in (strip, view) if b is not None]
        if not parts:
            return seen
        # One match over both parts (the view holds the corridor's strip), each taken from it.
        whole = (min(b[0] for b in parts), min(b[1] for b in parts), max(b[2] for b in parts), max(b[3] for b in parts))
        disparity = ranger.fine_disparity_in(whole, left, right)

        def part(b: tuple[int, ...]) -> np.ndarray:
            return disparity[b[1] - whole[1] : b[3] - whole[1], b[0] - whole[0] : b[2] - whole[0]]

        if strip is not None:
            in_corridor = groups_in_corridor(part(strip), strip, k, self._level_ground, self._corridor)
            seen = replace(seen, corridor=self._fixes(in_corridor, seen.stamp_ns, k))
        if view is not None:
            in_view = groups_in_view(part(view), view, k, self._level_ground, self._view)
            seen = replace(seen, view=self._fixes(in_view, seen.stamp_ns, k))
        return seen

    def _fixes(self, groups: Sequence[CorridorFix | ViewGroup], stamp_ns: int, k: Intrinsics) -> list[Fix]:
        return [Fix(g.bearing_deg, g.range_m, stamp_ns, self._sigma_m(g.range_m, k)) for g in groups]

    def _head_steady(self, stamp_ns: int) -> bool:
        """The camera turned less than STEADY_DEG over the last STEADY_S. While the head turns, the corridor sweeps
        across what stands beside it, and its fixes jump from one thing to the next: on straight_sidewalk every
        corridor "mover" (52 frames, 3 spoken "approaching ahead, step ...") came while the walker turned 10-20
        deg/s edging round an obstacle."""
        if not self.odometry.has_headings:
            return False
        then = stamp_ns - int(STEADY_S * NS)
        return abs(self.odometry.heading_at(stamp_ns) - self.odometry.heading_at(then)) <= STEADY_DEG

    def rgbd(self, frame: image_pb2.DepthFrame) -> Seen:
        color = image_array(frame.color, BGR8)
        depth_m = image_array(frame.depth, image_pb2.PIXEL_FORMAT_DEPTH16).astype(np.float32) * frame.depth_scale_m
        if depth_m.shape != color.shape[:2]:
            raise FrameError(f"depth {depth_m.shape[1]}x{depth_m.shape[0]} is not aligned with its colour image")
        k = _intrinsics(frame.intrinsics)
        return self._measure(color, k, frame.header.stamp_ns, lambda b: depth_from_image(b, depth_m))

    def color(self, img: image_pb2.Image) -> Seen:
        """A mono camera: bearings and classes; ranges come from depth's bins and the sonar in guidance."""
        return self._measure(image_array(img, BGR8), _intrinsics(img.intrinsics), img.header.stamp_ns, lambda _: 0.0)

    def _measure(
        self,
        bgr: np.ndarray,
        k: Intrinsics,
        stamp_ns: int,
        forward_of: Callable[[tuple[float, float, float, float]], float],
        nearest_of: Callable[[tuple[float, float, float, float]], tuple[float, float]] | None = None,
    ) -> Seen:
        """`forward_of` ranges a detector's box; `nearest_of` gives a moving region's nearest column and its depth
        (by default, the box centre at `forward_of`'s depth)."""
        boxes = [] if self.detector is None else self.detector.detect(bgr, self.config.score_min)
        kept = [b for b in boxes if b.label in COCO_HAZARDS]
        kept.sort(key=lambda b: -(b.x1_px - b.x0_px) * (b.y1_px - b.y0_px))
        placed = []
        for i, b in enumerate(kept):
            box = (b.x0_px, b.y0_px, b.x1_px, b.y1_px)
            placed.append(place(box, forward_of(box) if i < self.config.max_ranged else 0.0, k))
        sigma_m = [self._sigma_m(p.range_m, k) for p in placed]
        if nearest_of is None:
            nearest_of = lambda box: ((box[0] + box[2]) / 2, forward_of(box))  # noqa: E731
        moving = self._moving_regions(bgr, k, stamp_ns, nearest_of) if self.config.motion_path else []
        far = self._far_movers(bgr, k, stamp_ns) if self.config.still_movers else []
        return Seen(stamp_ns, kept, placed, sigma_m, k.fx * k.baseline_m, moving, far)

    @staticmethod
    def _sigma_m(range_m: float, k: Intrinsics) -> float:
        return range_sigma_m(range_m, k.fx * k.baseline_m) if k.baseline_m > 0 else NO_BASELINE_SIGMA_M

    def _moving_regions(
        self,
        bgr: np.ndarray,
        k: Intrinsics,
        stamp_ns: int,
        nearest_of: Callable[[tuple[float, float, float, float]], tuple[float, float]],
    ) -> list[Fix]:
        """Seed 004's regions that move against the background, at 320x240, each placed at its nearest part by the
        depth under it in the full frame; a region without a range is left out (it cannot be placed on the
        ground)."""
        c = MotionConfig()
        if self._motion_path is None:
            self._motion_path = MotionPath(c)
        h, w = bgr.shape[:2]
        gray = cv2.cvtColor(
            cv2.resize(bgr, (c.width_px, c.height_px), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2GRAY
        )
        sx, sy = w / c.width_px, h / c.height_px
        fixes = []
        ego = self._ego(self._motion_path.previous_stamp_ns, stamp_ns, k, sx, sy)
        for r in self._motion_path.step(gray, stamp_ns, ego):
            x0, y0, x1, y1 = r.box_px
            box = (x0 * sx, y0 * sy, x1 * sx, y1 * sy)
            column, forward = nearest_of(box)
            p = place(box, forward, k, column)
            if p.range_m > 0:
                fixes.append(Fix(p.bearing_deg, p.range_m, stamp_ns, self._sigma_m(p.range_m, k)))
        return fixes

    def _far_movers(self, bgr: np.ndarray, k: Intrinsics, stamp_ns: int) -> list[Fix]:
        """Regions that changed while the user stood, beyond the stereo paths' reach, ranged on the ground."""
        if not self.odometry.has_headings:
            return []
        c = self._still.config
        h, w = bgr.shape[:2]
        small = (
            bgr
            if (w, h) == (c.width_px, c.height_px)
            else cv2.resize(bgr, (c.width_px, c.height_px), interpolation=cv2.INTER_AREA)
        )
        km = _scaled(k, w / c.width_px, h / c.height_px)
        regions = self._still.step(
            small,
            stamp_ns,
            self.odometry.heading_at(stamp_ns),
            lambda a, b: rotation_homography(km, self._up, b - a),
            math.hypot(self.odometry.vx_mps, self.odometry.vy_mps),
        )
        camera = GroundCamera(km[0, 0], km[1, 1], km[0, 2], km[1, 2], c.width_px, c.height_px)
        fixes = []
        for r in regions:
            ground = self._level_ground.ground_at(camera, *r.foot_px)
            if ground is None or not c.min_range_m <= ground[1] <= c.max_range_m:
                continue
            bearing, range_m = ground
            if (r.box_px[3] - r.box_px[1]) * range_m / camera.fy_px <= FAR_MOVER_HEIGHT_MAX_M:
                sigma_m = self._level_ground.range_sigma_m(camera, range_m, FOOT_ROW_SIGMA_PX)
                fixes.append(Fix(bearing, range_m, stamp_ns, sigma_m))
        return fixes

    def _ego(self, prev_ns: int | None, stamp_ns: int, k: Intrinsics, sx: float, sy: float) -> Ego | None:
        """The camera's motion between two frames, from the heading history and the walker's speed; None before
        the IMU's heading has come."""
        if prev_ns is None or not self.odometry.has_headings:
            return None
        turned = self.odometry.heading_at(stamp_ns) - self.odometry.heading_at(prev_ns)
        walked = math.hypot(self.odometry.vx_mps, self.odometry.vy_mps) * max(0, stamp_ns - prev_ns) * 1e-9
        km = _scaled(k, sx, sy)
        return Ego(rotation_homography(km, self._up, turned), walked, k.fx / sx)

    def track(self, seen: Seen) -> None:
        if seen.f_b_px_m > 0:
            self._f_b_px_m = seen.f_b_px_m
        if self.config.motion_path:
            self.motion_tracks.step(seen.moving, seen.stamp_ns)
        if self.config.still_movers:
            self.far_tracks.step(seen.far, seen.stamp_ns)
        if self.config.corridor:
            self.corridor_tracks.step(seen.corridor, seen.stamp_ns)
        if self.config.view:
            self.view_tracks.step(seen.view, seen.stamp_ns)
        tracks = self.sort.step([(b.x0_px, b.y0_px, b.x1_px, b.y1_px) for b in seen.boxes])
        alive = set()
        for t in tracks:
            b, placed = seen.boxes[t.detection], seen.placed[t.detection]
            box = (b.x0_px, b.y0_px, b.x1_px, b.y1_px)
            c = self._classified.get(t.track_id)
            if c is None:
                c = self._classified[t.track_id] = _Classified(b.label, b.score, placed, box)
            c.label, c.score, c.placed, c.box, c.stamp_ns = b.label, b.score, placed, box, seen.stamp_ns
            if placed.range_m > 0:
                x, y = self.odometry.to_world(placed.bearing_deg, placed.range_m, seen.stamp_ns)
                fix = Fix(placed.bearing_deg, placed.range_m, seen.stamp_ns, seen.sigma_m[t.detection])
                cov = self.odometry.covariance(fix.bearing_deg, fix.sigma_m, fix.lateral_sigma_m(), seen.stamp_ns)
                if c.ground is None:
                    c.ground = GroundFilter(x, y, cov, seen.stamp_ns)
                else:
                    c.ground.update(x, y, cov, seen.stamp_ns)
            alive.add(t.track_id)
        self._classified = {tid: c for tid, c in self._classified.items() if tid in alive}

    def obstacles(self, stamp_ns: int) -> perception_pb2.ObstacleList:
        out = perception_pb2.ObstacleList()
        out.header.stamp_ns = stamp_ns
        for tid, c in self._classified.items():
            hazard = COCO_HAZARDS[c.label]
            coming = (
                c.ground is not None and c.ground.moving and relative(self.odometry, c.ground, stamp_ns).approaching
            )
            # Seed 001: High at every range, the others when near; and whatever comes toward the user.
            if not (reported(hazard, c.placed.range_m) or coming):
                continue
            o = out.obstacles.add(
                id=tid,
                obstacle_class=hazard.obstacle_class,
                label=c.label,
                hazard_level=hazard.hazard_level,
                bearing_deg=c.placed.bearing_deg,
                range_m=c.placed.range_m,
                height_band=perception_pb2.HEIGHT_BAND_BODY,
                width_m=c.placed.width_m,
                height_m=c.placed.height_m,
                confidence=c.score,
            )
            o.seen_by.append(perception_pb2.SENSOR_KIND_DETECTOR)
            if c.ground is not None:
                self._fill_motion(o, c.ground, stamp_ns)
        moving = [t for t in self.motion_tracks.tracks if t.moving and stamp_ns - t.last_ns <= FRESH_NS]
        for t in moving:
            self._class_agnostic(out, t, MOTION_ID0, stamp_ns)
        # The corridor's tracks only while they come at the walker over the ground faster than CORRIDOR_COMING_MPS:
        # it is there for what comes head-on, and a static thing ahead, placed with the walker's own motion from
        # localization, seems to move as much as that motion is wrong (its course tens of degrees off at times; its
        # speed, from the steps, lagging 0.6 m/s behind the walker speeding up from 0.4 m/s, when a bench ahead was
        # told "approaching, step right"). And not where one that does not come stands: a second group of one thing
        # (its back, or what it hides as the walker nears) slides onto the first as it is hidden. Its coming is the
        # filter's and that of a straight line through its last second of fixes, which a jump does not fit.
        toward = {id(t): toward_walker_mps(self.odometry, t.filter, stamp_ns) for t in self.corridor_tracks.tracks}
        standing = [t for t in self.corridor_tracks.tracks if t.confirmed and toward[id(t)] <= CORRIDOR_COMING_MPS]
        coming = [
            t
            for t in self.corridor_tracks.tracks
            if toward[id(t)] > CORRIDOR_COMING_MPS
            and (steady_toward_walker_mps(self.odometry, t, stamp_ns) or 0.0) > CORRIDOR_COMING_MPS
            and not _near_any(t, standing, stamp_ns)
        ]
        for tracks, id0 in (
            (self.far_tracks.tracks, FAR_ID0),
            (coming, CORRIDOR_ID0),
            (self.depth_tracks.tracks, DEPTH_ID0),
        ):
            for t in tracks:
                if t.moving and stamp_ns - t.last_ns <= FRESH_NS and not _near_any(t, moving, stamp_ns):
                    self._class_agnostic(out, t, id0, stamp_ns)
        # The view's tracks while a straight line through their last fixes also moves over the ground as a walking
        # person does, not at the walker's own pace (a piece of a wall beside them, cut off where the view's groups
        # stop being compact, slides along with them), and where no other path publishes the same thing.
        others = moving + [t for t in coming if t.moving]
        walker = np.array([self.odometry.vx_mps, self.odometry.vy_mps])
        for t in self.view_tracks.tracks:
            fresh = t.moving and stamp_ns - t.last_ns <= FRESH_NS
            line = steady_motion(t, stamp_ns, VIEW_STEADY_S, VIEW_STEADY_FIXES) if fresh else None
            if (
                line is not None
                and math.hypot(line[2], line[3]) > VIEW_MOVING_MPS
                and math.hypot(*(line[2:] - walker)) > VIEW_RELATIVE_MPS
                and not _near_any(t, others, stamp_ns)
            ):
                self._class_agnostic(out, t, VIEW_ID0, stamp_ns)
        return out

    def _class_agnostic(self, out: perception_pb2.ObstacleList, t: GroundTrack, id0: int, stamp_ns: int) -> None:
        rel = relative(self.odometry, t.filter, stamp_ns)
        o = out.obstacles.add(
            id=id0 + t.track_id,
            obstacle_class=perception_pb2.OBSTACLE_CLASS_OBSTRUCTION,
            label="moving object",
            hazard_level=perception_pb2.HAZARD_LEVEL_MEDIUM,
            bearing_deg=rel.bearing_deg,
            range_m=rel.range_m,
            height_band=perception_pb2.HEIGHT_BAND_BODY,
        )
        o.seen_by.append(perception_pb2.SENSOR_KIND_STEREO)
        self._fill_motion(o, t.filter, stamp_ns)
        o.moving = True  # by its track's own test (published only then), which for some paths is looser than 99 %

    def _fill_motion(self, o: perception_pb2.Obstacle, f: GroundFilter, stamp_ns: int) -> None:
        rel = relative(self.odometry, f, stamp_ns)
        o.velocity_x_mps, o.velocity_z_mps = rel.velocity_right_mps, rel.velocity_forward_mps
        x, _ = f.predicted(stamp_ns)
        o.ground_velocity_x_mps, o.ground_velocity_z_mps = self.odometry.to_camera(float(x[2]), float(x[3]), stamp_ns)
        o.moving = f.moving
        o.approaching = rel.approaching
        o.closest_approach_s, o.closest_distance_m = rel.closest_s, rel.closest_m
        if rel.approaching and rel.closest_m <= COLLISION_M:
            o.ttc_s = rel.closest_s


def _near_any(t: GroundTrack, others: Sequence[GroundTrack], stamp_ns: int) -> bool:
    """Whether another track is at about the same place: one object seen by two paths is published once."""
    x, _ = t.filter.predicted(stamp_ns)
    return any(math.hypot(*(o.filter.predicted(stamp_ns)[0][:2] - x[:2])) <= SAME_OBJECT_M for o in others)


def _scaled(k: Intrinsics, sx: float, sy: float) -> np.ndarray:
    """The camera matrix of an image scaled down by (sx, sy)."""
    return np.array([[k.fx / sx, 0, (k.cx + 0.5) / sx - 0.5], [0, k.fy / sy, (k.cy + 0.5) / sy - 0.5], [0, 0, 1]])


def _intrinsics(k: image_pb2.CameraIntrinsics) -> Intrinsics:
    if k.fx_px <= 0 or k.fy_px <= 0:
        raise FrameError("frame without camera intrinsics (fx, fy)")
    return Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.baseline_m)
