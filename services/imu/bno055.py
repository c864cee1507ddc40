"""The Bosch BNO055's UART protocol and register map (datasheet BST-BNO055-DS000, section 4.7).

Read:  host `AA 01 <reg> <len>`, device `BB <len> <data...>` or `EE <status>`.
Write: host `AA 00 <reg> <len> <data...>`, device `EE 01` on success or `EE <status>`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

START, READ, WRITE = 0xAA, 0x01, 0x00
READ_OK, STATUS = 0xBB, 0xEE
WRITE_SUCCESS = 0x01

CHIP_ID_REG, CHIP_ID = 0x00, 0xA0
DATA_START = 0x08  # ACC_DATA_X_LSB; a burst to CALIB_STAT (0x35) is 46 bytes
DATA_LENGTH = 0x36 - DATA_START
UNIT_SEL = 0x3B
OPR_MODE = 0x3D
MODE_CONFIG, MODE_NDOF = 0x00, 0x0C
# Units after UNIT_SEL = 0: m/s^2, degrees per second, degrees, Celsius.
ACCEL_LSB_PER_MPS2 = 100.0
MAG_LSB_PER_UT = 16.0
GYRO_LSB_PER_DPS = 16.0
QUAT_LSB = 1 << 14


class ProtocolError(ValueError):
    pass


def read_request(register: int, length: int) -> bytes:
    return bytes([START, READ, register, length])


def write_request(register: int, data: bytes) -> bytes:
    return bytes([START, WRITE, register, len(data)]) + data


@dataclass(frozen=True)
class Sample:
    accel_mps2: tuple[float, float, float]
    mag_ut: tuple[float, float, float]
    gyro_dps: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]  # w, x, y, z
    temperature_c: int
    calib: tuple[int, int, int, int]  # system, gyro, accel, mag (0-3)


def decode(data: bytes) -> Sample:
    """The 46-byte burst from ACC_DATA_X_LSB to CALIB_STAT."""
    if len(data) != DATA_LENGTH:
        raise ProtocolError(f"{len(data)} data bytes, expected {DATA_LENGTH}")
    acc = struct.unpack_from("<3h", data, 0)
    mag = struct.unpack_from("<3h", data, 6)
    gyr = struct.unpack_from("<3h", data, 12)
    quat = struct.unpack_from("<4h", data, 0x20 - DATA_START)
    temp = struct.unpack_from("<b", data, 0x34 - DATA_START)[0]
    cal = data[0x35 - DATA_START]
    return Sample(
        tuple(v / ACCEL_LSB_PER_MPS2 for v in acc),
        tuple(v / MAG_LSB_PER_UT for v in mag),
        tuple(v / GYRO_LSB_PER_DPS for v in gyr),
        tuple(v / QUAT_LSB for v in quat),
        temp,
        ((cal >> 6) & 3, (cal >> 4) & 3, (cal >> 2) & 3, cal & 3),
    )


def encode(sample: Sample) -> bytes:
    """The register burst a BNO055 holding `sample` returns (for emulators and tests)."""
    data = bytearray(DATA_LENGTH)

    def pack(offset: int, values, scale: float, n: int) -> None:
        clipped = [max(-32768, min(32767, round(v * scale))) for v in values]
        struct.pack_into(f"<{n}h", data, offset, *clipped)

    pack(0, sample.accel_mps2, ACCEL_LSB_PER_MPS2, 3)
    pack(6, sample.mag_ut, MAG_LSB_PER_UT, 3)
    pack(12, sample.gyro_dps, GYRO_LSB_PER_DPS, 3)
    pack(0x20 - DATA_START, sample.quaternion, QUAT_LSB, 4)
    struct.pack_into("<b", data, 0x34 - DATA_START, sample.temperature_c)
    s, g, a, m = sample.calib
    data[0x35 - DATA_START] = (s << 6) | (g << 4) | (a << 2) | m
    return bytes(data)
