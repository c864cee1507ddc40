"""The walker's world, built from an OpenStreetMap extract around a scenario's walk.

Roads become asphalt 12 cm below the sidewalks that line them (unless tagged without one), footways
and pedestrian streets become pedestrian surface, crossings are road-level areas where stepping down is
safe, buildings become walls. The scenario's obstacles are placed relative to the planned walk.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import networkx as nx
import numpy as np
import osmium
import shapely
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import substring, unary_union

from services.sim.scenario import Scenario
from wayfinder.domain.geo import LocalFrame
from wayfinder.msgs import truth_pb2

KERB_HEIGHT_M = 0.12
ROAD_TYPES = {
    "primary",
    "secondary",
    "tertiary",
    "residential",
    "unclassified",
    "service",
    "living_street",
    "primary_link",
    "secondary_link",
    "tertiary_link",
    "trunk",
    "trunk_link",
}
FOOT_TYPES = {"footway", "pedestrian", "path", "steps", "cycleway", "track", "bridleway"}
NOT_WALKABLE = {"motorway", "motorway_link", "construction", "raceway", "proposed", "escape", "trunk", "trunk_link"}
NO_SIDEWALK = {"no", "none", "separate"}
MARGIN_M = 60.0
SIDEWALK_WIDTH_M = 2.2
LANE_WIDTH_M = 3.2
CROSSING_RADIUS_M = 2.5
ZEBRA_WIDTH_M = 4.0
WALK_CLEARANCE_M = 1.3


@dataclass
class Way:
    osm_id: int
    tags: dict[str, str]
    line: LineString
    node_ids: list[int]

    @property
    def highway(self) -> str:
        return self.tags.get("highway", "")

    @property
    def half_width_m(self) -> float:
        width = _float(self.tags.get("width"))
        if width:
            return width / 2
        if self.highway in FOOT_TYPES:
            return 3.0 if self.highway == "pedestrian" else 1.2
        lanes = _float(self.tags.get("lanes")) or (1 if self.tags.get("oneway") == "yes" else 2)
        return lanes * LANE_WIDTH_M / 2

    @property
    def has_sidewalk(self) -> bool:
        side = self.tags.get("sidewalk", self.tags.get("sidewalk:both", ""))
        return self.highway in ROAD_TYPES and self.highway != "service" and side not in NO_SIDEWALK


def _float(text: str | None) -> float | None:
    try:
        return float(str(text).split()[0]) if text else None
    except ValueError:
        return None


# The simulator reads OSM itself, on purpose, and plans its walk on its own graph (_walk_graph, _plan):
# it is the truth the system under test is scored against, so it shares no code with services/routing
# (osm_reader.py, osm_tags.py, the planner). A bug there must show up as a wrong route in the evaluation,
# not be copied into the world the route is checked against.
class _Reader(osmium.SimpleHandler):
    def __init__(self, frame: LocalFrame, box: tuple[float, float, float, float]) -> None:
        super().__init__()
        self.frame, self.box = frame, box
        self.ways: list[Way] = []
        self.buildings: list[tuple[Polygon, float]] = []
        self.crossings: list[Point] = []
        self.node_xy: dict[int, tuple[float, float]] = {}

    def _inside(self, xy: tuple[float, float]) -> bool:
        x0, y0, x1, y1 = self.box
        return x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1

    def node(self, n: osmium.osm.Node) -> None:
        if n.tags.get("highway") == "crossing" or n.tags.get("crossing"):
            xy = self.frame.to_xy(n.location.lat, n.location.lon)
            if self._inside(xy):
                self.crossings.append(Point(xy))

    def way(self, w: osmium.osm.Way) -> None:
        tags = w.tags
        if "highway" not in tags and "building" not in tags:
            return
        try:
            pts = [(nd.ref, self.frame.to_xy(nd.lat, nd.lon)) for nd in w.nodes]
        except osmium.InvalidLocationError:
            return
        if len(pts) < 2 or not any(self._inside(xy) for _, xy in pts):
            return
        if "building" in tags:
            if len(pts) >= 4:
                poly = Polygon([xy for _, xy in pts])
                if poly.is_valid and poly.area > 2:
                    levels = _float(tags.get("building:levels")) or 3
                    self.buildings.append((poly, _float(tags.get("height")) or 3.0 * levels))
            return
        underground = tags.get("tunnel") not in (None, "no") or (
            tags.get("layer", "0").lstrip("-").isdigit() and int(tags.get("layer", "0")) < 0
        )
        if (
            tags.get("access") in ("no", "private")
            or tags.get("highway") in NOT_WALKABLE
            or tags.get("area") == "yes"
            or underground
        ):
            return
        for ref, xy in pts:
            self.node_xy[ref] = xy
        self.ways.append(Way(w.id, dict(tags), LineString([xy for _, xy in pts]), [ref for ref, _ in pts]))


@dataclass
class Thing:
    """A static or moving object of the world; footprint centre, size, vertical extent."""

    id: int
    true_class: int
    name: str
    x_m: float
    y_m: float
    length_m: float
    width_m: float
    bottom_m: float
    top_m: float
    yaw_deg: float = 0.0
    shape: str = "box"  # or "cylinder" (length = diameter)
    velocity: tuple[float, float] = (0.0, 0.0)  # over ground now, local frame (east, north)
    start_s: float = 0.0
    travel_m: float = math.inf
    moving: bool = False
    yields: bool = False  # steps aside for the walker, as most passers-by do for a cane user
    speed_mps: float = 0.0
    course: LineString | None = None  # the line a moving thing follows from its start, at speed_mps
    shift: tuple[float, float] = (0.0, 0.0)  # how far it has stepped aside off its course
    after_walked_m: float | None = None  # it starts delay_s after the walker has come this far along the walk
    delay_s: float = 0.0

    def beside(self, distance_m: float) -> tuple[float, float]:
        """A point `distance_m` to the thing's side (along its width axis)."""
        yaw = math.radians(self.yaw_deg)
        return self.x_m - math.sin(yaw) * distance_m, self.y_m + math.cos(yaw) * distance_m

    def footprint(self) -> Polygon:
        if self.shape == "cylinder":
            return Point(self.x_m, self.y_m).buffer(self.length_m / 2, quad_segs=8)
        c, s = math.cos(math.radians(self.yaw_deg)), math.sin(math.radians(self.yaw_deg))
        hl, hw = self.length_m / 2, self.width_m / 2
        corners = [
            (self.x_m + c * dx - s * dy, self.y_m + s * dx + c * dy)
            for dx, dy in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))
        ]
        return Polygon(corners)

    def present(self, t_s: float) -> bool:
        if not self.moving:
            return True
        return t_s >= self.start_s and self.speed_mps * (t_s - self.start_s) <= self.travel_m

    def arm(self, t_s: float, walked_m: float) -> None:
        """Set off the thing that waits for the walker to come `after_walked_m` along the walk."""
        if self.after_walked_m is not None and math.isinf(self.start_s) and walked_m >= self.after_walked_m:
            self.start_s = t_s + self.delay_s

    def advance(self, t_s: float, walker_xy: tuple[float, float] | None = None, dt_s: float = 0.0) -> None:
        """Move to where the course puts it at `t_s` (plus its steps aside); `velocity` is its motion now."""
        if not self.moving or self.course is None:
            return
        travelled = self.speed_mps * max(0.0, t_s - self.start_s)
        fwd = _direction(self.course, travelled)
        aside = np.zeros(2)
        if self.yields and walker_xy is not None and self.present(t_s) and dt_s > 0:
            aside = self._yield(walker_xy, fwd) * YIELD_SPEED_MPS
            self.shift = (self.shift[0] + aside[0] * dt_s, self.shift[1] + aside[1] * dt_s)
        p = self.course.interpolate(travelled)
        self.x_m, self.y_m = p.x + self.shift[0], p.y + self.shift[1]
        moving = self.speed_mps * fwd + aside if t_s >= self.start_s else np.zeros(2)
        self.velocity = (float(moving[0]), float(moving[1]))
        if self.speed_mps > 0:
            self.yaw_deg = math.degrees(math.atan2(fwd[1], fwd[0]))

    def _yield(self, walker_xy: tuple[float, float], fwd: np.ndarray) -> np.ndarray:
        """The unit sideways direction it steps in to let the walker by (zero when not in its way)."""
        if self.speed_mps < 1e-6:
            return np.zeros(2)
        rel = np.array(walker_xy) - np.array([self.x_m, self.y_m])
        right = np.array([fwd[1], -fwd[0]])
        ahead, side = float(rel @ fwd), float(rel @ right)
        if 0 < ahead < YIELD_AHEAD_M and abs(side) < YIELD_LATERAL_M:
            return right * (-1.0 if side > 0 else 1.0)
        return np.zeros(2)


def _direction(line: LineString, along_m: float) -> np.ndarray:
    """Unit direction of `line` at `along_m` (its last segment's beyond the end)."""
    end = min(max(along_m, 0.0), line.length)
    a, b = line.interpolate(max(end - 0.5, 0.0)), line.interpolate(min(end + 0.5, line.length))
    d = np.array([b.x - a.x, b.y - a.y])
    n = float(np.linalg.norm(d))
    return d / n if n > 1e-9 else np.array([1.0, 0.0])


# Default sizes: (class, shape, length, width, bottom, top, camvid label name)
KINDS: dict[str, tuple[int, str, float, float, float, float]] = {
    "pole": (truth_pb2.TRUE_CLASS_POLE, "cylinder", 0.10, 0.10, 0.0, 3.0),
    "bollard": (truth_pb2.TRUE_CLASS_BOLLARD, "cylinder", 0.20, 0.20, 0.0, 0.9),
    "tree": (truth_pb2.TRUE_CLASS_TREE, "cylinder", 0.35, 0.35, 0.0, 4.0),
    "bench": (truth_pb2.TRUE_CLASS_BENCH, "box", 1.6, 0.55, 0.0, 0.85),
    "bin": (truth_pb2.TRUE_CLASS_BIN, "cylinder", 0.55, 0.55, 0.0, 1.0),
    "parked_car": (truth_pb2.TRUE_CLASS_PARKED_CAR, "box", 4.4, 1.8, -KERB_HEIGHT_M, 1.45),
    "sign_board": (truth_pb2.TRUE_CLASS_SIGN_BOARD, "box", 0.08, 1.0, 1.45, 2.1),
    "branch": (truth_pb2.TRUE_CLASS_BRANCH, "box", 0.25, 1.6, 1.5, 1.75),
    "drop_off": (truth_pb2.TRUE_CLASS_DROP_OFF, "box", 1.5, 1.5, -0.3, 0.0),
    "pedestrian": (truth_pb2.TRUE_CLASS_PEDESTRIAN, "box", 0.35, 0.55, 0.0, 1.75),
    "car": (truth_pb2.TRUE_CLASS_CAR, "box", 4.4, 1.8, -KERB_HEIGHT_M, 1.5),
    "bicycle": (truth_pb2.TRUE_CLASS_BICYCLE, "box", 1.8, 0.6, -KERB_HEIGHT_M, 1.65),
}
HEAD_LEVEL_M = 1.2
# What holds up a sign board or a branch stands beside it, as solid as any pole: (kind, class, diameter, gap to
# the held thing's side, top; None: the held thing's top).
SUPPORTS: dict[str, tuple[str, int, float, float, float | None]] = {
    "sign_board": ("post", truth_pb2.TRUE_CLASS_POLE, 0.06, 0.05, None),
    "branch": ("trunk", truth_pb2.TRUE_CLASS_TREE, 0.30, 0.15, 3.0),
}
YIELD_AHEAD_M, YIELD_LATERAL_M, YIELD_SPEED_MPS = 3.5, 0.9, 0.8


@dataclass
class Walk:
    """The walk the virtual walker plans to take: a polyline on pedestrian surfaces."""

    line: LineString

    @property
    def length_m(self) -> float:
        return self.line.length

    def point(self, along_m: float) -> tuple[float, float]:
        p = self.line.interpolate(min(max(along_m, 0.0), self.line.length))
        return p.x, p.y

    def frame_at(self, along_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Unit forward and right vectors of the walk at `along_m`."""
        a = np.array(self.point(along_m - 0.5))
        b = np.array(self.point(along_m + 0.5))
        fwd = (b - a) / max(np.linalg.norm(b - a), 1e-9)
        return fwd, np.array([fwd[1], -fwd[0]])

    def project(self, x: float, y: float) -> float:
        return self.line.project(Point(x, y))


@dataclass
class World:
    frame: LocalFrame
    roads: list[Way]
    footways: list[Way]
    buildings: list[tuple[Polygon, float]]
    road_area: shapely.Geometry
    sidewalk_area: shapely.Geometry
    foot_area: shapely.Geometry
    crossing_area: shapely.Geometry
    drop_area: shapely.Geometry
    walk: Walk
    things: list[Thing] = field(default_factory=list)

    def surface(self, x: float, y: float) -> str:
        p = Point(x, y)
        if self.drop_area.contains(p):
            return "drop"
        if any(poly.contains(p) for poly, _ in self.buildings):
            return "building"
        if self.crossing_area.contains(p):
            return "crossing"
        if self.foot_area.contains(p):
            return "footway"
        if self.sidewalk_area.contains(p):
            return "sidewalk"
        if self.road_area.contains(p):
            return "road"
        return "ground"

    def ground_z(self, x: float, y: float) -> float:
        s = self.surface(x, y)
        if s == "drop":
            p = Point(x, y)
            return min(
                (t.bottom_m for t in self.things if t.name == "drop_off" and t.footprint().contains(p)), default=0.0
            )
        return -KERB_HEIGHT_M if s in ("road", "crossing") else 0.0

    def wall_distance_m(self, x: float, y: float) -> float:
        p = Point(x, y)
        return min((poly.exterior.distance(p) for poly, _ in self.buildings), default=math.inf)


PEDESTRIAN_SURFACES = {"sidewalk", "crossing", "footway"}
# Where a pedestrian belongs, for the share of time on pedestrian surfaces: the mapped ones, "ground" (paving at the
# sidewalk's level outside the mapped polygons: a forecourt, the sidewalk's width to a facade; the scene lays it as
# pavement, so neither a camera nor the map tells it from sidewalk) and "drop" (a scenario's drop-off, placed on the
# walk: a step down in the sidewalk). The walker itself keeps to the mapped ones where it can.
PEDESTRIAN_REALM = PEDESTRIAN_SURFACES | {"ground", "drop"}


def _walk_graph(ways: list[Way], node_xy: dict[int, tuple[float, float]]) -> nx.Graph:
    g = nx.Graph()
    for way in ways:
        for a, b in zip(way.node_ids, way.node_ids[1:], strict=False):
            length = math.dist(node_xy[a], node_xy[b])
            g.add_edge(a, b, weight=length, way=way)
    return g


def _nearest_node(g: nx.Graph, node_xy: dict[int, tuple[float, float]], xy: tuple[float, float]) -> int:
    ids = list(g.nodes)
    pts = np.array([node_xy[i] for i in ids])
    return ids[int(np.argmin(np.hypot(pts[:, 0] - xy[0], pts[:, 1] - xy[1])))]


def _leg_line(g: nx.Graph, node_xy, a: tuple[float, float], b: tuple[float, float], side: float) -> LineString:
    """Shortest walk from a to b over the graph; stretches along roads shifted onto the sidewalk."""
    nodes = nx.shortest_path(g, _nearest_node(g, node_xy, a), _nearest_node(g, node_xy, b), weight="weight")
    coords: list[tuple[float, float]] = []
    run: list[int] = []

    def flush() -> None:
        if len(run) < 2:
            return
        way = g.edges[run[0], run[1]]["way"]
        line = LineString([node_xy[n] for n in run])
        if way.highway in ROAD_TYPES:
            line = line.offset_curve(side * (way.half_width_m + SIDEWALK_WIDTH_M / 2))
        coords.extend(line.coords)

    for u, v in itertools.pairwise(nodes):
        on_road = g.edges[u, v]["way"].highway in ROAD_TYPES
        if len(run) >= 2 and (g.edges[run[-2], run[-1]]["way"].highway in ROAD_TYPES) != on_road:
            flush()
            run = [run[-1]]
        run = run or [u]
        run.append(v)
    flush()
    line = LineString(coords) if len(coords) >= 2 else LineString([a, b])
    return substring(line, line.project(Point(a)), line.project(Point(b)))


def _plan(g: nx.Graph, node_xy, stops: list[tuple[float, float]], crossings: list[bool], keep_side: str) -> Walk:
    """The walk through `stops`; at a stop flagged in `crossings` the walker crosses to the other side."""
    side = -1.0 if keep_side == "right" else 1.0  # shapely offsets positive to the left
    coords: list[tuple[float, float]] = []
    for i, (a, b) in enumerate(itertools.pairwise(stops)):
        if i > 0 and crossings[i]:
            side = -side
        coords.extend(_leg_line(g, node_xy, a, b, side).coords)
    deduped = [c for i, c in enumerate(coords) if i == 0 or math.dist(c, coords[i - 1]) > 0.05]
    return Walk(LineString(deduped))


def build(scenario: Scenario) -> World:
    frame = LocalFrame(scenario.start.lat, scenario.start.lon)
    stops = [scenario.start, *scenario.via, scenario.destination]
    points = [frame.to_xy(p.lat, p.lon) for p in stops]
    crossings = [getattr(p, "cross", False) for p in stops]
    xs, ys = [p[0] for p in points], [p[1] for p in points]
    box = (min(xs) - MARGIN_M, min(ys) - MARGIN_M, max(xs) + MARGIN_M, max(ys) + MARGIN_M)
    reader = _Reader(frame, box)
    reader.apply_file(str(scenario.map_path), locations=True)
    roads = [w for w in reader.ways if w.highway in ROAD_TYPES]
    footways = [w for w in reader.ways if w.highway not in ROAD_TYPES]
    walk = _plan(_walk_graph(reader.ways, reader.node_xy), reader.node_xy, points, crossings, scenario.keep_side)

    road_area = (
        unary_union([w.line.buffer(w.half_width_m, cap_style="flat") for w in roads] + _junctions(roads))
        if roads
        else Polygon()
    )
    buildings = _buildings_clear_of(
        reader.buildings, walk.line.buffer(MARGIN_M), road_area.union(walk.line.buffer(WALK_CLEARANCE_M))
    )
    building_area = unary_union([poly for poly, _ in buildings]) if buildings else Polygon()
    kerbed = unary_union([w.line.buffer(w.half_width_m + SIDEWALK_WIDTH_M) for w in roads if w.has_sidewalk])
    foot_area = unary_union([w.line.buffer(w.half_width_m) for w in footways if w.highway != "steps"])
    crossing_ways = [w.line.buffer(1.5) for w in footways if w.tags.get("footway") == "crossing"]
    crossing_area = unary_union([_zebra(p, roads) for p in reader.crossings] + crossing_ways)
    crossing_area = crossing_area.intersection(road_area)
    foot_area = foot_area.difference(road_area).difference(building_area)
    sidewalk_area = kerbed.difference(road_area).difference(building_area)
    world = World(
        frame, roads, footways, buildings, road_area, sidewalk_area, foot_area, crossing_area, Polygon(), walk
    )
    _place(world, scenario)
    return world


def _junctions(roads: list[Way]) -> list[Polygon]:
    """Discs where road ways meet, as wide as the narrowest of them: flat-capped buffers of two ways meeting at an
    angle leave a wedge out of the road on the outside of the bend."""
    discs = []
    for way in roads:
        for end in (Point(way.line.coords[0]), Point(way.line.coords[-1])):
            meeting = [o for o in roads if o is not way and o.line.distance(end) < 0.5]
            if meeting:
                discs.append(end.buffer(min(o.half_width_m for o in [way, *meeting])))
    return discs


def _zebra(node: Point, roads: list[Way]) -> shapely.Geometry:
    """A marked crossing at an OSM crossing node: the road's full width, ZEBRA_WIDTH_M along it."""
    road = min(roads, key=lambda w: w.line.distance(node), default=None)
    if road is None or road.line.distance(node) > 1.0:
        return node.buffer(CROSSING_RADIUS_M)
    s = road.line.project(node)
    a, b = road.line.interpolate(max(s - 1, 0)), road.line.interpolate(min(s + 1, road.line.length))
    direction = np.array([b.x - a.x, b.y - a.y])
    direction /= max(np.linalg.norm(direction), 1e-9)
    across = np.array([-direction[1], direction[0]]) * (road.half_width_m + 0.5)
    along = direction * ZEBRA_WIDTH_M / 2
    c = np.array([node.x, node.y])
    return Polygon([c - along - across, c + along - across, c + along + across, c - along + across])


def _buildings_clear_of(
    buildings: list[tuple[Polygon, float]], near: shapely.Geometry, keep_clear: shapely.Geometry
) -> list[tuple[Polygon, float]]:
    """Buildings near the walk, cut back where the map puts them on the road or the walked sidewalk
    (OSM roads and buildings are each a metre or two off; the sidewalk in front of a wall is real)."""
    out = []
    for poly, height in buildings:
        if not poly.intersects(near):
            continue
        cut = poly.difference(keep_clear)
        for part in getattr(cut, "geoms", [cut]):
            if isinstance(part, Polygon) and part.area > 2:
                out.append((part, height))
    return out


def _place(world: World, scenario: Scenario) -> None:
    walk = world.walk
    drops = []
    for i, ob in enumerate(scenario.obstacles, start=1):
        cls, shape, length, width, bottom, top = KINDS[ob.kind]
        fwd, right = walk.frame_at(ob.along_m)
        x, y = np.array(walk.point(ob.along_m)) + ob.offset_m * right
        yaw = math.degrees(math.atan2(fwd[1], fwd[0]))
        height = ob.height_m
        bottom = ob.bottom_m if ob.bottom_m is not None else bottom
        top = bottom + height if height else top
        if ob.kind == "drop_off" and height:  # a drop-off's height is its depth below the sidewalk
            bottom, top = -height, 0.0
        thing = Thing(
            i, cls, ob.kind, float(x), float(y), ob.length_m or length, ob.width_m or width, bottom, top, yaw, shape
        )
        world.things.append(thing)
        if ob.kind == "drop_off":
            drops.append(thing.footprint())
    world.drop_area = unary_union(drops) if drops else Polygon()
    for held in [t for t in world.things if t.name in SUPPORTS]:
        kind, cls, diameter, gap, top = SUPPORTS[held.name]
        x, y = held.beside(held.width_m / 2 + gap)
        world.things.append(
            Thing(
                len(world.things) + 1,
                cls,
                kind,
                x,
                y,
                diameter,
                diameter,
                0.0,
                held.top_m if top is None else top,
                0.0,
                "cylinder",
            )
        )
    first = len(world.things) + 1
    for j, ag in enumerate(scenario.agents):
        cls, shape, length, width, bottom, top = KINDS[ag.kind]
        fwd, right = walk.frame_at(ag.along_m)
        start = np.array(walk.point(ag.along_m)) + ag.offset_m * right
        velocity = ag.velocity_mps[0] * fwd + ag.velocity_mps[1] * right
        speed = float(np.linalg.norm(velocity))
        if ag.follow_road and world.roads and speed > 1e-9:
            course = _lane_course(world.roads, start, velocity, ag.travel_m)
        else:
            heading = velocity / speed if speed > 1e-9 else np.array([1.0, 0.0])
            course = LineString([start, start + heading * max(ag.travel_m, 1.0)])
        thing = Thing(
            first + j,
            cls,
            ag.kind,
            float(start[0]),
            float(start[1]),
            length,
            width,
            bottom,
            top,
            math.degrees(math.atan2(velocity[1], velocity[0])),
            shape,
            start_s=ag.start_s if ag.after_walked_m is None else math.inf,
            after_walked_m=ag.after_walked_m,
            delay_s=ag.start_s,
            travel_m=ag.travel_m,
            moving=True,
            yields=ag.yields,
            speed_mps=speed,
            course=course,
        )
        thing.advance(0.0)
        world.things.append(thing)


LANE_STEP_M = 1.0
JOIN_M = 1.0  # road ways whose ends lie this near go on from each other
STRAIGHT_ON_DEG = 45.0
LANE_EASE_M = 8.0  # where the road changes width, a road user drifts to its new line over this far


def _lane_course(roads: list[Way], start: np.ndarray, velocity: np.ndarray, travel_m: float) -> LineString:
    """The line a road user follows from `start` in the direction of `velocity` for `travel_m`: along the nearest
    road, keeping its distance from the road's edge on its side (a lane; a line along the sidewalk), where a way ends
    onto the one that goes on most nearly straight, and straight on where none does."""
    here = Point(*start)
    way = min(roads, key=lambda w: w.line.distance(here))
    line, s0 = way.line, way.line.project(here)
    if float(velocity @ _direction(line, s0)) < 0:
        line, s0 = LineString(line.coords[::-1]), line.length - s0
    fwd = _direction(line, s0)
    lateral = float((start - np.array(line.interpolate(s0).coords[0])) @ np.array([fwd[1], -fwd[0]]))
    side, edge_gap = (1.0 if lateral >= 0 else -1.0), way.half_width_m - abs(lateral)
    coords = list(substring(line, s0, line.length).coords)
    laterals, joins = [lateral], [0.0]  # the line it keeps on each way, from where that way starts
    used = {id(way)}
    while (length := LineString(coords).length if len(coords) > 1 else 0.0) < travel_m and len(coords) > 1:
        heading = _direction(LineString(coords), length)
        best: tuple[float, Way, list] | None = None
        for w in roads:
            if id(w) in used:
                continue
            for ordered in (list(w.line.coords), list(w.line.coords)[::-1]):
                if math.dist(ordered[0], coords[-1]) > JOIN_M:
                    continue
                straight = float(_direction(LineString(ordered), 0.0) @ heading)
                if straight > math.cos(math.radians(STRAIGHT_ON_DEG)) and (best is None or straight > best[0]):
                    best = (straight, w, ordered)
        if best is None:
            break
        _, w, ordered = best
        used.add(id(w))
        coords += ordered[1:]
        laterals.append(side * (w.half_width_m - edge_gap))
        joins.append(length)
    if len(coords) < 2 or LineString(coords).length < travel_m:  # straight on past the road's end
        end = np.array(coords[-1])
        d = _direction(LineString(coords), math.inf) if len(coords) > 1 else velocity / np.linalg.norm(velocity)
        coords.append(tuple(end + d * (travel_m + 1.0)))
    centre = LineString(coords)
    pts = []
    for at in np.arange(0.0, min(travel_m, centre.length) + LANE_STEP_M, LANE_STEP_M):
        d = _direction(centre, at)
        lat = laterals[0] + sum(
            (b - a) * min(1.0, max(0.0, (at - j) / LANE_EASE_M))
            for a, b, j in zip(laterals, laterals[1:], joins[1:], strict=False)
        )
        pts.append(np.array(centre.interpolate(at).coords[0]) + np.array([d[1], -d[0]]) * lat)
    pts[0] = start
    return LineString(pts)
