"""Where frames come from: a V4L2/USB camera or a video file through OpenCV, a folder of images, an
Intel RealSense D435 (optional extra); split side-by-side stereo, or two cameras as a pair."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

IMAGE_SUFFIXES = {".jpg", ".jpeg", ".png", ".bmp", ".ppm", ".pgm", ".tif", ".tiff"}


class SourceLost(Exception):
    """The camera, file or folder is gone or stopped delivering; re-open it."""


class BadFrame(Exception):
    """One frame could not be decoded; the source itself is fine."""


class Source(Protocol):
    def read(self) -> list[np.ndarray]: ...  # one image, or left and right
    def close(self) -> None: ...


class VideoSource:
    """A camera by index or device path, or a video file (looped)."""

    def __init__(self, uri: str, is_file: bool, width: int, height: int, fps: float, loop: bool) -> None:
        self.uri, self.is_file, self.loop = uri, is_file, loop
        if is_file and not Path(uri).is_file():
            raise SourceLost(f"no video file {uri}")
        target: int | str = int(uri) if uri.isdigit() else uri
        self._cap = cv2.VideoCapture(target) if is_file else cv2.VideoCapture(target, cv2.CAP_V4L2)
        if not self._cap.isOpened():
            raise SourceLost(f"cannot open {'video file' if is_file else 'camera'} {uri}")
        if not is_file:
            self._cap.set(cv2.CAP_PROP_FRAME_WIDTH, width)
            self._cap.set(cv2.CAP_PROP_FRAME_HEIGHT, height)
            self._cap.set(cv2.CAP_PROP_FPS, fps)

    def read(self) -> list[np.ndarray]:
        ok, frame = self._cap.read()
        if not ok and self.is_file and self.loop:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, frame = self._cap.read()
        if not ok or frame is None:
            raise SourceLost(f"{self.uri} returned no frame")
        return [frame]

    def close(self) -> None:
        self._cap.release()


class FolderSource:
    """Images of a folder in name order (looped): recorded walks, calibration sets."""

    def __init__(self, folder: str, loop: bool) -> None:
        self.folder, self.loop = Path(folder), loop
        if not self.folder.is_dir():
            raise SourceLost(f"no image folder {folder}")
        self._files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self._files:
            raise SourceLost(f"no images in {folder}")
        self._next = 0

    def read(self) -> list[np.ndarray]:
        if self._next >= len(self._files):
            if not self.loop:
                raise SourceLost(f"end of {self.folder}")
            self._next = 0
        path = self._files[self._next]
        self._next += 1
        if not path.is_file():
            raise SourceLost(f"{path} is gone")
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise BadFrame(f"cannot decode {path.name}")
        return [image]

    def close(self) -> None:
        pass


class SideBySide:
    """One frame holding the left image in its left half and the right in its right half."""

    def __init__(self, inner: Source) -> None:
        self.inner = inner

    def read(self) -> list[np.ndarray]:
        (frame,) = self.inner.read()
        half = frame.shape[1] // 2
        return [frame[:, :half], frame[:, half : 2 * half]]

    def close(self) -> None:
        self.inner.close()


class Pair:
    """Two cameras read back to back (not hardware-synchronised: the gap is in the timestamps)."""

    def __init__(self, left: Source, right: Source) -> None:
        self.left, self.right = left, right

    def read(self) -> list[np.ndarray]:
        return self.left.read() + self.right.read()

    def close(self) -> None:
        self.left.close()
        self.right.close()


class RealSense:
    """Intel RealSense D435: colour plus depth aligned to colour, and the colour intrinsics."""

    def __init__(self, width: int, height: int, fps: float) -> None:
        try:
            import pyrealsense2 as rs  # optional: pip install -e .[realsense]
        except ImportError:
            raise SourceLost("source=realsense needs pyrealsense2 (pip install -e .[realsense])") from None
        self._rs = rs
        config = rs.config()
        config.enable_stream(rs.stream.color, width, height, rs.format.bgr8, int(fps))
        config.enable_stream(rs.stream.depth, width, height, rs.format.z16, int(fps))
        self._pipe = rs.pipeline()
        try:
            profile = self._pipe.start(config)
        except RuntimeError as exc:
            raise SourceLost(f"RealSense: {exc}") from None
        self.depth_scale_m = profile.get_device().first_depth_sensor().get_depth_scale()
        self._align = rs.align(rs.stream.color)
        stream = profile.get_stream(rs.stream.color).as_video_stream_profile()
        i = stream.get_intrinsics()
        self.intrinsics = (i.fx, i.fy, i.ppx, i.ppy)

    def read(self) -> list[np.ndarray]:
        try:
            frames = self._align.process(self._pipe.wait_for_frames(1000))
        except RuntimeError as exc:
            raise SourceLost(f"RealSense: {exc}") from None
        color, depth = frames.get_color_frame(), frames.get_depth_frame()
        if not color or not depth:
            raise BadFrame("RealSense frame without colour or depth")
        return [np.asanyarray(color.get_data()), np.asanyarray(depth.get_data())]

    def close(self) -> None:
        self._pipe.stop()


class Pacer:
    """Holds a file or folder source to its nominal rate; live cameras pace themselves."""

    def __init__(self, rate_hz: float) -> None:
        self.period = 1.0 / rate_hz
        self._next = time.monotonic()

    def delay(self) -> float:
        self._next += self.period
        now = time.monotonic()
        if self._next < now - 1.0:
            self._next = now  # fell far behind: do not burst to catch up
        return max(0.0, self._next - now)
