"""A serial device that may vanish and come back (USB unplugged, Bluetooth SPP dropped).

Opens with backoff, reads complete lines, throws away over-long lines, counts every problem in the
service's error counters and never raises out of the read loop.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Iterator

import serial

from wayfinder.backoff import Backoff
from wayfinder.health import ErrorCounters

log = logging.getLogger(__name__)
REOPEN_INITIAL_S = 0.1
REOPEN_MAX_S = 1.0
READ_TIMEOUT_S = 0.05


class SerialLink:
    def __init__(
        self,
        port: str,
        baudrate: int,
        errors: ErrorCounters,
        stop: threading.Event,
        max_line_bytes: int = 512,
        on_change: Callable[[str | None], None] | None = None,
    ) -> None:
        """`on_change` gets a one-line problem when the device is missing or lost, None when it is open."""
        self.port, self.baudrate = port, baudrate
        self._on_change = on_change or (lambda problem: None)
        self.errors, self.stop = errors, stop
        self.max_line_bytes = max_line_bytes
        self.connected = threading.Event()
        self._serial: serial.Serial | None = None

    def _open(self) -> serial.Serial | None:
        backoff = Backoff(REOPEN_INITIAL_S, REOPEN_MAX_S)
        while not self.stop.is_set():
            try:
                ser = serial.Serial(self.port, self.baudrate, timeout=READ_TIMEOUT_S)
            except (serial.SerialException, OSError) as exc:
                if backoff.first:
                    log.warning("cannot open %s: %s; retrying", self.port, str(exc).splitlines()[0])
                    self.errors.add("open_failed")
                    self._on_change(f"no device at {self.port}")
                self.stop.wait(backoff.next())
                continue
            log.info("opened %s at %d baud", self.port, self.baudrate)
            self._serial = ser
            self.connected.set()
            self._on_change(None)
            return ser
        return None

    def _lost(self, exc: Exception) -> None:
        log.warning("lost %s: %s", self.port, str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        self.errors.add("device_lost")
        self.connected.clear()
        self._on_change(f"lost {self.port}")
        if self._serial is not None:
            try:
                self._serial.close()
            except (serial.SerialException, OSError):
                pass
        self._serial = None

    def write(self, data: bytes) -> bool:
        """Write to the device if it is open; False (and counted) if it is not or the write failed."""
        ser = self._serial
        if ser is None:
            return False
        try:
            ser.write(data)
            return True
        except (serial.SerialException, OSError) as exc:
            self._lost(exc)
            return False

    def read_exact(self, n: int, timeout_s: float) -> bytes | None:
        """Read n bytes for a request/response protocol; None on timeout or loss."""
        ser = self._serial
        if ser is None:
            return None
        try:
            ser.timeout = timeout_s
            data = ser.read(n)
            ser.timeout = READ_TIMEOUT_S
        except (serial.SerialException, OSError, TypeError) as exc:
            self._lost(exc)
            return None
        return data if len(data) == n else None

    def ensure_open(self) -> bool:
        return self._serial is not None or self._open() is not None

    def lines(self) -> Iterator[bytes]:
        """Complete lines (terminator stripped) until stop is set, across disconnects."""
        buffer = bytearray()
        while not self.stop.is_set():
            ser = self._serial if self._serial is not None else self._open()
            if ser is None:
                return
            try:
                chunk = ser.read(max(1, ser.in_waiting))
            except (serial.SerialException, OSError, TypeError) as exc:
                self._lost(exc)
                buffer.clear()  # a line cut by the disconnect is not to be trusted
                continue
            buffer += chunk
            while True:
                end = _line_end(buffer)
                if end < 0:
                    break
                line = bytes(buffer[:end]).strip(b"\r\n")
                del buffer[: end + 1]
                if len(line) > self.max_line_bytes:
                    self.errors.add("line_too_long")
                elif line:
                    yield line
            if len(buffer) > self.max_line_bytes:
                self.errors.add("line_too_long")
                buffer.clear()

    def close(self) -> None:
        if self._serial is not None:
            self._serial.close()
            self._serial = None


def xor_checksum(body: bytes) -> int:
    """NMEA's checksum: the XOR of the bytes between `$` and `*` (also the sonar belt's)."""
    value = 0
    for b in body:
        value ^= b
    return value


def _line_end(buffer: bytearray) -> int:
    """Index of the first CR or LF (MaxSonar ends lines with CR alone; CRLF leaves an empty line)."""
    ends = [i for i in (buffer.find(b"\r"), buffer.find(b"\n")) if i >= 0]
    return min(ends, default=-1)
