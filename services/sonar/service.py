"""The sonar belt over serial or Bluetooth SPP: one SonarRanges per sweep, invalid readings marked."""

from __future__ import annotations

import logging
import time
from typing import Literal

from pydantic import Field, model_validator

from services.sonar.protocol import ParseError, Sweep, parse_maxsonar, parse_wfson
from services.sonar.validity import RangeFilter
from wayfinder import registry
from wayfinder.domain.rig import BELT, SONAR_FOV_DEG, SONAR_MAX_M, SONAR_MIN_M
from wayfinder.msgs import sensors_pb2
from wayfinder.serial_link import SerialLink
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)
TOPIC = registry.topic("sonar.ranges")


class Settings(StrictModel):
    port: str = "/dev/ttyACM0"  # or /dev/rfcomm0 for the Bluetooth belt
    baudrate: Literal[9600, 19200, 38400, 57600, 115200] = 57600
    # wfson: the belt's microcontroller; maxsonar_in / maxsonar_mm: one sensor wired directly.
    protocol: Literal["wfson", "maxsonar_in", "maxsonar_mm"] = "wfson"
    sensor_ids: list[str] = [m.sensor_id for m in BELT]
    azimuths_deg: list[float] = [m.azimuth_deg for m in BELT]
    fov_deg: float = Field(SONAR_FOV_DEG, gt=0, le=180)
    min_range_m: float = Field(SONAR_MIN_M, ge=0)
    max_range_m: float = Field(SONAR_MAX_M, gt=0, le=10)

    @model_validator(mode="after")
    def _one_azimuth_per_sensor(self) -> Settings:
        if len(self.sensor_ids) != len(self.azimuths_deg):
            raise ValueError(f"{len(self.sensor_ids)} sensor_ids but {len(self.azimuths_deg)} azimuths_deg")
        if self.protocol != "wfson" and len(self.sensor_ids) != 1:
            raise ValueError(f"protocol {self.protocol} reads one sensor: give one sensor_id")
        return self


class Belt:
    """Pure: raw lines in, SonarRanges out (or None for a line that is not a sweep)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.filters = [RangeFilter(settings.min_range_m, settings.max_range_m) for _ in settings.sensor_ids]
        self.last_seq: int | None = None
        self.gaps = 0

    def parse(self, line: bytes) -> Sweep:
        s = self.settings
        if s.protocol == "wfson":
            return parse_wfson(line, len(s.sensor_ids))
        return parse_maxsonar(line, inches=s.protocol == "maxsonar_in")

    def sweep(self, line: bytes, t_s: float) -> sensors_pb2.SonarRanges:
        """Raises ParseError for a line that is not a sweep."""
        sweep = self.parse(line)
        if sweep.seq is not None:
            if self.last_seq is not None and sweep.seq > self.last_seq + 1:
                self.gaps += sweep.seq - self.last_seq - 1
            self.last_seq = sweep.seq
        msg = sensors_pb2.SonarRanges()
        msg.header.frame_id = "belt"
        for sensor_id, azimuth, mm, filt in zip(
            self.settings.sensor_ids, self.settings.azimuths_deg, sweep.ranges_mm, self.filters, strict=True
        ):
            range_m = mm / 1000 if mm else None
            valid = filt.update(range_m, t_s)
            msg.readings.add(
                sensor_id=sensor_id,
                range_m=range_m or 0.0,
                valid=valid,
                fov_deg=self.settings.fov_deg,
                azimuth_deg=azimuth,
                min_range_m=self.settings.min_range_m,
                max_range_m=self.settings.max_range_m,
            )
        return msg


def main(service: Service, settings: Settings) -> None:
    pub = service.publisher(TOPIC)
    belt = Belt(settings)
    link = SerialLink(
        settings.port,
        settings.baudrate,
        service.errors,
        service.stop,
        on_change=lambda problem: service.condition("device", problem),
    )
    service.ready()
    for line in link.lines():
        received_ns = time.monotonic_ns()
        try:
            msg = belt.sweep(line, received_ns / 1e9)
        except ParseError as exc:
            service.errors.add("bad_line")
            log.debug("ignored line %r: %s", line[:80], exc)
            continue
        msg.header.stamp_ns = received_ns
        pub.put(msg)
        if belt.gaps:
            service.errors.add("sequence_gap", belt.gaps)
            belt.gaps = 0
    link.close()
