"""A service as a real process: liveliness, hang detection, clean exit on signals."""

from __future__ import annotations

import signal
import time

import pytest
import zenoh

from tests.helpers import LivelinessWatch, bound_s, bus_env, start
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.realtime


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_service_is_alive_then_exits_cleanly_within_2_s(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path, sig
):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        proc.send_signal(sig)
        started = time.monotonic()
        rc = proc.wait(timeout=bound_s(5))
        took = time.monotonic() - started
    finally:
        proc.kill()
    output = proc.stdout.read()
    assert rc == 0, output
    assert took < bound_s(2.0), f"exit took {took:.2f} s"
    watch.wait_for("recorder", "delete", timeout_s=1)
    assert (tmp_path / "r.mcap").stat().st_size > 0


def test_hung_service_loses_liveliness_within_1_s(runtime: RuntimeSettings, session: zenoh.Session, tmp_path):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        proc.send_signal(signal.SIGSTOP)
        noticed_s = watch.wait_for("recorder", "delete", timeout_s=bound_s(3))
        proc.send_signal(signal.SIGCONT)
        watch.wait_for("recorder", "put", count=2, timeout_s=5)
    finally:
        proc.kill()
        proc.wait()
    assert noticed_s < bound_s(1.0), f"hang noticed after {noticed_s:.2f} s"
