"""The dashboard's web app (FastAPI): the page, the login, the live state pushed as server-sent events at a bounded
rate, the map, the camera preview and the commands. Thin: the state, the access rules and the command checks are
state.py, auth.py and commands.py; `send` puts a checked command on the bus.

Every /api path but /api/login needs a session (the cookie the login sets, or `Authorization: Bearer <token>`);
POST /api/command needs an operator's. Errors are JSON {"error": "one line"} with a 4xx status."""

from __future__ import annotations

import asyncio
import gzip
import json
import logging
import threading
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path

from fastapi import FastAPI, Request
from fastapi.responses import FileResponse, JSONResponse, Response, StreamingResponse
from fastapi.staticfiles import StaticFiles

from services.dashboard import commands
from services.dashboard.auth import Auth, LoginRefused, Role, Session
from services.dashboard.map_view import MapView
from services.dashboard.state import Cursor, LiveState
from wayfinder.msgs import audio_pb2

log = logging.getLogger(__name__)
STATIC = Path(__file__).parent / "static"
COOKIE = "wf_dashboard"
KEEPALIVE_S = 15.0
MAX_LOGIN_BYTES = 1024


@dataclass
class Dashboard:
    state: LiveState
    auth: Auth
    send: Callable[[audio_pb2.UserCommand], None]
    map_view: MapView | None = None
    map_error: str = ""
    profiles: tuple[str, ...] = ()  # the route profiles routing knows (maps/profiles/*.yaml)
    push_hz: float = 5.0
    secure_cookie: bool = False  # TLS: the cookie only travels encrypted
    count: Callable[[str], None] = lambda kind: None  # an error counter in the service's health
    stop: threading.Event = field(default_factory=threading.Event)  # ends the event streams on shutdown


def _error(status: int, message: str, headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse({"error": message}, status, headers)


def _token(request: Request) -> str | None:
    bearer = request.headers.get("authorization", "")
    return bearer.removeprefix("Bearer ").strip() if bearer.startswith("Bearer ") else request.cookies.get(COOKIE)


def _refused() -> JSONResponse:
    return _error(401, "not logged in, or the session expired: POST /api/login")


def _client(request: Request) -> str:
    return request.client.host if request.client else "unknown"


def create_app(d: Dashboard) -> FastAPI:
    app = FastAPI(title="Wayfinder dashboard", docs_url=None, redoc_url=None, openapi_url=None)
    app.mount("/static", StaticFiles(directory=STATIC), name="static")

    def session_of(request: Request) -> Session | None:
        return d.auth.session(_token(request))

    @app.get("/", include_in_schema=False)
    def page() -> FileResponse:
        return FileResponse(STATIC / "index.html", headers={"Cache-Control": "no-store"})

    @app.get("/healthz")
    def healthz() -> dict:
        return {"ok": True}

    @app.post("/api/login")
    async def login(request: Request) -> Response:
        body = await request.body()
        try:
            doc = json.loads(body) if len(body) <= MAX_LOGIN_BYTES else None
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            return _error(400, f"malformed JSON: {exc}")
        if not isinstance(doc, dict) or not isinstance(doc.get("password"), str):
            return _error(400, 'expected {"password": "..."}')
        client = _client(request)
        try:
            token, session = d.auth.login(doc["password"], client)
        except LoginRefused as exc:
            d.count("login_failed")
            log.warning("failed login from %s: %s", client, exc)
            if exc.retry_after_s is not None:
                return _error(429, str(exc), {"Retry-After": str(max(1, round(exc.retry_after_s)))})
            return _error(401, str(exc))
        log.info("%s logged in from %s", session.role.value, client)
        response = JSONResponse({"role": session.role.value, "token": token, "expires_in_s": d.auth.session_ttl_s})
        response.set_cookie(
            COOKIE,
            token,
            max_age=int(d.auth.session_ttl_s),
            httponly=True,
            samesite="strict",
            secure=d.secure_cookie,
        )
        return response

    @app.post("/api/logout")
    def logout(request: Request) -> Response:
        d.auth.logout(_token(request))
        response = JSONResponse({"ok": True})
        response.delete_cookie(COOKIE)
        return response

    @app.get("/api/me")
    def me(request: Request) -> Response:
        session = session_of(request)
        return _refused() if session is None else JSONResponse({"role": session.role.value})

    @app.get("/api/map")
    def map_drawing(request: Request) -> Response:
        if session_of(request) is None:
            return _refused()
        if d.map_view is None:
            return _error(503, f"no map loaded: {d.map_error}")
        body = d.map_view.drawing_gzip()
        if "gzip" in request.headers.get("accept-encoding", ""):
            return Response(body, media_type="application/json", headers={"Content-Encoding": "gzip"})
        return Response(gzip.decompress(body), media_type="application/json")

    @app.get("/api/places")
    def places(request: Request, q: str = "") -> Response:
        if session_of(request) is None:
            return _refused()
        if d.map_view is None:
            return _error(503, f"no map loaded: {d.map_error}")
        return JSONResponse({"names": d.map_view.search(q[: commands.MAX_NAME_CHARS])})

    @app.get("/api/profiles")
    def profiles(request: Request) -> Response:
        if session_of(request) is None:
            return _refused()
        return JSONResponse({"profiles": list(d.profiles)})

    @app.get("/api/state")
    def state(request: Request) -> Response:
        if session_of(request) is None:
            return _refused()
        text, _ = d.state.changes(Cursor())
        return Response(text or "{}", media_type="application/json")

    @app.get("/api/preview")
    def preview(request: Request) -> Response:
        if session_of(request) is None:
            return _refused()
        image = d.state.preview
        if image is None:
            return _error(404, "no camera preview yet (camera.preview)")
        return Response(image.data, media_type=f"image/{image.format or 'jpeg'}", headers={"Cache-Control": "no-store"})

    @app.get("/api/events")
    def events(request: Request) -> Response:
        if session_of(request) is None:
            return _refused()
        return StreamingResponse(
            _stream(d, request),
            media_type="text/event-stream",
            headers={"Cache-Control": "no-store", "X-Accel-Buffering": "no"},
        )

    @app.post("/api/command")
    async def command(request: Request) -> Response:
        session = session_of(request)
        if session is None:
            return _refused()
        if session.role is not Role.OPERATOR:
            return _error(403, "viewers cannot send commands: log in as the operator")
        pose = d.state.newest("pose")
        near = (pose["lat"], pose["lon"]) if isinstance(pose, dict) else None
        try:
            cmd = commands.parse(await request.body(), d.map_view, near, d.profiles)
        except commands.CommandError as exc:
            d.count("bad_command")
            log.warning("command refused: %s", exc)
            return _error(exc.status, str(exc))
        d.send(cmd)
        sent = d.state.sent(cmd, session.role.value)
        log.info("sent %s %s", commands.kind_name(cmd.kind), sent.argument)
        return JSONResponse(sent.shape(), 202)

    return app


async def _stream(d: Dashboard, request: Request) -> AsyncIterator[str]:
    """The state as it changes, at most push_hz updates a second: each is the newest of every section (latest wins,
    so a slow page skips versions, never queues them) and the cues since the last; ends when the session does."""
    cursor, idle_s, period_s = Cursor(), 0.0, 1.0 / d.push_hz
    while not d.stop.is_set():
        if d.auth.session(_token(request)) is None:
            yield "event: expired\ndata: {}\n\n"
            return
        text, cursor = d.state.changes(cursor)
        if text is not None:
            idle_s = 0.0
            yield f"data: {text}\n\n"
        elif idle_s >= KEEPALIVE_S:
            idle_s = 0.0
            yield ": keep-alive\n\n"
        await asyncio.sleep(period_s)
        idle_s += period_s
