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
from services.gnss.nmea import Gga, Gsa, Gst, NmeaError, Rmc, Sentence, parse, with_checksum
from services.gnss.receiver import mtk_10hz, ublox_10hz
from tests.helpers import PtyDevice, Watch, bound_s, bus_env, needs_shared, start, wait_until
from wayfinder.msgs import health_pb2, sensors_pb2
from wayfinder.serial_link import xor_checksum
from wayfinder.settings import REPO_ROOT, RuntimeSettings

LOGS = REPO_ROOT.parent / "shared" / "data" / "logs"
GGA = b"$GPGGA,123519.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*5D"
BODIES = (
    "GPGGA,123519.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
    "GNRMC,123519.00,A,4807.038,N,01131.000,W,022.4,084.4,230394,003.1,W,A",
    "GPGSA,A,3,04,05,,09,12,,,24,,,,,2.5,1.3,2.1",
    "GPGST,123519.00,1.2,1.9,1.3,45.0,1.8,1.5,2.6",
)
# Text that float() or int() would take but NMEA does not write, and values just out of a field's range.
TRICKY = ("1_0", "1e308", "1e3", " 1", "1 ", "+inf", "inf", "nan", "0x10", "+1", "--1", "1.2.3", ".", "-", "")
TRICKY += ("-2.7", "-0", "4294967296", "100", "99.99", "361", "1001", "9" * 40, "N", "S", "E", "W", "NS", "M", "A")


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
    with pytest.raises(NmeaError, match="latitude"):
        parse(with_checksum("GPGGA,123519.00,4867.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,").strip())


def _crafted(body: int, field: int, text: str) -> bytes:
    fields = BODIES[body].split(",")
    fields[field] = text
    return with_checksum(",".join(fields)).strip()


@pytest.mark.parametrize(
    ("body", "field", "text", "name"),
    [
        (0, 7, "4294967296", "satellites"),  # once killed the service: out of the fix message's uint32
        (0, 7, "100", "satellites"),
        (0, 8, "-2.7", "hdop"),
        (0, 8, "1e308", "hdop"),
        (0, 8, "1_0", "hdop"),
        (0, 8, "100.0", "hdop"),
        (0, 8, "0x10", "hdop"),
        (0, 9, " 1", "altitude"),
        (0, 9, "+inf", "altitude"),
        (0, 9, "nan", "altitude"),
        (0, 9, "+545.4", "altitude"),
        (0, 9, "25000.0", "altitude"),
        (0, 10, "F", "altitude unit"),
        (0, 11, "-300.0", "geoid separation"),
        (0, 13, "-2.0", "differential age"),
        (0, 14, "1024", "station"),
        (0, 6, "9", "fix quality"),
        (0, 1, "246000.00", "time"),
        (0, 1, "12351.900", "time"),
        (0, 3, "NS", "latitude"),
        (0, 3, "E", "latitude"),
        (0, 3, "", "latitude"),
        (0, 5, "N", "longitude"),
        (0, 4, "01131.0e0", "longitude"),
        (1, 7, "-1.0", "speed"),
        (1, 7, "1001.0", "speed"),
        (1, 8, "360.1", "course"),
        (1, 8, "1e2", "course"),
        (1, 9, "310294", "date"),
        (1, 10, "181.0", "magnetic variation"),
        (1, 11, "N", "magnetic variation"),
        (1, 2, "X", "status"),
        (2, 2, "4", "fix type"),
        (2, 3, "0", "satellite"),
        (2, 3, "1000", "satellite"),
        (2, 15, "-2.5", "pdop"),
        (2, 16, "1.3.0", "hdop"),
        (2, 17, "inf", "vdop"),
        (3, 2, "-1.2", "range rms"),
        (3, 5, "361.0", "orientation"),
        (3, 6, "-1.8", "latitude sigma"),
        (3, 7, "1e1", "longitude sigma"),
        (3, 8, "nan", "altitude sigma"),
    ],
)
@pytest.mark.unit
def test_a_field_outside_its_nmea_meaning_drops_the_sentence_naming_the_field(body, field, text, name):
    with pytest.raises(NmeaError, match=name):
        parse(_crafted(body, field, text))


@pytest.mark.unit
def test_a_sentence_with_too_many_or_too_few_fields_is_dropped():
    for body in BODIES:
        for fields in (f"{body},0,0", body.rsplit(",", 2)[0]):
            with pytest.raises(NmeaError, match="fields"):
                parse(with_checksum(fields).strip())


def _assert_within_nmea_meaning(sentence: Sentence) -> None:
    if isinstance(sentence, Gga | Rmc):
        assert sentence.latitude_deg is None or -90 <= sentence.latitude_deg <= 90
        assert sentence.longitude_deg is None or -180 <= sentence.longitude_deg <= 180
    if isinstance(sentence, Gga):
        assert 0 <= sentence.quality <= 8 and 0 <= sentence.satellites <= 99
        assert sentence.hdop is None or 0 <= sentence.hdop <= 99.99
        assert sentence.altitude_m is None or -1000 <= sentence.altitude_m <= 20_000
    elif isinstance(sentence, Rmc):
        assert sentence.speed_mps is None or 0 <= sentence.speed_mps <= 1000 * 1852 / 3600
        assert sentence.course_deg is None or 0 <= sentence.course_deg <= 360
    elif isinstance(sentence, Gsa):
        assert sentence.fix_dim in (1, 2, 3)
        assert all(dop is None or 0 <= dop <= 99.99 for dop in (sentence.pdop, sentence.hdop, sentence.vdop))
    else:
        assert isinstance(sentence, Gst)
        sigmas = (sentence.lat_sigma_m, sentence.lon_sigma_m, sentence.alt_sigma_m)
        assert all(sigma is None or 0 <= sigma < 1e7 for sigma in sigmas)


def _checksummed(body: bytes) -> bytes:
    return b"$" + body + b"*" + b"%02X" % xor_checksum(body)


@st.composite
def _crafted_sentences(draw: st.DrawFn) -> bytes:
    """One of the four sentences with one to three fields replaced by tricky or random text, or a field more or
    less; checksummed, so that only the fields can make it invalid."""
    fields = draw(st.sampled_from(BODIES)).split(",")
    text = st.one_of(
        st.sampled_from(TRICKY), st.text(st.characters(min_codepoint=0x20, max_codepoint=0x7E), max_size=12)
    )
    for _ in range(draw(st.integers(1, 3))):
        fields[draw(st.integers(1, len(fields) - 1))] = draw(text)
    extra = draw(st.sampled_from((0, 0, 0, 1, -1)))  # mostly as many fields as a receiver sends
    fields = [*fields, draw(text)] if extra > 0 else fields[: len(fields) + extra]
    return _checksummed(",".join(fields).encode())


@settings(max_examples=2_000, deadline=None)
@given(st.one_of(_crafted_sentences(), st.binary(max_size=90).map(_checksummed)))
@pytest.mark.unit
def test_checksummed_crafted_sentences_are_dropped_or_within_their_nmea_meaning(line):
    try:
        sentence = parse(line)
    except NmeaError:
        return
    _assert_within_nmea_meaning(sentence)
    FixAssembler(uere_m=3.0).add(sentence)  # a parsed sentence always makes a fix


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
                device.write(_crafted(0, 7, "4294967296") + b"\r\n")  # checksummed, once fatal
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
    # The random bytes, the cut GGA, the wrong checksum and the crafted GGA.
    assert errors["bad_sentence"] + errors.get("bad_checksum", 0) >= 4 and errors["line_too_long"] >= 1
