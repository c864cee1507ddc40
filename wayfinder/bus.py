"""Typed publish/subscribe over zenoh with the registry's quality of service.

Heavy topics are latest-wins: the zenoh callback only parks the newest samples in a bounded slot and a
worker thread decodes and handles them, so a slow consumer drops old frames instead of queueing seconds
of them. Safety topics travel on a session of their own.
"""

from __future__ import annotations

import collections
import json
import logging
import socket
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Generic, TypeVar

import zenoh
from google.protobuf.message import DecodeError, Message

from wayfinder import access, link, registry
from wayfinder.access import TOOL_ROLE
from wayfinder.clock import Clock
from wayfinder.health import ErrorCounters, InputStats, RateMeter
from wayfinder.msgs import header_pb2
from wayfinder.registry import Delivery, Topic, alive_key
from wayfinder.settings import RuntimeSettings, SettingsError

log = logging.getLogger(__name__)

M = TypeVar("M", bound=Message)
SHM_POOL_BYTES = 64 << 20
SHM_MIN_BYTES = 64 * 1024


def zenoh_config(runtime: RuntimeSettings, mode: str | None = None, role: str | None = None) -> zenoh.Config:
    """The session's config; with `runtime.tls_dir` set, a TLS client (or a router enforcing the registry's access
    control) as `role` (runtime.tls_role first, then `role`, then the tools' role)."""
    config = zenoh.Config.from_file(str(runtime.zenoh_config))
    chosen_mode = mode or runtime.zenoh_mode
    if chosen_mode:
        config.insert_json5("mode", f'"{chosen_mode}"')
    if runtime.zenoh_connect is not None:
        config.insert_json5("connect/endpoints", _json_list(runtime.zenoh_connect))
    if runtime.zenoh_listen is not None:
        config.insert_json5("listen/endpoints", _json_list(runtime.zenoh_listen))
    config.insert_json5("transport/shared_memory/enabled", "true" if runtime.zenoh_shm else "false")
    if chosen_mode == "router" and runtime.zenoh_link_interfaces:
        for section, value in link.link_policy(runtime.rig, runtime.zenoh_link_interfaces).items():
            config.insert_json5(section, json.dumps(value))
        retry = {"period_init_ms": link.RECONNECT_MS, "period_max_ms": link.RECONNECT_MS, "period_increase_factor": 1}
        config.insert_json5("connect/retry", json.dumps(retry))
        for section in ("connect/endpoints", "listen/endpoints"):
            endpoints = json.loads(config.get_json(section))
            config.insert_json5(section, json.dumps([link.with_send_buffer(e) for e in endpoints]))
    if runtime.tls_dir is not None:
        _tls(config, runtime.tls_dir, chosen_mode, runtime.tls_role or role or TOOL_ROLE)
        if chosen_mode == "router":
            acl = access.access_control(runtime.rig, runtime.acl_stand_ins)
            config.insert_json5("access_control", json.dumps(acl))
    return config


def _tls(config: zenoh.Config, certs: Path, mode: str | None, role: str) -> None:
    """Mutual TLS as `role`. Only routers listen: a service is a client of its host's router, whose access control
    (wayfinder.access) then sees everything it says; a peer would take connections that no router checks."""
    if mode not in (None, "client", "router"):
        raise SettingsError(f"bad setting WF_ZENOH_MODE: {mode} with WF_TLS_DIR (services are clients of a router)")
    files = {"ca": certs / "ca.pem", "key": certs / f"{role}.key", "cert": certs / f"{role}.pem"}
    for path in files.values():
        if not path.is_file():
            raise SettingsError(f"bad setting WF_TLS_DIR: no {path} (wayfinder certs makes it)")
    if mode != "router":
        config.insert_json5("mode", '"client"')
        config.insert_json5("listen/endpoints", "[]")
    endpoints = json.loads(config.get_json("connect/endpoints")) + json.loads(config.get_json("listen/endpoints"))
    plain = [e for e in endpoints if not e.startswith("tls/")]
    if plain:
        raise SettingsError(f"bad setting WF_ZENOH_CONNECT/LISTEN: {plain[0]} is not a tls/ endpoint (WF_TLS_DIR)")
    tls = {"root_ca_certificate": str(files["ca"]), "enable_mtls": True}
    tls |= {"connect_private_key": str(files["key"]), "connect_certificate": str(files["cert"])}
    if mode == "router":
        tls |= {"listen_private_key": str(files["key"]), "listen_certificate": str(files["cert"])}
    config.insert_json5("transport/link/tls", json.dumps(tls))
    config.insert_json5("scouting/gossip/enabled", "false")


def free_port() -> int:
    """A TCP port on loopback that nothing listens on right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _json_list(items: list[str]) -> str:
    return "[" + ",".join(f'"{item}"' for item in items) + "]"


def header_of(msg: Message) -> header_pb2.Header | None:
    """The message's standard header (field 1 of every topic's message), None for a message without one."""
    header = getattr(msg, "header", None)
    return header if isinstance(header, header_pb2.Header) else None


def stamp_header(msg: Message, source: str, seq: int, valid: bool, now_ns: int) -> None:
    """Fill the standard header: capture stamps default to now, seq and source always set."""
    header = header_of(msg)
    if header is None:
        return
    if not header.stamp_ns:
        header.stamp_ns = now_ns
    if not header.wall_ns:
        header.wall_ns = time.time_ns()
    header.seq = seq
    header.source = source
    header.valid = valid


class Publisher(Generic[M]):
    def __init__(self, bus: Bus, topic: Topic[M], key: str, congestion: zenoh.CongestionControl | None = None) -> None:
        self.topic = topic
        self.key = key
        self._bus = bus
        qos = topic.qos
        self._pub = bus.session_for(topic).declare_publisher(
            key,
            priority=qos.priority,
            congestion_control=congestion or qos.congestion,
            express=qos.express,
        )
        self._seq = 0
        self._lock = threading.Lock()
        self.meter = RateMeter()

    def put(self, msg: M, valid: bool = True) -> None:
        """Publish `msg`; it goes out valid=false when the caller or a stale required input says so."""
        if not isinstance(msg, self.topic.msg):
            raise TypeError(f"{self.topic.name} carries {self.topic.msg_name}, not {type(msg).__name__}")
        with self._lock:
            now_ns = self._bus.clock.now_ns()
            stamp_header(msg, self._bus.service, self._seq, valid and self._bus.inputs_fresh(), now_ns)
            self._seq += 1
            self._pub.put(self._bus.payload(msg.SerializeToString()))
            self.meter.mark(now_ns / 1e9)

    def put_bytes(self, payload: bytes) -> None:
        """Publish an already-serialised message unchanged (replay)."""
        with self._lock:
            self._pub.put(self._bus.payload(payload))
            self.meter.mark(self._bus.clock.now_s())

    @property
    def matched(self) -> bool:
        # zenoh's stub says bool, but it is a MatchingStatus, always truthy: its .matching is the answer.
        return bool(self._pub.matching_status.matching)  # type: ignore[attr-defined]

    def close(self) -> None:
        self._pub.undeclare()


class Subscription(Generic[M]):
    """Delivers decoded messages of one topic to `handler` on a worker thread."""

    def __init__(
        self,
        bus: Bus,
        topic: Topic[M],
        key: str,
        handler: Callable[[M], None],
        stats: InputStats,
    ) -> None:
        self.topic = topic
        self.stats = stats
        self._bus = bus
        self._handler = handler
        depth = topic.qos.depth
        self._slot: collections.deque[zenoh.Sample] = collections.deque(maxlen=depth)
        self._latest_wins = topic.qos.delivery is Delivery.LATEST
        self._ready = threading.Condition()
        self._closed = False
        self._worker = threading.Thread(target=self._work, name=f"sub-{topic.name}", daemon=True)
        self._worker.start()
        self._sub = bus.session_for(topic).declare_subscriber(key, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        self.stats.arrived(self._bus.clock.now_s())
        with self._ready:
            if len(self._slot) == self._slot.maxlen and not self._latest_wins:
                self._bus.errors.add(f"queue_full:{self.topic.name}")
            self._slot.append(sample)
            self._ready.notify()

    def _work(self) -> None:
        while True:
            with self._ready:
                while not self._slot and not self._closed:
                    self._ready.wait()
                if self._closed:
                    return
                sample = self._slot.popleft()
            msg = self._decode(sample)
            if msg is None:
                continue
            try:
                self._handler(msg)
            except Exception:
                self._bus.errors.add(f"handler_error:{self.topic.name}")
                log.exception("handler for %s failed", self.topic.name)

    def _decode(self, sample: zenoh.Sample) -> M | None:
        payload = sample.payload.to_bytes()
        if len(payload) > self.topic.max_bytes:
            self._bus.errors.add(f"oversized:{self.topic.name}")
            log.warning("dropped %d-byte message on %s (limit %d)", len(payload), sample.key_expr, self.topic.max_bytes)
            return None
        try:
            msg = self.topic.msg.FromString(payload)
        except DecodeError as exc:
            self._bus.errors.add(f"decode_error:{self.topic.name}")
            log.warning("undecodable message on %s: %s", sample.key_expr, exc)
            return None
        if (header := header_of(msg)) is not None:
            self.stats.sequence(header.source, header.seq)
        return msg

    def close(self) -> None:
        self._sub.undeclare()
        with self._ready:
            self._closed = True
            self._ready.notify()
        self._worker.join(timeout=1.0)


class QueryError(Exception):
    """A query that got no usable reply: nobody answered in time, the answer was an error, or undecodable."""


class Queryable(Generic[M]):
    """Answers requests on a query key with `handler(request) -> reply`. A bad request (undecodable, oversized)
    is counted and answered with a one-line error; the handler runs on zenoh's thread, so it must be quick."""

    def __init__(self, bus: Bus, topic: Topic[M], handler: Callable[[M], Message]) -> None:
        self.topic = topic
        self._bus = bus
        self._handler = handler
        self._q = bus.session_for(topic).declare_queryable(topic.key(bus.runtime.rig), self._on_query)

    def _on_query(self, query: zenoh.Query) -> None:
        try:
            self._answer(query)
        finally:
            query.drop()  # ends the query now: the asker is not left waiting for its timeout

    def _answer(self, query: zenoh.Query) -> None:
        payload = query.payload.to_bytes() if query.payload is not None else b""
        try:
            if len(payload) > self.topic.max_bytes:
                raise ValueError(f"request of {len(payload)} bytes over the {self.topic.max_bytes}-byte limit")
            request = self.topic.msg.FromString(payload)
        except (DecodeError, ValueError) as exc:
            self._bus.errors.add(f"bad_request:{self.topic.name}")
            log.warning("bad request on %s: %s", self.topic.name, exc)
            query.reply_err(f"bad request: {exc}".encode())
            return
        reply = self._handler(request)
        if "header" in reply.DESCRIPTOR.fields_by_name:
            stamp_header(reply, self._bus.service, 0, True, self._bus.clock.now_ns())
        query.reply(query.key_expr, reply.SerializeToString())

    def close(self) -> None:
        self._q.undeclare()


def query(session: zenoh.Session, rig: str, topic: Topic[M], request: M, timeout_s: float = 2.0) -> Message:
    """Send `request` to the topic's queryable and return its first reply (of type topic.reply)."""
    if topic.reply is None:
        raise TypeError(f"{topic.name} is not a query")
    for reply in session.get(topic.key(rig), payload=request.SerializeToString(), timeout=timeout_s):
        if reply.ok is None:
            why = reply.err.payload.to_bytes().decode(errors="replace") if reply.err is not None else "empty reply"
            raise QueryError(f"{topic.name}: {why}")
        try:
            return topic.reply.FromString(reply.ok.payload.to_bytes())
        except DecodeError as exc:
            raise QueryError(f"{topic.name}: undecodable reply: {exc}") from None
    raise QueryError(f"{topic.name}: no reply within {timeout_s:g} s (is the {topic.producer} service running?)")


class Bus:
    """The zenoh sessions of one service and the entities declared on them."""

    def __init__(self, runtime: RuntimeSettings, service: str, mode: str | None = None) -> None:
        self.runtime = runtime
        self.service = service
        self.errors = ErrorCounters()
        self.inputs_fresh: Callable[[], bool] = lambda: True
        self._config = lambda: zenoh_config(runtime, mode, service)
        # A second session of a router would be a second router (its own listener, its own link to the other
        # host); a router's own messages are only its health.
        self._router = (mode or runtime.zenoh_mode) == "router"
        self.session = zenoh.open(self._config())
        self._safety_session: zenoh.Session | None = None
        self._shm: zenoh.shm.ShmProvider | None = None
        self._lock = threading.Lock()
        self.clock = Clock(follows_sim=runtime.clock == "sim")
        self._clock_sub = self._follow_sim_clock() if runtime.clock == "sim" else None

    def _follow_sim_clock(self) -> zenoh.Subscriber:
        topic = registry.topic("sim.clock")

        def on_step(sample: zenoh.Sample) -> None:
            try:
                self.clock.follow(topic.msg.FromString(sample.payload.to_bytes()).header.stamp_ns)
            except DecodeError:
                self.errors.add("decode_error:sim.clock")

        return self.session_for(topic).declare_subscriber(topic.key(self.runtime.rig), on_step)

    def session_for(self, topic: Topic) -> zenoh.Session:
        if not topic.qos.own_session or self._router:
            return self.session
        with self._lock:
            if self._safety_session is None:
                self._safety_session = zenoh.open(self._config())
            return self._safety_session

    def payload(self, data: bytes) -> bytes | zenoh.shm.ZShmMut:
        """Large payloads go through an explicit shared-memory buffer (no copy into the socket)."""
        if not self.runtime.zenoh_shm or len(data) < SHM_MIN_BYTES:
            return data
        try:
            with self._lock:
                if self._shm is None:
                    self._shm = zenoh.shm.ShmProvider.default_backend(SHM_POOL_BYTES)
                buf = self._shm.alloc(len(data), zenoh.shm.GarbageCollect())
            buf[0 : len(data)] = data
            return buf
        except Exception as exc:  # pool exhausted or SHM unavailable: the plain path still works
            self.errors.add("shm_fallback")
            log.debug("shared memory unavailable (%s), sending a copy", exc)
            return data

    def publisher(self, topic: Topic[M], service: str = "") -> Publisher[M]:
        return Publisher(self, topic, topic.key(self.runtime.rig, service))

    def subscribe(
        self, topic: Topic[M], handler: Callable[[M], None], stats: InputStats, key: str | None = None
    ) -> Subscription[M]:
        return Subscription(self, topic, key or topic.pattern(self.runtime.rig), handler, stats)

    def queryable(self, topic: Topic[M], handler: Callable[[M], Message]) -> Queryable[M]:
        return Queryable(self, topic, handler)

    def declare_alive(self) -> zenoh.LivelinessToken:
        return self.session.liveliness().declare_token(alive_key(self.runtime.rig, self.service))

    def close(self) -> None:
        if self._clock_sub is not None:
            self._clock_sub.undeclare()
        for session in (self._safety_session, self.session):
            if session is not None:
                session.close()


def subscribe_raw(session: zenoh.Session, key: str, callback: Callable[[zenoh.Sample], None]) -> zenoh.Subscriber:
    """Every sample on `key`, undecoded (recorder, status). The callback must be quick."""
    return session.declare_subscriber(key, callback)
