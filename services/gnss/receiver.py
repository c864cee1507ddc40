"""Set-up a receiver for 10 Hz walking use: the sentences to send when the port opens."""

from __future__ import annotations

import struct

from services.gnss.nmea import with_checksum


def mtk_10hz() -> list[bytes]:
    """MediaTek MT3339 (Adafruit Ultimate GPS, seed 001): RMC, GGA, GSA every fix; 10 Hz updates.

    At 10 Hz the default 9600 baud is too slow for these sentences: the port must run at 115200 (the
    first command switches the receiver; the service then opens at `baudrate`).
    """
    return [
        with_checksum("PMTK251,115200"),
        with_checksum("PMTK314,0,1,0,1,1,0,0,0,0,0,0,0,0,0,0,0,0,0,0"),  # RMC, GGA, GSA
        with_checksum("PMTK220,100"),  # 100 ms between fixes
        with_checksum("PMTK300,100,0,0,0,0"),
    ]


def _ubx(cls: int, msg_id: int, payload: bytes) -> bytes:
    frame = bytes([cls, msg_id]) + struct.pack("<H", len(payload)) + payload
    a = b = 0
    for byte in frame:
        a = (a + byte) & 0xFF
        b = (b + a) & 0xFF
    return b"\xb5\x62" + frame + bytes([a, b])


def ublox_10hz() -> list[bytes]:
    """u-blox M8/M9: 100 ms measurement rate (UBX-CFG-RATE), GST on every fix (UBX-CFG-MSG)."""
    return [
        _ubx(0x06, 0x08, struct.pack("<HHH", 100, 1, 1)),  # measRate 100 ms, navRate 1, GPS time
        _ubx(0x06, 0x01, bytes([0xF0, 0x07, 0, 1, 0, 1, 0, 0])),  # NMEA GST on UART1 and USB
    ]


SETUPS = {"mtk": mtk_10hz, "ublox": ublox_10hz, "none": lambda: []}
