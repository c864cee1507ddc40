"""The routing service's state, without the bus: the map and its router, the profiles, the active route and its
follower, and what to do when the user leaves the route. One lock-free object, driven by one thread at a time."""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field
from pathlib import Path

from services.routing.profile import Profile, ProfileError, load_profile
from services.routing.route_result import to_proto
from services.routing.search import Router
from wayfinder.domain.route_follower import Arrived, Event, FollowerError, OffRoute, RouteFollower
from wayfinder.domain.walk_graph import MapError, load_graph
from wayfinder.msgs import navigation_pb2

log = logging.getLogger(__name__)

# The pose's heading is the direction the user walks only while they walk, and only when it is known this well.
WALKING_MPS = 0.5
HEADING_KNOWN_DEG = 30.0


def walking_heading_deg(pose: navigation_pb2.Pose) -> float | None:
    """The direction the user is walking, or None when standing or the heading is not known."""
    known = 0 < pose.heading_accuracy_deg <= HEADING_KNOWN_DEG
    return pose.heading_deg if known and pose.speed_mps >= WALKING_MPS else None


def parse_place(text: str) -> tuple[tuple[float, float] | None, str]:
    """A destination as typed: "lat,lon" gives coordinates, anything else is a name."""
    parts = text.split(",")
    if len(parts) == 2:
        try:
            lat, lon = float(parts[0]), float(parts[1])
        except ValueError:
            return None, text.strip()
        if -90 <= lat <= 90 and -180 <= lon <= 180:
            return (lat, lon), ""
    return None, text.strip()


@dataclass
class Planner:
    map_path: Path
    profile_name: str = ""
    router: Router | None = None
    map_error: str | None = None
    profiles: dict[str, Profile] = field(default_factory=dict)
    route: navigation_pb2.Route | None = None
    follower: RouteFollower | None = None
    destination: tuple[tuple[float, float] | None, str] | None = None  # (point, name) the user asked for
    _ids: itertools.count = field(default_factory=lambda: itertools.count(1))

    def __post_init__(self) -> None:
        try:
            self.router = Router(load_graph(self.map_path))
        except MapError as exc:
            self.map_error = str(exc)

    def profile(self, name: str) -> Profile:
        name = name or self.profile_name
        if name not in self.profiles:
            self.profiles[name] = load_profile(name)
        return self.profiles[name]

    def answer(self, request: navigation_pb2.RouteRequest) -> navigation_pb2.Route:
        """A route for a request; never raises: a missing map or bad profile is a not-found reply saying why."""
        if self.router is None:
            return navigation_pb2.Route(found=False, error=f"no map: {self.map_error}")
        try:
            profile = self.profile(request.profile)
        except ProfileError as exc:
            return navigation_pb2.Route(found=False, error=str(exc))
        origin = (request.origin.latitude_deg, request.origin.longitude_deg)
        has_point = request.HasField("destination") and not request.destination_name
        destination = (request.destination.latitude_deg, request.destination.longitude_deg) if has_point else None
        heading = request.origin_heading_deg if request.HasField("origin_heading_deg") else None
        result = self.router.route(origin, destination, request.destination_name, profile, heading)
        route = to_proto(result, next(self._ids))
        route.profile = profile.name
        return route

    def use_profile(self, name: str) -> str | None:
        """Plan with this profile (a name under maps/profiles/) from now on; a one-line error, and nothing changed,
        for a path or a profile that does not load."""
        if "/" in name or name.endswith((".yaml", ".yml")):
            return f"a route profile by its name under maps/profiles/, not a path: {name!r}"
        try:
            self.profile(name)
        except ProfileError as exc:
            return str(exc)
        self.profile_name = name
        return None

    def go_to(
        self,
        origin: navigation_pb2.LatLon,
        place: tuple[tuple[float, float] | None, str],
        heading_deg: float | None = None,
    ) -> navigation_pb2.Route:
        """Plan from origin (where the user walks toward `heading_deg`, if known) to the place and make it the
        active route (when found)."""
        self.destination = place
        point, name = place
        request = navigation_pb2.RouteRequest(origin=origin, destination_name=name, origin_heading_deg=heading_deg)
        if point is not None:
            request.destination.latitude_deg, request.destination.longitude_deg = point
        return self.activate(self.answer(request))

    def activate(self, route: navigation_pb2.Route) -> navigation_pb2.Route:
        if route.found:
            try:
                self.follower = RouteFollower(route)
                self.route = route
            except FollowerError as exc:  # found but nothing to follow: already there
                log.info("route %d not followed: %s", route.route_id, exc)
                self.follower, self.route = None, route
        return route

    def follow(
        self, pose: navigation_pb2.Pose, stamp_ns: int
    ) -> tuple[navigation_pb2.GuidanceState | None, list[Event], navigation_pb2.Route | None]:
        """The guidance state for a pose, its events, and a new route when leaving the old one made one."""
        if self.follower is None:
            return None, [], None
        state, events = self.follower.update(pose, stamp_ns)
        state.route_id = self.route.route_id
        rerouted = None
        for ev in events:
            if isinstance(ev, OffRoute) and self.destination is not None:
                new = self.go_to(ev.request.origin, self.destination, walking_heading_deg(pose))
                if new.found:
                    rerouted = new
            elif isinstance(ev, Arrived):
                self.destination = None
        return state, events, rerouted
