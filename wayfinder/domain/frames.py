"""The camera frames on the bus, built in one place: the camera service and the simulator publish the same
StereoPair and DepthFrame messages, with the same frame ids, so the depth service cannot tell them apart."""

from __future__ import annotations

import numpy as np

from wayfinder.domain.images import fill_bgr
from wayfinder.msgs import image_pb2

CAMERA = "camera"  # a mono colour image
CAMERA_LEFT = "camera_left"  # a stereo pair, and its left image
CAMERA_RIGHT = "camera_right"
CAMERA_COLOR = "camera_color"  # an RGB-D frame, and its colour image


def stereo_pair(
    left: np.ndarray, right: np.ndarray, intrinsics: image_pb2.CameraIntrinsics | None, stamp_ns: int = 0
) -> image_pb2.StereoPair:
    """A rectified pair of HxWx3 BGR images; `intrinsics` are the rectified left camera's, with the pair's
    baseline_m, and go on the pair and on both images."""
    pair = image_pb2.StereoPair(intrinsics=intrinsics)
    fill_bgr(pair.left, left, CAMERA_LEFT, intrinsics)
    fill_bgr(pair.right, right, CAMERA_RIGHT, intrinsics)
    pair.header.frame_id = CAMERA_LEFT
    pair.header.stamp_ns = stamp_ns
    return pair


def depth_frame(
    depth: np.ndarray,
    color: np.ndarray | None,
    intrinsics: image_pb2.CameraIntrinsics,
    *,
    depth_scale_m: float,
    min_range_m: float,
    max_range_m: float,
    stamp_ns: int = 0,
) -> image_pb2.DepthFrame:
    """An HxW depth image in units of `depth_scale_m` (0 = no measurement; DEPTH16, little endian) with
    the HxWx3 BGR colour image it is aligned to, if any; `intrinsics` go on the frame and on both images."""
    d = np.ascontiguousarray(depth.astype("<u2"))
    h, w = d.shape
    image = image_pb2.Image(
        width_px=w,
        height_px=h,
        format=image_pb2.PIXEL_FORMAT_DEPTH16,
        step_bytes=w * 2,
        data=d.tobytes(),
        intrinsics=intrinsics,
    )
    frame = image_pb2.DepthFrame(
        depth=image,
        intrinsics=intrinsics,
        depth_scale_m=depth_scale_m,
        min_range_m=min_range_m,
        max_range_m=max_range_m,
    )
    if color is not None:
        fill_bgr(frame.color, color, CAMERA_COLOR, intrinsics)
    frame.header.frame_id = CAMERA_COLOR
    frame.header.stamp_ns = stamp_ns
    return frame
