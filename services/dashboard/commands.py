"""The page's controls as `user.command` messages: the same commands a button or a voice command on the rig sends.
A request is checked whole before anything goes on the bus; a bad one is a CommandError with one line saying why.

    {"kind": "pause"} | {"kind": "resume"} | {"kind": "repeat_last"} | {"kind": "mute_beacon"}
    {"kind": "unmute_beacon"} | {"kind": "set_verbosity", "verbosity": "beeps_only" | "key_phrases" | "all"}
    {"kind": "set_destination", "lat": 43.74, "lon": 7.42} | {"kind": "set_destination", "name": "Place du Casino"}
    {"kind": "set_route_profile", "profile": "cautious"}  (one of routing's profiles, maps/profiles/*.yaml)
"""

from __future__ import annotations

import json
import math
from collections.abc import Collection

from services.dashboard.map_view import DestinationError, MapView
from wayfinder.msgs import audio_pb2

KINDS = {
    "repeat_last": audio_pb2.USER_COMMAND_KIND_REPEAT_LAST,
    "set_verbosity": audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY,
    "mute_beacon": audio_pb2.USER_COMMAND_KIND_MUTE_BEACON,
    "unmute_beacon": audio_pb2.USER_COMMAND_KIND_UNMUTE_BEACON,
    "pause": audio_pb2.USER_COMMAND_KIND_PAUSE,
    "resume": audio_pb2.USER_COMMAND_KIND_RESUME,
    "set_destination": audio_pb2.USER_COMMAND_KIND_SET_DESTINATION,
    "set_route_profile": audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE,
}
VERBOSITIES = {
    "beeps_only": audio_pb2.VERBOSITY_BEEPS_ONLY,
    "key_phrases": audio_pb2.VERBOSITY_KEY_PHRASES,
    "all": audio_pb2.VERBOSITY_ALL,
}
FIELDS = {"set_verbosity": {"verbosity"}, "set_destination": {"lat", "lon", "name"}, "set_route_profile": {"profile"}}
MAX_BODY_BYTES = 4096
MAX_NAME_CHARS = 200


class CommandError(ValueError):
    """A request that sends nothing; `status` is the HTTP status to answer with."""

    def __init__(self, message: str, status: int = 422) -> None:
        super().__init__(message)
        self.status = status


def kind_name(kind: int) -> str:
    """The page's name of a command kind ("pause")."""
    return audio_pb2.UserCommandKind.Name(kind).removeprefix("USER_COMMAND_KIND_").lower()


def parse(
    body: bytes, map_view: MapView | None, near: tuple[float, float] | None, profiles: Collection[str] = ()
) -> audio_pb2.UserCommand:
    """The command a request body asks for; a destination must lie on the map (names found nearest `near`), a route
    profile be one of `profiles`."""
    if len(body) > MAX_BODY_BYTES:
        raise CommandError(f"request of {len(body)} bytes, at most {MAX_BODY_BYTES}", 413)
    try:
        doc = json.loads(body)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CommandError(f"malformed JSON: {exc}", 400) from None
    if not isinstance(doc, dict):
        raise CommandError('expected a JSON object such as {"kind": "pause"}', 400)
    kind = doc.get("kind")
    if kind not in KINDS:
        raise CommandError(f"unknown command {kind!r} (known: {', '.join(KINDS)})")
    extra = set(doc) - {"kind"} - FIELDS.get(kind, set())
    if extra:
        raise CommandError(f"{kind} takes no {', '.join(sorted(extra))}")
    cmd = audio_pb2.UserCommand(kind=KINDS[kind])
    if kind == "set_verbosity":
        verbosity = doc.get("verbosity")
        if verbosity not in VERBOSITIES:
            raise CommandError(f"unknown verbosity {verbosity!r} (known: {', '.join(VERBOSITIES)})")
        cmd.verbosity = VERBOSITIES[verbosity]
    elif kind == "set_destination":
        cmd.argument = _destination(doc, map_view, near)
    elif kind == "set_route_profile":
        profile = doc.get("profile")
        if profile not in profiles:
            raise CommandError(f"unknown route profile {profile!r} (known: {', '.join(profiles) or 'none'})")
        cmd.route_profile = profile
    return cmd


def _destination(doc: dict, map_view: MapView | None, near: tuple[float, float] | None) -> str:
    if map_view is None:
        raise CommandError("no map loaded: a destination cannot be checked", 503)
    try:
        if "name" in doc:
            name = doc["name"]
            if set(doc) & {"lat", "lon"} or not isinstance(name, str) or not name.strip():
                raise CommandError("set_destination takes either a name (text) or lat and lon (numbers)")
            if len(name) > MAX_NAME_CHARS:
                raise CommandError(f"a name of at most {MAX_NAME_CHARS} characters")
            return map_view.named(name, near).argument
        lat, lon = doc.get("lat"), doc.get("lon")
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v) for v in (lat, lon))
        if not numbers:
            raise CommandError("set_destination takes either a name (text) or lat and lon (numbers)")
        return map_view.point(float(lat), float(lon)).argument
    except DestinationError as exc:
        raise CommandError(str(exc)) from None
