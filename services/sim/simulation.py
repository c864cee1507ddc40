"""One simulated walk, stepped at the IMU rate: the world moves, the walker walks, the sensors sample
and the truth is scored. No bus here: `tick()` returns the messages that are due."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from google.protobuf.message import Message
from shapely.geometry import Polygon

from services.sim import chatter, frontal, label_frames, movers, truth, walker
from services.sim.evaluation import PLANE_AHEAD_M, Evaluation, is_warning
from services.sim.frontal import FrameTruth
from services.sim.gait import Gait
from services.sim.localization_score import LocalizationScore, TrueState
from services.sim.scenario import Scenario
from services.sim.scene import LABEL, CameraModel, Rendered, Scene
from services.sim.segmentation_score import SegmentationScore
from services.sim.sensors import STEEL_UT_AT_1M, Gnss, HeadPose, Imu, MagneticField, Sonar, steel_field_ut
from services.sim.world import PEDESTRIAN_SURFACES, World, build
from wayfinder import registry
from wayfinder.bus import header_of
from wayfinder.domain.frames import depth_frame, stereo_pair
from wayfinder.domain.geo import wrap_deg
from wayfinder.domain.polar_grid import LAYOUTS
from wayfinder.domain.rig import BELT, SONAR_FOV_DEG, SONAR_MAX_M, SONAR_MIN_M, STEREO_BASELINE_M
from wayfinder.msgs import audio_pb2, image_pb2, navigation_pb2, perception_pb2, sensors_pb2, truth_pb2

IMU_DT_S = 0.01
SONAR_PERIOD_S = 1.0 / registry.topic("sonar.ranges").rate_hz
GNSS_PERIOD_S = 0.1
TRUTH_PERIOD_S = 0.1
HEAD_SWAY_DEG, HEAD_SWAY_HZ = 2.0, 0.4  # slow look-around
DEPTH_MAX_M = 10.0  # D435-like: no depth beyond this
# The walking corridor's ground level is probed this far apart across it and along it (chatter's clear stretches).
LEVEL_PROBE_ACROSS_M, LEVEL_PROBE_ALONG_M = 0.6, 0.25


@dataclass(frozen=True)
class RigConfig:
    camera: str = "stereo"  # "stereo", "rgbd" or "both"
    width_px: int = 320
    height_px: int = 240
    camera_rate_hz: float = 15.0
    camera_height_m: float = 1.70
    camera_pitch_deg: float = 20.0
    baseline_m: float = STEREO_BASELINE_M
    labels: bool = True
    layout: str = "seed002_6x2"


class Simulation:
    def __init__(self, scenario: Scenario, rig: RigConfig, world: World | None = None) -> None:
        self.scenario, self.rig = scenario, rig
        self.world = world or build(scenario)
        self.scene = Scene(self.world)
        rng = np.random.default_rng(scenario.seed)
        self.sonar = Sonar(self.scene, rng)
        self.gnss = Gnss(self.world.frame, scenario.gnss_sigma_m, rng)
        # The gyro's offsets from a generator of their own: the other sensors' noise stays as it was for a seed.
        offsets = np.random.default_rng(None if scenario.seed is None else (scenario.seed, 1))
        field = MagneticField(scenario.field_horizontal_ut, scenario.field_down_ut, scenario.declination_deg)
        self.imu = Imu(field, rng, offsets)
        self._steel = [t for t in self.world.things if t.true_class in STEEL_UT_AT_1M]
        self.camera = CameraModel(rig.width_px, rig.height_px)
        self.walker = walker.start(self.world, by_beacon=scenario.walker_steers_by == "beacon")
        self.gait = Gait()
        self.layout = LAYOUTS[rig.layout]
        self.evaluation = Evaluation(self.world.walk.length_m, self.layout)
        self.localization = LocalizationScore()
        self.segmentation = SegmentationScore()
        self.t_s = 0.0
        # The simulator's clock, which stamps everything it sends: the host's monotonic time at the start plus the
        # simulated time. Stamped as sent instead, a walk the machine renders at half speed would tell the IMU's
        # consumers that each 10 ms of turning took 20 ms, and a tracker that a car drove at half its speed.
        self.origin_ns = time.monotonic_ns()
        self._next = {"sonar": 0.0, "gnss": 0.0, "camera": 0.0, "truth": 0.0}
        self.events: list[truth_pb2.SimEvent] = []

    def stamp_ns(self) -> int:
        """Now on the simulator's clock."""
        return self.origin_ns + round(self.t_s * 1e9)

    @property
    def done(self) -> bool:
        return self.walker.arrived or self.t_s >= self.scenario.duration_s

    # -- inputs from the bus ----------------------------------------------------------------------
    def hear(self, cue: audio_pb2.Cue, latency_ms: float | None) -> None:
        self.walker.hear(cue, self.t_s, self.world)
        self.evaluation.cue(cue, self.t_s, latency_ms)
        if is_warning(cue):
            kerb = self.level_change(cue) if chatter.is_kerb_cue(cue) else None
            self.evaluation.chatter.cue(cue, self.t_s, kerb, self.echo_beyond_grid_m(cue))

    def saw_walkable(self, area: perception_pb2.WalkableArea) -> None:
        self.segmentation.area(area)

    def saw_grid(self, grid: perception_pb2.ObstacleGrid) -> None:
        self.evaluation.grid(grid)

    def saw_obstacles(self, obstacles: perception_pb2.ObstacleList) -> None:
        head = self.head()
        w = self.walker
        self.evaluation.hazards(
            obstacles, truth.objects(self.world, self.world.things, self.t_s, w.x_m, w.y_m, head.heading_deg)
        )

    def saw_tracks(self, tracks: perception_pb2.ObstacleList) -> None:
        """The detection service's tracks (head frame, from the frame captured at their stamp), for MOT scores."""
        rad = np.radians([o.bearing_deg for o in tracks.obstacles])
        r = np.array([o.range_m for o in tracks.obstacles])
        xz = np.stack([r * np.sin(rad), r * np.cos(rad)], axis=1) if len(r) else np.zeros((0, 2))
        self.evaluation.tracks(tracks.header.stamp_ns, [o.id for o in tracks.obstacles], xz)

    def saw_heading(self, heading: sensors_pb2.Heading) -> None:
        self.localization.heading(heading.header.stamp_ns, heading.heading_deg, heading.accuracy_deg)

    def saw_pose(self, pose: navigation_pb2.Pose) -> None:
        if pose.header.valid:
            x, y = self.world.frame.to_xy(pose.position.latitude_deg, pose.position.longitude_deg)
            self.localization.position(pose.header.stamp_ns, x, y, pose.h_accuracy_m, pose.speed_mps)

    # -- stepping ---------------------------------------------------------------------------------
    def head(self) -> HeadPose:
        w, steps = self.walker, self.gait.head()
        return HeadPose(
            w.x_m,
            w.y_m,
            self.rig.camera_height_m + steps.rise_m,
            (w.heading_deg + w.head_yaw_deg + HEAD_SWAY_DEG * math.sin(2 * math.pi * HEAD_SWAY_HZ * self.t_s)) % 360,
            self.rig.camera_pitch_deg + steps.pitch_deg,
            steps.roll_deg,
        )

    def tick(self) -> list[tuple[str, object]]:
        """Advance IMU_DT_S; the (registry topic name, message) pairs due now."""
        self.t_s += IMU_DT_S
        t = self.t_s
        things = self.world.things
        walked_m = self.world.walk.project(self.walker.x_m, self.walker.y_m)
        for thing in things:
            thing.arm(t, walked_m)
            thing.advance(t, (self.walker.x_m, self.walker.y_m), IMU_DT_S)
        for ev in self.walker.step(self.world, things, t, IMU_DT_S):
            self.evaluation.event(ev.kind, ev.detail, t, self.walker.x_m, self.walker.y_m, ev.thing_id)
            if ev.kind != "cane":
                self.events.append(
                    truth_pb2.SimEvent(
                        kind=ev.kind, detail=ev.detail, object_id=ev.thing_id, x_m=self.walker.x_m, y_m=self.walker.y_m
                    )
                )
        self.gait.advance(self.walker.speed_mps, IMU_DT_S)
        self.evaluation.step(IMU_DT_S, self.world.surface(self.walker.x_m, self.walker.y_m))
        self.evaluation.distance_m = self.walker.distance_m
        out: list[tuple[str, object]] = [("sim.clock", truth_pb2.SimClock(sim_time_s=t)), ("imu.sample", self._imu())]
        if self._due("sonar", SONAR_PERIOD_S):
            out.append(("sonar.ranges", self._sonar()))
        if self._due("gnss", GNSS_PERIOD_S):
            out.append(("gnss.fix", self._gnss()))
        if self._due("truth", TRUTH_PERIOD_S):
            out += self._truth()
        if self._due("camera", 1.0 / self.rig.camera_rate_hz):
            self.scene.move(things, t)
            out += self._frames()
        out += [("sim.event", e) for e in self.events]
        self.events.clear()
        stamp = self.stamp_ns()
        w = self.walker
        self.localization.truth(
            stamp, TrueState(w.x_m, w.y_m, self.head().heading_deg, self._head_turn_rate_dps(), w.speed_mps)
        )
        for _, msg in out:
            header = header_of(msg) if isinstance(msg, Message) else None
            if header is not None and not header.stamp_ns:
                header.stamp_ns = stamp
        return out

    def _due(self, name: str, period_s: float) -> bool:
        if self.t_s + 1e-9 < self._next[name]:
            return False
        self._next[name] += period_s
        return True

    # -- sensors ----------------------------------------------------------------------------------
    def _imu(self) -> sensors_pb2.ImuSample:
        """The helmet IMU (mounted level; the camera is tilted on the helmet): bob, sway, turns."""
        w, head, steps = self.walker, self.head(), self.gait.head()
        h = math.radians(w.heading_deg)
        centripetal = w.speed_mps * math.radians(w.yaw_rate_dps)
        accel_world = np.array([math.cos(h) * centripetal, -math.sin(h) * centripetal, steps.accel_up_mps2])
        steel = [
            (STEEL_UT_AT_1M[t.true_class], np.array([t.x_m, t.y_m, (t.bottom_m + t.top_m) / 2])) for t in self._steel
        ]
        accel, gyro, mag = self.imu.sample(
            head.heading_deg,
            self._head_turn_rate_dps(),
            accel_world,
            head.pitch_deg - self.rig.camera_pitch_deg,
            head.roll_deg,
            steps.pitch_rate_dps,
            steps.roll_rate_dps,
            steel_field_ut(self.imu.earth_world_ut(), np.array([head.x_m, head.y_m, head.z_m]), steel),
        )
        return sensors_pb2.ImuSample(
            accel_mps2=sensors_pb2.Vector3(x=accel[0], y=accel[1], z=accel[2]),
            gyro_radps=sensors_pb2.Vector3(x=gyro[0], y=gyro[1], z=gyro[2]),
            mag_ut=sensors_pb2.Vector3(x=mag[0], y=mag[1], z=mag[2]),
            temperature_c=22.0,
        )

    def _head_turn_rate_dps(self) -> float:
        w = self.walker
        sway = HEAD_SWAY_DEG * 2 * math.pi * HEAD_SWAY_HZ * math.cos(2 * math.pi * HEAD_SWAY_HZ * self.t_s)
        return w.yaw_rate_dps + w.head_yaw_rate_dps + sway

    def _sonar(self) -> sensors_pb2.SonarRanges:
        w = self.walker
        msg = sensors_pb2.SonarRanges()
        ground = self.world.ground_z(w.x_m, w.y_m)
        for (sensor_id, range_m, valid), sensor in zip(
            self.sonar.measure(w.x_m, w.y_m, w.heading_deg, ground), BELT, strict=True
        ):
            msg.readings.add(
                sensor_id=sensor_id,
                range_m=range_m,
                valid=valid,
                fov_deg=SONAR_FOV_DEG,
                azimuth_deg=sensor.azimuth_deg,
                min_range_m=SONAR_MIN_M,
                max_range_m=SONAR_MAX_M,
            )
        msg.header.frame_id = "belt"
        return msg

    def _gnss_bias_m(self) -> np.ndarray:
        """The scenario's biased stretch: where the fix is moved to, in the local frame (zero outside it)."""
        bias, walk = self.scenario.gnss_bias, self.world.walk
        along = walk.project(self.walker.x_m, self.walker.y_m)
        if bias is None or not bias.from_m <= along <= bias.to_m:
            return np.zeros(2)
        return walk.frame_at(along)[1] * bias.right_m

    def _gnss(self) -> sensors_pb2.GnssFix:
        w = self.walker
        walls = self.world.wall_distance_m(w.x_m, w.y_m)
        x, y = np.array([w.x_m, w.y_m]) + self._gnss_bias_m()
        lat, lon, _, _ = self.gnss.fix(float(x), float(y), GNSS_PERIOD_S, walls)
        sigma = self.gnss.sigma_m(walls)  # per axis; h_accuracy_m is the horizontal error, as receivers report it
        return sensors_pb2.GnssFix(
            latitude_deg=lat,
            longitude_deg=lon,
            altitude_m=40.0,
            fix_type=sensors_pb2.FIX_TYPE_3D,
            satellites_used=9,
            hdop=round(sigma / 2.5, 1),
            h_accuracy_m=sigma * math.sqrt(2),
            v_accuracy_m=sigma * 1.5,
            course_deg=w.heading_deg,
            speed_mps=w.speed_mps,
            gnss_time_ns=time.time_ns(),
        )

    # -- truth ------------------------------------------------------------------------------------
    def _truth(self) -> list[tuple[str, object]]:
        w, head = self.walker, self.head()
        lat, lon = self.world.frame.to_latlon(w.x_m, w.y_m)
        pose = truth_pb2.TruePose(
            x_m=w.x_m,
            y_m=w.y_m,
            z_m=self.world.ground_z(w.x_m, w.y_m),
            heading_deg=w.heading_deg,
            head_yaw_deg=wrap_deg(head.heading_deg - w.heading_deg),
            speed_mps=w.speed_mps,
            surface=self.world.surface(w.x_m, w.y_m),
            distance_walked_m=w.distance_m,
        )
        pose.position.latitude_deg, pose.position.longitude_deg = lat, lon
        things = self.world.things
        objects = truth.objects(self.world, things, self.t_s, w.x_m, w.y_m, head.heading_deg)
        grid = truth.grid(self.world, things, self.t_s, w.x_m, w.y_m, head.heading_deg, self.layout)
        self.evaluation.truth_frame(grid, self.t_s)
        clear = self.corridor_clear()
        self.evaluation.chatter.truth(grid, self.t_s, clear, clear and self.corridor_clear(chatter.OPEN_MARGIN_M))
        self.evaluation.movers.observe(self.stamp_ns(), self.t_s, self.moving_truth(head)[0])
        return [("sim.truth.pose", pose), ("sim.truth.objects", objects), ("sim.truth.grid", grid)]

    def level_change(self, cue: audio_pb2.Cue) -> bool:
        """Whether the ground level changes where a kerb cue points (services/sim/chatter.py): along its bearing
        from the head's heading, +-KERB_SPREAD_DEG, out to its range + KERB_REACH_M."""
        w, head = self.walker, self.head()
        underfoot = self.world.ground_z(w.x_m, w.y_m)
        reach = max(cue.distance_m, 0.5) + chatter.KERB_REACH_M
        for spread in (-chatter.KERB_SPREAD_DEG, 0.0, chatter.KERB_SPREAD_DEG):
            h = math.radians(head.heading_deg + cue.azimuth_deg + spread)
            for r in np.arange(0.2, reach + 1e-9, 0.1):
                z = self.world.ground_z(w.x_m + r * math.sin(h), w.y_m + r * math.cos(h))
                if abs(z - underfoot) >= chatter.KERB_STEP_M:
                    return True
        return False

    def echo_beyond_grid_m(self, cue: audio_pb2.Cue) -> float | None:
        """For a cue ranged by the sonar (services/sim/chatter.py): the nearest true echo of the belt's beams that
        cover its direction and reach past the grid's edge (inf: they heard nothing); None for any other cue."""
        if not chatter.is_sonar_cue(cue):
            return None
        w, head = self.walker, self.head()
        azimuth = wrap_deg(cue.azimuth_deg + head.heading_deg - w.heading_deg)  # the belt turns with the body
        edge_deg = max(abs(e) for e in self.layout.sector_edges_deg)
        beams = [
            s
            for s in BELT
            if abs(s.azimuth_deg) + SONAR_FOV_DEG / 2 > edge_deg
            and abs(wrap_deg(azimuth - s.azimuth_deg)) <= SONAR_FOV_DEG / 2
        ]
        if not beams:
            return None
        echoes = self.sonar.measure(w.x_m, w.y_m, w.heading_deg, self.world.ground_z(w.x_m, w.y_m), noise=False)
        return min((r for (_, r, valid), s in zip(echoes, BELT, strict=True) if valid and s in beams), default=math.inf)

    def corridor_clear(self, margin_m: float = 0.0) -> bool:
        """Nothing in the walking corridor (services/sim/chatter.py): no object between the ground and the height
        limit, no wall, no change of ground level within CORRIDOR_HALF_WIDTH_M of the walker's path for
        CORRIDOR_LENGTH_M ahead; `margin_m`: nor that much beyond it, either side and ahead."""
        w = self.walker
        h = math.radians(w.heading_deg)
        fwd, right = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
        here = np.array([w.x_m, w.y_m])
        half, length = chatter.CORRIDOR_HALF_WIDTH_M + margin_m, chatter.CORRIDOR_LENGTH_M + margin_m
        corridor = Polygon(
            [
                here - right * half,
                here + right * half,
                here + right * half + fwd * length,
                here - right * half + fwd * length,
            ]
        )
        underfoot = self.world.ground_z(w.x_m, w.y_m)
        for t in self.world.things:
            if (
                t.present(self.t_s)
                and t.top_m - underfoot > 0.05
                and t.bottom_m - underfoot < truth.HEIGHT_LIMIT_M
                and t.footprint().intersects(corridor)
            ):
                return False
        if any(poly.intersects(corridor) for poly, _ in self.world.buildings):
            return False
        for a in np.linspace(-half, half, 1 + math.ceil(2 * half / LEVEL_PROBE_ACROSS_M)):
            for d in np.linspace(LEVEL_PROBE_ALONG_M, length, math.ceil(length / LEVEL_PROBE_ALONG_M)):
                x, y = here + right * a + fwd * d
                if abs(self.world.ground_z(x, y) - underfoot) >= chatter.KERB_STEP_M:
                    return False
        return True

    def moving_truth(self, head: HeadPose) -> tuple[list[movers.MoverState], list[tuple[float, float]]]:
        w = self.walker
        h = math.radians(w.heading_deg)
        velocity = (math.sin(h) * w.speed_mps, math.cos(h) * w.speed_mps)
        return movers.states(self.world.things, self.t_s, (w.x_m, w.y_m), velocity, w.heading_deg, head.heading_deg)

    # -- cameras ----------------------------------------------------------------------------------
    def intrinsics(self) -> image_pb2.CameraIntrinsics:
        c = self.camera
        return image_pb2.CameraIntrinsics(
            width_px=c.width_px,
            height_px=c.height_px,
            fx_px=c.fx_px,
            fy_px=c.fy_px,
            cx_px=c.cx_px,
            cy_px=c.cy_px,
            baseline_m=self.rig.baseline_m,
        )

    def eye(self, head: HeadPose, offset_m: float) -> np.ndarray:
        """Where a camera `offset_m` right of the helmet's centre sees from, over the ground underfoot."""
        return head.eye + np.array([0, 0, self.world.ground_z(head.x_m, head.y_m)]) + head.axes()[1] * offset_m

    def render_eye(self, offset_m: float, with_labels: bool) -> Rendered:
        head = self.head()
        fwd, _, up = head.axes()
        return self.scene.render(self.eye(head, offset_m), fwd, up, self.camera, with_labels)

    def _frames(self) -> list[tuple[str, object]]:
        out: list[tuple[str, object]] = []
        stamp = self.stamp_ns()
        half = self.rig.baseline_m / 2
        left = None
        if self.rig.camera in ("stereo", "both"):
            left = self.render_eye(-half, self.rig.labels)
            right = self.render_eye(half, False)
            out.append(
                ("camera.stereo", stereo_pair(left.rgb[..., ::-1], right.rgb[..., ::-1], self.intrinsics(), stamp))
            )
        if self.rig.camera in ("rgbd", "both"):
            centre = self.render_eye(0.0, self.rig.labels and left is None)
            left = left or centre
            depth_mm = np.where(
                np.isfinite(centre.depth_m) & (centre.depth_m <= DEPTH_MAX_M), np.round(centre.depth_m * 1000), 0
            )
            out.append(
                (
                    "camera.rgbd",
                    depth_frame(
                        depth_mm,
                        centre.rgb[..., ::-1],
                        self.intrinsics(),
                        depth_scale_m=0.001,
                        min_range_m=0.2,
                        max_range_m=DEPTH_MAX_M,
                        stamp_ns=stamp,
                    ),
                )
            )
        if left is not None and self.rig.labels:
            ids, pixels = np.unique(left.thing_ids, return_counts=True)
            visible = {int(i) for i in ids if i}
            in_view = {int(i) for i, n in zip(ids, pixels, strict=True) if i and n >= movers.MOT_VISIBLE_PX}
            if (left.labels == LABEL["building"]).any():
                visible.add(truth.WALL_ID)
        else:
            visible = in_view = None
        head, w = self.head(), self.walker
        at = (self.world, self.world.things, self.t_s, w.x_m, w.y_m, head.heading_deg, self.layout)
        truth_now = FrameTruth.of(truth.grid(*at), truth.grid(*at, margin_m=frontal.MARGIN_M), visible)
        h = math.radians(head.heading_deg)
        ahead_z = self.world.ground_z(head.x_m + PLANE_AHEAD_M * math.sin(h), head.y_m + PLANE_AHEAD_M * math.cos(h))
        over_ahead_m = head.z_m + self.world.ground_z(head.x_m, head.y_m) - ahead_z
        self.evaluation.frame(stamp, truth_now, self.t_s, head.z_m, head.pitch_deg, over_ahead_m)
        self.evaluation.movers.frame(stamp, *self.moving_truth(head), in_view)
        if self.rig.labels and left is not None:
            eye = self.eye(head, -half)
            walkable, _ = label_frames.walkable_truth(
                self.world, eye, head, self.camera, left.labels, left.depth_m, stride=4
            )
            on_foot = self.world.surface(head.x_m, head.y_m) in PEDESTRIAN_SURFACES
            self.segmentation.frame(stamp, walkable, on_foot, self.t_s)
            h, w = left.labels.shape
            labels = image_pb2.Image(
                width_px=w,
                height_px=h,
                format=image_pb2.PIXEL_FORMAT_LABEL8,
                step_bytes=w,
                data=left.labels.tobytes(),
                intrinsics=self.intrinsics(),
            )
            labels.header.stamp_ns = stamp
            out.append(("sim.truth.labels", labels))
        return out

    def report(self) -> dict:
        return {
            "scenario": self.scenario.name,
            "sim_time_s": round(self.t_s, 2),
            **self.evaluation.report(),
            "localization_vs_truth": self.localization.report(),
            "segmentation_vs_truth": self.segmentation.report(),
        }

    def close(self) -> None:
        self.scene.close()
