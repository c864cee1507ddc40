"""Sentences of one epoch into one GnssFix, published as soon as its GGA arrives: position from GGA,
course and speed from RMC, fix type from GSA, accuracy from the newest GST when the receiver sends one
(else HDOP times a typical range error)."""

from __future__ import annotations

import datetime as dt
import math

from services.gnss.nmea import Gga, Gsa, Gst, Rmc, Sentence
from wayfinder.msgs import sensors_pb2

_QUALITY = {
    0: sensors_pb2.FIX_TYPE_NONE,
    1: sensors_pb2.FIX_TYPE_3D,
    2: sensors_pb2.FIX_TYPE_DGPS,
    4: sensors_pb2.FIX_TYPE_RTK_FIXED,
    5: sensors_pb2.FIX_TYPE_RTK_FLOAT,
    6: sensors_pb2.FIX_TYPE_DEAD_RECKONING,
}


GST_MAX_AGE_S = 2.0


def _seconds_between(earlier: dt.time, later: dt.time) -> float:
    day = 86_400.0
    a = earlier.hour * 3600 + earlier.minute * 60 + earlier.second + earlier.microsecond / 1e6
    b = later.hour * 3600 + later.minute * 60 + later.second + later.microsecond / 1e6
    return (b - a) % day


class FixAssembler:
    def __init__(self, uere_m: float) -> None:
        self.uere_m = uere_m
        self._rmc: Rmc | None = None
        self._gst: Gst | None = None
        self._gsa: Gsa | None = None
        self._date: dt.date | None = None

    def add(self, sentence: Sentence) -> sensors_pb2.GnssFix | None:
        """Feed one sentence; returns a fix when an epoch's GGA arrives."""
        if isinstance(sentence, Rmc):
            self._rmc = sentence
            self._date = sentence.date or self._date
        elif isinstance(sentence, Gst):
            self._gst = sentence
        elif isinstance(sentence, Gsa):
            self._gsa = sentence
        elif isinstance(sentence, Gga):
            return self._fix(sentence)
        return None

    def _fix(self, gga: Gga) -> sensors_pb2.GnssFix:
        fix = sensors_pb2.GnssFix(
            satellites_used=gga.satellites, hdop=gga.hdop or 0.0, altitude_m=gga.altitude_m or 0.0
        )
        fix.header.frame_id = "wgs84"
        has_position = gga.quality > 0 and gga.latitude_deg is not None and gga.longitude_deg is not None
        fix.fix_type = _QUALITY.get(gga.quality, sensors_pb2.FIX_TYPE_3D) if has_position else sensors_pb2.FIX_TYPE_NONE
        if self._gsa is not None and self._gsa.fix_dim == 2 and fix.fix_type == sensors_pb2.FIX_TYPE_3D:
            fix.fix_type = sensors_pb2.FIX_TYPE_2D
        if has_position:
            fix.latitude_deg, fix.longitude_deg = gga.latitude_deg, gga.longitude_deg
        # Receivers send GST after GGA: use the newest one, if it is from the last GST_MAX_AGE_S.
        gst = self._gst
        if gst is not None and _seconds_between(gst.time_utc, gga.time_utc) > GST_MAX_AGE_S:
            gst = None
        if gst is not None and gst.lat_sigma_m is not None and gst.lon_sigma_m is not None:
            fix.h_accuracy_m = math.hypot(gst.lat_sigma_m, gst.lon_sigma_m)
            fix.v_accuracy_m = gst.alt_sigma_m or 0.0
        elif gga.hdop:
            fix.h_accuracy_m = gga.hdop * self.uere_m
        rmc = self._rmc if self._rmc is not None and self._rmc.time_utc == gga.time_utc else None
        if rmc is not None and rmc.valid:
            fix.speed_mps = rmc.speed_mps or 0.0
            fix.course_deg = rmc.course_deg or 0.0
        if self._date is not None:
            stamp = dt.datetime.combine(self._date, gga.time_utc, tzinfo=dt.UTC)
            fix.gnss_time_ns = int(stamp.timestamp() * 1e9)
        return fix
