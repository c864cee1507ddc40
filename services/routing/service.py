"""The routing service: routes on request (a zenoh queryable) and to the user's destination, then follows the
active one: bearing and distance to the next waypoint, the next instruction, off-route and re-routing."""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Annotated

from pydantic import Field

from services.routing.planner import Planner, parse_place, walking_heading_deg
from services.routing.profile import ProfileError, load_profile
from wayfinder import registry
from wayfinder.domain.route_follower import OffRoute
from wayfinder.msgs import audio_pb2, navigation_pb2
from wayfinder.service import Service, wait_stopped
from wayfinder.settings import REPO_ROOT, StrictModel, loads_with

log = logging.getLogger(__name__)


class Settings(StrictModel):
    map: Path = REPO_ROOT / "maps" / "monaco.graph.npz"  # `wayfinder map build FILE.osm.pbf` writes it
    # Under maps/profiles/ or a YAML path; empty: default.
    profile: Annotated[str, loads_with(load_profile, ProfileError)] = ""
    destination: str = ""  # "lat,lon" or a place name, routed from the first pose; empty: wait for a command
    guidance_hz: float = Field(5.0, gt=0, le=20)
    # The destination is planned from the first pose this accurate, or from whatever comes after plan_wait_s: a
    # cold start's first fix 13 m off put crossing_car_left's walker (seed 3) on a 260 m route starting "turn around".
    plan_accuracy_m: float = Field(10.0, gt=0, le=100)
    plan_wait_s: float = Field(20.0, ge=0, le=300)


def main(service: Service, settings: Settings) -> None:
    planner = Planner(settings.map, settings.profile)
    if planner.map_error:
        log.error("no map, routes cannot be planned: %s", planner.map_error)
        service.condition("map", planner.map_error)
        service.errors.add("no_map")
    lock = threading.Lock()  # the router reuses one search workspace
    route_pub = service.publisher(registry.topic("routing.route"))
    state_pub = service.publisher(registry.topic("routing.guidance"))
    query_ms = service.latency("route_ms")
    pending = [parse_place(settings.destination)] if settings.destination else []
    last_state_ns = 0
    first_pose_ns: int | None = None

    def publish_route(route: navigation_pb2.Route, why: str) -> None:
        if route.found:
            log.info(
                "route %d (%s): %.0f m (shortest %.0f m), %d instructions",
                route.route_id,
                why,
                route.length_m,
                route.shortest_length_m,
                len(route.instructions),
            )
        else:
            service.errors.add("no_route")
            log.warning("no route (%s): %s", why, route.error)
        route_pub.put(route, valid=route.found)

    def on_query(request: navigation_pb2.RouteRequest) -> navigation_pb2.Route:
        started = time.perf_counter()
        with lock:
            reply = planner.answer(request)
        query_ms.observe_ms((time.perf_counter() - started) * 1e3)
        return reply

    def on_pose(pose: navigation_pb2.Pose) -> None:
        nonlocal last_state_ns, first_pose_ns
        now = service.clock.now_ns()
        first_pose_ns = now if first_pose_ns is None else first_pose_ns
        accurate = 0 < pose.h_accuracy_m <= settings.plan_accuracy_m
        waited = now - first_pose_ns >= settings.plan_wait_s * 1e9
        with lock:
            if pending and (accurate or waited):
                why = "destination" if accurate else f"destination, position only +-{pose.h_accuracy_m:.0f} m"
                publish_route(planner.go_to(pose.position, pending.pop(), walking_heading_deg(pose)), why)
            state, events, rerouted = planner.follow(pose, now)
        if rerouted is not None:
            publish_route(rerouted, "off route")
        if any(isinstance(ev, OffRoute) for ev in events):
            service.errors.add("off_route")
        if state is not None and (now - last_state_ns >= 1e9 / settings.guidance_hz or events):
            last_state_ns = now
            state_pub.put(state, valid=pose.header.valid)

    def on_command(cmd: audio_pb2.UserCommand) -> None:
        if cmd.kind == audio_pb2.USER_COMMAND_KIND_SET_DESTINATION:
            with lock:
                pending[:] = [parse_place(cmd.argument)]
        elif cmd.kind == audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE:
            with lock:
                error = planner.use_profile(cmd.route_profile)
                if error is None and not pending and planner.destination is not None:
                    pending[:] = [planner.destination]  # replanned from the next pose
            if error is not None:
                log.warning("route profile not changed: %s", error)
                service.errors.add("bad_profile")
            else:
                log.info("route profile %s", cmd.route_profile or "default")

    service.queryable(registry.ROUTE_QUERY, on_query)
    service.subscribe(registry.topic("localization.pose"), on_pose)
    service.subscribe(registry.topic("user.command"), on_command, required=False)
    service.ready()
    wait_stopped(service.stop)
