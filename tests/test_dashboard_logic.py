"""The dashboard's logic without the bus or a server: logins and sessions, command checks, the live state's pushes
and which commands were acted on, the map's drawing and destinations."""

from __future__ import annotations

import gzip
import json

import pytest

from services.dashboard.auth import Auth, LoginRefused, Role
from services.dashboard.commands import CommandError, parse
from services.dashboard.map_view import MapView
from services.dashboard.state import ANSWER_WITHIN_S, Cursor, LiveState
from services.routing.mapbuild import build_map
from tests.helpers import TEST_DATA
from wayfinder.domain.walk_graph import load_graph
from wayfinder.msgs import audio_pb2, navigation_pb2

pytestmark = pytest.mark.unit

SMALL = TEST_DATA / "routing_small.osm"
ON_MAP = (43.73, 7.4210)  # Rue Grimaldi's south sidewalk in the small map
OFF_MAP = (43.75, 7.45)


class Clock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


@pytest.fixture(scope="module")
def map_view(tmp_path_factory) -> MapView:
    return MapView(load_graph(build_map(SMALL, tmp_path_factory.mktemp("maps") / "small.graph.npz").out))


def test_each_password_logs_in_its_role_and_a_wrong_one_nothing():
    auth = Auth("operator-pw", "viewer-pw")
    assert auth.session(auth.login("operator-pw", "a")[0]).role is Role.OPERATOR
    assert auth.session(auth.login("viewer-pw", "a")[0]).role is Role.VIEWER
    with pytest.raises(LoginRefused, match="wrong password"):
        auth.login("operator-p", "a")
    assert auth.session("made-up") is None and auth.session(None) is None


def test_without_a_viewer_password_nobody_logs_in_as_viewer_with_an_empty_one():
    auth = Auth("operator-pw")
    with pytest.raises(LoginRefused):
        auth.login("", "a")


@pytest.mark.parametrize(
    ("operator", "viewer", "words"),
    [
        ("", "", "must be set"),
        ("short", "", "at least 8"),
        ("operator-pw", "viewer", "at least 8"),
        ("same-secret", "same-secret", "must differ"),
    ],
)
def test_a_missing_short_or_shared_password_is_refused(operator, viewer, words):
    with pytest.raises(ValueError, match=words):
        Auth(operator, viewer)


def test_sessions_expire_and_logout_ends_one():
    clock = Clock()
    auth = Auth("operator-pw", session_ttl_s=60, clock=clock)
    token, _ = auth.login("operator-pw", "a")
    other, _ = auth.login("operator-pw", "a")
    clock.t += 59
    assert auth.session(token) is not None
    auth.logout(other)
    assert auth.session(other) is None
    clock.t += 1
    assert auth.session(token) is None


def test_failed_logins_lock_out_the_client_until_the_oldest_ages_out_and_only_that_client():
    clock = Clock()
    auth = Auth("operator-pw", max_failures=3, failure_window_s=60, clock=clock)
    for _ in range(3):
        with pytest.raises(LoginRefused) as wrong:
            auth.login("guess", "10.0.0.9")
        assert wrong.value.retry_after_s is None
        clock.t += 10
    with pytest.raises(LoginRefused, match="too many") as locked:
        auth.login("operator-pw", "10.0.0.9")  # even the right one
    assert locked.value.retry_after_s == pytest.approx(30)
    assert auth.login("operator-pw", "10.0.0.7")  # another client
    clock.t += 30
    assert auth.login("operator-pw", "10.0.0.9")


@pytest.mark.parametrize(
    ("doc", "kind", "field", "value"),
    [
        ({"kind": "pause"}, audio_pb2.USER_COMMAND_KIND_PAUSE, None, None),
        ({"kind": "resume"}, audio_pb2.USER_COMMAND_KIND_RESUME, None, None),
        ({"kind": "repeat_last"}, audio_pb2.USER_COMMAND_KIND_REPEAT_LAST, None, None),
        ({"kind": "mute_beacon"}, audio_pb2.USER_COMMAND_KIND_MUTE_BEACON, None, None),
        ({"kind": "unmute_beacon"}, audio_pb2.USER_COMMAND_KIND_UNMUTE_BEACON, None, None),
        (
            {"kind": "set_verbosity", "verbosity": "all"},
            audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY,
            "verbosity",
            audio_pb2.VERBOSITY_ALL,
        ),
        (
            {"kind": "set_destination", "lat": ON_MAP[0], "lon": ON_MAP[1]},
            audio_pb2.USER_COMMAND_KIND_SET_DESTINATION,
            "argument",
            "43.7300000,7.4210000",
        ),
        (
            {"kind": "set_destination", "name": "rue grimaldi"},
            audio_pb2.USER_COMMAND_KIND_SET_DESTINATION,
            "argument",
            "Rue Grimaldi",
        ),
    ],
)
def test_each_control_is_the_user_command_the_rig_sends(map_view, doc, kind, field, value):
    cmd = parse(json.dumps(doc).encode(), map_view, None)
    assert cmd.kind == kind
    if field:
        assert getattr(cmd, field) == value


@pytest.mark.parametrize(
    ("body", "status", "words"),
    [
        (b"{kind: pause", 400, "malformed JSON"),
        (b"\xff\xfe", 400, "malformed JSON"),
        (b'["pause"]', 400, "JSON object"),
        (b'{"kind": "jump"}', 422, "unknown command 'jump'"),
        (b'{"kind": "pause", "lat": 1}', 422, "pause takes no lat"),
        (b'{"kind": "set_verbosity", "verbosity": "loud"}', 422, "unknown verbosity"),
        (json.dumps({"kind": "set_destination", "lat": OFF_MAP[0], "lon": OFF_MAP[1]}).encode(), 422, "off the map"),
        (b'{"kind": "set_destination", "lat": 91, "lon": 7.42}', 422, "not a position"),
        (b'{"kind": "set_destination", "lat": "43.73", "lon": 7.42}', 422, r"lat and lon \(numbers\)"),
        (b'{"kind": "set_destination", "lat": NaN, "lon": 7.42}', 422, r"lat and lon \(numbers\)"),
        (b'{"kind": "set_destination", "name": "Rue Grimaldy Nord Sud"}', 422, "no street or place named"),
        (b'{"kind": "set_destination", "name": "Rue Grimaldi", "lat": 43.73}', 422, "either a name"),
        (b'{"kind": "set_destination"}', 422, "either a name"),
        (b" " * 5000, 413, "at most"),
    ],
)
def test_a_bad_request_is_an_error_with_a_clear_message(map_view, body, status, words):
    with pytest.raises(CommandError, match=words) as err:
        parse(body, map_view, None)
    assert err.value.status == status


def test_a_destination_without_a_map_cannot_be_checked():
    with pytest.raises(CommandError, match="no map") as err:
        parse(b'{"kind": "set_destination", "name": "x"}', None, None)
    assert err.value.status == 503
    assert parse(b'{"kind": "pause"}', None, None).kind == audio_pb2.USER_COMMAND_KIND_PAUSE


def test_the_search_box_finds_names_by_word_starts(map_view):
    assert map_view.search("grim") == ["Rue Grimaldi"]
    assert map_view.search("  ") == []


def test_the_drawing_holds_every_edge_with_crossings_marked(map_view):
    drawing = json.loads(gzip.decompress(map_view.drawing_gzip()))
    assert len(drawing["lines"]) == map_view.graph.n_edges
    assert {line[0] for line in drawing["lines"]} >= {"", "c", "s"}
    assert all(len(line) % 2 == 1 and len(line) >= 5 for line in drawing["lines"])


def pose(lat: float) -> navigation_pb2.Pose:
    return navigation_pb2.Pose(position=navigation_pb2.LatLon(latitude_deg=lat, longitude_deg=7.42), h_accuracy_m=3)


def test_a_push_holds_only_what_changed_the_newest_of_each_and_every_new_cue():
    state = LiveState()
    assert state.changes(Cursor()) == (None, Cursor())
    for lat in (43.1, 43.2, 43.3):  # a page that was slow sees only the newest
        state.put("pose", lambda lat=lat: {"lat": lat})
    for n in range(3):
        state.on_cue(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text=f"cue {n}"))
    text, cursor = state.changes(Cursor())
    doc = json.loads(text)
    assert doc["pose"] == {"lat": 43.3}
    assert [c["text"] for c in doc["cues"]] == ["cue 0", "cue 1", "cue 2"]
    assert state.changes(cursor) == (None, cursor)
    state.on_cue(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEEP, reason="obstacle front 1.2 m"))
    text, _ = state.changes(cursor)
    assert list(json.loads(text)) == ["cues"] and json.loads(text)["cues"][0]["n"] == 4


def test_a_section_is_made_once_per_version_however_many_pages_ask():
    state, made = LiveState(), []
    state.put("pose", lambda: made.append(1) or {"lat": 1})
    for _ in range(10):
        state.changes(Cursor())
    assert made == [1]


def test_commands_are_marked_acted_on_by_their_answer_and_unanswered_after_a_while():
    clock = Clock()
    state = LiveState(clock=clock)
    pause = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_PAUSE), "operator")
    go = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_DESTINATION, argument="x"), "operator")
    repeat = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_REPEAT_LAST), "operator")
    verbosity = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY), "operator")
    state.on_cue(audio_pb2.Cue(text="bollard ahead", reason="obstacle 3 front 1.4 m"))  # no answer to anything
    assert pause.status == "sent"
    state.on_cue(audio_pb2.Cue(text="paused, hazard warnings stay on", reason="command USER_COMMAND_KIND_PAUSE"))
    state.on_route(navigation_pb2.Route(found=False, error="no walkway within 150 m"))
    state.on_cue(audio_pb2.Cue(text="turn left", reason="repeat: waypoint 2"))
    assert (pause.status, pause.answer) == ("acted", "paused, hazard warnings stay on")
    assert (go.status, go.answer) == ("refused", "no walkway within 150 m")
    assert repeat.status == "acted"
    clock.t += ANSWER_WITHIN_S + 1
    text, _ = state.changes(Cursor())
    shown = {c["id"]: c["status"] for c in json.loads(text)["commands"]}
    assert shown == {pause.id: "acted", go.id: "refused", repeat.id: "acted", verbosity.id: "no answer"}


def test_routings_answer_after_the_wait_still_marks_the_destination_but_guidances_does_not():
    clock = Clock()
    state = LiveState(clock=clock)
    go = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_DESTINATION, argument="x"), "operator")
    pause = state.sent(audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_PAUSE), "operator")
    clock.t += ANSWER_WITHIN_S + 1
    state.changes(Cursor())
    assert (go.status, pause.status) == ("no answer", "no answer")
    # Routing held the destination for an accurate pose; guidance's late words are not taken for an answer.
    state.on_route(navigation_pb2.Route(found=True, route_id=1, length_m=59.0))
    state.on_cue(audio_pb2.Cue(text="paused, hazard warnings stay on", reason="command USER_COMMAND_KIND_PAUSE"))
    assert (go.status, go.answer) == ("acted", "route 1: 59 m")
    assert pause.status == "no answer"


def test_a_route_planned_with_a_profile_answers_the_command_for_that_profile():
    state = LiveState(clock=Clock())
    kind = audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE
    default = state.sent(audio_pb2.UserCommand(kind=kind, route_profile="default"), "operator")
    cautious = state.sent(audio_pb2.UserCommand(kind=kind, route_profile="cautious"), "operator")
    state.on_route(navigation_pb2.Route(found=True, route_id=2, length_m=61.0, profile="cautious"))
    assert (cautious.status, cautious.answer) == ("acted", "route 2 (cautious): 61 m")
    assert (default.status, default.argument) == ("sent", "default")


def test_a_route_profile_must_be_one_routing_has(map_view):
    known = ("cautious", "default")
    cmd = parse(b'{"kind": "set_route_profile", "profile": "cautious"}', map_view, None, known)
    assert (cmd.kind, cmd.route_profile) == (audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE, "cautious")
    for body in (b'{"kind": "set_route_profile"}', b'{"kind": "set_route_profile", "profile": ["cautious"]}'):
        with pytest.raises(CommandError, match="unknown route profile"):
            parse(body, map_view, None, known)
