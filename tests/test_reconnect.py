"""Services may start before their router and reconnect quickly when it restarts."""

from __future__ import annotations

import signal

import pytest
import zenoh

from tests.helpers import LivelinessWatch, bound_s, bus_env, known_router_port, start
from wayfinder.bus import zenoh_config
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.realtime


def test_service_waits_for_its_router_and_reconnects_after_a_router_restart(tmp_path):
    port = known_router_port()  # the restarted router must come back on it
    runtime = RuntimeSettings(rig="reconnect", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    router_env = bus_env(runtime, WF_ZENOH_CONNECT="", WF_ZENOH_LISTEN=f"tcp/127.0.0.1:{port}")
    recorder = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime))
    router = start(["run", "router"], router_env)
    client = runtime.model_copy(update={"zenoh_mode": "client"})
    try:
        with zenoh.open(zenoh_config(client)) as session:
            watch = LivelinessWatch(session, runtime.rig)
            watch.wait_for("router", "put", timeout_s=10)
            watch.wait_for("recorder", "put", timeout_s=5)
            router.kill()
            router.wait()
            router = start(["run", "router"], router_env)
            watch.wait_for("router", "put", count=2, timeout_s=10)
            watch.wait_for("recorder", "put", count=2, timeout_s=5)
        # The router announces itself once its service runtime is up, a little after its zenoh session
        # accepts connections, so the recorder is usually back first (negative).
        reconnect_s = watch.times[("recorder", "put", 2)] - watch.times[("router", "put", 2)]
        print(f"recorder back {reconnect_s:.3f} s after the router announced itself")
        assert reconnect_s < bound_s(1.0), f"recorder back {reconnect_s:.2f} s after the router"
        recorder.send_signal(signal.SIGTERM)
        assert recorder.wait(timeout=5) == 0
    finally:
        for proc in (recorder, router):
            proc.kill()
            proc.wait()
