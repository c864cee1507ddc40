"""One frame to the obstacle picture: depth, points, ground plane, polar grid, hazards, the free direction.
Pure: messages in, messages out, per-stage timings alongside."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from services.depth import avoidance, hazards
from services.depth.attitude import UpFilter, camera_up
from services.depth.grid import BinCounts, Persistence, accumulate, obstacle_points, point_threshold, to_ground
from services.depth.ground import GroundEstimator, Plane
from wayfinder import registry
from wayfinder.domain.images import image_array
from wayfinder.domain.polar_grid import LAYOUTS, sector_centres_deg
from wayfinder.domain.rig import STEREO_BASELINE_M, up_from_pitch
from wayfinder.domain.stereo import (
    Intrinsics,
    RangedMatcher,
    bin_rows,
    depth_from_disparity,
    points_from_depth,
    rows_binned,
)
from wayfinder.msgs import image_pb2, perception_pb2, sensors_pb2

BGR8 = image_pb2.PIXEL_FORMAT_BGR8
URGENT_M = 2.0
HIGH_HAZARD_M, MEDIUM_HAZARD_M = 1.5, 3.0


@dataclass(frozen=True)
class DepthConfig:
    layout: str = "seed002_6x2"
    height_limit_m: float = 1.9
    kerb_m: float = 0.08
    method: str = "sgbm"
    nearest_m: float = 0.5  # the disparity search reaches this near (with each frame's f·B); nearer reads near
    block: int = 5
    row_binning: bool = False
    point_columns: int = 160  # points per image row: every n-th row and column, n from the resolution
    camera_height_m: float = 1.7  # first guess, refined by the plane
    mount_pitch_deg: float = 20.0  # camera tilt relative to the IMU (level when the head is)


@dataclass
class Outputs:
    grid: perception_pb2.ObstacleGrid
    obstacles: perception_pb2.ObstacleList
    free: perception_pb2.FreeDirection
    timings_ms: dict[str, float] = field(default_factory=dict)
    too_near_px: int = 0  # pixels nearer than the disparity search sees: read by a half-size pass
    # What seed 000's path needs from the frame: its disparity (NaN where unmatched), camera and plane.
    disparity: np.ndarray | None = None
    intrinsics: Intrinsics | None = None
    plane: Plane | None = None


class Pipeline:
    def __init__(self, config: DepthConfig) -> None:
        self.config = config
        self.layout = LAYOUTS[config.layout]
        self.matcher = RangedMatcher(config.method, config.block, config.nearest_m)
        self.ground = GroundEstimator(config.camera_height_m, up_from_pitch(config.mount_pitch_deg))
        self.plane: Plane | None = None
        self.persistence = Persistence()
        self.frames = self.plane_failures = 0
        self.attitude = UpFilter(1.0 / registry.topic("imu.sample").rate_hz)

    def imu(self, sample: sensors_pb2.ImuSample) -> None:
        """Gravity prior: the IMU's up (see attitude.py), in the camera tilted on top of it."""
        a, w = sample.accel_mps2, sample.gyro_radps
        self.attitude.update(np.array([a.x, a.y, a.z]), np.array([w.x, w.y, w.z]), sample.header.stamp_ns)
        if self.attitude.up is not None:
            self.ground.set_gravity(camera_up(self.attitude.up, self.config.mount_pitch_deg))

    def stereo(self, pair: image_pb2.StereoPair) -> Outputs:
        t0 = time.perf_counter()
        k = pair.intrinsics
        intr = Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.baseline_m)
        left, right = image_array(pair.left, BGR8), image_array(pair.right, BGR8)
        # The points take only every step-th row: matching rows averaged in pairs (more at higher resolutions) halves
        # the time, but costs 1.6 points of bad-2px on a real pair at 640 px (bench/depth_real.py), so it is opt-in.
        binning = max(1, self._step(pair.left.width_px) // 2) if self.config.row_binning else 1
        if binning > 1:
            left, right = bin_rows(left, binning), bin_rows(right, binning)
            intr = rows_binned(intr, binning)
        disp, too_near = self.matcher.disparity(left, right, intr)
        t1 = time.perf_counter()
        out = self._from_depth(
            depth_from_disparity(disp, intr),
            intr,
            pair.left.width_px,
            pair.left.height_px,
            perception_pb2.SENSOR_KIND_STEREO,
            binning,
        )
        out.timings_ms = {"disparity_ms": (t1 - t0) * 1e3, **out.timings_ms}
        out.disparity, out.intrinsics, out.too_near_px = disp, intr, too_near
        return out

    def rgbd(self, frame: image_pb2.DepthFrame) -> Outputs:
        k = frame.intrinsics
        intr = Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px)
        raw = image_array(frame.depth, image_pb2.PIXEL_FORMAT_DEPTH16)
        depth = np.where(raw > 0, raw * frame.depth_scale_m, np.nan).astype(np.float32)
        out = self._from_depth(
            depth, intr, frame.depth.width_px, frame.depth.height_px, perception_pb2.SENSOR_KIND_RGBD
        )
        # Seed 000 thinks in disparity: that of a stereo head with the rig's baseline at the same depth.
        out.intrinsics = Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px, STEREO_BASELINE_M)
        out.disparity = (k.fx_px * STEREO_BASELINE_M / depth).astype(np.float32)
        return out

    def _step(self, width_px: int) -> int:
        return max(1, round(width_px / self.config.point_columns))

    def _from_depth(
        self, depth: np.ndarray, intr: Intrinsics, width: int, height: int, kind: int, binning: int = 1
    ) -> Outputs:
        """`depth` may have its rows binned in groups of `binning` (`intr` is then that image's camera)."""
        cfg = self.config
        t0 = time.perf_counter()
        step = self._step(width)
        row_step = max(1, step // binning)
        points = points_from_depth(depth, intr, step, row_step)
        t1 = time.perf_counter()
        plane = self.ground.estimate(points)
        self.frames += 1
        if plane is None:
            self.plane_failures += 1
        else:
            self.plane = plane
        t2 = time.perf_counter()
        grid_msg = perception_pb2.ObstacleGrid(
            layout=self.layout.name,
            height_limit_m=cfg.height_limit_m,
            point_threshold=point_threshold(width, height, step),
        )
        obstacles = perception_pb2.ObstacleList()
        free = perception_pb2.FreeDirection(direction=perception_pb2.AVOID_DIRECTION_UNSPECIFIED)
        if self.plane is None:
            return Outputs(grid_msg, obstacles, free, {"points_ms": (t1 - t0) * 1e3, "ground_ms": (t2 - t1) * 1e3})
        g = to_ground(points, self.plane)
        footprint_m2 = points[:, 2] ** 2 * (step / intr.fx) * (row_step / intr.fy)  # what a point's pixel covers
        counts = self.persistence.confirm(
            accumulate(g, self.layout, cfg.height_limit_m, grid_msg.point_threshold, footprint_m2)
        )
        t3 = time.perf_counter()
        drops = hazards.drops(g, cfg.kerb_m)
        above = obstacle_points(g, cfg.height_limit_m)
        direction, bearing, free_m = avoidance.choose(
            avoidance.free_ranges(
                g.azimuth_deg[above], g.range_m[above], avoidance.view_half_deg(width, intr.cx, intr.fx)
            )
        )
        t4 = time.perf_counter()
        self._fill_grid(grid_msg, counts, plane is not None)
        self._fill_obstacles(obstacles, counts, drops, kind)
        free.direction, free.bearing_deg, free.free_range_m = direction, bearing, free_m
        return Outputs(
            grid_msg,
            obstacles,
            free,
            {
                "points_ms": (t1 - t0) * 1e3,
                "ground_ms": (t2 - t1) * 1e3,
                "grid_ms": (t3 - t2) * 1e3,
                "hazards_ms": (t4 - t3) * 1e3,
            },
            plane=self.plane,
        )

    def _fill_grid(self, msg: perception_pb2.ObstacleGrid, counts: BinCounts, fresh_plane: bool) -> None:
        p = self.plane
        msg.ground.normal_x, msg.ground.normal_y, msg.ground.normal_z = (float(v) for v in p.normal)
        msg.ground.offset_m = msg.ground.camera_height_m = msg.camera_height_m = p.camera_height_m
        msg.ground.pitch_deg, msg.ground.roll_deg = p.pitch_deg, p.roll_deg
        msg.ground.confidence, msg.ground.inliers, msg.ground.valid = p.confidence, p.inliers, fresh_plane
        lay = self.layout
        for s in range(lay.sectors):
            for b in range(lay.ranges):
                occupied = bool(counts.occupied[s, b])
                msg.bins.add(
                    azimuth_min_deg=lay.sector_edges_deg[s],
                    azimuth_max_deg=lay.sector_edges_deg[s + 1],
                    range_min_m=lay.range_edges_m[b],
                    range_max_m=lay.range_edges_m[b + 1],
                    point_count=int(counts.count[s, b]),
                    occupied=occupied,
                    sector_index=s,
                    range_index=b,
                    nearest_range_m=float(counts.nearest_m[s, b]) if occupied else 0.0,
                )

    def _fill_obstacles(
        self, msg: perception_pb2.ObstacleList, counts: BinCounts, drops: list[hazards.Drop], kind: int
    ) -> None:
        centres = sector_centres_deg(self.layout)
        for s, b in zip(*np.nonzero(counts.occupied), strict=True):
            rng = float(counts.nearest_m[s, b])
            head = bool(counts.head_only[s, b])
            msg.obstacles.add(
                id=1 + s * self.layout.ranges + b,
                obstacle_class=perception_pb2.OBSTACLE_CLASS_OBSTRUCTION,
                label="head-level obstacle" if head else "obstacle",
                bearing_deg=float(centres[s]),
                range_m=rng,
                hazard_level=_hazard(rng, head),
                urgent=rng < URGENT_M or (head and rng < HIGH_HAZARD_M * 2),
                height_band=perception_pb2.HEIGHT_BAND_HEAD if head else perception_pb2.HEIGHT_BAND_BODY,
                seen_by=[kind],
                confidence=min(1.0, counts.count[s, b] / (4 * counts.threshold)),
            )
        for i, d in enumerate(drops):
            msg.obstacles.add(
                id=1000 + i,
                obstacle_class=perception_pb2.OBSTACLE_CLASS_DROP_OFF
                if d.depth_m > 0.15 or d.kind == "missing"
                else perception_pb2.OBSTACLE_CLASS_KERB,
                label=f"{d.kind} {d.depth_m * 100:.0f} cm",
                bearing_deg=0.0,
                range_m=d.range_m,
                hazard_level=_hazard(d.range_m, True),
                urgent=d.range_m < URGENT_M,
                height_band=perception_pb2.HEIGHT_BAND_NEGATIVE,
                seen_by=[kind],
            )


def _hazard(range_m: float, raise_one: bool) -> int:
    level = 3 if range_m < HIGH_HAZARD_M else 2 if range_m < MEDIUM_HAZARD_M else 1
    return min(3, level + (1 if raise_one else 0))
