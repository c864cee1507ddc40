"""`wayfinder up`: the compose file's services as local processes over a local zenoh network.

Each service gets a prefixed log, is restarted with backoff when it dies or, having a compose healthcheck, when its
health stops while its process lives (hung: killed after the healthcheck's interval times its retries without a
health message, as compose would mark it unhealthy), and all are stopped on Ctrl-C or SIGTERM (SIGTERM first,
SIGKILL after a grace period).
"""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence

import zenoh

from wayfinder import registry
from wayfinder.backoff import Backoff
from wayfinder.bus import subscribe_raw, zenoh_config
from wayfinder.msgs import health_pb2
from wayfinder.service import wait_stopped
from wayfinder.settings import RuntimeSettings
from wayfinder.tools.compose import ServiceSpec

log = logging.getLogger(__name__)

BACKOFF_INITIAL_S = 0.25
BACKOFF_MAX_S = 8.0
# A process that ran this long without dying counts as healthy again: the backoff starts over.
HEALTHY_AFTER_S = 10.0
STOP_GRACE_S = 3.0
HUNG_POLL_S = 0.25


def local_argv(command: Sequence[str]) -> list[str]:
    """Compose commands name the `wayfinder` console script; run it from this interpreter."""
    if command and command[0] == "wayfinder":
        return [sys.executable, "-m", "wayfinder", *command[1:]]
    return list(command)


class Supervised:
    """One service: started, watched, restarted with backoff, stopped."""

    def __init__(
        self, spec: ServiceSpec, base_env: Mapping[str, str], emit: Callable[[str], None], stopping: threading.Event
    ) -> None:
        self.spec = spec
        self.restarts = 0
        self.exit_code: int | None = None
        self.finished = threading.Event()  # set when a service that is not restarted has ended
        self.process: subprocess.Popen[str] | None = None
        self.started_at = 0.0
        self.killed_hung = 0
        self._env = {**base_env, **spec.environment, "PYTHONUNBUFFERED": "1"}
        self._emit = emit
        self._stopping = stopping
        self._thread = threading.Thread(target=self._watch, name=f"watch-{spec.name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _spawn(self) -> subprocess.Popen[str]:
        self.started_at = time.monotonic()
        return subprocess.Popen(
            local_argv(self.spec.command),
            env=self._env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            bufsize=1,
            start_new_session=True,
        )

    def _watch(self) -> None:
        backoff = Backoff(BACKOFF_INITIAL_S, BACKOFF_MAX_S)
        prefix = f"{self.spec.name:>12} | "
        while not self._stopping.is_set():
            started = time.monotonic()
            try:
                self.process = self._spawn()
            except OSError as exc:
                self._emit(f"{prefix}cannot start {self.spec.command[0]}: {exc}")
                rc = None
            else:
                self._emit(f"{prefix}started pid {self.process.pid}")
                if self._stopping.is_set():  # stop() ran while this process was being spawned
                    self.signal(signal.SIGTERM)
                assert self.process.stdout is not None
                for line in self.process.stdout:
                    self._emit(prefix + line.rstrip("\n"))
                rc = self.process.wait()
            if self._stopping.is_set():
                self._emit(f"{prefix}stopped (exit {rc})")
                return
            if self.spec.restart == "no" or (self.spec.restart == "on-failure" and rc == 0):
                self.exit_code = rc
                self._emit(f"{prefix}finished (exit {rc})")
                self.finished.set()
                return
            if time.monotonic() - started > HEALTHY_AFTER_S:
                backoff.reset()
            delay = backoff.next()
            self._emit(f"{prefix}exited with {rc}; restarting in {delay:.2f} s")
            if self._stopping.wait(delay):
                return
            self.restarts += 1

    def signal(self, sig: int) -> None:
        proc = self.process
        if proc is not None and proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass

    def join(self, timeout: float) -> bool:
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def kill_if_hung(self, last_health: float | None, now: float) -> None:
        """SIGKILL a process whose health stopped (or never came) for its healthcheck's time; it is then restarted."""
        proc, check = self.process, self.spec.health
        if check is None or proc is None or proc.poll() is not None or self._stopping.is_set():
            return
        since = last_health if last_health and last_health > self.started_at else self.started_at + check.start_period_s
        if now - since > check.unhealthy_after_s:
            self._emit(
                f"{self.spec.name:>12} | no health for {now - since:.1f} s while pid {proc.pid} lives: killing it"
            )
            self.killed_hung += 1
            self.signal(signal.SIGKILL)


class HealthHeard:
    """When each service's health was last heard on the local router (monotonic s), by service and pid."""

    def __init__(self, runtime: RuntimeSettings) -> None:
        self._runtime = runtime
        self._last: dict[tuple[str, int], float] = {}
        self._session: zenoh.Session | None = None
        self._opened = threading.Event()
        threading.Thread(target=self._open, name="health-heard", daemon=True).start()

    def _open(self) -> None:  # the router is one of the services started: wait for it off the main thread
        self._session = zenoh.open(zenoh_config(self._runtime, mode="client"))
        subscribe_raw(self._session, registry.topic("health").pattern(self._runtime.rig), self._on_health)
        self._opened.set()

    def _on_health(self, sample: zenoh.Sample) -> None:
        msg = health_pb2.ServiceHealth.FromString(sample.payload.to_bytes())
        self._last[(msg.service, msg.pid)] = time.monotonic()

    @property
    def listening(self) -> bool:
        return self._opened.is_set()

    def last(self, service: str, pid: int) -> float | None:
        return self._last.get((service, pid))

    def close(self) -> None:
        if self._session is not None:
            self._session.close()


class Launcher:
    def __init__(
        self,
        specs: Sequence[ServiceSpec],
        base_env: Mapping[str, str] | None = None,
        emit: Callable[[str], None] = print,
        bus: RuntimeSettings | None = None,
    ) -> None:
        """`bus`: how to reach the services' router, to hear their health (None: only deaths are restarted)."""
        self.stopping = threading.Event()
        self._bus = bus
        self._heard: HealthHeard | None = None
        lock = threading.Lock()

        def locked_emit(line: str) -> None:
            with lock:
                emit(line)

        env = dict(os.environ if base_env is None else base_env)
        self.services = {s.name: Supervised(s, env, locked_emit, self.stopping) for s in specs}

    def start(self) -> None:
        for service in self.services.values():
            service.start()
        if self._bus is not None and any(s.spec.health for s in self.services.values()):
            self._heard = HealthHeard(self._bus)
            threading.Thread(target=self._watch_health, name="watch-health", daemon=True).start()

    def _watch_health(self) -> None:
        heard = self._heard
        assert heard is not None
        while not self.stopping.wait(HUNG_POLL_S):
            if not heard.listening:
                continue  # no router yet: nothing is known about anyone's health
            now = time.monotonic()
            for service in self.services.values():
                proc = service.process
                if proc is not None:
                    service.kill_if_hung(heard.last(service.spec.name, proc.pid), now)

    def stop(self) -> None:
        self.stopping.set()
        # Its session first, while the router is still up. Closed after the router had stopped, the launcher once
        # aborted as it exited ("FATAL: exception not rethrown", rc -6, CI under load): a zenoh thread still at work
        # at the interpreter's exit is the likely cause, and a session closed while its router is there leaves none.
        if self._heard is not None:
            self._heard.close()
        for service in self.services.values():
            service.signal(signal.SIGTERM)
        deadline = time.monotonic() + STOP_GRACE_S
        for service in self.services.values():
            if not service.join(max(0.0, deadline - time.monotonic())):
                service.signal(signal.SIGKILL)
                service.join(1.0)

    def run_until_signalled(self) -> int:
        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
        self.start()
        wait_stopped(stop)
        self.stop()
        return 0
