"""Local tangent-plane coordinates (x east, y north, metres) around an origin, and compass angles."""

from __future__ import annotations

import math
from dataclasses import dataclass

EARTH_RADIUS_M = 6_371_008.8


@dataclass(frozen=True)
class LocalFrame:
    lat0_deg: float
    lon0_deg: float

    @property
    def _m_per_deg_lat(self) -> float:
        return math.radians(1.0) * EARTH_RADIUS_M

    @property
    def _m_per_deg_lon(self) -> float:
        return self._m_per_deg_lat * math.cos(math.radians(self.lat0_deg))

    def to_xy(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        return ((lon_deg - self.lon0_deg) * self._m_per_deg_lon, (lat_deg - self.lat0_deg) * self._m_per_deg_lat)

    def to_latlon(self, x_m: float, y_m: float) -> tuple[float, float]:
        return (self.lat0_deg + y_m / self._m_per_deg_lat, self.lon0_deg + x_m / self._m_per_deg_lon)


def heading_of(dx: float, dy: float) -> float:
    """Compass heading (clockwise from north) of a direction in the local frame."""
    return math.degrees(math.atan2(dx, dy)) % 360.0


def wrap_deg(angle: float) -> float:
    """An angle in (-180, 180]."""
    a = (angle + 180.0) % 360.0 - 180.0
    return 180.0 if a == -180.0 else a
