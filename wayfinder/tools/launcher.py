"""`wayfinder up`: the compose file's services as local processes over a local zenoh network.

Each service gets a prefixed log, is restarted with backoff when it dies, and all are stopped on
Ctrl-C or SIGTERM (SIGTERM first, SIGKILL after a grace period).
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

from wayfinder.backoff import Backoff
from wayfinder.service import wait_stopped
from wayfinder.tools.compose import ServiceSpec

log = logging.getLogger(__name__)

BACKOFF_INITIAL_S = 0.25
BACKOFF_MAX_S = 8.0
# A process that ran this long without dying counts as healthy again: the backoff starts over.
HEALTHY_AFTER_S = 10.0
STOP_GRACE_S = 3.0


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
        self._env = {**base_env, **spec.environment, "PYTHONUNBUFFERED": "1"}
        self._emit = emit
        self._stopping = stopping
        self._thread = threading.Thread(target=self._watch, name=f"watch-{spec.name}", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def _spawn(self) -> subprocess.Popen[str]:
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


class Launcher:
    def __init__(
        self,
        specs: Sequence[ServiceSpec],
        base_env: Mapping[str, str] | None = None,
        emit: Callable[[str], None] = print,
    ) -> None:
        self.stopping = threading.Event()
        lock = threading.Lock()

        def locked_emit(line: str) -> None:
            with lock:
                emit(line)

        env = dict(os.environ if base_env is None else base_env)
        self.services = {s.name: Supervised(s, env, locked_emit, self.stopping) for s in specs}

    def start(self) -> None:
        for service in self.services.values():
            service.start()

    def stop(self) -> None:
        self.stopping.set()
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
