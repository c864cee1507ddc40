"""NMEA 0183 sentences of a GNSS receiver: GGA, RMC, GSA, GST (any talker: GP, GN, GL, GA, GB).

Every sentence must carry a valid checksum and its number of fields; a field that is not in plain NMEA
syntax, or is outside its NMEA meaning (a hemisphere other than N/S or E/W, 100 satellites, a negative
HDOP), makes the whole sentence invalid, never a half-filled fix.
"""

from __future__ import annotations

import datetime as dt
import re
from dataclasses import dataclass

from wayfinder.serial_link import xor_checksum

MAX_SENTENCE_BYTES = 82  # NMEA 0183 limit, including $ and CR LF
# Fields are printable ASCII but for the delimiters $ and *, so that the checksum covers exactly the fields.
_SENTENCE = re.compile(rb"\$([A-Z]{2})([A-Z]{3}),([\x20-\x23\x25-\x29\x2b-\x7e]*)\*([0-9A-Fa-f]{2})")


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
MAX_KNOTS = 1000  # receivers stop giving fixes above 1000 knots (the COCOM limit)


def with_checksum(body: str) -> bytes:
    """A complete sentence line (CR LF included) from its body between $ and *."""
    return f"${body}*{xor_checksum(body.encode()):02X}\r\n".encode()


# Plain NMEA numbers: digits with one optional decimal point, a leading minus only in a field that can be negative;
# never what float() also takes (1e308, 1_0, " 1", inf, nan).
_UNSIGNED = re.compile(r"\d+\.?\d*|\.\d+")
_SIGNED = re.compile(r"-?(\d+\.?\d*|\.\d+)")
MAX_DOP = 99.99  # receivers send 99.99 for "no geometry"
MAX_SIGMA_M = 1e7  # beyond the Earth's radius: no position error


def _number(text: str, name: str, low: float, high: float) -> float | None:
    """A number within low..high ("" is None); signed only where `low` is negative."""
    if text == "":
        return None
    if not (_SIGNED if low < 0 else _UNSIGNED).fullmatch(text):
        raise NmeaError(f"bad {name}: not a plain number")
    value = float(text)
    if not low <= value <= high:
        raise NmeaError(f"bad {name}: {value:g} not in {low:g}..{high:g}")
    return value


def _int(text: str, name: str, low: int, high: int) -> int | None:
    if text == "":
        return None
    if not re.fullmatch(r"\d+", text):
        raise NmeaError(f"bad {name}: not a whole number")
    value = int(text)
    if not low <= value <= high:
        raise NmeaError(f"bad {name}: {value} not in {low}..{high}")
    return value


def _metres(text: str, unit: str, name: str, low: float, high: float) -> float | None:
    value = _number(text, name, low, high)
    if unit not in ("", "M") or (value is not None and unit != "M"):
        raise NmeaError(f"bad {name} unit: want M")
    return value


def _time(text: str) -> dt.time:
    if not re.fullmatch(r"\d{6}(\.\d{1,3})?", text):
        raise NmeaError("bad time: want hhmmss.sss")
    hh, mm, ss = int(text[0:2]), int(text[2:4]), float(text[4:])
    if hh > 23 or mm > 59 or ss >= 61:
        raise NmeaError("bad time: out of the day")
    whole = int(ss)
    return dt.time(hh, mm, min(whole, 59), round((ss - whole) * 1e6))


# Per axis: the digits of its degrees, its limit, and its hemispheres (the negative one second).
_AXES = {"latitude": (2, 90.0, ("N", "S")), "longitude": (3, 180.0, ("E", "W"))}


def _angle(value: str, hemi: str, axis: str) -> float | None:
    """Degrees and minutes, ddmm.mmmm for a latitude and dddmm.mmmm for a longitude."""
    if value == "" and hemi == "":
        return None
    degree_digits, limit, hemispheres = _AXES[axis]
    if hemi not in hemispheres:
        raise NmeaError(f"bad {axis}: hemisphere not {' or '.join(hemispheres)}")
    if not re.fullmatch(rf"\d{{{degree_digits}}}\d{{2}}(\.\d{{1,8}})?", value):
        raise NmeaError(f"bad {axis}: want {'d' * degree_digits}mm.mmmm")
    minutes = float(value[degree_digits:])
    degrees = int(value[:degree_digits]) + minutes / 60
    if minutes >= 60 or degrees > limit:
        raise NmeaError(f"bad {axis}: out of range")
    return -degrees if hemi == hemispheres[1] else degrees


def parse(line: bytes) -> Sentence:
    """One sentence line without its CR LF; NmeaError, and nothing else, for any line that is not a usable one."""
    if len(line) > MAX_SENTENCE_BYTES:
        raise NmeaError("sentence too long")
    match = _SENTENCE.fullmatch(line)
    if not match:
        raise NmeaError("not an NMEA sentence")
    body = line[1 : line.index(b"*")]
    if xor_checksum(body) != int(match.group(4), 16):
        raise NmeaError("bad checksum")
    kind = match.group(2).decode()
    fields = match.group(3).decode().split(",")
    if kind not in _PARSERS:
        raise NmeaError(f"{kind} not used")
    parser, fewest, most = _PARSERS[kind]
    if not fewest <= len(fields) <= most:
        raise NmeaError(f"{kind}: {len(fields)} fields, not {fewest}..{most}")
    return parser(fields + [""] * (most - len(fields)))


def _gga(f: list[str]) -> Gga:
    _metres(f[10], f[11], "geoid separation", -200, 200)  # the geoid is within 110 m of the ellipsoid
    _number(f[12], "differential age", 0, 3600)  # seconds: corrections an hour old are none
    _int(f[13], "differential station", 0, 1023)
    return Gga(
        _time(f[0]),
        _angle(f[1], f[2], "latitude"),
        _angle(f[3], f[4], "longitude"),
        _int(f[5], "fix quality", 0, 8) or 0,
        _int(f[6], "satellites", 0, 99) or 0,
        _number(f[7], "hdop", 0, MAX_DOP),
        _metres(f[8], f[9], "altitude", -1000, 20_000),  # the Dead Sea's shore to above the COCOM 18 km
    )


def _rmc(f: list[str]) -> Rmc:
    if f[1] not in ("A", "V"):
        raise NmeaError("bad status: not A or V")
    date = None
    if f[8]:
        if not re.fullmatch(r"\d{6}", f[8]):
            raise NmeaError("bad date: want ddmmyy")
        try:
            date = dt.date(2000 + int(f[8][4:6]), int(f[8][2:4]), int(f[8][0:2]))
        except ValueError:
            raise NmeaError("bad date: no such day") from None
    variation = _number(f[9], "magnetic variation", 0, 180)
    if f[10] not in ("", "E", "W") or (variation is not None and f[10] == ""):
        raise NmeaError("bad magnetic variation: hemisphere not E or W")
    knots = _number(f[6], "speed", 0, MAX_KNOTS)
    return Rmc(
        _time(f[0]),
        f[1] == "A",
        _angle(f[2], f[3], "latitude"),
        _angle(f[4], f[5], "longitude"),
        None if knots is None else knots * KNOTS_TO_MPS,
        _number(f[7], "course", 0, 360),
        date,
    )


def _gsa(f: list[str]) -> Gsa:
    if f[1] not in ("1", "2", "3"):
        raise NmeaError("bad fix type: not 1, 2 or 3")
    for prn in f[2:14]:
        _int(prn, "satellite id", 1, 999)
    _int(f[17], "system id", 1, 15)
    return Gsa(
        int(f[1]),
        _number(f[14], "pdop", 0, MAX_DOP),
        _number(f[15], "hdop", 0, MAX_DOP),
        _number(f[16], "vdop", 0, MAX_DOP),
    )


def _gst(f: list[str]) -> Gst:
    for text, name in zip(f[1:4], ("range rms", "semi-major sigma", "semi-minor sigma"), strict=True):
        _number(text, name, 0, MAX_SIGMA_M)
    _number(f[4], "orientation", 0, 360)
    return Gst(
        _time(f[0]),
        _number(f[5], "latitude sigma", 0, MAX_SIGMA_M),
        _number(f[6], "longitude sigma", 0, MAX_SIGMA_M),
        _number(f[7], "altitude sigma", 0, MAX_SIGMA_M),
    )


# Per sentence: its parser and its fewest and most fields (RMC grew a mode in NMEA 2.3 and a navigation status in
# 4.1, GSA a system id in 4.1); a parser sees the optional fields a sentence lacks as empty.
_PARSERS = {"GGA": (_gga, 14, 14), "RMC": (_rmc, 11, 13), "GSA": (_gsa, 17, 18), "GST": (_gst, 8, 8)}
