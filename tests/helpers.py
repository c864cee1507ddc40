"""Helpers for tests that run real zenoh sessions and Wayfinder processes."""

from __future__ import annotations

import importlib.util
import json
import math
import os
import re
import select
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.msgs import audio_pb2
from wayfinder.settings import REPO_ROOT, RuntimeSettings

WAYFINDER = [sys.executable, "-m", "wayfinder"]
# The test tiers, one marker per test (tests/conftest.py checks), in the order .ci/run runs them.
TIERS = ("unit", "process", "realtime", "e2e")
SHARED_DATA = REPO_ROOT.parent / "shared" / "data"
TEST_DATA = Path(__file__).parent / "data"


# The simulator's extra (pybullet) has wheels for Python 3.11 only: elsewhere its tests are skipped, saying so.
SIMULATOR_MISSING = importlib.util.find_spec("pybullet") is None
NO_SIMULATOR = "needs the simulator: pybullet (the sim extra) is not installed; it has wheels for Python 3.11 only"
needs_simulator = pytest.mark.skipif(SIMULATOR_MISSING, reason=NO_SIMULATOR)


def needs_shared(*paths: str) -> pytest.MarkDecorator:
    """Marks a test that reads ../shared/data/<path> (the shared maps, logs, images): skipped when one is absent."""
    missing = [path for path in paths if not (SHARED_DATA / path).exists()]
    return pytest.mark.skipif(bool(missing), reason=f"needs ../shared/data/{', '.join(missing)}: absent")


def monaco_graph() -> Path:
    """maps/monaco.graph.npz (what the services load by default), built from the shared extract if absent."""
    from services.routing.mapbuild import build_map  # osmium and scipy, only for the tests that need the map

    graph = REPO_ROOT / "maps" / "monaco.graph.npz"
    if not graph.is_file():
        build_map(SHARED_DATA / "osm" / "monaco.osm.pbf", graph)
    return graph


def realtime_scale() -> float:
    """WF_REALTIME_SCALE: the factor on every wall-clock bound of the realtime tests (default 1.0), for a machine
    slower or busier than the one the bounds were measured on."""
    raw = os.environ.get("WF_REALTIME_SCALE", "1.0")
    try:
        scale = float(raw)
    except ValueError:
        scale = math.nan
    if not (math.isfinite(scale) and scale > 0):
        raise ValueError(f"WF_REALTIME_SCALE={raw!r}: must be a positive number (1.0 when unset)")
    return scale


def bound_s(seconds: float) -> float:
    """A realtime test's wall-clock bound in seconds, scaled by WF_REALTIME_SCALE."""
    return seconds * realtime_scale()


def bound_ms(milliseconds: float) -> float:
    """A realtime test's wall-clock bound in milliseconds, scaled by WF_REALTIME_SCALE."""
    return milliseconds * realtime_scale()


def wait_until(predicate: Callable[[], bool], timeout_s: float, what: str) -> None:
    """Poll a condition that has no event to wait on (another process's state), failing after timeout."""
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
        threading.Event().wait(0.01)


def router_config(runtime: RuntimeSettings) -> zenoh.Config:
    """A router's zenoh config with its admin space readable, so that listening_port can ask it."""
    config = zenoh_config(runtime, mode="router")
    config.insert_json5("adminspace/enabled", "true")
    return config


def listening_port(session: zenoh.Session) -> int:
    """The TCP port a router session opened with router_config listens on (its endpoint may have said port 0)."""
    replies = list(session.get(f"@/{session.info.zid()}/router", timeout=5.0))
    locators = [
        loc
        for r in replies
        if r.ok is not None
        for loc in json.loads(r.ok.payload.to_string())["locators"]
        if loc.startswith("tcp/")
    ]
    assert locators, "the router reported no TCP locator"
    return int(locators[0].rsplit(":", 1)[1])


ZENOH_REACHED_AT = re.compile(r"Zenoh can be reached at: (?:tcp|tls)/[^\s:]+:(\d+)")
# For a Wayfinder process's environment: zenoh logs the endpoints it listens on (ZENOH_REACHED_AT).
LOG_LISTEN_ENDPOINTS = {"RUST_LOG": "error,zenoh::net::runtime::orchestrator=info"}


def logged_port(proc: subprocess.Popen[str], timeout_s: float) -> int:
    """The TCP (or TLS) port a process started with LOG_LISTEN_ENDPOINTS logs that it listens on."""
    found: list[int] = []
    lines: list[str] = []
    done = threading.Event()

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if match := ZENOH_REACHED_AT.search(line):
                found.append(int(match.group(1)))
                break
        done.set()

    threading.Thread(target=read, daemon=True).start()
    done.wait(timeout_s)
    assert found, f"no listening port logged within {timeout_s} s: {''.join(lines)[-2000:]}"
    return found[0]


def known_router_port() -> int:
    """A port for a router process that others must know before it starts (or that restarts on it): the one a
    first run of the router on port 0 was given, stopped again at once."""
    env = bus_env(
        RuntimeSettings(rig="portprobe", zenoh_connect=[]), WF_ZENOH_LISTEN="tcp/127.0.0.1:0", **LOG_LISTEN_ENDPOINTS
    )
    first = start(["run", "router"], env)
    try:
        return logged_port(first, 10)
    finally:
        first.kill()
        first.wait()


def bus_env(runtime: RuntimeSettings, **extra: str) -> dict[str, str]:
    """Environment for a Wayfinder subprocess on the test router."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("WF_")}
    env.update(
        WF_RIG=runtime.rig,
        WF_ZENOH_CONNECT=",".join(runtime.zenoh_connect or []),
        WF_ZENOH_LISTEN="tcp/127.0.0.1:0",
        PYTHONUNBUFFERED="1",
    )
    env.update(extra)
    return env


def start(args: list[str], env: dict[str, str], cwd: Path = REPO_ROOT) -> subprocess.Popen[str]:
    return subprocess.Popen(
        WAYFINDER + args, env=env, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )


def assert_bad_model_exits_2(service: str, model: Path, content: bytes | None) -> None:
    """`wayfinder run SERVICE` with its model at `model` (absent, or holding `content`): exit 2, one line naming it."""
    if content is not None:
        model.write_bytes(content)
    proc = subprocess.run(
        [*WAYFINDER, "run", service, "--set", f"model={model}"],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=60,
        env={"PATH": "/usr/bin:/bin", "WF_ZENOH_MODE": "peer", "WF_ZENOH_LISTEN": "tcp/127.0.0.1:0"},
    )
    assert proc.returncode == 2, proc.stderr
    lines = [line for line in proc.stderr.splitlines() if str(model) in line]
    assert len(lines) == 1, proc.stderr


class LivelinessWatch:
    """Collects PUT/DELETE liveliness events for a rig's services, with waits on a condition."""

    def __init__(self, session: zenoh.Session, rig: str) -> None:
        self.events: list[tuple[str, str]] = []
        self.times: dict[tuple[str, str, int], float] = {}  # (service, kind, nth) -> monotonic arrival
        self._changed = threading.Condition()

        def on_event(sample: zenoh.Sample) -> None:
            kind = "put" if sample.kind == zenoh.SampleKind.PUT else "delete"
            event = (registry.service_of_alive_key(str(sample.key_expr)), kind)
            with self._changed:
                self.events.append(event)
                self.times[(*event, self.events.count(event))] = time.monotonic()
                self._changed.notify_all()

        self._sub = session.liveliness().declare_subscriber(registry.alive_pattern(rig), on_event, history=True)

    def wait_for(self, service: str, kind: str, count: int = 1, timeout_s: float = 3.0) -> float:
        """Wait until `service` has had `count` events of `kind`; returns the wait in seconds."""
        start = time.monotonic()
        with self._changed:
            ok = self._changed.wait_for(lambda: self.events.count((service, kind)) >= count, timeout_s)
        assert ok, f"no {kind} #{count} for {service} within {timeout_s} s: {self.events}"
        return time.monotonic() - start


class PtyDevice:
    """A serial device for a driver to open at `path`: a pseudo-terminal behind a stable symlink,
    which can vanish (unplugged) and come back under the same name."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._master: int | None = None
        self.plug()

    def plug(self) -> None:
        master, slave = os.openpty()
        tty.setraw(slave)
        self._slave_name = os.ttyname(slave)
        os.close(slave)
        self._master = master
        tmp = self.path.with_suffix(".new")
        tmp.unlink(missing_ok=True)
        tmp.symlink_to(self._slave_name)
        tmp.replace(self.path)

    def unplug(self) -> None:
        self.path.unlink(missing_ok=True)
        if self._master is not None:
            os.close(self._master)
            self._master = None

    def write(self, data: bytes) -> None:
        assert self._master is not None, "device is unplugged"
        os.write(self._master, data)

    def read(self, n: int, timeout_s: float) -> bytes:
        """Bytes the driver wrote, up to n, waiting up to timeout_s for the first."""
        assert self._master is not None
        ready, _, _ = select.select([self._master], [], [], timeout_s)
        return os.read(self._master, n) if ready else b""

    @property
    def fd(self) -> int:
        assert self._master is not None
        return self._master

    def close(self) -> None:
        self.unplug()


class Watch:
    """Every message on one registry topic of a rig, and the newest health of the service that sends it."""

    def __init__(self, session: zenoh.Session, rig: str, topic: str, service: str, key: str | None = None) -> None:
        self.items: list = []
        self.health = None
        self._lock = threading.Lock()
        msg_type = registry.topic(topic).msg
        health_type = registry.topic("health").msg

        def on_item(sample: zenoh.Sample) -> None:
            with self._lock:
                self.items.append(msg_type.FromString(sample.payload.to_bytes()))

        def on_health(sample: zenoh.Sample) -> None:
            self.health = health_type.FromString(sample.payload.to_bytes())

        self._subs = [
            session.declare_subscriber(key or registry.topic(topic).key(rig), on_item),
            session.declare_subscriber(registry.topic("health").key(rig, service), on_health),
        ]

    def count(self) -> int:
        with self._lock:
            return len(self.items)

    def snapshot(self) -> list:
        """The messages so far, a copy safe to read while more arrive."""
        with self._lock:
            return list(self.items)

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()


def wait_said(
    watch: Watch,
    words: str,
    since_ns: int,
    timeout_s: float,
    clock: str = "stamp_ns",
    context: Callable[[], str] = str,
) -> audio_pb2.Cue:
    """The first speech cue on `watch` with `words`, its header's `clock` (stamp_ns: the walk's clock, or wall_ns)
    at or after `since_ns`; failing with what was said, timed from `since_ns`, and what `context()` says."""

    def heard() -> list[audio_pb2.Cue]:
        return [
            c
            for c in watch.snapshot()
            if c.kind == audio_pb2.CUE_KIND_SPEECH and words in c.text and getattr(c.header, clock) >= since_ns
        ]

    try:
        wait_until(lambda: bool(heard()), timeout_s, f"{words!r} said")
    except AssertionError as exc:
        spoken = [f"{(getattr(c.header, clock) - since_ns) / 1e9:+.1f} s {c.text}" for c in watch.snapshot() if c.text]
        raise AssertionError(f"{exc}; said (time from then): {spoken[-25:]}{context()}") from None
    return heard()[0]
