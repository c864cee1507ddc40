"""A GNSS receiver's NMEA over serial: one GnssFix per epoch, with an honest accuracy."""

from __future__ import annotations

import logging
import time
from typing import Literal

from pydantic import Field

from services.gnss.fix import FixAssembler
from services.gnss.nmea import MAX_SENTENCE_BYTES, NmeaError, parse
from services.gnss.receiver import SETUPS
from wayfinder import registry
from wayfinder.serial_link import SerialLink
from wayfinder.service import Service
from wayfinder.settings import StrictModel

log = logging.getLogger(__name__)
TOPIC = registry.topic("gnss.fix")


class Settings(StrictModel):
    port: str = "/dev/ttyUSB0"
    baudrate: Literal[4800, 9600, 19200, 38400, 57600, 115200, 230400] = 115200
    # Set-up sentences sent when the port opens: "mtk" (Adafruit Ultimate GPS), "ublox", or "none".
    receiver: Literal["mtk", "ublox", "none"] = "none"
    # Typical user range error: h_accuracy = HDOP x this, when the receiver sends no GST.
    uere_m: float = Field(3.0, gt=0, le=50)


def main(service: Service, settings: Settings) -> None:
    pub = service.publisher(TOPIC)
    assembler = FixAssembler(settings.uere_m)
    setup = SETUPS[settings.receiver]()

    def on_change(problem: str | None) -> None:
        service.condition("device", problem)
        if problem is None:  # (re)opened: the receiver may have lost its settings with its power
            for sentence in setup:
                link.write(sentence)

    link = SerialLink(
        settings.port,
        settings.baudrate,
        service.errors,
        service.stop,
        max_line_bytes=MAX_SENTENCE_BYTES * 4,
        on_change=on_change,
    )
    service.ready()
    for line in link.lines():
        received_ns = time.monotonic_ns()
        try:
            sentence = parse(line)
        except NmeaError as exc:
            kind = "bad_checksum" if "checksum" in str(exc) else "bad_sentence"
            if "not used" not in str(exc):
                service.errors.add(kind)
            continue
        fix = assembler.add(sentence)
        if fix is not None:
            fix.header.stamp_ns = received_ns
            pub.put(fix, valid=fix.fix_type != 0)
    link.close()
