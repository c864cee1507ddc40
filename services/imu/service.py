"""The BNO055 IMU of seed 001: UART register protocol over pyserial (or I2C through Adafruit's
library on a single-board computer), polled at 100 Hz."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from typing import Literal

from pydantic import Field

from services.imu import bno055
from wayfinder import registry
from wayfinder.msgs import sensors_pb2
from wayfinder.serial_link import SerialLink
from wayfinder.service import Service
from wayfinder.settings import SettingsError, StrictModel

log = logging.getLogger(__name__)
TOPIC = registry.topic("imu.sample")
RESPONSE_TIMEOUT_S = 0.05


class Settings(StrictModel):
    source: Literal["uart", "i2c"] = "uart"
    port: str = "/dev/ttyS0"
    baudrate: Literal[115200] = 115200  # the BNO055's UART runs at 115200 only
    rate_hz: float = Field(100.0, gt=0, le=200)
    i2c_address: int = 0x28


def to_message(s: bno055.Sample) -> sensors_pb2.ImuSample:
    msg = sensors_pb2.ImuSample(
        accel_mps2=sensors_pb2.Vector3(x=s.accel_mps2[0], y=s.accel_mps2[1], z=s.accel_mps2[2]),
        gyro_radps=sensors_pb2.Vector3(
            x=math.radians(s.gyro_dps[0]), y=math.radians(s.gyro_dps[1]), z=math.radians(s.gyro_dps[2])
        ),
        mag_ut=sensors_pb2.Vector3(x=s.mag_ut[0], y=s.mag_ut[1], z=s.mag_ut[2]),
        temperature_c=s.temperature_c,
        calib_system=s.calib[0],
        calib_gyro=s.calib[1],
        calib_accel=s.calib[2],
        calib_mag=s.calib[3],
    )
    norm = math.sqrt(sum(q * q for q in s.quaternion))
    if 0.9 < norm < 1.1:  # all zero until the fusion has started
        msg.has_orientation = True
        msg.orientation.w, msg.orientation.x, msg.orientation.y, msg.orientation.z = s.quaternion
    msg.header.frame_id = "helmet_imu"
    return msg


class UartBno055:
    """Request/response over a SerialLink; every failure is counted, none raises."""

    def __init__(self, link: SerialLink, service: Service) -> None:
        self.link, self.service = link, service
        self.ready = False

    def _read(self, register: int, length: int) -> bytes | None:
        if not self.link.write(bno055.read_request(register, length)):
            return None
        head = self.link.read_exact(2, RESPONSE_TIMEOUT_S)
        if head is None:
            self.service.errors.add("timeout")
            return None
        if head[0] == bno055.STATUS:
            self.service.errors.add(f"status_{head[1]:02x}")
            return None
        if head[0] != bno055.READ_OK or head[1] != length:
            self.service.errors.add("bad_response")
            self.link.read_exact(256, 0.005)  # drain what is left of a garbled reply
            return None
        return self.link.read_exact(length, RESPONSE_TIMEOUT_S)

    def _write(self, register: int, value: int) -> bool:
        if not self.link.write(bno055.write_request(register, bytes([value]))):
            return False
        reply = self.link.read_exact(2, RESPONSE_TIMEOUT_S)
        return reply == bytes([bno055.STATUS, bno055.WRITE_SUCCESS])

    def start(self) -> bool:
        """Check the chip and switch it to NDOF fusion with SI units."""
        chip = self._read(bno055.CHIP_ID_REG, 1)
        if chip != bytes([bno055.CHIP_ID]):
            self.service.errors.add("no_chip")
            return False
        ok = (
            self._write(bno055.OPR_MODE, bno055.MODE_CONFIG)
            and self._write(bno055.UNIT_SEL, 0x00)
            and self._write(bno055.OPR_MODE, bno055.MODE_NDOF)
        )
        self.ready = ok
        return ok

    def sample(self) -> bno055.Sample | None:
        data = self._read(bno055.DATA_START, bno055.DATA_LENGTH)
        if data is None:
            return None
        return bno055.decode(data)


def _i2c_sampler(settings: Settings) -> Callable[[], bno055.Sample | None]:
    try:
        import adafruit_bno055  # optional: only on a single-board computer with Blinka
        import board
    except ImportError:
        raise SettingsError(
            "source=i2c needs adafruit-circuitpython-bno055 and Blinka (pip install wayfinder[sbc])"
        ) from None
    chip = adafruit_bno055.BNO055_I2C(board.I2C(), address=settings.i2c_address)

    def sample() -> bno055.Sample | None:
        gx, gy, gz = chip.gyro  # rad/s
        return bno055.Sample(
            tuple(chip.acceleration),
            tuple(chip.magnetic),
            (math.degrees(gx), math.degrees(gy), math.degrees(gz)),
            tuple(chip.quaternion),
            int(chip.temperature),
            tuple(chip.calibration_status),
        )

    return sample


def main(service: Service, settings: Settings) -> None:
    pub = service.publisher(TOPIC)
    period = 1.0 / settings.rate_hz
    if settings.source == "i2c":
        sample = _i2c_sampler(settings)
        uart = None
    else:
        link = SerialLink(
            settings.port,
            settings.baudrate,
            service.errors,
            service.stop,
            on_change=lambda problem: service.condition("device", problem),
        )
        uart = UartBno055(link, service)
        sample = uart.sample
    service.ready()
    next_t = time.monotonic()
    while not service.stop.is_set():
        if uart is not None and (not uart.link.ensure_open() or not uart.link.connected.is_set()):
            continue
        if uart is not None and not uart.ready:
            if not uart.start():
                service.stop.wait(0.2)
                continue
            log.info("BNO055 in NDOF mode")
        stamp = time.monotonic_ns()
        got = sample()
        if got is None:
            if uart is not None and not uart.link.connected.is_set():
                uart.ready = False  # re-initialise after the device comes back
        else:
            msg = to_message(got)
            msg.header.stamp_ns = stamp
            pub.put(msg)
        next_t += period
        service.stop.wait(max(0.0, next_t - time.monotonic()))
        if time.monotonic() - next_t > 0.5:
            next_t = time.monotonic()  # fell behind (device stalled): do not burst to catch up
