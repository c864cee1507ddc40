"""The GNSS driver: NMEA parsing under fuzzing, and real GPX tracks replayed through a pty."""

from __future__ import annotations

import random
import threading
import time

import pytest
import zenoh
from hypothesis import given, settings
from hypothesis import strategies as st

from services.gnss import gpx
from services.gnss.fix import FixAssembler
from services.gnss.nmea import Gga, NmeaError, parse, with_checksum
from services.gnss.receiver import mtk_10hz, ublox_10hz
from tests.helpers import PtyDevice, Watch, bound_s, bus_env, needs_shared, start, wait_until
from wayfinder.msgs import health_pb2, sensors_pb2
from wayfinder.serial_link import xor_checksum
from wayfinder.settings import REPO_ROOT, RuntimeSettings

LOGS = REPO_ROOT.parent / "shared" / "data" / "logs"
GGA = b"$GPGGA,123519.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*5D"


@pytest.mark.unit
def test_parse_the_four_sentences():
    gga = parse(with_checksum("GPGGA,123519.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,").strip())
    assert isinstance(gga, Gga) and gga.latitude_deg == pytest.approx(48.1173) and gga.satellites == 8
    rmc = parse(with_checksum("GNRMC,123519.00,A,4807.038,N,01131.000,W,022.4,084.4,230394,003.1,W").strip())
    assert rmc.longitude_deg == pytest.approx(-11.516667) and rmc.speed_mps == pytest.approx(11.523, abs=1e-3)
    gst = parse(with_checksum("GPGST,123519.00,1.2,1.9,1.3,45.0,1.8,1.5,2.6").strip())
    assert (gst.lat_sigma_m, gst.lon_sigma_m) == (1.8, 1.5)
    gsa = parse(with_checksum("GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1").strip())
    assert gsa.fix_dim == 3 and gsa.hdop == 1.3
    with pytest.raises(NmeaError, match="checksum"):
        parse(GGA.replace(b"*5D", b"*5E"))
    with pytest.raises(NmeaError, match="position"):
        parse(with_checksum("GPGGA,123519.00,4867.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,").strip())


@pytest.mark.unit
def test_an_epoch_becomes_one_fix_with_gst_accuracy():
    asm = FixAssembler(uere_m=3.0)
    for body in (
        "GPRMC,101500.00,A,4500.000,N,01400.000,E,1.0,90.0,021026,,,A",
        "GPGST,101500.00,1.0,1.0,1.0,0.0,2.4,1.8,3.0",
    ):
        assert asm.add(parse(with_checksum(body).strip())) is None
    fix = asm.add(parse(with_checksum("GPGGA,101500.00,4500.000,N,01400.000,E,1,10,0.8,12.0,M,46.9,M,,").strip()))
    assert fix.h_accuracy_m == pytest.approx(3.0) and fix.course_deg == 90.0
    assert fix.fix_type == sensors_pb2.FIX_TYPE_3D and fix.gnss_time_ns > 0
    stale = FixAssembler(uere_m=3.0)
    stale.add(parse(with_checksum("GPGST,101500.00,1.0,1.0,1.0,0.0,2.4,1.8,3.0").strip()))
    late = stale.add(parse(with_checksum("GPGGA,101503.00,4500.000,N,01400.000,E,1,10,0.8,12.0,M,46.9,M,,").strip()))
    assert late.h_accuracy_m == pytest.approx(2.4)  # GST 3 s old: HDOP x UERE instead


@pytest.mark.unit
def test_setup_sentences_carry_valid_checksums():
    for line in mtk_10hz():
        parse_body = line.strip()
        assert xor_checksum(parse_body[1 : parse_body.index(b"*")]) == int(parse_body[-2:], 16)
    rate = ublox_10hz()[0]
    assert rate.startswith(b"\xb5\x62\x06\x08") and rate[6:8] == (100).to_bytes(2, "little")


@settings(max_examples=10_000, deadline=None)
@given(
    st.one_of(
        st.binary(max_size=100),
        st.tuples(st.integers(0, len(GGA) - 1), st.integers(0, 255)).map(
            lambda pv: GGA[: pv[0]] + bytes([pv[1]]) + GGA[pv[0] + 1 :]
        ),
    )
)
@pytest.mark.unit
def test_fuzzed_sentences_never_raise_and_accept_only_valid_checksums(data):
    try:
        sentence = parse(data)
    except NmeaError:
        return
    body = data[1 : data.index(b"*")]
    assert xor_checksum(body) == int(data[-2:], 16)
    if isinstance(sentence, Gga) and sentence.latitude_deg is not None:
        assert -90 <= sentence.latitude_deg <= 90


@pytest.mark.parametrize("track", ["korita-zbevnica.gpx", "around-visnjan-with-car.gpx"])
@pytest.mark.realtime
@needs_shared("logs/korita-zbevnica.gpx", "logs/around-visnjan-with-car.gpx")
def test_real_gpx_tracks_replayed_through_the_driver(runtime: RuntimeSettings, session: zenoh.Session, tmp_path, track):
    points = gpx.read(LOGS / track)[:60]
    epochs = list(gpx.sentences(points))
    device = PtyDevice(tmp_path / "gnss")
    got = Watch(session, runtime.rig, "gnss.fix", "gnss")
    proc = start(["run", "gnss", "--set", f"port={device.path}", "--set", "receiver=mtk"], bus_env(runtime))
    pace = threading.Event()  # never set: 50 Hz epochs, five times a real receiver's rate
    try:
        wait_until(lambda: got.health is not None, 10, "the gnss service's health")
        setup = device.read(400, 2.0)
        for i, epoch in enumerate(epochs):
            device.write(b"".join(epoch))
            if i == 20:  # a burst of garbage in the middle of the track
                rng = random.Random(1)
                device.write(bytes(rng.randrange(256) for _ in range(200)) + b"\r\n")
                device.write(epochs[0][2][:30] + b"\r\n")
                device.write(epochs[0][2].replace(b"*", b"*F")[:-3] + b"\r\n")
                device.write(b"$GPGGA," + b"9" * 10_000 + b"\r\n")
            pace.wait(0.02)
        wait_until(lambda: got.count() >= len(points), 5, f"{len(points)} fixes")
        device.unplug()
        wait_until(lambda: got.health.state == health_pb2.SERVICE_STATE_DEGRADED, 5, "the lost receiver in health")
        device.plug()
        back = time.monotonic()
        while got.count() == len(points) and time.monotonic() - back < bound_s(5):
            device.write(b"".join(epochs[-1]))
            pace.wait(0.1)
        resumed_s = time.monotonic() - back
        errors = dict(got.health.errors)
    finally:
        proc.terminate()
        proc.wait(5)
        device.close()
    assert b"PMTK220,100" in setup
    assert resumed_s < bound_s(2.0)
    for fix, point in zip(got.items, points, strict=False):
        assert fix.latitude_deg == pytest.approx(point.latitude_deg, abs=1e-6)
        assert fix.longitude_deg == pytest.approx(point.longitude_deg, abs=1e-6)
        assert fix.header.valid
    # Accuracy from each epoch's GST (sigmas 1.9 m and 1.7 m), not from HDOP (0.9 x 3 m).
    assert [round(f.h_accuracy_m, 2) for f in got.items[: len(points)]] == [2.55] * len(points)
    assert errors["bad_sentence"] + errors.get("bad_checksum", 0) >= 2 and errors["line_too_long"] >= 1
