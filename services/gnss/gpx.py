"""A GPX track as the NMEA a receiver would have sent: for replaying real walks through the driver."""

from __future__ import annotations

import datetime as dt
import math
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from services.gnss.nmea import KNOTS_TO_MPS, with_checksum
from wayfinder.domain.geo import EARTH_RADIUS_M


@dataclass(frozen=True)
class TrackPoint:
    latitude_deg: float
    longitude_deg: float
    altitude_m: float
    time: dt.datetime | None


def read(path: Path) -> list[TrackPoint]:
    points = []
    for el in ET.parse(path).getroot().iter():
        if el.tag.rsplit("}", 1)[-1] != "trkpt":
            continue
        ele = next((c.text for c in el if c.tag.endswith("ele")), None)
        when = next((c.text for c in el if c.tag.endswith("time")), None)
        points.append(
            TrackPoint(
                float(el.get("lat")),
                float(el.get("lon")),
                float(ele or 0.0),
                dt.datetime.fromisoformat(when.replace("Z", "+00:00")) if when else None,
            )
        )
    return points


def _dm(value: float, degree_digits: int, hemis: str) -> tuple[str, str]:
    hemi = hemis[0] if value >= 0 else hemis[1]
    value = abs(value)
    degrees = int(value)
    minutes = (value - degrees) * 60
    return f"{degrees:0{degree_digits}d}{minutes:08.5f}", hemi


def _course_and_speed(a: TrackPoint, b: TrackPoint) -> tuple[float, float]:
    lat1, lat2 = math.radians(a.latitude_deg), math.radians(b.latitude_deg)
    dlon = math.radians(b.longitude_deg - a.longitude_deg)
    east = math.sin(dlon) * math.cos(lat2)
    north = math.cos(lat1) * math.sin(lat2) - math.sin(lat1) * math.cos(lat2) * math.cos(dlon)
    course = math.degrees(math.atan2(east, north))
    dist = EARTH_RADIUS_M * math.hypot(lat2 - lat1, dlon * math.cos((lat1 + lat2) / 2))
    seconds = (b.time - a.time).total_seconds() if a.time and b.time else 1.0
    return course % 360, dist / max(seconds, 1e-3)


def sentences(points: list[TrackPoint], hdop: float = 0.9, sigma_m: float = 2.5) -> Iterator[list[bytes]]:
    """Per track point: the RMC, GST and GGA of that epoch (GST first, so each fix has its own)."""
    for i, p in enumerate(points):
        when = p.time or dt.datetime(2026, 1, 1, tzinfo=dt.UTC) + dt.timedelta(seconds=i)
        hms = when.strftime("%H%M%S") + f".{when.microsecond // 10000:02d}"
        lat, ns = _dm(p.latitude_deg, 2, "NS")
        lon, ew = _dm(p.longitude_deg, 3, "EW")
        nxt = points[min(i + 1, len(points) - 1)]
        course, speed = _course_and_speed(p, nxt) if nxt is not p else (0.0, 0.0)
        yield [
            with_checksum(
                f"GPRMC,{hms},A,{lat},{ns},{lon},{ew},{speed / KNOTS_TO_MPS:.2f},{course:.1f},"
                f"{when.strftime('%d%m%y')},,,A"
            ),
            with_checksum(
                f"GPGST,{hms},{sigma_m:.1f},{sigma_m:.1f},{sigma_m * 0.7:.1f},0.0,"
                f"{sigma_m * 0.75:.1f},{sigma_m * 0.66:.1f},{sigma_m * 1.4:.1f}"
            ),
            with_checksum(f"GPGGA,{hms},{lat},{ns},{lon},{ew},1,09,{hdop:.1f},{p.altitude_m:.1f},M,47.0,M,,"),
        ]
