"""`wayfinder up`: services from a compose file as supervised local processes."""

from __future__ import annotations

import os
import re
import signal
import threading
import time
from pathlib import Path

import psutil
import pytest
import zenoh

from tests.helpers import TEST_DATA, LivelinessWatch, bound_s, known_router_port, needs_shared, start
from wayfinder import registry
from wayfinder.bus import subscribe_raw, zenoh_config
from wayfinder.msgs import health_pb2
from wayfinder.settings import RuntimeSettings, SettingsError
from wayfinder.tools import compose

TWO = TEST_DATA / "compose-two.yml"


@pytest.mark.unit
def test_profiles_and_replacements_select_services():
    specs = compose.load(TWO, {"WAYFINDER_ROUTER_PORT": "9000", "WAYFINDER_TEST_DIR": "/tmp/x"})  # no socket is opened
    assert [s.name for s in compose.select(specs)] == ["router", "recorder", "helmet_recorder"]
    assert [s.name for s in compose.select(specs, ["helmet"])] == ["router", "helmet_recorder"]
    replaced = compose.select(specs, ["backpack"], ["recorder=helmet_recorder"])
    assert [s.name for s in replaced] == ["router", "helmet_recorder"]
    assert specs["router"].environment["WF_ZENOH_LISTEN"] == "tcp/0.0.0.0:9000"
    assert specs["recorder"].command[-1] == "output=/tmp/x/walk-{time}.mcap"
    assert specs["recorder"].environment["WF_ZENOH_CONNECT"].endswith("127.0.0.1" + ":9000")
    with pytest.raises(SettingsError, match="camera=sim"):
        compose.select(specs, replace=["camera=sim"])


@pytest.mark.unit
def test_interpolation_follows_compose_rules():
    env = {"SET": "a", "EMPTY": ""}
    assert compose.interpolate("${SET:-b} ${EMPTY:-c} ${EMPTY-d} ${UNSET-e} $$HOME ${UNSET}", env) == "a c  e $HOME "


class HealthWatch:
    def __init__(self, session: zenoh.Session, rig: str) -> None:
        self.pids: dict[str, int] = {}
        self._changed = threading.Condition()

        def on_health(sample: zenoh.Sample) -> None:
            msg = health_pb2.ServiceHealth.FromString(sample.payload.to_bytes())
            with self._changed:
                self.pids[msg.service] = msg.pid
                self._changed.notify_all()

        self._sub = subscribe_raw(session, registry.topic("health").pattern(rig), on_health)

    def wait_pid(self, service: str, other_than: int = 0, timeout_s: float = 5.0) -> int:
        with self._changed:
            ok = self._changed.wait_for(lambda: self.pids.get(service, other_than) != other_than, timeout_s)
        assert ok, f"no health from {service} (other than pid {other_than})"
        return self.pids[service]


@pytest.mark.realtime
def test_up_starts_restarts_and_stops_services(tmp_path: Path):
    port = known_router_port()  # `up` gives it to every service before the router starts
    env = {k: v for k, v in os.environ.items() if not k.startswith(("WF_", "WAYFINDER_"))}
    env.update(WAYFINDER_RIG="launch", WAYFINDER_TEST_DIR=str(tmp_path))
    launched = time.monotonic()
    launcher = start(["up", "--compose", str(TWO), "--profile", "backpack", "--port", str(port)], env)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(launcher.stdout), daemon=True)
    reader.start()
    runtime = RuntimeSettings(rig="launch", zenoh_mode="client", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    try:
        with zenoh.open(zenoh_config(runtime)) as session:
            alive = LivelinessWatch(session, "launch")
            health = HealthWatch(session, "launch")
            alive.wait_for("router", "put", timeout_s=10)
            alive.wait_for("recorder", "put", timeout_s=10)
            both_alive_s = time.monotonic() - launched
            first = health.wait_pid("recorder")
            os.kill(first, signal.SIGKILL)
            alive.wait_for("recorder", "delete", timeout_s=bound_s(2))
            alive.wait_for("recorder", "put", count=2, timeout_s=5)
            second = health.wait_pid("recorder", other_than=first)
            os.kill(second, signal.SIGSTOP)  # hung: its process lives, its health stops
            stopped = time.monotonic()
            third = health.wait_pid("recorder", other_than=second, timeout_s=10)
            hung_restart_s = time.monotonic() - stopped
        launcher.send_signal(signal.SIGINT)
        rc = launcher.wait(timeout=8)
    finally:
        launcher.kill()
    reader.join(2)
    log = "".join(lines)
    print(f"both alive after {both_alive_s:.2f} s, a hung recorder replaced after {hung_restart_s:.2f} s")
    assert both_alive_s < bound_s(3.0), f"both alive only after {both_alive_s:.2f} s"
    assert rc == 0, log
    assert "recorder | exited with -9; restarting" in log
    assert re.search(rf"recorder \| no health for [\d.]+ s while pid {second} lives: killing it", log), log
    # The healthcheck's 1 s x 2 retries, the launcher's poll and first backoff, then a start as long as the first one.
    assert hung_restart_s < bound_s(2.0 + 0.25 + 0.25 + 1.0) + both_alive_s
    assert not psutil.pid_exists(third) or psutil.Process(third).status() == psutil.STATUS_ZOMBIE
    assert "helmet_recorder" not in log
    assert "router | stopped (exit 0)" in log and "recorder | stopped (exit 0)" in log
    assert list(tmp_path.glob("walk-*.mcap"))


@pytest.mark.process
@needs_shared("osm/monaco.osm.pbf")
def test_a_terminated_eval_stops_the_services_it_started():
    env = {k: v for k, v in os.environ.items() if not k.startswith(("WF_", "WAYFINDER_"))}
    evaluation = start(["eval", "straight_sidewalk"], env)
    try:
        for line in evaluation.stdout:
            if line.startswith("         sim | started"):
                break
        services = psutil.Process(evaluation.pid).children(recursive=True)
        assert len(services) >= 5
        evaluation.send_signal(signal.SIGTERM)
        assert evaluation.wait(timeout=15) == 130
        _, alive = psutil.wait_procs(services, timeout=5)
        assert not alive, [p.cmdline() for p in alive]
    finally:
        evaluation.kill()
