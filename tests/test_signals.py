"""A stop signal stops the process: when the kernel hands it to a thread other than the main one, and when it comes
while the main thread is inside the stop event's wait."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap
import threading

import pytest

from wayfinder.service import stop_on_signals

pytestmark = pytest.mark.process

# The main thread blocks SIGTERM after starting a worker, so the kernel must deliver it to the worker: the Python
# handler is then only flagged, and runs only if the main thread wakes (what a zenoh or audio thread does to a
# service at random).
CHILD = textwrap.dedent(
    """
    import signal, sys, threading, time
    from wayfinder.service import stop_on_signals, wait_stopped
    stop = threading.Event()
    threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
    with stop_on_signals(stop):
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
        print("waiting", flush=True)
        wait_stopped(stop)
    print("stopped", flush=True)
    """
)


def test_sigterm_delivered_to_another_thread_stops_the_main_thread_wait():
    proc = subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == "waiting"
        proc.send_signal(signal.SIGTERM)
        out, _ = proc.communicate(timeout=10)
    finally:
        proc.kill()
    assert proc.returncode == 0
    assert out.strip() == "stopped"


def test_a_stop_signal_inside_the_stop_events_wait_does_not_deadlock():
    """The handler runs in the main thread between two bytecodes, perhaps inside `stop.wait()` while that holds the
    event's (not reentrant) lock: `stop.set()` there waited for it forever (a stalled simulator never stopped in
    CI). Here a thread holds the lock as that wait does and runs the handler."""
    stop = threading.Event()
    with stop_on_signals(stop):
        handler = signal.getsignal(signal.SIGTERM)
    assert callable(handler)

    def interrupted_wait() -> None:
        with stop._cond:  # the lock Event.wait holds
            handler(signal.SIGTERM, None)

    t = threading.Thread(target=interrupted_wait, daemon=True)
    t.start()
    t.join(5.0)
    assert not t.is_alive(), "the handler blocked on the lock the interrupted wait holds"
    assert stop.wait(5.0)
