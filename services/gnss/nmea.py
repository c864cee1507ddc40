"""NMEA 0183 sentences of a GNSS receiver: GGA, RMC, GSA, GST (any talker: GP, GN, GL, GA, GB).

Every sentence must carry a valid checksum; a field that does not parse makes the whole sentence
invalid, never a half-filled fix.
"""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass

from wayfinder.serial_link import xor_checksum

MAX_SENTENCE_BYTES = 82  # NMEA 0183 limit, including $ and CR LF
_SENTENCE = re.compile(rb"^\$([A-Z]{2})([A-Z]{3}),([\x20-\x7e]*)\*([0-9A-Fa-f]{2})$")


class NmeaError(ValueError):
    """A line that is not a usable sentence; the message says why in a few words."""


@dataclass(frozen=True)
class Gga:
    time_utc: dt.time
    latitude_deg: float | None
    longitude_deg: float | None
    quality: int
    satellites: int
    hdop: float | None
    altitude_m: float | None


@dataclass(frozen=True)
class Rmc:
    time_utc: dt.time
    valid: bool
    latitude_deg: float | None
    longitude_deg: float | None
    speed_mps: float | None
    course_deg: float | None
    date: dt.date | None


@dataclass(frozen=True)
class Gsa:
    fix_dim: int  # 1 none, 2 2D, 3 3D
    pdop: float | None
    hdop: float | None
    vdop: float | None


@dataclass(frozen=True)
class Gst:
    time_utc: dt.time
    lat_sigma_m: float | None
    lon_sigma_m: float | None
    alt_sigma_m: float | None


Sentence = Gga | Rmc | Gsa | Gst
KNOTS_TO_MPS = 1852 / 3600


def with_checksum(body: str) -> bytes:
    """A complete sentence line (CR LF included) from its body between $ and *."""
    return f"${body}*{xor_checksum(body.encode()):02X}\r\n".encode()


def _float(text: str, name: str) -> float | None:
    if text == "":
        return None
    try:
        value = float(text)
    except ValueError:
        raise NmeaError(f"bad {name}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise NmeaError(f"bad {name}")
    return value


def _int(text: str, name: str) -> int:
    if not text.isdigit():
        raise NmeaError(f"bad {name}")
    return int(text)


def _time(text: str) -> dt.time:
    if not re.fullmatch(r"\d{6}(\.\d{1,3})?", text):
        raise NmeaError("bad time")
    hh, mm, ss = int(text[0:2]), int(text[2:4]), float(text[4:])
    if hh > 23 or mm > 59 or ss >= 61:
        raise NmeaError("bad time")
    whole = int(ss)
    return dt.time(hh, mm, min(whole, 59), round((ss - whole) * 1e6))


def _angle(value: str, hemi: str, degree_digits: int, limit: float) -> float | None:
    if value == "" and hemi == "":
        return None
    if not re.fullmatch(rf"\d{{{degree_digits}}}\d{{2}}(\.\d{{1,8}})?", value) or not hemi or hemi not in "NSEW":
        raise NmeaError("bad position")
    degrees = int(value[:degree_digits]) + float(value[degree_digits:]) / 60
    if float(value[degree_digits:]) >= 60 or degrees > limit:
        raise NmeaError("bad position")
    return -degrees if hemi in "SW" else degrees


def parse(line: bytes) -> Sentence:
    if len(line) > MAX_SENTENCE_BYTES:
        raise NmeaError("sentence too long")
    match = _SENTENCE.match(line)
    if not match:
        raise NmeaError("not an NMEA sentence")
    body = line[1 : line.index(b"*")]
    if xor_checksum(body) != int(match.group(4), 16):
        raise NmeaError("bad checksum")
    kind = match.group(2).decode()
    fields = match.group(3).decode().split(",")
    parser = _PARSERS.get(kind)
    if parser is None:
        raise NmeaError(f"{kind} not used")
    try:
        return parser(fields)
    except IndexError:
        raise NmeaError(f"{kind}: too few fields") from None


def _gga(f: list[str]) -> Gga:
    quality = _int(f[5], "fix quality") if f[5] else 0
    return Gga(
        _time(f[0]),
        _angle(f[1], f[2], 2, 90),
        _angle(f[3], f[4], 3, 180),
        quality,
        _int(f[6], "satellites") if f[6] else 0,
        _float(f[7], "hdop"),
        _float(f[8], "altitude"),
    )


def _rmc(f: list[str]) -> Rmc:
    if f[1] not in ("A", "V"):
        raise NmeaError("bad status")
    date = None
    if f[8]:
        if not re.fullmatch(r"\d{6}", f[8]):
            raise NmeaError("bad date")
        try:
            date = dt.date(2000 + int(f[8][4:6]), int(f[8][2:4]), int(f[8][0:2]))
        except ValueError:
            raise NmeaError("bad date") from None
    knots = _float(f[6], "speed")
    course = _float(f[7], "course")
    if (knots is not None and knots < 0) or (course is not None and not 0 <= course <= 360):
        raise NmeaError("bad speed or course")
    return Rmc(
        _time(f[0]),
        f[1] == "A",
        _angle(f[2], f[3], 2, 90),
        _angle(f[4], f[5], 3, 180),
        None if knots is None else knots * KNOTS_TO_MPS,
        course,
        date,
    )


def _gsa(f: list[str]) -> Gsa:
    dim = _int(f[1], "fix type")
    if dim not in (1, 2, 3):
        raise NmeaError("bad fix type")
    return Gsa(dim, _float(f[14], "pdop"), _float(f[15], "hdop"), _float(f[16], "vdop"))


def _gst(f: list[str]) -> Gst:
    return Gst(
        _time(f[0]), _float(f[5], "latitude sigma"), _float(f[6], "longitude sigma"), _float(f[7], "altitude sigma")
    )


_PARSERS = {"GGA": _gga, "RMC": _rmc, "GSA": _gsa, "GST": _gst}
