"""What the page shows, kept from the bus: the newest message of each kind (latest wins; turned into JSON only when a
page is sent an update, at most once per version), the cue log, the service table, and the commands sent with
whether they were acted on. Thread-safe: bus handlers put, the web server's pushes read."""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from services.dashboard import shapes
from services.dashboard.commands import kind_name
from wayfinder.msgs import audio_pb2, health_pb2, image_pb2, navigation_pb2, truth_pb2

CUE_LOG = 200  # cues kept for a page that connects; one connected gets every cue
COMMAND_LOG = 20
EVENT_LOG = 50
# A command that no service answered within this long is marked so ("no answer"): guidance answers its own at once.
# Routing holds a destination until a pose within its plan_accuracy_m or for plan_wait_s of the walk (longer on the
# wall's clock when the walk lags a loaded machine's), so its answer may come later and then still marks the command.
ANSWER_WITHIN_S = 10.0


def _dumps(value: object) -> str:
    return json.dumps(value, separators=(",", ":"))


@dataclass
class SentCommand:
    id: int
    kind: int
    argument: str
    role: str
    sent_s: float
    wall_ns: int
    status: str = "sent"  # "sent", "acted", "refused", "no answer"
    answer: str = ""

    def shape(self) -> dict:
        return {
            "id": self.id,
            "kind": kind_name(self.kind),
            "argument": self.argument,
            "role": self.role,
            "wall_ns": self.wall_ns,
            "status": self.status,
            "answer": self.answer,
        }


@dataclass(frozen=True)
class Cursor:
    """What one page has been sent: sections up to `version`, cues up to number `cue`."""

    version: int = 0
    cue: int = 0


@dataclass
class LiveState:
    clock: Callable[[], float] = time.monotonic
    _lock: threading.Lock = field(default_factory=threading.Lock)
    _version: int = 0
    _pending: dict[str, tuple[int, Callable[[], object]]] = field(default_factory=dict)
    _json: dict[str, tuple[int, str]] = field(default_factory=dict)
    _cues: deque[dict] = field(default_factory=lambda: deque(maxlen=CUE_LOG))
    _cue_n: int = 0
    _commands: deque[SentCommand] = field(default_factory=lambda: deque(maxlen=COMMAND_LOG))
    _command_ids: itertools.count = field(default_factory=lambda: itertools.count(1))
    _events: deque[dict] = field(default_factory=lambda: deque(maxlen=EVENT_LOG))
    _alive: dict[str, bool] = field(default_factory=dict)
    _health: dict[str, health_pb2.ServiceHealth] = field(default_factory=dict)
    preview: image_pb2.CompressedImage | None = None

    def put(self, section: str, shape: Callable[[], object]) -> None:
        """The section's newest content, as a function that makes it (called only when a page needs it)."""
        with self._lock:
            self._put(section, shape)

    def _put(self, section: str, shape: Callable[[], object]) -> None:
        self._version += 1
        self._pending[section] = (self._version, shape)

    # -- bus inputs -------------------------------------------------------------------------------
    def on_route(self, msg: navigation_pb2.Route) -> None:
        with self._lock:
            self._put("route", lambda: shapes.route(msg))
            status = "acted" if msg.found else "refused"
            planned = f"route {msg.route_id}" + (f" ({msg.profile})" if msg.profile else "")
            answer = f"{planned}: {msg.length_m:.0f} m" if msg.found else msg.error
            self._answered(lambda c: c.kind == audio_pb2.USER_COMMAND_KIND_SET_DESTINATION, status, answer, late=True)
            self._answered(
                lambda c: c.kind == audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE and c.argument == msg.profile,
                status,
                answer,
                late=True,
            )

    def on_cue(self, msg: audio_pb2.Cue) -> None:
        with self._lock:
            self._cue_n += 1
            self._cues.append(shapes.cue(self._cue_n, msg))
            self._version += 1
            reason = msg.reason
            self._answered(
                lambda c: (
                    reason == f"command {audio_pb2.UserCommandKind.Name(c.kind)}"
                    or (c.kind == audio_pb2.USER_COMMAND_KIND_REPEAT_LAST and reason.startswith("repeat:"))
                ),
                "acted",
                msg.text,
            )

    def on_health(self, msg: health_pb2.ServiceHealth) -> None:
        with self._lock:
            self._health[msg.service] = msg
            self._put_services()

    def on_alive(self, service: str, alive: bool) -> None:
        with self._lock:
            self._alive[service] = alive
            self._put_services()

    def on_event(self, msg: truth_pb2.SimEvent) -> None:
        with self._lock:
            self._events.append(shapes.event(msg))
            events = list(self._events)
            self._put("events", lambda: events)

    def on_preview(self, msg: image_pb2.CompressedImage) -> None:
        with self._lock:
            self.preview = msg
            self._put("preview", lambda: {"seq": msg.header.seq, "width": msg.width_px, "height": msg.height_px})

    def _put_services(self) -> None:
        names = sorted(set(self._alive) | set(self._health))
        rows = [
            {"name": n, "alive": self._alive.get(n, False), **(shapes.health(h) if (h := self._health.get(n)) else {})}
            for n in names
        ]
        self._put("services", lambda: rows)

    # -- commands ---------------------------------------------------------------------------------
    def sent(self, cmd: audio_pb2.UserCommand, role: str) -> SentCommand:
        with self._lock:
            entry = SentCommand(
                next(self._command_ids),
                cmd.kind,
                cmd.argument or cmd.route_profile,
                role,
                self.clock(),
                cmd.header.wall_ns,
            )
            self._commands.append(entry)
            self._put_commands()
            return entry

    def _answered(self, matches: Callable[[SentCommand], bool], status: str, answer: str, late: bool = False) -> None:
        """The oldest command still waiting that this answer is for, marked; `late`: or one already "no answer"."""
        waiting = ("sent", "no answer") if late else ("sent",)
        for c in self._commands:
            if c.status in waiting and matches(c):
                c.status, c.answer = status, answer
                self._put_commands()
                return

    def _put_commands(self) -> None:
        rows = [c.shape() for c in reversed(self._commands)]
        self._put("commands", lambda: rows)

    def _expire_commands(self) -> None:
        now = self.clock()
        late = [c for c in self._commands if c.status == "sent" and now - c.sent_s > ANSWER_WITHIN_S]
        for c in late:
            c.status = "no answer"
        if late:
            self._put_commands()

    def newest(self, section: str) -> object:
        """A section's content now (None if nothing came), for the API and the destination search."""
        with self._lock:
            entry = self._pending.get(section)
        return None if entry is None else entry[1]()

    # -- pushes -----------------------------------------------------------------------------------
    def changes(self, cursor: Cursor) -> tuple[str | None, Cursor]:
        """A JSON object of the sections newer than the cursor ({"cues": [...]} holds only the cues after it), or
        None when nothing changed; and the cursor after it."""
        with self._lock:
            self._expire_commands()
            if self._version <= cursor.version:
                return None, cursor
            due = {s: p for s, p in self._pending.items() if p[0] > cursor.version}
            cues = [c for c in self._cues if c["n"] > cursor.cue]
            after = Cursor(self._version, self._cue_n)
        parts = [f'"{section}":{self._cached(section, version, shape)}' for section, (version, shape) in due.items()]
        if cues:
            parts.append(f'"cues":{_dumps(cues)}')
        return ("{" + ",".join(parts) + "}" if parts else None), after

    def _cached(self, section: str, version: int, shape: Callable[[], object]) -> str:
        """The section as JSON, made once per version however many pages ask."""
        with self._lock:
            cached = self._json.get(section)
        if cached is not None and cached[0] == version:
            return cached[1]
        text = _dumps(shape())
        with self._lock:
            if self._json.get(section, (-1, ""))[0] < version:
                self._json[section] = (version, text)
        return text
