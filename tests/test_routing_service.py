"""The routing service on the bus: routes by query, clear refusals, and a missing map that degrades the service
instead of stopping it."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest
import zenoh

from services.routing.mapbuild import build_map
from tests.helpers import LivelinessWatch, Watch, bus_env, monaco_graph, needs_shared, start, wait_until
from wayfinder import registry
from wayfinder.bus import QueryError, query, zenoh_config
from wayfinder.msgs import audio_pb2, health_pb2, navigation_pb2
from wayfinder.settings import REPO_ROOT, RuntimeSettings

pytestmark = pytest.mark.process

MONACO = REPO_ROOT.parent / "shared" / "data" / "osm" / "monaco.osm.pbf"
CASINO_SQUARE = (43.7394, 7.4276)
STRAIGHT_SIDEWALK = (43.7416925, 7.4281807)


def request(
    origin: tuple[float, float], destination: tuple[float, float] | None = None, name: str = ""
) -> navigation_pb2.RouteRequest:
    req = navigation_pb2.RouteRequest(
        origin=navigation_pb2.LatLon(latitude_deg=origin[0], longitude_deg=origin[1]), destination_name=name
    )
    if destination is not None:
        req.destination.latitude_deg, req.destination.longitude_deg = destination
    return req


def ask(session: zenoh.Session, rig: str, req: navigation_pb2.RouteRequest) -> navigation_pb2.Route:
    replies: list[navigation_pb2.Route] = []

    def answered() -> bool:
        try:
            replies.append(query(session, rig, registry.ROUTE_QUERY, req, timeout_s=1.0))
        except QueryError:
            return False
        return True

    wait_until(answered, 10, "a reply on routing.query")
    return replies[-1]


@needs_shared("osm/monaco.osm.pbf")
def test_routes_by_query_and_clear_refusals(runtime: RuntimeSettings, tmp_path: Path):
    graph = build_map(MONACO, tmp_path / "monaco.graph.npz").out
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        proc = start(["run", "routing", "--set", f"map={graph}"], bus_env(runtime))
        try:
            alive.wait_for("routing", "put", timeout_s=30)
            route = ask(session, runtime.rig, request(STRAIGHT_SIDEWALK, CASINO_SQUARE))
            assert route.found and 300 < route.length_m < 1500 and route.shortest_length_m <= route.length_m + 1e-6
            assert (
                route.waypoints[0].distance_m == 0
                and route.instructions[-1].kind == navigation_pb2.INSTRUCTION_KIND_ARRIVE
            )
            by_name = ask(session, runtime.rig, request(STRAIGHT_SIDEWALK, name="place du casino"))
            assert by_name.found, by_name.error
            far = ask(session, runtime.rig, request(STRAIGHT_SIDEWALK, (43.0, 7.0)))  # at sea
            assert not far.found and far.error.startswith("no route:")
            unknown = ask(session, runtime.rig, request(STRAIGHT_SIDEWALK, name="rue qui n'existe pas"))
            assert not unknown.found and "no street or place named" in unknown.error
            assert proc.poll() is None
        finally:
            proc.terminate()
            proc.communicate(timeout=15)


def test_a_missing_map_degrades_the_service_and_every_reply_says_why(runtime: RuntimeSettings, tmp_path: Path):
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        health = Watch(session, runtime.rig, "routing.route", "routing")
        proc = start(["run", "routing", "--set", f"map={tmp_path / 'nowhere.graph.npz'}"], bus_env(runtime))
        try:
            alive.wait_for("routing", "put", timeout_s=30)
            reply = ask(session, runtime.rig, request(STRAIGHT_SIDEWALK, CASINO_SQUARE))
            assert not reply.found and reply.error.startswith("no map:") and "\n" not in reply.error
            wait_until(lambda: health.health is not None, 5, "the routing service's health")
            assert health.health.state == health_pb2.SERVICE_STATE_DEGRADED and health.health.errors["no_map"] == 1
        finally:
            proc.terminate()
            out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0 and "no map" in out


def pose_at(lat_lon: tuple[float, float], accuracy_m: float) -> navigation_pb2.Pose:
    pose = navigation_pb2.Pose(h_accuracy_m=accuracy_m)
    pose.position.latitude_deg, pose.position.longitude_deg = lat_lon
    return pose


@needs_shared("osm/monaco.osm.pbf")
def test_the_destination_waits_for_an_accurate_position_but_not_forever(runtime: RuntimeSettings, tmp_path: Path):
    graph = build_map(MONACO, tmp_path / "monaco.graph.npz").out
    destination = f"--set=destination={CASINO_SQUARE[0]},{CASINO_SQUARE[1]}"
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        routes = Watch(session, runtime.rig, "routing.route", "routing")
        poses = session.declare_publisher(registry.topic("localization.pose").key(runtime.rig))
        procs = [
            start(
                ["run", "routing", "--set", f"map={graph}", destination, "--set", "plan_wait_s=300"], bus_env(runtime)
            )
        ]
        try:
            alive.wait_for("routing", "put", timeout_s=30)
            for _ in range(20):  # 2 s of a cold start's poses, 13 m off: no route from those
                poses.put(pose_at(STRAIGHT_SIDEWALK, 13.0).SerializeToString())
                threading.Event().wait(0.1)
            assert routes.count() == 0
            wait_until(
                lambda: poses.put(pose_at(STRAIGHT_SIDEWALK, 4.0).SerializeToString()) or routes.count() > 0,
                10,
                "a route once the position is accurate",
            )
            assert routes.items[0].found
            procs[0].terminate()
            procs[0].communicate(timeout=15)
            # A position that never gets better: planned from it after plan_wait_s, not never.
            alive.wait_for("routing", "delete", timeout_s=15)
            procs[0] = start(
                ["run", "routing", "--set", f"map={graph}", destination, "--set", "plan_wait_s=1"], bus_env(runtime)
            )
            alive.wait_for("routing", "put", count=2, timeout_s=30)
            wait_until(
                lambda: poses.put(pose_at(STRAIGHT_SIDEWALK, 13.0).SerializeToString()) or routes.count() > 1,
                10,
                "a route from the poor position after the wait",
            )
            assert routes.items[1].found
        finally:
            procs[0].terminate()
            procs[0].communicate(timeout=15)


@needs_shared("osm/monaco.osm.pbf")
def test_a_route_profile_command_replans_the_active_route_and_an_unknown_one_changes_nothing(
    runtime: RuntimeSettings,
):
    destination = f"--set=destination={CASINO_SQUARE[0]},{CASINO_SQUARE[1]}"
    args = ["run", "routing", "--set", f"map={monaco_graph()}", destination, "--set", "plan_wait_s=0"]
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        routes = Watch(session, runtime.rig, "routing.route", "routing")
        poses = session.declare_publisher(registry.topic("localization.pose").key(runtime.rig))
        commands = session.declare_publisher(registry.topic("user.command").key(runtime.rig))
        proc = start(args, bus_env(runtime))

        def route_after(n: int, what: str) -> navigation_pb2.Route:
            wait_until(
                lambda: poses.put(pose_at(STRAIGHT_SIDEWALK, 4.0).SerializeToString()) or routes.count() > n, 10, what
            )
            return routes.snapshot()[n]

        def profile(name: str) -> None:
            cmd = audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE, route_profile=name)
            commands.put(cmd.SerializeToString())

        try:
            alive.wait_for("routing", "put", timeout_s=30)
            first = route_after(0, "the destination's route")
            profile("no-such-profile")
            profile(str(REPO_ROOT / "maps" / "profiles" / "cautious.yaml"))  # a name, not a path, from a command
            wait_until(lambda: routes.health is not None and routes.health.errors["bad_profile"] == 2, 5, "bad_profile")
            profile("cautious")
            second = route_after(1, "the route replanned with the cautious profile")
            assert (first.profile, second.profile) == ("default", "cautious")
            assert second.found and second.route_id > first.route_id
            assert second.cost > first.cost  # every penalty at least the default's, and crossings on the way
            assert routes.count() == 2  # the refused profiles replanned nothing
        finally:
            proc.terminate()
            proc.communicate(timeout=15)
