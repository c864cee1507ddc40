"""`wayfinder status`: which services are alive, their state, and their topics' rates and ages."""

from __future__ import annotations

import threading
from dataclasses import dataclass

import zenoh

from wayfinder import registry
from wayfinder.bus import subscribe_raw
from wayfinder.msgs import health_pb2


@dataclass
class ServiceView:
    name: str
    alive: bool
    health: health_pb2.ServiceHealth | None = None


def alive_services(session: zenoh.Session, rig: str, timeout_s: float = 1.0) -> set[str]:
    replies = session.liveliness().get(registry.alive_pattern(rig), timeout=timeout_s)
    return {registry.service_of_alive_key(str(r.ok.key_expr)) for r in replies if r.ok is not None}


def collect(session: zenoh.Session, rig: str, wait_s: float) -> list[ServiceView]:
    """Alive services and the newest health of each, waiting up to `wait_s` for every health."""
    topic = registry.topic("health")
    latest: dict[str, health_pb2.ServiceHealth] = {}
    changed = threading.Condition()

    def on_health(sample: zenoh.Sample) -> None:
        msg = health_pb2.ServiceHealth.FromString(sample.payload.to_bytes())
        with changed:
            latest[msg.service] = msg
            changed.notify_all()

    subscriber = subscribe_raw(session, topic.pattern(rig), on_health)
    alive = alive_services(session, rig)
    with changed:
        changed.wait_for(lambda: alive <= set(latest), timeout=wait_s)
        seen = dict(latest)
    subscriber.undeclare()
    names = sorted(alive | set(seen))
    return [ServiceView(n, n in alive, seen.get(n)) for n in names]


HEALTHY_STATES = (health_pb2.SERVICE_STATE_STARTING, health_pb2.SERVICE_STATE_OK, health_pb2.SERVICE_STATE_DEGRADED)
_WILDCARDS = ("0.0.0.0", "[::]")


def own_router_endpoints(listen: list[str]) -> list[str]:
    """Where a router that listens on `listen` is reached from its own host (a wildcard address as loopback)."""
    endpoints = []
    for endpoint in listen:
        scheme, _, address = endpoint.partition("/")
        host, _, port = address.rpartition(":")
        if port not in ("", "0"):
            endpoints.append(f"{scheme}/{'127.0.0.1' if host in _WILDCARDS else host}:{port}")
    return endpoints


def check(session: zenoh.Session, rig: str, service: str, wait_s: float) -> str | None:
    """None when `service` is healthy (alive, its health heard within `wait_s`, not ERROR or STOPPING), else why."""
    heard: list[health_pb2.ServiceHealth] = []
    arrived = threading.Event()

    def on_health(sample: zenoh.Sample) -> None:
        heard.append(health_pb2.ServiceHealth.FromString(sample.payload.to_bytes()))
        arrived.set()

    subscriber = subscribe_raw(session, registry.topic("health").key(rig, service), on_health)
    try:
        if service not in alive_services(session, rig):
            return f"{service} is not alive"
        if not arrived.wait(wait_s):
            return f"{service} is alive but published no health within {wait_s:g} s (hung?)"
    finally:
        subscriber.undeclare()
    health = heard[-1]
    if health.state not in HEALTHY_STATES:
        state = health_pb2.ServiceState.Name(health.state).removeprefix("SERVICE_STATE_").lower()
        return f"{service} is {state}: {health.detail}"
    return None


def _age(seconds: float) -> str:
    return "never" if seconds < 0 else f"{seconds:.2f}s"


def format_table(views: list[ServiceView]) -> str:
    state_name = health_pb2.ServiceState.Name
    lines = [f"{'service':<14}{'alive':<7}{'state':<10}{'pid':>8}{'uptime':>9}{'cpu%':>7}{'rss MB':>8}  detail"]
    for v in views:
        h = v.health
        if h is None:
            lines.append(f"{v.name:<14}{'yes' if v.alive else 'no':<7}{'?':<10}")
            continue
        state = state_name(h.state).removeprefix("SERVICE_STATE_").lower()
        lines.append(
            f"{v.name:<14}{'yes' if v.alive else 'no':<7}{state:<10}{h.pid:>8}{h.uptime_s:>8.0f}s"
            f"{h.cpu_percent:>7.1f}{h.rss_mb:>8.1f}  {h.detail}"
        )
        for i in h.inputs:
            lines.append(
                f"{'':<4}in  {i.topic:<24}{i.rate_hz:>7.1f} Hz (nominal {i.nominal_rate_hz:g})"
                f"  age {_age(i.age_s)}  dropped {i.dropped}{'' if i.fresh else '  STALE'}"
            )
        for o in h.outputs:
            lines.append(f"{'':<4}out {o.topic:<24}{o.rate_hz:>7.1f} Hz  published {o.published}")
        for lat in h.latencies:
            lines.append(f"{'':<4}lat {lat.name:<24}p50 {lat.p50_ms:.2f} ms  p99 {lat.p99_ms:.2f} ms")
        if h.errors:
            lines.append(f"{'':<4}errors " + ", ".join(f"{k}={n}" for k, n in sorted(h.errors.items())))
    return "\n".join(lines)
