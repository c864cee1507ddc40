"""Line protocols of the sonar belt.

`$WFSON,<seq>,<r1_mm>,...,<rN_mm>*<CS>`: the belt's microcontroller (deploy/firmware/sonar_belt), one
line per sweep, ranges in millimetres left to right (0 = no echo), CS the XOR of the bytes between
`$` and `*` as two hex digits, as in NMEA. Also a single directly wired MaxSonar's own output:
`R<digits>` followed by CR, inches on the LV-EZ models, millimetres on the HRLV models.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from wayfinder.serial_link import xor_checksum

MAX_SENSORS = 8
MAX_SEQ = 2**32 - 1
MAX_RANGE_MM = 10_000
_WFSON = re.compile(rb"^\$WFSON,(\d{1,10}),((?:\d{1,5},){0,7}\d{1,5})\*([0-9A-Fa-f]{2})$")
_MAXSONAR = re.compile(rb"^R(\d{3,4})$")
MM_PER_INCH = 25.4


class ParseError(ValueError):
    """A line that is not a valid sweep; the message says why in a few words."""


@dataclass(frozen=True)
class Sweep:
    seq: int | None
    ranges_mm: tuple[int, ...]


def encode_wfson(seq: int, ranges_mm: list[int]) -> bytes:
    body = b"WFSON," + str(seq).encode() + b"," + b",".join(str(r).encode() for r in ranges_mm)
    return b"$" + body + b"*" + f"{xor_checksum(body):02X}".encode() + b"\r\n"


def parse_wfson(line: bytes, sensors: int) -> Sweep:
    match = _WFSON.match(line)
    if not match:
        raise ParseError("not a $WFSON sentence")
    body = line[1 : line.index(b"*")]
    if xor_checksum(body) != int(match.group(3), 16):
        raise ParseError("bad checksum")
    seq = int(match.group(1))
    ranges = tuple(int(v) for v in match.group(2).split(b","))
    if seq > MAX_SEQ:
        raise ParseError("sequence out of range")
    if len(ranges) != sensors:
        raise ParseError(f"{len(ranges)} ranges, expected {sensors}")
    if any(r > MAX_RANGE_MM for r in ranges):
        raise ParseError("range beyond 10 m")
    return Sweep(seq, ranges)


def parse_maxsonar(line: bytes, inches: bool) -> Sweep:
    match = _MAXSONAR.match(line)
    if not match:
        raise ParseError("not an R<range> reading")
    value = int(match.group(1))
    mm = round(value * MM_PER_INCH) if inches else value
    if mm > MAX_RANGE_MM:
        raise ParseError("range beyond 10 m")
    return Sweep(None, (mm,))
