"""Record a 5 s synthetic stream to MCAP and replay it: every message, in order, on time."""

from __future__ import annotations

import signal
import statistics
import threading
import time
from pathlib import Path

import pytest
import zenoh

from tests.helpers import LivelinessWatch, bound_ms, bound_s, bus_env, start, wait_until
from wayfinder import registry
from wayfinder.bus import subscribe_raw
from wayfinder.mcap_log import read
from wayfinder.msgs import image_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.realtime

STREAM_S = 5.0
STREAMS = {  # topic name -> (rate, message factory)
    "sonar.ranges": (
        20,
        lambda i: sensors_pb2.SonarRanges(
            readings=[sensors_pb2.SonarReading(sensor_id="left", range_m=0.2 + i % 40 * 0.1, valid=True)]
        ),
    ),
    "imu.sample": (100, lambda i: sensors_pb2.ImuSample(accel_mps2=sensors_pb2.Vector3(x=0.1 * i, z=9.81))),
    "camera.color": (
        15,
        lambda i: image_pb2.Image(
            width_px=320,
            height_px=240,
            format=image_pb2.PIXEL_FORMAT_BGR8,
            step_bytes=960,
            data=bytes([i % 256]) * (320 * 240 * 3),
        ),
    ),
}


def publish_stream(runtime: RuntimeSettings) -> dict[str, list[bytes]]:
    """Publish STREAMS for STREAM_S seconds at their rates; returns each key's payloads in order."""
    schedule = sorted((i / rate, name) for name, (rate, _) in STREAMS.items() for i in range(int(STREAM_S * rate)))
    sent: dict[str, list[bytes]] = {}
    pacing = threading.Event()  # never set: waits pace the stream
    with Service("synthetic", runtime) as svc:
        pubs = {name: svc.publisher(registry.topic(name)) for name in STREAMS}
        for pub in pubs.values():
            wait_until(lambda p=pub: p.matched, 5, f"the recorder to subscribe {pub.key}")
        start_t = time.monotonic()
        for offset, name in schedule:
            pacing.wait(max(0.0, start_t + offset - time.monotonic()))
            msg = STREAMS[name][1](len(sent.get(pubs[name].key, [])))
            pubs[name].put(msg)
            sent.setdefault(pubs[name].key, []).append(msg.SerializeToString())
    return sent


def record_to(runtime: RuntimeSettings, session: zenoh.Session, tmp_path: Path) -> Path:
    path = tmp_path / "walk.mcap"
    assert_recorded(record(runtime, session, path), by_key([(r.key, r.payload) for r in read(path)]), runtime.rig)
    return path


def assert_recorded(sent: dict[str, list[bytes]], recorded: dict[str, list[bytes]], rig: str) -> None:
    """Every message recorded in order; frames (latest-wins, dropped under congestion) may miss a few."""
    frames = registry.topic("camera.color").key(rig)
    for key, payloads in sent.items():
        if key != frames:
            assert recorded[key] == payloads, key
            continue
        it = iter(payloads)
        assert all(any(p == q for q in it) for p in recorded[key]), "frames out of order or altered"
        assert len(recorded[key]) >= 0.95 * len(payloads)


def by_key(items: list[tuple[str, bytes]]) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    for key, payload in items:
        out.setdefault(key, []).append(payload)
    return out


def record(runtime: RuntimeSettings, session: zenoh.Session, path: Path) -> dict[str, list[bytes]]:
    watch = LivelinessWatch(session, runtime.rig)
    recorder = start(["record", "-o", str(path)], bus_env(runtime))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        sent = publish_stream(runtime)
        recorder.send_signal(signal.SIGINT)
        assert recorder.wait(timeout=5) == 0, recorder.stdout.read()
    finally:
        recorder.kill()
    return sent


def replay(
    runtime: RuntimeSettings, session: zenoh.Session, path: Path, rate: str, topics: tuple[str, ...] = tuple(STREAMS)
):
    got: list[tuple[str, bytes, float]] = []
    lock = threading.Lock()
    wanted = {registry.topic(n).key(runtime.rig) for n in topics}

    def on_sample(sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key in wanted:
            with lock:
                got.append((key, sample.payload.to_bytes(), time.monotonic()))

    subscriber = subscribe_raw(session, registry.all_pattern(runtime.rig), on_sample)
    args = ["replay", str(path), "--rate", rate, "--wait-subscribers", "5", "--topics", ",".join(topics)]
    proc = start(args, bus_env(runtime))
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 0, out
    total = sum(int(STREAM_S * STREAMS[n][0]) for n in topics)
    wait_until(lambda: len(got) >= total, 5, f"{total} replayed messages")
    subscriber.undeclare()
    return got


def test_record_then_replay_reproduces_payloads_order_and_timing(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path: Path
):
    path = tmp_path / "walk.mcap"
    sent = record(runtime, session, path)
    recorded = [r for r in read(path) if r.key in sent]
    assert_recorded(sent, by_key([(r.key, r.payload) for r in recorded]), runtime.rig)
    sent = by_key([(r.key, r.payload) for r in recorded])  # from here on the recording is the reference
    assert [r.log_time_ns for r in recorded] == sorted(r.log_time_ns for r in recorded)
    assert {r.topic.name for r in read(path)} >= {"health", *STREAMS}

    got = replay(runtime, session, path, "1")
    assert by_key([(k, p) for k, p, _ in got]) == sent
    # Original timing: each message's offset from the first matches the recording's.
    first_log, first_arrival = recorded[0].log_time_ns, got[0][2]
    arrival = {(k, p): t for k, p, t in got}
    errors_ms = [
        abs((arrival[(r.key, r.payload)] - first_arrival) - (r.log_time_ns - first_log) / 1e9) * 1e3 for r in recorded
    ]
    # Loose bounds: on an idle machine the median error is about 0.1 ms, but a loaded 2-core CI machine
    # delays processes by tens of ms; a replay that ignored the recorded timing would be off by seconds.
    assert statistics.median(errors_ms) < bound_ms(250), f"median timing error {statistics.median(errors_ms):.1f} ms"
    recorded_span_s = (recorded[-1].log_time_ns - first_log) / 1e9
    assert got[-1][2] - got[0][2] == pytest.approx(recorded_span_s, abs=bound_s(0.1 * recorded_span_s))


def test_replay_flat_out_and_by_topic(runtime: RuntimeSettings, session: zenoh.Session, tmp_path: Path):
    path = record_to(runtime, session, tmp_path)
    sent = by_key([(r.key, r.payload) for r in read(path) if r.topic.name in STREAMS])
    started = time.monotonic()
    got = replay(runtime, session, path, "max", ("sonar.ranges", "camera.color"))
    assert time.monotonic() - started < bound_s(STREAM_S)
    del sent[registry.topic("imu.sample").key(runtime.rig)]
    assert by_key([(k, p) for k, p, _ in got]) == sent
