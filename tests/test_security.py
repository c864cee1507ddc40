"""Issue 17: nobody without the rig's certificate reaches its bus, and a certificate of one role cannot say what
another role says. A real router process (`wayfinder run router` with WF_TLS_DIR) and real zenoh sessions over
mutual TLS on loopback."""

from __future__ import annotations

import os
import shutil
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import zenoh

from tests.helpers import LOG_LISTEN_ENDPOINTS, WAYFINDER, LivelinessWatch, logged_port, start
from wayfinder import registry
from wayfinder.bus import header_of, zenoh_config
from wayfinder.msgs import audio_pb2, health_pb2, sensors_pb2
from wayfinder.settings import RuntimeSettings
from wayfinder.tools import certs

pytestmark = pytest.mark.process
RIG = "test"
CONNECT_TIMEOUT_MS = 3000
REFUSED_WITHIN_MS = 1000  # a refused handshake fails at once: zenoh goes on trying until this timeout


@pytest.fixture(scope="module")
def rig_certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("certs") / "rig"
    certs.make_rig(out, RIG)
    return out


@pytest.fixture(scope="module")
def stranger_certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Certificates with the right common names from another authority."""
    out = tmp_path_factory.mktemp("certs") / "stranger"
    certs.make_rig(out, RIG, roles=["guidance", "dashboard", "sonar"])
    return out


@pytest.fixture
def endpoint(rig_certs: Path) -> Iterator[str]:
    """A TLS router process on a loopback port it chose, enforcing the registry's access control."""
    env = {
        "WF_RIG": RIG,
        "WF_TLS_DIR": str(rig_certs),
        "WF_ZENOH_LISTEN": "tls/127.0.0.1:0",
        "WF_ZENOH_CONNECT": "",
        "PYTHONUNBUFFERED": "1",
        **LOG_LISTEN_ENDPOINTS,
    }
    proc = start(["run", "router"], env)
    try:
        yield f"tls/127.0.0.1:{logged_port(proc, 20)}"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def open_as(role: str, certs_dir: Path | None, endpoint: str, timeout_ms: int = CONNECT_TIMEOUT_MS) -> zenoh.Session:
    runtime = RuntimeSettings(rig=RIG, tls_dir=certs_dir, tls_role=role, zenoh_connect=[endpoint], zenoh_shm=False)
    config = zenoh_config(runtime, mode="client")
    config.insert_json5("connect/timeout_ms", str(timeout_ms))
    return zenoh.open(config)


class Heard:
    """Every message on the watched topics, by the source its header names."""

    def __init__(self, session: zenoh.Session, *topic_names: str) -> None:
        self.sources: list[tuple[str, str]] = []
        self._changed = threading.Condition()
        self._subs = [session.declare_subscriber(registry.topic(n).key(RIG), self._on(n)) for n in topic_names]

    def _on(self, name: str):
        msg_type = registry.topic(name).msg

        def on_sample(sample: zenoh.Sample) -> None:
            header = header_of(msg_type.FromString(sample.payload.to_bytes()))
            with self._changed:
                self.sources.append((name, header.source if header else ""))
                self._changed.notify_all()

        return on_sample

    def wait_for(self, *expected: tuple[str, str], timeout_s: float = 5.0) -> None:
        with self._changed:
            ok = self._changed.wait_for(lambda: set(expected) <= set(self.sources), timeout_s)
        assert ok, f"not heard within {timeout_s} s: {set(expected) - set(self.sources)}; heard {self.sources}"


def put(session: zenoh.Session, name: str, source: str) -> None:
    """A message of topic `name` put on its key; plain puts from one session keep their order, so a later put
    heard means an earlier one would have been."""
    session.put(registry.topic(name).key(RIG), message(name, source))


def message(name: str, source: str) -> bytes:
    """A message of topic `name`, stamped now, its header naming `source`."""
    msg = registry.topic(name).msg()
    if name == "guidance.cue":
        msg = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, priority=audio_pb2.CUE_PRIORITY_URGENT, text="cross now")
    elif name == "user.command":
        msg = audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_DESTINATION, argument="the harbour")
    elif name == "sonar.ranges":
        msg = sensors_pb2.SonarRanges(readings=[sensors_pb2.SonarReading(range_m=5.0)])
    header = header_of(msg)
    assert header is not None
    header.stamp_ns, header.source = time.monotonic_ns(), source
    return msg.SerializeToString()


def test_without_the_rig_certificate_no_connection_is_made(
    endpoint: str, rig_certs: Path, stranger_certs: Path
) -> None:
    plain = endpoint.replace("tls/", "tcp/")
    config = zenoh_config(RuntimeSettings(rig=RIG, zenoh_connect=[plain], zenoh_shm=False), mode="client")
    config.insert_json5("connect/timeout_ms", str(REFUSED_WITHIN_MS))
    with pytest.raises(zenoh.ZError):
        zenoh.open(config)  # no TLS at all
    for role in ("guidance", "dashboard", "sonar"):
        with pytest.raises(zenoh.ZError):
            open_as(role, stranger_certs, endpoint, REFUSED_WITHIN_MS)  # right names, another authority
    with open_as("audio", rig_certs, endpoint) as audio:  # and the router is there for the rig's own
        assert audio.info.routers_zid()
    env = {"WF_RIG": RIG, "WF_TLS_DIR": str(rig_certs), "WF_ZENOH_CONNECT": "", "WF_ZENOH_LISTEN": endpoint}
    check = subprocess.run([*WAYFINDER, "status", "--check", "router"], env={**os.environ, **env}, timeout=30)
    assert check.returncode == 0  # in the router's environment, with the tools' certificate


def test_certs_for_a_rig_are_made_once(rig_certs: Path) -> None:
    again = subprocess.run(
        [*WAYFINDER, "certs", "-o", str(rig_certs), "--rig", RIG], capture_output=True, text=True, timeout=30
    )
    assert again.returncode == 2
    assert again.stderr.strip().endswith("remove it first to make new ones)"), again.stderr


def test_a_wrong_role_is_refused_and_never_heard_while_the_right_roles_flow(endpoint: str, rig_certs: Path) -> None:
    sessions = {
        role: open_as(role, rig_certs, endpoint)
        for role in ("audio", "dashboard", "guidance", "imu", "sonar", "controls")
    }
    try:
        heard = Heard(sessions["audio"], "guidance.cue", "user.command", "sonar.ranges", "imu.sample")
        alive = LivelinessWatch(sessions["audio"], RIG)
        # The first messages may beat the subscriptions to the router: go on until the rightful ones are heard, from
        # a declared publisher as the services have (it sends only while it knows of a subscriber).
        sonar = sessions["sonar"].declare_publisher(registry.topic("sonar.ranges").key(RIG))
        deadline = time.monotonic() + 10
        while heard.sources.count(("sonar.ranges", "sonar")) < 5 and time.monotonic() < deadline:
            sonar.put(message("sonar.ranges", "sonar"))
            time.sleep(0.05)
        assert heard.sources.count(("sonar.ranges", "sonar")) >= 5, heard.sources
        # Each forger says what another role says, then something of its own: hearing the second, the router had the
        # first (same session, same order) and let it through or not.
        put(sessions["dashboard"], "guidance.cue", "forger")
        put(sessions["guidance"], "user.command", "forger")
        put(sessions["imu"], "sonar.ranges", "forger")
        forged_token = sessions["imu"].liveliness().declare_token(registry.alive_key(RIG, "audio"))
        put(sessions["guidance"], "guidance.cue", "guidance")
        put(sessions["dashboard"], "user.command", "dashboard")
        put(sessions["controls"], "user.command", "controls")
        put(sessions["imu"], "imu.sample", "imu")
        own_token = sessions["imu"].liveliness().declare_token(registry.alive_key(RIG, "imu"))
        heard.wait_for(
            ("guidance.cue", "guidance"),
            ("user.command", "dashboard"),
            ("user.command", "controls"),
            ("imu.sample", "imu"),
        )
        alive.wait_for("imu", "put")
        assert not [h for h in heard.sources if h[1] == "forger"], heard.sources
        assert ("audio", "put") not in alive.events
        forged_token.undeclare()
        own_token.undeclare()
    finally:
        for session in sessions.values():
            session.close()


def test_a_healthcheck_runs_on_its_own_roles_certificate_alone(endpoint: str, rig_certs: Path, tmp_path: Path) -> None:
    """As in its container: `wayfinder status --check guidance` with only ca.pem and guidance's key and certificate,
    against a guidance (here a session with guidance's certificate) that is alive and says it is well."""
    own = tmp_path / "certs"
    own.mkdir()
    for f in ("ca.pem", "guidance.pem", "guidance.key"):
        shutil.copy(rig_certs / f, own / f)
    env = {
        **{k: v for k, v in os.environ.items() if not k.startswith(("WF_", "WAYFINDER_"))},
        "WF_RIG": RIG,
        "WF_TLS_DIR": str(own),
        "WF_ZENOH_CONNECT": endpoint,
    }
    check = [*WAYFINDER, "status", "--check", "guidance"]
    with open_as("guidance", rig_certs, endpoint) as guidance:
        gone = subprocess.run(check, env=env, capture_output=True, text=True, timeout=30)
        token = guidance.liveliness().declare_token(registry.alive_key(RIG, "guidance"))
        health = guidance.declare_publisher(registry.topic("health").key(RIG, "guidance"))
        stop = threading.Event()

        def beat() -> None:
            while not stop.wait(0.2):
                health.put(
                    health_pb2.ServiceHealth(service="guidance", state=health_pb2.SERVICE_STATE_OK).SerializeToString()
                )

        beating = threading.Thread(target=beat, daemon=True)
        beating.start()
        try:
            well = subprocess.run(check, env=env, capture_output=True, text=True, timeout=30)
        finally:
            stop.set()
            beating.join()
            token.undeclare()
    assert gone.returncode == 1 and "guidance is not alive" in gone.stderr, gone.stderr  # connected, as guidance
    assert well.returncode == 0, well.stderr
