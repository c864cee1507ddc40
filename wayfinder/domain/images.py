"""Filling image messages from numpy arrays, shared by everything that publishes frames."""

from __future__ import annotations

import numpy as np

from wayfinder.msgs import image_pb2


def fill_bgr(
    img: image_pb2.Image, frame: np.ndarray, frame_id: str, intrinsics: image_pb2.CameraIntrinsics | None = None
) -> image_pb2.Image:
    """Fill `img` in place with an HxWx3 BGR frame; an image nested in a pair is filled where it lies,
    so the pixels are not copied again into the pair."""
    frame = np.ascontiguousarray(frame)
    img.width_px, img.height_px, img.step_bytes = frame.shape[1], frame.shape[0], frame.shape[1] * 3
    img.format = image_pb2.PIXEL_FORMAT_BGR8
    img.data = frame.tobytes()
    img.header.frame_id = frame_id
    if intrinsics is not None:
        img.intrinsics.CopyFrom(intrinsics)
    return img
