"""Filling image messages from numpy arrays, shared by everything that publishes frames."""

from __future__ import annotations

import cv2
import numpy as np

from wayfinder.msgs import image_pb2

PREVIEW_QUALITY = 70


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


class FrameError(ValueError):
    """An image message whose size, format or data cannot be the frame it claims to be."""


_FORMATS: dict[int, tuple[int, str]] = {
    image_pb2.PIXEL_FORMAT_BGR8: (3, "u1"),
    image_pb2.PIXEL_FORMAT_DEPTH16: (1, "<u2"),
    image_pb2.PIXEL_FORMAT_DISPARITY16: (1, "<u2"),
}


def image_array(img: image_pb2.Image, expected_format: int) -> np.ndarray:
    """The pixels of `img` as an HxW(x3) array (a view on the message's bytes); FrameError on a format other than
    `expected_format` or data that does not fill width x height."""
    if img.format != expected_format or expected_format not in _FORMATS:
        raise FrameError(
            f"frame format {image_pb2.PixelFormat.Name(img.format)}, expected "
            f"{image_pb2.PixelFormat.Name(expected_format)}"
        )
    channels, dtype = _FORMATS[expected_format]
    need = img.width_px * img.height_px * channels * np.dtype(dtype).itemsize
    if img.width_px == 0 or img.height_px == 0 or len(img.data) != need:
        raise FrameError(f"frame {img.width_px}x{img.height_px} has {len(img.data)} bytes, expected {need}")
    a = np.frombuffer(img.data, dtype=dtype)
    return a.reshape(img.height_px, img.width_px, channels) if channels > 1 else a.reshape(img.height_px, img.width_px)


def jpeg_preview(image: np.ndarray, width_px: int, stamp_ns: int = 0) -> image_pb2.CompressedImage:
    """A small JPEG of an HxWx3 BGR image, `width_px` wide, for the dashboard (camera.preview)."""
    height_px = max(1, round(image.shape[0] * width_px / image.shape[1]))
    small = cv2.resize(image, (width_px, height_px), interpolation=cv2.INTER_AREA)
    _, jpeg = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, PREVIEW_QUALITY])
    preview = image_pb2.CompressedImage(format="jpeg", data=jpeg.tobytes(), width_px=width_px, height_px=height_px)
    preview.header.stamp_ns = stamp_ns
    return preview
