"""A stop signal the kernel hands to a thread other than the main one still stops the process."""

from __future__ import annotations

import signal
import subprocess
import sys
import textwrap

import pytest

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
