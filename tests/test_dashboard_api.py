"""The dashboard's API (FastAPI's TestClient) wired to a real bus: every endpoint, logins and their failures, and
bad commands answered 4xx with nothing on the bus, which a zenoh subscriber on loopback watches; the event stream
through a real uvicorn server."""

from __future__ import annotations

import json
import logging
import re
import ssl
import subprocess
from collections.abc import Iterator
from pathlib import Path

import httpx2
import pytest
import zenoh
from fastapi.testclient import TestClient

from services.dashboard.app import Dashboard, create_app
from services.dashboard.server import WebServer
from services.dashboard.service import Settings, wire
from services.routing.mapbuild import build_map
from tests.helpers import TEST_DATA, WAYFINDER, Watch, bus_env, wait_until
from wayfinder import registry
from wayfinder.msgs import audio_pb2, image_pb2, navigation_pb2
from wayfinder.service import Service
from wayfinder.settings import REPO_ROOT, RuntimeSettings

pytestmark = pytest.mark.process

SMALL = TEST_DATA / "routing_small.osm"
OPERATOR, VIEWER = "operator-secret", "viewer-secret"
GET_PATHS = ("/api/me", "/api/map", "/api/places?q=rue", "/api/profiles", "/api/state", "/api/preview", "/api/events")


@pytest.fixture(scope="module")
def small_map(tmp_path_factory) -> Path:
    return build_map(SMALL, tmp_path_factory.mktemp("maps") / "small.graph.npz").out


class Rig:
    def __init__(self, client: TestClient, dashboard: Dashboard, service: Service, commands: Watch) -> None:
        self.client, self.dashboard, self.service, self.commands = client, dashboard, service, commands

    def login(self, password: str = OPERATOR) -> None:
        assert self.client.post("/api/login", json={"password": password}).status_code == 200

    def sent_kinds(self) -> list[int]:
        return [c.kind for c in self.commands.snapshot()]

    def fence(self) -> None:
        """A good command through, so that anything sent before it would have arrived by now."""
        before = len(self.sent_kinds())
        assert self.client.post("/api/command", json={"kind": "repeat_last"}).status_code == 202
        wait_until(lambda: len(self.sent_kinds()) > before, 5, "the fence command on the bus")


def dashboard_rig(runtime: RuntimeSettings, session: zenoh.Session, settings: Settings) -> Iterator[Rig]:
    commands = Watch(session, runtime.rig, "user.command", "dashboard")
    with Service("dashboard", runtime) as service:
        dashboard, alive = wire(service, settings)
        try:
            with TestClient(create_app(dashboard), client=("10.1.2.3", 5000)) as client:
                yield Rig(client, dashboard, service, commands)
        finally:
            alive.undeclare()
            commands.close()


@pytest.fixture
def rig(runtime: RuntimeSettings, session: zenoh.Session, small_map: Path) -> Iterator[Rig]:
    settings = Settings(operator_password=OPERATOR, viewer_password=VIEWER, map=small_map, login_failures=3, push_hz=20)
    yield from dashboard_rig(runtime, session, settings)


def publish(session: zenoh.Session, runtime: RuntimeSettings, topic: str, msg) -> None:
    session.put(registry.topic(topic).key(runtime.rig), msg.SerializeToString())


def test_nothing_but_the_page_and_the_login_without_a_session(rig: Rig):
    assert rig.client.get("/").status_code == 200 and "<title>Wayfinder dashboard" in rig.client.get("/").text
    assert rig.client.get("/static/dashboard.js").status_code == 200
    assert rig.client.get("/healthz").json() == {"ok": True}
    for path in GET_PATHS:
        r = rig.client.get(path)
        assert r.status_code == 401 and "not logged in" in r.json()["error"], path
    r = rig.client.post("/api/command", json={"kind": "pause"})
    assert r.status_code == 401
    r = rig.client.get("/api/me", headers={"Authorization": "Bearer not-a-token"})
    assert r.status_code == 401
    rig.login()
    rig.fence()
    assert rig.sent_kinds() == [audio_pb2.USER_COMMAND_KIND_REPEAT_LAST]


def test_the_page_fetches_nothing_from_elsewhere(rig: Rig):
    page = rig.client.get("/").text
    assets = re.findall(r'(?:src|href)="([^"]+)"', page)
    assert assets == ["/static/dashboard.css", "/static/dashboard.js"]
    for text in [page] + [rig.client.get(a).text for a in assets]:
        assert not re.search(r"https?://|//[a-z]|@import|url\(", text), "an outside reference in the page"


def test_failed_logins_are_refused_logged_counted_and_then_rate_limited(rig: Rig, caplog):
    caplog.set_level(logging.WARNING)
    for _ in range(3):
        r = rig.client.post("/api/login", json={"password": "guess-guess"})
        assert r.status_code == 401 and r.json()["error"] == "wrong password"
    r = rig.client.post("/api/login", json={"password": OPERATOR})
    assert r.status_code == 429 and "too many failed logins from 10.1.2.3" in r.json()["error"]
    assert int(r.headers["Retry-After"]) > 0
    assert "wf_dashboard" not in r.cookies
    assert sum("failed login from 10.1.2.3" in m for m in caplog.messages) == 4
    assert rig.service.health().errors["login_failed"] == 4
    for body in (b"{password", b'{"password": 5}', b"[]"):
        r = rig.client.post("/api/login", content=body)
        assert r.status_code == 400 and r.json()["error"]


def test_a_login_sets_a_session_cookie_that_logout_and_expiry_end(rig: Rig):
    r = rig.client.post("/api/login", json={"password": VIEWER})
    assert r.json()["role"] == "viewer"
    cookie = r.headers["set-cookie"].lower()
    assert "httponly" in cookie and "samesite=strict" in cookie
    assert rig.client.get("/api/me").json() == {"role": "viewer"}
    assert rig.client.post("/api/logout").status_code == 200
    assert rig.client.get("/api/me").status_code == 401
    token = rig.client.post("/api/login", json={"password": OPERATOR}).json()["token"]
    bearer = {"Authorization": f"Bearer {token}"}
    rig.client.cookies.clear()
    assert rig.client.get("/api/me", headers=bearer).json() == {"role": "operator"}
    now = rig.dashboard.auth.clock()
    rig.dashboard.auth.clock = lambda: now + rig.dashboard.auth.session_ttl_s + 1
    r = rig.client.get("/api/me", headers=bearer)
    assert r.status_code == 401 and "expired" in r.json()["error"]


def test_operator_commands_go_on_the_bus_as_user_commands(rig: Rig):
    rig.login()
    sent = [
        {"kind": "pause"},
        {"kind": "set_verbosity", "verbosity": "beeps_only"},
        {"kind": "set_destination", "lat": 43.73, "lon": 7.421},
        {"kind": "set_destination", "name": "rue grimaldi"},
        {"kind": "set_route_profile", "profile": "cautious"},
    ]
    for body in sent:
        r = rig.client.post("/api/command", json=body)
        assert r.status_code == 202 and r.json()["status"] == "sent", r.text
    wait_until(lambda: len(rig.sent_kinds()) == 5, 5, "five commands on the bus")
    pause, verbosity, point, named, profile = rig.commands.snapshot()
    assert pause.kind == audio_pb2.USER_COMMAND_KIND_PAUSE and pause.header.source == "dashboard"
    assert verbosity.verbosity == audio_pb2.VERBOSITY_BEEPS_ONLY
    assert point.argument == "43.7300000,7.4210000" and named.argument == "Rue Grimaldi"
    assert profile.kind == audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE and profile.route_profile == "cautious"
    commands = rig.client.get("/api/state").json()["commands"]
    kinds = ["set_route_profile", "set_destination", "set_destination", "set_verbosity", "pause"]
    assert [c["kind"] for c in commands] == kinds and commands[0]["argument"] == "cautious"


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        (b'{"kind": "pause"', 400, "malformed JSON"),
        (b'{"kind": "self_destruct"}', 422, "unknown command 'self_destruct'"),
        (b'{"kind": "set_destination", "lat": 43.80, "lon": 7.50}', 422, "off the map"),
        (b'{"kind": "set_destination", "name": "Avenue Nulle Part"}', 422, "no street or place named"),
        (b'{"kind": "set_verbosity", "verbosity": 3}', 422, "unknown verbosity"),
        (b'{"kind": "set_route_profile", "profile": "reckless"}', 422, "unknown route profile 'reckless'"),
        (b'{"kind": "set_route_profile", "profile": "../profiles/cautious.yaml"}', 422, "unknown route profile"),
    ],
)
def test_a_bad_command_is_a_4xx_with_a_clear_message_and_nothing_on_the_bus(rig: Rig, body, status, words):
    rig.login()
    r = rig.client.post("/api/command", content=body, headers={"Content-Type": "application/json"})
    assert r.status_code == status and words in r.json()["error"]
    rig.fence()
    assert rig.sent_kinds() == [audio_pb2.USER_COMMAND_KIND_REPEAT_LAST]
    assert rig.service.health().errors["bad_command"] == 1


def test_a_viewer_watches_but_cannot_send_commands(rig: Rig):
    rig.login(VIEWER)
    assert rig.client.get("/api/state").status_code == 200
    r = rig.client.post("/api/command", json={"kind": "pause"})
    assert r.status_code == 403 and "viewers cannot send commands" in r.json()["error"]
    rig.login(OPERATOR)
    rig.fence()
    assert rig.sent_kinds() == [audio_pb2.USER_COMMAND_KIND_REPEAT_LAST]


def test_map_places_state_and_preview_come_from_the_map_and_the_bus(rig: Rig, session, runtime):
    rig.login(VIEWER)
    zipped = rig.client.get("/api/map", headers={"Accept-Encoding": "gzip"})
    plain = rig.client.get("/api/map", headers={"Accept-Encoding": "identity"})
    assert zipped.json() == plain.json() and len(plain.json()["lines"]) == rig.dashboard.map_view.graph.n_edges
    assert rig.client.get("/api/places", params={"q": "grim"}).json() == {"names": ["Rue Grimaldi"]}
    assert rig.client.get("/api/profiles").json() == {"profiles": ["cautious", "default"]}  # maps/profiles
    r = rig.client.get("/api/preview")
    assert r.status_code == 404 and "no camera preview" in r.json()["error"]
    pose = navigation_pb2.Pose(position=navigation_pb2.LatLon(latitude_deg=43.73, longitude_deg=7.421), h_accuracy_m=4)
    jpeg = image_pb2.CompressedImage(format="jpeg", data=b"\xff\xd8 not really a jpeg \xff\xd9", width_px=2)
    cue = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text="crossing ahead", reason="instruction 2")

    def arrived() -> bool:
        for topic, msg in (("localization.pose", pose), ("camera.preview", jpeg), ("guidance.cue", cue)):
            publish(session, runtime, topic, msg)
        state = rig.client.get("/api/state").json()
        return {"pose", "preview", "cues"} <= set(state)

    wait_until(arrived, 10, "pose, preview and a cue in the state")
    state = rig.client.get("/api/state").json()
    assert state["pose"]["lat"] == 43.73 and state["pose"]["accuracy_m"] == 4
    assert state["cues"][0]["text"] == "crossing ahead"
    r = rig.client.get("/api/preview")
    assert r.headers["content-type"] == "image/jpeg" and r.content == jpeg.data
    wait_until(lambda: "services" in rig.client.get("/api/state").json(), 5, "the service table")
    rows = {s["name"]: s for s in rig.client.get("/api/state").json()["services"]}
    assert rows["dashboard"]["alive"] is False  # not ready: the process calls service.ready() once it listens


def test_the_event_stream_pushes_changes_through_a_real_server(rig: Rig):
    token = rig.client.post("/api/login", json={"password": VIEWER}).json()["token"]
    server = WebServer(rig.client.app, "127.0.0.1", 0)
    port = server.start()
    rig.dashboard.state.put("pose", lambda: {"lat": 1.5})
    try:
        with httpx2.stream(
            "GET", f"http://127.0.0.1:{port}/api/events", headers={"Authorization": f"Bearer {token}"}, timeout=5
        ) as r:
            assert r.headers["content-type"].startswith("text/event-stream")
            lines = r.iter_lines()
            first = next(line for line in lines if line.startswith("data: "))
            assert json.loads(first.removeprefix("data: "))["pose"] == {"lat": 1.5}
            rig.dashboard.state.put("pose", lambda: {"lat": 2.5})
            second = next(line for line in lines if line.startswith("data: "))
            assert json.loads(second.removeprefix("data: ")) == {"pose": {"lat": 2.5}}
    finally:
        rig.dashboard.stop.set()
        server.stop()


def test_without_a_map_destinations_are_refused_and_health_says_why(runtime, session, tmp_path):
    settings = Settings(operator_password=OPERATOR, map=tmp_path / "missing.graph.npz")
    for rig in dashboard_rig(runtime, session, settings):
        rig.login()
        r = rig.client.get("/api/map")
        assert r.status_code == 503 and "map file not found" in r.json()["error"]
        r = rig.client.post("/api/command", json={"kind": "set_destination", "lat": 43.73, "lon": 7.42})
        assert r.status_code == 503 and "no map" in r.json()["error"]
        health = rig.service.health()
        assert health.errors["no_map"] == 1 and "map file not found" in health.detail
        rig.fence()


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        ({}, "operator password must be set"),
        ({"WF_DASHBOARD_OPERATOR_PASSWORD": "short"}, "at least 8 characters"),
        ({"WF_DASHBOARD_OPERATOR_PASSWORD": "same-secret", "WF_DASHBOARD_VIEWER_PASSWORD": "same-secret"}, "differ"),
    ],
)
def test_the_service_refuses_to_start_without_a_password_of_its_own(runtime, extra, words):
    env = bus_env(runtime, **extra)
    result = subprocess.run(
        [*WAYFINDER, "run", "dashboard"], env=env, cwd=REPO_ROOT, capture_output=True, text=True, timeout=30
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0] and lines[0].startswith("wayfinder dashboard: "), result.stderr


def test_with_certificates_it_serves_only_https_and_the_cookie_only_over_it(runtime, session, small_map, tmp_path):
    cert, key = tmp_path / "dashboard.crt", tmp_path / "dashboard.key"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1", "-subj", "/CN=127.0.0.1",
         "-addext", "subjectAltName=IP:127.0.0.1",
         "-keyout", str(key), "-out", str(cert)],
        check=True,
        capture_output=True,
    )  # fmt: skip
    settings = Settings(operator_password=OPERATOR, map=small_map, tls_cert=cert, tls_key=key)
    for rig in dashboard_rig(runtime, session, settings):
        server = WebServer(rig.client.app, "127.0.0.1", 0, cert, key)
        port = server.start()
        try:
            trusted = ssl.create_default_context(cafile=str(cert))
            r = httpx2.post(f"https://127.0.0.1:{port}/api/login", json={"password": OPERATOR}, verify=trusted)
            assert r.status_code == 200 and "secure" in r.headers["set-cookie"].lower()
            with pytest.raises(httpx2.HTTPError):
                httpx2.get(f"http://127.0.0.1:{port}/healthz", timeout=5)
        finally:
            rig.dashboard.stop.set()
            server.stop()


def test_tls_needs_both_the_certificate_and_its_key(tmp_path):
    cert = tmp_path / "dashboard.crt"
    cert.write_text("x")
    with pytest.raises(ValueError, match="go together"):
        Settings(operator_password=OPERATOR, tls_cert=cert)
