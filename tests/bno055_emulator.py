"""A BNO055 on the far side of a pseudo-terminal: answers the UART protocol from a list of samples
(a recorded log), advancing through them at the log's own rate."""

from __future__ import annotations

import math
import os
import random
import select
import threading
import time
from pathlib import Path

from services.imu import bno055


def xsens_samples(path: Path, limit: int | None = None) -> tuple[float, list[bno055.Sample]]:
    """(rate, samples) of an Xsens MT export: accelerometer m/s^2, gyro rad/s, magnetometer in units
    of the local field (scaled here to a 48 uT field)."""
    rate = 100.0
    samples = []
    header: list[str] | None = None
    for line in path.read_text().splitlines():
        if line.startswith("// Sample rate:"):
            rate = float(line.split(":")[1].strip().removesuffix("Hz"))
        elif line.startswith("Counter"):
            header = line.split()
        elif header and line.strip():
            row = dict(zip(header, (float(v) for v in line.split()), strict=False))
            samples.append(
                bno055.Sample(
                    (row["Acc_X"], row["Acc_Y"], row["Acc_Z"]),
                    tuple(48.0 * row[f"Mag_{a}"] for a in "XYZ"),
                    tuple(math.degrees(row[f"Gyr_{a}"]) for a in "XYZ"),
                    (1.0, 0.0, 0.0, 0.0),
                    24,
                    (3, 3, 3, 3),
                )
            )
            if limit and len(samples) >= limit:
                break
    return rate, samples


class Bno055Emulator:
    def __init__(self, fd: int, samples: list[bno055.Sample], rate_hz: float) -> None:
        self.fd, self.samples, self.rate_hz = fd, samples, rate_hz
        self.mode = bno055.MODE_CONFIG
        self.served: list[int] = []  # index of the sample in each data reply
        self.silent = threading.Event()  # set: stop answering (a stalled device)
        self.garble = threading.Event()  # set: answer the next data reads with line noise
        self.garbled = 0
        self._rng = random.Random(5)
        self._stop = threading.Event()
        self._start = time.monotonic()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _read(self, n: int) -> bytes:
        out = b""
        while len(out) < n and not self._stop.is_set():
            ready, _, _ = select.select([self.fd], [], [], 0.05)
            if ready:
                try:
                    out += os.read(self.fd, n - len(out))
                except OSError:
                    return b""
        return out

    def _run(self) -> None:
        while not self._stop.is_set():
            head = self._read(4)
            if len(head) < 4 or head[0] != bno055.START:
                continue
            _, op, reg, length = head
            if self.silent.is_set():
                continue
            if op == bno055.WRITE:
                data = self._read(length)
                if reg == bno055.OPR_MODE and data:
                    self.mode = data[0]
                self._send(bytes([bno055.STATUS, bno055.WRITE_SUCCESS]))
            elif reg == bno055.CHIP_ID_REG:
                self._send(bytes([bno055.READ_OK, 1, bno055.CHIP_ID]))
            elif reg == bno055.DATA_START and self.garble.is_set():
                self.garbled += 1
                self._send(bytes(self._rng.randrange(256) for _ in range(self._rng.randrange(1, 80))))
                if self.garbled >= 5:
                    self.garble.clear()
            elif reg == bno055.DATA_START and length == bno055.DATA_LENGTH and self.mode == bno055.MODE_NDOF:
                i = min(int((time.monotonic() - self._start) * self.rate_hz), len(self.samples) - 1)
                self.served.append(i)
                self._send(bytes([bno055.READ_OK, length]) + bno055.encode(self.samples[i]))
            else:
                self._send(bytes([bno055.STATUS, 0x07]))  # REGMAP_INVALID_ADDRESS

    def _send(self, data: bytes) -> None:
        try:
            os.write(self.fd, data)
        except OSError:
            pass

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(1)
