"""The sonar driver through pyserial on a pseudo-terminal, and its line parser under fuzzing."""

from __future__ import annotations

import random
import threading
import time

import pytest
import zenoh
from hypothesis import given, settings
from hypothesis import strategies as st

from services.sonar.protocol import ParseError, encode_wfson, parse_maxsonar, parse_wfson
from services.sonar.service import Belt, Settings
from tests.helpers import PtyDevice, Watch, bound_s, bus_env, start, wait_until
from wayfinder.msgs import health_pb2
from wayfinder.serial_link import xor_checksum
from wayfinder.settings import RuntimeSettings


@pytest.mark.unit
def test_wfson_roundtrip_and_rejections():
    line = encode_wfson(7, [1200, 0, 4500, 230]).strip()
    assert parse_wfson(line, 4).ranges_mm == (1200, 0, 4500, 230)
    for bad, why in [
        (line.replace(b"1200", b"1300"), "checksum"),
        (line[:-3], "not a"),
        (encode_wfson(7, [1, 2, 3]).strip(), "3 ranges"),
        (b"$WFSON,1,2,3,4,5*ZZ", "not a"),
    ]:
        with pytest.raises(ParseError, match=why):
            parse_wfson(bad, 4)
    assert parse_maxsonar(b"R047", inches=True).ranges_mm == (1194,)
    assert parse_maxsonar(b"R1194", inches=False).ranges_mm == (1194,)


@settings(max_examples=10_000, deadline=None)
@given(st.binary(max_size=120))
@pytest.mark.unit
def test_fuzzed_lines_never_raise_anything_but_parse_errors(data):
    for parse in (lambda b: parse_wfson(b, 4), lambda b: parse_maxsonar(b, True)):
        try:
            sweep = parse(data)
        except ParseError:
            continue
        # Anything accepted is a well-formed sentence whose checksum matches.
        if sweep.seq is not None:
            assert data.startswith(b"$WFSON,") and xor_checksum(data[1 : data.index(b"*")]) == int(data[-2:], 16)
        else:
            assert data.startswith(b"R") and data[1:].isdigit()


@settings(max_examples=10_000, deadline=None)
@given(
    st.lists(st.integers(0, 10_000), min_size=4, max_size=4),
    st.integers(0, 2**32 - 1),
    st.integers(0, 40),
    st.integers(0, 255),
)
@pytest.mark.unit
def test_a_corrupted_byte_is_never_accepted(ranges, seq, position, value):
    line = bytearray(encode_wfson(seq, ranges).strip())
    position %= len(line)
    if line[position] == value:
        return
    line[position] = value
    try:
        sweep = parse_wfson(bytes(line), 4)
    except ParseError:
        return
    # A single changed byte can only pass if it kept the meaning (e.g. hex digit case).
    assert sweep.ranges_mm == tuple(ranges) and sweep.seq == seq


@pytest.mark.unit
def test_implausible_jumps_and_out_of_range_are_invalid():
    belt = Belt(Settings())
    t = 0.0

    def sweep(mm):
        nonlocal t
        t += 0.1
        return [r.valid for r in belt.sweep(encode_wfson(int(t * 10), mm).strip(), t).readings]

    assert sweep([3000, 3000, 3000, 3000]) == [True] * 4
    assert sweep([3000, 300, 3000, 0]) == [True, False, True, False]  # 2.7 m in 0.1 s; no echo
    assert sweep([3000, 310, 3000, 5000]) == [True, True, True, False]  # the near reading repeats; beyond 4.5 m
    assert sweep([150, 3000, 3000, 3000])[0] is False  # under the 0.2 m minimum


@pytest.mark.realtime
def test_driver_survives_garbage_and_a_vanishing_device(runtime: RuntimeSettings, session: zenoh.Session, tmp_path):
    device = PtyDevice(tmp_path / "belt")
    got = Watch(session, runtime.rig, "sonar.ranges", "sonar")
    proc = start(["run", "sonar", "--set", f"port={device.path}"], bus_env(runtime))
    seq = 0

    def send(n: int) -> None:
        nonlocal seq
        for _ in range(n):
            device.write(encode_wfson(seq, [1500 + seq % 7, 2200, 0, 900]))
            seq += 1

    try:
        wait_until(lambda: got.health is not None, 10, "the sonar service's health")
        before = got.count()
        send(5)
        wait_until(lambda: got.count() >= before + 5, 3, "five sweeps")
        rng = random.Random(4)
        device.write(bytes(rng.randrange(256) for _ in range(300)) + b"\n")  # random bytes
        device.write(encode_wfson(99, [1, 2, 3, 4])[:12] + b"\n")  # a cut line
        device.write(encode_wfson(100, [1500, 2200, 0, 900]).replace(b"*", b"*0")[:-4] + b"\r\n")  # bad checksum
        device.write(b"$WFSON," + b"1," * 5000 + b"\n")  # a 10 kB line
        before = got.count()
        send(5)
        wait_until(lambda: got.count() >= before + 5, 3, "sweeps after the garbage")
        device.unplug()
        wait_until(
            lambda: got.health is not None and got.health.state == health_pb2.SERVICE_STATE_DEGRADED,
            5,
            "health to report the lost device",
        )
        assert "belt" in got.health.detail
        device.plug()
        back = time.monotonic()
        before = got.count()
        pace = threading.Event()  # never set: the belt's own 10 Hz pace
        while got.count() == before and time.monotonic() - back < bound_s(5):
            send(1)
            pace.wait(0.1)
        resumed_s = time.monotonic() - back
        wait_until(lambda: got.health.state == health_pb2.SERVICE_STATE_OK, 3, "health back to OK")
        errors = dict(got.health.errors)
    finally:
        proc.terminate()
        proc.wait(5)
        device.close()
    assert resumed_s < bound_s(2.0), f"publishing resumed {resumed_s:.2f} s after the device came back"
    assert errors["bad_line"] >= 3 and errors["line_too_long"] >= 1 and errors["device_lost"] >= 1
    first = got.items[0]
    assert [r.sensor_id for r in first.readings] == ["left", "centre_left", "centre_right", "right"]
    assert [r.valid for r in first.readings] == [True, True, False, True]
    assert first.readings[1].range_m == pytest.approx(2.2)
