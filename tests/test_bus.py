"""Typed publish/subscribe over real zenoh sessions on loopback."""

from __future__ import annotations

import threading
import time

import pytest
import zenoh

from tests.helpers import wait_until
from wayfinder import registry
from wayfinder.health import InputStats
from wayfinder.msgs import health_pb2, image_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import RuntimeSettings

SONAR = registry.topic("sonar.ranges")
FRAMES = registry.topic("camera.color")


class Inbox:
    """Messages a handler received, with a wait on their count."""

    def __init__(self, gate: threading.Event | None = None) -> None:
        self.items: list = []
        self._changed = threading.Condition()
        self._gate = gate

    def __call__(self, msg) -> None:
        with self._changed:
            self.items.append(msg)
            self._changed.notify_all()
        if self._gate is not None:
            self._gate.wait(10)

    def wait_count(self, n: int, timeout_s: float = 3.0) -> list:
        with self._changed:
            assert self._changed.wait_for(lambda: len(self.items) >= n, timeout_s), (
                f"got {len(self.items)} of {n} messages"
            )
            return list(self.items)


def sweep(range_m: float) -> sensors_pb2.SonarRanges:
    return sensors_pb2.SonarRanges(readings=[sensors_pb2.SonarReading(sensor_id="left", range_m=range_m, valid=True)])


def wait_matched(pub, timeout_s: float = 3.0) -> None:
    wait_until(lambda: pub.matched, timeout_s, f"a subscriber on {pub.key}")


@pytest.mark.process
def test_typed_roundtrip_fills_the_header(runtime: RuntimeSettings):
    inbox = Inbox()
    with Service("sonar", runtime) as producer, Service("guidance", runtime) as consumer:
        consumer.subscribe(SONAR, inbox)
        pub = producer.publisher(SONAR)
        wait_matched(pub)
        for r in (1.0, 2.0, 3.0):
            pub.put(sweep(r))
        got = inbox.wait_count(3)
    assert [m.readings[0].range_m for m in got] == [1.0, 2.0, 3.0]
    assert [m.header.seq for m in got] == [0, 1, 2]
    assert all(m.header.source == "sonar" and m.header.valid and m.header.stamp_ns > 0 for m in got)


@pytest.mark.process
def test_slow_consumer_gets_the_newest_frame_not_a_backlog(runtime: RuntimeSettings):
    gate = threading.Event()
    inbox = Inbox(gate)
    with Service("camera", runtime) as producer, Service("depth", runtime) as consumer:
        sub = consumer.subscribe(FRAMES, inbox)
        pub = producer.publisher(FRAMES)
        wait_matched(pub)
        frame = image_pb2.Image(width_px=320, height_px=240, data=bytes(320 * 240 * 3))
        pub.put(frame)
        inbox.wait_count(1)  # the handler is now stuck on the gate
        for _ in range(49):
            pub.put(frame)
        wait_until(lambda: sub.stats.meter.count == 50, 5, "all 50 frames to arrive")
        gate.set()
        got = inbox.wait_count(2)
        with inbox._changed:  # nothing more than the ring's depth may follow
            inbox._changed.wait_for(lambda: len(inbox.items) > 1 + FRAMES.qos.depth, 0.3)
    assert len(inbox.items) == 1 + FRAMES.qos.depth
    assert got[-1].header.seq == 49
    assert sub.stats.dropped == 49 - FRAMES.qos.depth


@pytest.mark.process
def test_safety_messages_queue_and_all_arrive_in_order(runtime: RuntimeSettings):
    gate = threading.Event()
    inbox = Inbox(gate)
    with Service("sonar", runtime) as producer, Service("guidance", runtime) as consumer:
        consumer.subscribe(SONAR, inbox)
        pub = producer.publisher(SONAR)
        wait_matched(pub)
        for i in range(200):
            pub.put(sweep(i / 100))
        inbox.wait_count(1)
        gate.set()
        got = inbox.wait_count(200)
    assert [m.header.seq for m in got] == list(range(200))


@pytest.mark.process
def test_bad_payloads_are_counted_and_the_stream_goes_on(runtime: RuntimeSettings, session: zenoh.Session):
    inbox = Inbox()
    with Service("guidance", runtime) as consumer:
        sub = consumer.subscribe(SONAR, inbox)
        # As the sonar's own publisher does (SAFETY): with the default DROP, the 64 KiB message and the good one
        # after it were sometimes dropped on loopback (1 run in 5).
        raw = session.declare_publisher(SONAR.key(runtime.rig), congestion_control=SONAR.qos.congestion)
        wait_until(lambda: raw.matching_status.matching, 3, "guidance to subscribe")
        raw.put(b"\xff\xff\xff garbage")
        raw.put(bytes(SONAR.max_bytes + 1))
        raw.put(sweep(1.5).SerializeToString())
        got = inbox.wait_count(1)
        wait_until(lambda: sub.stats.meter.count == 3, 3, "all three samples")
        errors = consumer.health().errors
    assert got[0].readings[0].range_m == 1.5
    assert errors["decode_error:sonar.ranges"] == 1
    assert errors["oversized:sonar.ranges"] == 1


@pytest.mark.process
def test_stale_required_input_makes_outputs_invalid_and_health_degraded(runtime: RuntimeSettings):
    inbox = Inbox()
    out = registry.topic("guidance.cue")
    fast_stale = runtime.model_copy(update={"stale_after_periods": 10.0})  # sonar: 0.5 s
    with (
        Service("sonar", runtime) as sonar,
        Service("guidance", fast_stale) as guidance,
        Service("audio", runtime) as audio,
    ):
        audio.subscribe(out, inbox, required=False)
        sonar_in = guidance.subscribe(SONAR, lambda _msg: None)
        cue = guidance.publisher(out)
        sonar_pub = sonar.publisher(SONAR)
        wait_matched(sonar_pub)
        wait_matched(cue)
        sonar_pub.put(sweep(1.0))
        wait_until(lambda: sonar_in.stats.meter.count == 1, 3, "the sonar sweep")
        cue.put(cue.topic.msg(text="fresh"))
        wait_until(lambda: not guidance.inputs_fresh(), 3, "the sonar input to go stale")
        cue.put(cue.topic.msg(text="stale"))
        got = inbox.wait_count(2)
        health = guidance.health()
    assert [(m.text, m.header.valid) for m in got] == [("fresh", True), ("stale", False)]
    assert health.state == health_pb2.SERVICE_STATE_DEGRADED and "sonar.ranges" in health.detail


@pytest.mark.process
def test_health_reports_rates_ages_and_latencies(runtime: RuntimeSettings):
    inbox = Inbox()
    with Service("imu", runtime) as imu, Service("localization", runtime) as loc:
        loc.subscribe(registry.topic("imu.sample"), inbox)
        pub = imu.publisher(registry.topic("imu.sample"))
        wait_matched(pub)
        for _ in range(20):
            pub.put(sensors_pb2.ImuSample())
        inbox.wait_count(20)
        loc.latency("fuse").observe_ms(2.0)
        health = loc.health()
        out = imu.health()
    (inp,) = health.inputs
    assert inp.topic == "imu.sample" and inp.received == 20 and inp.fresh and inp.age_s >= 0
    assert health.latencies[0].name == "fuse" and health.latencies[0].p50_ms == 2.0
    assert out.outputs[0].published == 20


@pytest.mark.process
def test_queries_get_typed_replies_and_bad_requests_a_one_line_error(runtime: RuntimeSettings):
    from wayfinder.bus import QueryError, query
    from wayfinder.msgs import navigation_pb2

    route = registry.ROUTE_QUERY

    def answer(req: navigation_pb2.RouteRequest) -> navigation_pb2.Route:
        return navigation_pb2.Route(found=True, length_m=req.destination.latitude_deg)

    request = navigation_pb2.RouteRequest(destination=navigation_pb2.LatLon(latitude_deg=42.0))
    with Service("routing", runtime) as server, Service("guidance", runtime) as client:
        with pytest.raises(QueryError, match="no reply"):
            query(client.bus.session, runtime.rig, route, request, timeout_s=0.2)
        server.queryable(route, answer)
        replies: list[navigation_pb2.Route] = []

        def answered() -> bool:
            try:
                replies.append(query(client.bus.session, runtime.rig, route, request, timeout_s=0.3))
            except QueryError:
                return False
            return True

        wait_until(answered, 5.0, "a reply from the routing queryable")
        assert replies[-1].found and replies[-1].length_m == 42.0 and replies[-1].header.source == "routing"
        bad = [r for r in client.bus.session.get(route.key(runtime.rig), payload=b"\xff\xff\xff", timeout=2.0)]
        assert len(bad) == 1 and bad[0].err is not None and b"bad request" in bad[0].err.payload.to_bytes()
        assert server.errors.snapshot().get("bad_request:routing.query") == 1


@pytest.mark.unit
def test_a_fast_input_is_stale_after_its_periods_but_never_sooner_than_the_floor():
    imu = InputStats("imu.sample", 100.0, True)
    imu.arrived(10.0)
    assert not imu.fresh(10.05, 3, 0.0)  # 3 periods of a 100 Hz IMU: 30 ms
    assert imu.fresh(10.05, 3, 0.2) and not imu.fresh(10.25, 3, 0.2)
    sonar = InputStats("sonar.ranges", 10.0, True)
    sonar.arrived(10.0)
    assert sonar.fresh(10.25, 3, 0.2) and not sonar.fresh(10.35, 3, 0.2)  # its own 3 periods are longer


@pytest.mark.process
def test_with_clock_sim_a_service_takes_its_time_and_its_inputs_ages_from_the_simulator(runtime: RuntimeSettings):
    """A simulator stepping slower than real time is slow motion to its consumers: an input it sends every
    simulated 100 ms never goes stale however long the machine takes between steps, and stamps are on its clock."""
    inbox, heard = Inbox(), Inbox()
    clock_topic = registry.topic("sim.clock")
    sim_runtime = runtime.model_copy(update={"clock": "sim"})
    with Service("sim", runtime) as sim, Service("guidance", sim_runtime) as guidance:
        sonar_in = guidance.subscribe(SONAR, inbox)
        cue = guidance.publisher(registry.topic("guidance.cue"))
        sim.subscribe(cue.topic, heard, required=False)
        ticks, sonar_pub = sim.publisher(clock_topic), sim.publisher(SONAR)
        wait_matched(sonar_pub)
        wait_until(lambda: ticks.matched, 3, "the guidance following the clock")
        start_ns = time.monotonic_ns() + 10**10  # 10 s ahead of the host's clock: no host time could pass for it
        for step in range(4):
            now_ns = start_ns + step * 100_000_000
            ticks.put(clock_topic.msg(sim_time_s=step * 0.1, header={"stamp_ns": now_ns}))
            wait_until(lambda now_ns=now_ns: guidance.clock.now_ns() == now_ns, 3, "the clock to follow")
            sonar_pub.put(sweep(1.0 + step), valid=True)
            inbox.wait_count(step + 1)
            threading.Event().wait(0.4)  # the machine is slow: 0.4 s of host time per simulated 0.1 s
            assert guidance.inputs_fresh(), f"sonar stale at step {step}"
        wait_matched(cue)
        cue.put(cue.topic.msg(text="now"))
        said = heard.wait_count(1)[0]
        got = inbox.wait_count(4)
        assert sonar_in.stats.meter.count == 4 and guidance.clock.now_ns() == start_ns + 300_000_000
    assert said.header.stamp_ns == start_ns + 300_000_000  # stamped on the simulator's clock
    assert all(m.header.stamp_ns < start_ns for m in got)  # the sim service itself keeps the host's clock
    assert guidance.clock.simulated and not sim.clock.simulated


@pytest.mark.process
def test_a_router_is_one_session_even_on_the_simulators_clock(runtime: RuntimeSettings):
    """A second session of a router is a second router: its own listener, its own link to the other host."""
    router_runtime = runtime.model_copy(
        update={"clock": "sim", "zenoh_connect": [], "zenoh_listen": ["tcp/127.0.0.1:0"]}
    )
    with Service("router", router_runtime, mode="router") as router:
        for name in ("sim.clock", "sonar.ranges", "user.command", "health"):
            assert router.bus.session_for(registry.topic(name)) is router.bus.session, name
