"""The runtime every Wayfinder service runs in.

A service module (``services/<name>/service.py``) defines ``Settings`` (a StrictModel) and
``main(service, settings)``; ``run`` (behind ``wayfinder run <name>``, which imports the module: the core never
imports a service) validates the settings, opens the bus, announces liveliness, publishes health at 1 Hz, and
stops cleanly on SIGTERM or SIGINT.
"""

from __future__ import annotations

import faulthandler
import logging
import os
import signal
import socket
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from types import ModuleType
from typing import TypeVar

import psutil
import zenoh
from google.protobuf.message import Message

from wayfinder import logs, realtime, registry, settings
from wayfinder.bus import Bus, Publisher, Queryable, Subscription
from wayfinder.health import ErrorCounters, InputStats, LatencyWindow, overall_state
from wayfinder.msgs import health_pb2
from wayfinder.settings import RuntimeSettings, SettingsError

log = logging.getLogger(__name__)
M = TypeVar("M", bound=Message)
# Python hands the GIL to a waiting thread only every 5 ms by default, so a safety message could wait
# behind a thread decoding a frame; 0.5 ms bounds that wait at a small cost in throughput.
GIL_SWITCH_INTERVAL_S = 0.0005


class Service:
    """One running service: its bus, inputs, outputs, health and stop signal."""

    def __init__(self, name: str, runtime: RuntimeSettings, mode: str | None = None, watchdog_s: float = 0.0) -> None:
        """`watchdog_s`: exit the process when the health loop stalls this long (runtime.watchdog_s, for a service
        run as its own process: never inside a test's)."""
        self.name = name
        self.runtime = runtime
        self._watchdog_s = watchdog_s
        sys.setswitchinterval(GIL_SWITCH_INTERVAL_S)
        self.stop = threading.Event()
        # Before the bus opens: zenoh's threads inherit the scheduling of the thread that opens it.
        refused = realtime.enter(runtime.rt_priority, whole_process=True) if runtime.rt_priority else None
        if runtime.nice:
            realtime.lower(runtime.nice)
        self.bus = Bus(runtime, name, mode)
        self.bus.inputs_fresh = self.inputs_fresh
        self.clock = self.bus.clock
        self.errors: ErrorCounters = self.bus.errors
        self._inputs: list[InputStats] = []
        self._subscriptions: list[Subscription] = []
        self._queryables: list[Queryable] = []
        self._publishers: list[Publisher] = []
        self._latencies: dict[str, LatencyWindow] = {}
        self._conditions: dict[str, str] = {}
        if refused:
            log.error("%s", refused)
            self.condition("realtime", refused)
        self._started = time.monotonic()
        self._process = psutil.Process()
        self._process.cpu_percent(None)
        self._token: zenoh.LivelinessToken | None = None
        self._health_pub = self.bus.publisher(registry.topic("health"), name)
        self._health_thread = threading.Thread(target=self._health_loop, name="health", daemon=True)

    # -- wiring -----------------------------------------------------------------------------------
    def publisher(self, topic: registry.Topic[M]) -> Publisher[M]:
        pub = self.bus.publisher(topic)
        self._publishers.append(pub)
        return pub

    def subscribe(
        self,
        topic: registry.Topic[M],
        handler: Callable[[M], None],
        required: bool = True,
        key: str | None = None,
    ) -> Subscription[M]:
        """Receive `topic`; a stale `required` input marks this service's outputs valid=false."""
        stats = InputStats(topic.name, topic.rate_hz, required)
        self._inputs.append(stats)
        sub = self.bus.subscribe(topic, handler, stats, key)
        self._subscriptions.append(sub)
        return sub

    def queryable(self, topic: registry.Topic[M], handler: Callable[[M], Message]) -> Queryable[M]:
        """Answer `topic`'s requests with `handler(request) -> reply` (quick: it runs on zenoh's thread)."""
        q = self.bus.queryable(topic, handler)
        self._queryables.append(q)
        return q

    def latency(self, stage: str) -> LatencyWindow:
        return self._latencies.setdefault(stage, LatencyWindow(stage))

    def ready(self) -> None:
        """Announce the service alive; call once its subscriptions are declared."""
        if self._token is None:
            self._token = self.bus.declare_alive()
            log.info("alive as %s", registry.alive_key(self.runtime.rig, self.name))

    def condition(self, name: str, problem: str | None) -> None:
        """Report (or with None clear) a problem outside the bus, such as a lost device: health says
        DEGRADED with the problem as its detail until it is cleared."""
        if problem is None:
            self._conditions.pop(name, None)
        else:
            self._conditions[name] = problem

    @contextmanager
    def bulk_work(self) -> Iterator[None]:
        """The calling thread leaves real-time scheduling for the block: bulk work (the simulator's physics and
        rendering) must not hold a CPU from the threads that carry the safety messages. It comes back for what
        follows (the simulator's publishing: a sweep stamped and then preempted before it leaves would be late)."""
        if not self.runtime.rt_priority:
            yield
            return
        realtime.leave()
        try:
            yield
        finally:
            realtime.enter(self.runtime.rt_priority)

    def inputs_fresh(self) -> bool:
        now = self.clock.now_s()
        r = self.runtime
        return all(i.fresh(now, r.stale_after_periods, r.stale_min_s) for i in self._inputs if i.required)

    # -- health -----------------------------------------------------------------------------------
    def health(self) -> health_pb2.ServiceHealth:
        now = self.clock.now_s()
        inputs = [i.report(now, self.runtime.stale_after_periods, self.runtime.stale_min_s) for i in self._inputs]
        state, detail = overall_state(
            inputs, {i.topic for i in self._inputs if i.required}, self.stop.is_set(), list(self._conditions.values())
        )
        msg = health_pb2.ServiceHealth(
            service=self.name,
            state=state,
            detail=detail,
            inputs=inputs,
            uptime_s=time.monotonic() - self._started,
            cpu_percent=self._process.cpu_percent(None),
            rss_mb=self._process.memory_info().rss / 2**20,
            pid=os.getpid(),
            host=socket.gethostname(),
        )
        for pub in self._publishers:
            msg.outputs.add(topic=pub.topic.name, rate_hz=pub.meter.rate_hz(now), published=pub.meter.count)
        for window in self._latencies.values():
            report = window.report()
            if report is not None:
                msg.latencies.append(report)
        msg.errors.update(self.errors.snapshot())
        return msg

    def _health_loop(self) -> None:
        while True:
            if self._watchdog_s:
                # faulthandler's own thread waits without the GIL: it fires even when no Python code can run.
                faulthandler.dump_traceback_later(self._watchdog_s + self.runtime.health_period_s, exit=True)
            if self.stop.wait(self.runtime.health_period_s):
                break
            try:
                self._health_pub.put(self.health())
            except Exception:
                log.exception("health publish failed")

    # -- lifecycle --------------------------------------------------------------------------------
    def __enter__(self) -> Service:
        self._health_thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        if self._watchdog_s:
            faulthandler.cancel_dump_traceback_later()
        if self._token is not None:
            self._token.undeclare()
        for sub in self._subscriptions:
            sub.close()
        for q in self._queryables:
            q.close()
        self._health_thread.join(timeout=1.0)
        self.bus.close()


# The kernel may hand SIGTERM to any thread (zenoh's, audio's); the C handler then only flags the Python one,
# which runs when the main thread next executes bytecode. A main thread blocked on a lock with no timeout never
# does, so the service would never stop: waking every SIGNAL_POLL_S lets the handler run.
SIGNAL_POLL_S = 0.2


def wait_stopped(stop: threading.Event) -> None:
    """Blocks the main thread until `stop` is set, by a signal handler or another thread."""
    while not stop.wait(SIGNAL_POLL_S):
        pass


def _set_from_handler(stop: threading.Event) -> None:
    """Sets `stop` from a signal handler. The handler runs in the main thread between two bytecodes, perhaps inside
    `stop.wait()` while it holds the event's lock (not reentrant): `stop.set()` there waits for that lock forever (a
    stalled simulator never stopped on SIGTERM in CI). Another thread takes the lock once the handler has returned."""
    threading.Thread(target=stop.set, name="stop-signal", daemon=True).start()


@contextmanager
def stop_on_signals(stop: threading.Event) -> Iterator[None]:
    previous = {sig: signal.getsignal(sig) for sig in (signal.SIGTERM, signal.SIGINT)}
    for sig in previous:
        signal.signal(sig, lambda *_: _set_from_handler(stop))
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def load_settings(name: str, module: ModuleType, overrides: Iterable[str]) -> tuple[RuntimeSettings, object]:
    scopes = registry.SERVICES
    runtime = settings.load(RuntimeSettings, None, known_scopes=scopes)
    own = settings.load(module.Settings, name, overrides, known_scopes=scopes)
    return runtime, own


class StartupError(Exception):
    """A service that cannot start (a missing or corrupt model file): it exits 2 with this one-line message."""


def run(name: str, module: ModuleType, overrides: Iterable[str] = ()) -> int:
    """Runs service `name` from its `module`: exit 0 on a clean stop, 2 on a bad setting or a failed start."""
    try:
        runtime, own = load_settings(name, module, overrides)
    except SettingsError as exc:
        print(f"wayfinder {name}: {exc}", file=sys.stderr)
        return 2
    logs.setup(name, runtime.log_format, runtime.log_level)
    # `kill -USR1 <pid>` prints every thread's stack to stderr: how to see where a service hangs (a stop that
    # never ends) without stopping it.
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    mode = getattr(module, "ZENOH_MODE", None)
    try:
        with Service(name, runtime, mode, runtime.watchdog_s) as svc, stop_on_signals(svc.stop):
            module.main(svc, own)
    except StartupError as exc:
        print(f"wayfinder {name}: {exc}", file=sys.stderr)
        return 2
    log.info("stopped")
    return 0
