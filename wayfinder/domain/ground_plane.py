"""Pixels to the ground and back: a flat ground plane under a pinhole camera (x right, y down, z forward).

The plane is n·p + d = 0 with n the unit normal pointing up and d the camera's height (the depth service's plane,
or one made from the configured height and pitch). Ground coordinates are metres forward (the optical axis laid
onto the plane) and right of the camera's foot; bearings positive to the right."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from wayfinder.domain.rig import up_from_pitch


@dataclass(frozen=True)
class Camera:
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    width_px: int
    height_px: int

    def scaled(self, width_px: int, height_px: int) -> Camera:
        sx, sy = width_px / self.width_px, height_px / self.height_px
        # Pixel centres: a pixel's centre x maps to (x + 0.5) * s - 0.5.
        return Camera(
            self.fx_px * sx,
            self.fy_px * sy,
            (self.cx_px + 0.5) * sx - 0.5,
            (self.cy_px + 0.5) * sy - 0.5,
            width_px,
            height_px,
        )


@dataclass(frozen=True)
class GroundPlane:
    normal: tuple[float, float, float]  # unit, pointing up, in the camera frame
    height_m: float

    @staticmethod
    def level(height_m: float, pitch_deg: float) -> GroundPlane:
        up = up_from_pitch(pitch_deg)
        return GroundPlane((float(up[0]), float(up[1]), float(up[2])), height_m)

    def axes(self) -> tuple[np.ndarray, np.ndarray]:
        """Unit forward (the optical axis laid onto the plane) and right vectors in the camera frame."""
        n = np.asarray(self.normal)
        forward = np.array([0.0, 0.0, 1.0]) - n[2] * n
        forward /= np.linalg.norm(forward)
        return forward, np.cross(forward, n)

    def ground_at(self, camera: Camera, col_px: float, row_px: float) -> tuple[float, float] | None:
        """(bearing_deg, range_m from the camera's foot) of the ground point seen at a pixel; None at or above the
        horizon."""
        ray = np.array([(col_px - camera.cx_px) / camera.fx_px, (row_px - camera.cy_px) / camera.fy_px, 1.0])
        n = np.asarray(self.normal)
        down = -float(n @ ray)
        if down <= 1e-3:
            return None
        on_ground = ray * (self.height_m / down) + self.height_m * n  # from the camera's foot
        f, r = self.axes()
        forward_m, right_m = float(on_ground @ f), float(on_ground @ r)
        return math.degrees(math.atan2(right_m, forward_m)), math.hypot(right_m, forward_m)

    def range_sigma_m(self, camera: Camera, range_m: float, row_sigma_px: float = 1.0) -> float:
        """A ground range's 1-sigma from an error of `row_sigma_px` in the row it was read at: r^2 / (f h) a pixel."""
        return range_m * range_m * row_sigma_px / (camera.fy_px * self.height_m)


def ground_to_pixels(
    camera: Camera, plane: GroundPlane, forward_m: np.ndarray, right_m: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixel columns, rows (rounded) and whether each ground point (forward, right of the camera's foot) is in
    view, in front of the camera."""
    f, r = plane.axes()
    n = np.asarray(plane.normal)
    foot = -plane.height_m * n
    p = foot + forward_m[..., None] * f + right_m[..., None] * r
    z = p[..., 2]
    safe = np.where(z > 1e-3, z, 1.0)
    u = np.round(camera.fx_px * p[..., 0] / safe + camera.cx_px).astype(np.int64)
    v = np.round(camera.fy_px * p[..., 1] / safe + camera.cy_px).astype(np.int64)
    inside = (z > 1e-3) & (u >= 0) & (u < camera.width_px) & (v >= 0) & (v < camera.height_px)
    return np.where(inside, u, 0), np.where(inside, v, 0), inside


@dataclass(frozen=True)
class PolarSamples:
    """Ground points on rays from the camera's foot: bearings x ranges, and the pixel each falls on."""

    bearings_deg: np.ndarray  # B
    ranges_m: np.ndarray  # R
    u: np.ndarray  # B x R
    v: np.ndarray
    inside: np.ndarray  # B x R bool

    @staticmethod
    def of(camera: Camera, plane: GroundPlane, step_deg: float, step_m: float, max_m: float) -> PolarSamples:
        half = math.degrees(math.atan2(camera.width_px / 2, camera.fx_px))
        bearings = np.arange(-math.floor(half / step_deg), math.floor(half / step_deg) + 1) * step_deg
        ranges = np.arange(step_m, max_m + step_m / 2, step_m)
        b = np.radians(bearings)[:, None]
        u, v, inside = ground_to_pixels(camera, plane, ranges[None, :] * np.cos(b), ranges[None, :] * np.sin(b))
        return PolarSamples(bearings, ranges, u, v, inside)
