"""Frames in, WalkableArea out: the segmentation network, then seed 001's walkable area (walkable.py) on the ground
plane (the depth service's while fresh, else the configured camera height and pitch) toward the route's bearing.
Pure: messages in, messages out; the caller passes capture stamps, no clock is read."""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from services.segmentation.labels import CLASS_NAMES
from services.segmentation.model import INPUT_HW, Segmenter
from services.segmentation.walkable import Walkable, WalkableConfig, analyse
from wayfinder.domain.ground_plane import Camera, GroundPlane
from wayfinder.domain.images import FrameError, image_array
from wayfinder.msgs import image_pb2, navigation_pb2, perception_pb2, sensors_pb2

BGR8 = image_pb2.PIXEL_FORMAT_BGR8
ASPECT_TOLERANCE = 0.02  # the network saw 4:3 frames; others would be stretched


class FrameSizeError(FrameError):
    """A frame whose aspect is not the network's 4:3."""


@dataclass(frozen=True)
class PipelineConfig:
    walkable: WalkableConfig = field(default_factory=WalkableConfig)
    camera_height_m: float = 1.7
    mount_pitch_deg: float = 20.0
    plane_max_age_s: float = 1.0  # depth's plane is used while this fresh
    route_max_age_s: float = 5.0


def wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


class Pipeline:
    def __init__(self, segmenter: Segmenter, config: PipelineConfig = PipelineConfig()) -> None:
        self.segmenter, self.config = segmenter, config
        self._plane: tuple[int, GroundPlane] | None = None
        self._route: tuple[int, navigation_pb2.GuidanceState] | None = None
        self._heading_deg: float | None = None

    def depth_grid(self, grid: perception_pb2.ObstacleGrid) -> None:
        g = grid.ground
        if g.valid and g.camera_height_m > 0:
            plane = GroundPlane((g.normal_x, g.normal_y, g.normal_z), g.camera_height_m)
            self._plane = (grid.header.stamp_ns, plane)

    def guidance(self, state: navigation_pb2.GuidanceState) -> None:
        self._route = (state.header.stamp_ns, state)

    def heading(self, msg: sensors_pb2.Heading) -> None:
        self._heading_deg = msg.heading_deg

    def plane(self, stamp_ns: int) -> tuple[GroundPlane, bool]:
        """The plane for a frame captured at stamp_ns, and whether it is depth's."""
        c = self.config
        if self._plane is not None and abs(stamp_ns - self._plane[0]) <= c.plane_max_age_s * 1e9:
            return self._plane[1], True
        return GroundPlane.level(c.camera_height_m, c.mount_pitch_deg), False

    def route_bearing_deg(self, stamp_ns: int) -> float:
        """The next waypoint's bearing relative to the camera's forward; 0 (straight on) with no fresh route."""
        if self._route is None or abs(stamp_ns - self._route[0]) > self.config.route_max_age_s * 1e9:
            return 0.0
        state = self._route[1]
        if state.arrived:
            return 0.0
        if self._heading_deg is None:
            return wrap_deg(state.relative_bearing_deg)
        return wrap_deg(state.bearing_to_waypoint_deg - self._heading_deg)

    def frame(self, image: image_pb2.Image, stamp_ns: int, intrinsics: image_pb2.CameraIntrinsics) -> Walkable:
        """One BGR frame; FrameError (FrameSizeError for a wrong aspect) when it cannot be segmented."""
        bgr = image_array(image, BGR8)
        h, w = bgr.shape[:2]
        if abs(w / h - INPUT_HW[1] / INPUT_HW[0]) > ASPECT_TOLERANCE * INPUT_HW[1] / INPUT_HW[0]:
            raise FrameSizeError(f"frame {w}x{h} is not 4:3 like the network's {INPUT_HW[1]}x{INPUT_HW[0]}")
        k = intrinsics if intrinsics.fx_px > 0 else image.intrinsics
        if k.fx_px <= 0 or k.width_px == 0 or k.height_px == 0:
            raise FrameError("frame without camera intrinsics")
        camera = Camera(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.width_px, k.height_px).scaled(INPUT_HW[1], INPUT_HW[0])
        small = bgr if (h, w) == INPUT_HW else cv2.resize(bgr, INPUT_HW[::-1], interpolation=cv2.INTER_AREA)
        seg = self.segmenter.segment(small)
        plane, _ = self.plane(stamp_ns)
        return analyse(
            small, seg.labels, seg.probability, camera, plane, self.route_bearing_deg(stamp_ns), self.config.walkable
        )

    def message(self, walkable: Walkable, stamp_ns: int) -> perception_pb2.WalkableArea:
        msg = perception_pb2.WalkableArea(
            walkable_fraction=walkable.walkable_fraction,
            on_pedestrian_surface=walkable.on_pedestrian_surface,
            correction_bearing_deg=walkable.rectified_bearing_deg - walkable.route_bearing_deg,
            walkable_range_m=walkable.range_at(0.0),
            road_edge_range_m=walkable.road_edge_range_m,
            road_edge_bearing_deg=walkable.road_edge_bearing_deg,
            rectified_bearing_deg=walkable.rectified_bearing_deg,
            route_bearing_deg=walkable.route_bearing_deg,
            crossing_in_view=walkable.crossing_in_view,
            crossing_range_m=walkable.crossing_range_m,
            road_ahead_range_m=walkable.road_ahead_range_m,
            plane_from_depth=self.plane(stamp_ns)[1],
        )
        msg.header.stamp_ns = stamp_ns
        mask = quarter_mask(walkable.walkable)
        msg.mask_height_px, msg.mask_width_px = mask.shape
        msg.walkable_mask = mask.tobytes()
        for bearing, reach, end in zip(walkable.bearings_deg, walkable.ranges_m, walkable.end_labels, strict=True):
            name = CLASS_NAMES[end] if end < len(CLASS_NAMES) else ""
            msg.rays.add(bearing_deg=float(bearing), walkable_range_m=float(reach), end_class=name)
        return msg


def quarter_mask(mask: np.ndarray) -> np.ndarray:
    """A boolean mask at a quarter of its size, 1 where most of each 4x4 cell is set."""
    h, w = mask.shape[0] // 4, mask.shape[1] // 4
    cells = mask[: h * 4, : w * 4].reshape(h, 4, w, 4)
    return (cells.mean(axis=(1, 3)) >= 0.5).astype(np.uint8)


def stereo_left(pair: image_pb2.StereoPair) -> tuple[image_pb2.Image, image_pb2.CameraIntrinsics]:
    return pair.left, pair.intrinsics


def rgbd_color(frame: image_pb2.DepthFrame) -> tuple[image_pb2.Image, image_pb2.CameraIntrinsics]:
    if not frame.HasField("color") or frame.color.width_px == 0:
        raise FrameError("RGB-D frame without a colour image")
    return frame.color, frame.intrinsics


def color_image(image: image_pb2.Image) -> tuple[image_pb2.Image, image_pb2.CameraIntrinsics]:
    return image, image.intrinsics
