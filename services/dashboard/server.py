"""uvicorn in a thread of the service, stopped with it: the bus threads never wait on a page."""

from __future__ import annotations

import threading
from pathlib import Path

import uvicorn
from fastapi import FastAPI

START_TIMEOUT_S = 10.0


class ListenError(Exception):
    """The server could not listen (address in use, bad certificate); the message is one line."""


class WebServer:
    def __init__(self, app: FastAPI, host: str, port: int, cert: Path | None = None, key: Path | None = None) -> None:
        config = uvicorn.Config(
            app,
            host=host,
            port=port,
            log_config=None,
            access_log=False,
            ssl_certfile=str(cert) if cert else None,
            ssl_keyfile=str(key) if key else None,
            timeout_graceful_shutdown=1,
            lifespan="off",
        )
        self._where = f"{host}:{port}"
        self._server = uvicorn.Server(config)
        self._failure: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="http", daemon=True)

    def _run(self) -> None:
        try:
            self._server.run()
        except BaseException as exc:  # uvicorn exits (SystemExit) when it cannot bind
            self._failure = exc

    def start(self) -> int:
        """Starts serving; returns the port it listens on (the one the system chose for port 0)."""
        self._thread.start()
        while not self._server.started:
            self._thread.join(0.02)
            if not self._thread.is_alive():
                why = f": {self._failure}" if self._failure and str(self._failure) not in ("", "1", "3") else ""
                raise ListenError(f"cannot listen on {self._where}{why} (address in use or not this host's?)")
        return int(self._server.servers[0].sockets[0].getsockname()[1])

    def stop(self) -> None:
        self._server.should_exit = True
        self._thread.join(START_TIMEOUT_S)
