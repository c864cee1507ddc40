"""The dashboard service: everything worth watching from the bus into the live state, the web app in a thread,
checked commands from the page onto `user.command`."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Self

import zenoh
from pydantic import AfterValidator, Field, FilePath, model_validator

from services.dashboard import shapes
from services.dashboard.app import Dashboard, create_app
from services.dashboard.auth import Auth, check_distinct, check_secret
from services.dashboard.map_view import MapView
from services.dashboard.server import ListenError, WebServer
from services.dashboard.state import LiveState
from wayfinder import registry
from wayfinder.domain.walk_graph import MapError, load_graph
from wayfinder.msgs import audio_pb2
from wayfinder.service import Service, StartupError, wait_stopped
from wayfinder.settings import REPO_ROOT, StrictModel

log = logging.getLogger(__name__)


def _operator(secret: str) -> str:
    try:
        return check_secret(secret, "operator")
    except ValueError as exc:
        raise ValueError(f"{exc}: WF_DASHBOARD_OPERATOR_PASSWORD or --set operator_password=...") from None


def _viewer(secret: str) -> str:
    return check_secret(secret, "viewer") if secret else secret


class Settings(StrictModel):
    # The backpack's address as set: 127.0.0.1 unless told otherwise (never every interface by default).
    host: str = "127.0.0.1"
    port: int = Field(8080, ge=0, le=65535)  # 0: the system picks one (logged)
    operator_password: Annotated[str, AfterValidator(_operator)] = Field("", validate_default=True)
    viewer_password: Annotated[str, AfterValidator(_viewer)] = ""  # empty: no viewer logins
    session_ttl_s: float = Field(8 * 3600.0, gt=0, le=7 * 86400)
    login_failures: int = Field(5, ge=1, le=100)  # failed logins per client address within login_window_s
    login_window_s: float = Field(60.0, gt=0, le=3600)
    push_hz: float = Field(5.0, gt=0, le=20)
    map: Path = REPO_ROOT / "maps" / "monaco.graph.npz"
    profiles: Path = REPO_ROOT / "maps" / "profiles"  # the route profiles offered: routing's, one YAML file each
    tls_cert: FilePath | None = None  # both, or neither: https with them
    tls_key: FilePath | None = None

    @model_validator(mode="after")
    def _pairs(self) -> Self:
        if (self.tls_cert is None) != (self.tls_key is None):
            raise ValueError("tls_cert and tls_key go together")
        check_distinct(self.operator_password, self.viewer_password)
        return self


def wire(service: Service, settings: Settings) -> tuple[Dashboard, zenoh.Subscriber[None]]:
    """The dashboard on the service's bus: its inputs into the live state, checked commands out; and the
    liveliness subscriber that keeps the service table (undeclare it when done)."""
    state = LiveState()
    commands = service.publisher(registry.topic("user.command"))
    lock = threading.Lock()

    def send(cmd: audio_pb2.UserCommand) -> None:
        with lock:
            commands.put(cmd)

    dashboard = Dashboard(
        state,
        Auth(
            settings.operator_password,
            settings.viewer_password,
            settings.session_ttl_s,
            settings.login_failures,
            settings.login_window_s,
        ),
        send,
        push_hz=settings.push_hz,
        secure_cookie=settings.tls_cert is not None,
        count=service.errors.add,
        profiles=tuple(sorted(p.stem for p in settings.profiles.glob("*.yaml"))),
    )
    try:
        dashboard.map_view = MapView(load_graph(settings.map))
    except MapError as exc:
        log.error("no map, the page shows no streets and takes no destination: %s", exc)
        dashboard.map_error = str(exc)
        service.condition("map", str(exc))
        service.errors.add("no_map")

    handlers: dict[str, Callable[[Any], None]] = {
        "localization.pose": lambda m: state.put("pose", lambda: shapes.pose(m)),
        "sim.truth.pose": lambda m: state.put("truth", lambda: shapes.true_pose(m)),
        "routing.route": state.on_route,
        "routing.guidance": lambda m: state.put("guidance", lambda: shapes.guidance(m)),
        "depth.grid": lambda m: state.put("grid", lambda: shapes.grid(m)),
        "depth.obstacles": lambda m: state.put("depth_obstacles", lambda: shapes.obstacles(m)),
        "detection.obstacles": lambda m: state.put("tracks", lambda: shapes.obstacles(m)),
        "guidance.cue": state.on_cue,
        "health": state.on_health,
        "sim.event": state.on_event,
        "camera.preview": state.on_preview,
    }
    for name, handler in handlers.items():
        service.subscribe(registry.topic(name), handler, required=False)

    def on_alive(sample: zenoh.Sample) -> None:
        state.on_alive(registry.service_of_alive_key(str(sample.key_expr)), sample.kind == zenoh.SampleKind.PUT)

    alive = service.bus.session.liveliness().declare_subscriber(
        registry.alive_pattern(service.runtime.rig), on_alive, history=True
    )
    return dashboard, alive


def main(service: Service, settings: Settings) -> None:
    dashboard, alive = wire(service, settings)
    server = WebServer(create_app(dashboard), settings.host, settings.port, settings.tls_cert, settings.tls_key)
    try:
        port = server.start()
    except ListenError as exc:
        alive.undeclare()
        raise StartupError(str(exc)) from None
    scheme = "https" if settings.tls_cert else "http"
    log.info("dashboard at %s://%s:%d/", scheme, settings.host, port)
    service.ready()
    wait_stopped(service.stop)
    dashboard.stop.set()
    server.stop()
    alive.undeclare()
