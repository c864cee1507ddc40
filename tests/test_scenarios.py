"""The scenario set: enough walks over enough cities, each built from its real map with the walk where the file
says and its obstacles where real street furniture stands (on the walkway or at the kerb, never in a wall, never
closing the way)."""

from __future__ import annotations

import datetime as dt
import functools
import math

import numpy as np
import pytest
import yaml
from shapely.geometry import Point

from services.localization.declination import MagneticModel
from services.localization.heading_filter import HeadingConfig
from services.sim import scenario as scenarios
from services.sim.world import HEAD_LEVEL_M, PEDESTRIAN_SURFACES, World, build
from tests.helpers import needs_shared

pytestmark = pytest.mark.unit

MIN_SCENARIOS, MIN_MAPS = 10, 3
# How far the planned walk may begin or end from the file's start and destination (a point a step off the mapped
# way snaps onto it).
ENDS_WITHIN_M = 8.0
# A parked car stands in the road (or across the kerb line) with its side this near the walkway's edge: in the
# parking lane, the map's road widths being a metre or so off (Monaco's cars stand 1.0-1.1 m out).
KERB_GAP_M = 1.2
# The narrowest way past an obstacle a scenario may leave on the walkway (1 m is the usual minimum clear width of a
# sidewalk; the cane corridor is 0.6 m).
MIN_PASSAGE_M = 0.8
MAPS = ("osm/monaco.osm.pbf", "osm/helsinki.osm.pbf", "osm/andorra.osm.pbf")


def _files() -> dict[str, scenarios.Scenario]:
    """Every scenario file, parsed without looking for its map."""
    return {
        name: scenarios.Scenario.model_validate(yaml.safe_load(scenarios.resolve(name).read_text()))
        for name in scenarios.all_names()
    }


@functools.cache
def _world(name: str) -> World:
    return build(scenarios.load(name))


def test_at_least_ten_scenarios_over_three_cities():
    files = _files()
    maps = {s.map for s in files.values()}
    assert len(files) >= MIN_SCENARIOS, sorted(files)
    assert len(maps) >= MIN_MAPS, maps
    for name, s in files.items():
        assert s.name == name, f"{name}.yaml names itself {s.name!r}"
        assert s.description.strip(), name


def _misplaced(world: World) -> list[str]:
    """What is wrong with where the world's static obstacles stand: off the walkway (a parked car: not at the kerb),
    inside a building, or (standing on the ground) leaving less than MIN_PASSAGE_M of walkway past them."""
    problems = []
    statics = [t for t in world.things if not t.moving]
    walkway = world.sidewalk_area.union(world.foot_area).union(world.crossing_area)
    for t in statics:
        foot = t.footprint()
        where = world.surface(t.x_m, t.y_m)
        if any(poly.intersection(foot).area > 0.01 for poly, _ in world.buildings):
            problems.append(f"{t.name} at ({t.x_m:.1f}, {t.y_m:.1f}) stands in a building")
        if t.name == "parked_car":
            if not foot.intersects(world.road_area) or foot.distance(walkway) > KERB_GAP_M:
                problems.append(f"parked_car at ({t.x_m:.1f}, {t.y_m:.1f}) is not in the road at the kerb ({where})")
        elif where not in PEDESTRIAN_SURFACES | {"drop"}:
            problems.append(f"{t.name} at ({t.x_m:.1f}, {t.y_m:.1f}) stands on {where}")
    # What stands on the ground must leave a way past; a step down is walked over, and what hangs at head height
    # (a sign board, a branch: the scenario's point) is ducked or stepped round, its post or trunk checked on its own.
    blocking = [t.footprint() for t in statics if t.name != "drop_off" and t.bottom_m < HEAD_LEVEL_M]
    for t in statics:
        if t.name in ("drop_off", "parked_car") or t.bottom_m >= HEAD_LEVEL_M:
            continue
        along = world.walk.project(t.x_m, t.y_m)
        centre, (_, right) = np.array(world.walk.point(along)), world.walk.frame_at(along)
        free = [
            world.surface(*p) in PEDESTRIAN_SURFACES | {"drop"} and not any(b.contains(Point(*p)) for b in blocking)
            for p in (centre + d * right for d in np.arange(-5.0, 5.0, 0.05))
        ]
        widest = run = 0
        for ok in free:
            run = run + 1 if ok else 0
            widest = max(widest, run)
        if widest * 0.05 < MIN_PASSAGE_M:
            problems.append(f"{t.name} {along:.0f} m along leaves {widest * 0.05:.2f} m to pass")
    return problems


@needs_shared(*MAPS)
@pytest.mark.parametrize("name", scenarios.all_names())
def test_the_walk_runs_from_start_to_destination(name):
    world, s = _world(name), scenarios.load(name)
    start, end = world.walk.point(0.0), world.walk.point(world.walk.length_m)
    assert math.dist(start, world.frame.to_xy(s.start.lat, s.start.lon)) < ENDS_WITHIN_M
    assert math.dist(end, world.frame.to_xy(s.destination.lat, s.destination.lon)) < ENDS_WITHIN_M
    # Long enough to meet what it holds, short enough to walk in its time at 1 m/s with a margin.
    assert 50 < world.walk.length_m < 0.9 * s.duration_s, f"{world.walk.length_m:.0f} m in {s.duration_s} s"
    for via in s.via:
        assert world.walk.line.distance(Point(world.frame.to_xy(via.lat, via.lon))) < ENDS_WITHIN_M


@needs_shared(*MAPS)
@pytest.mark.parametrize("name", scenarios.all_names())
def test_the_obstacles_stand_on_the_walkway_or_at_the_kerb_and_leave_a_way_past(name):
    assert _misplaced(_world(name)) == []


@needs_shared("osm/helsinki.osm.pbf")
def test_an_obstacle_in_a_wall_in_the_road_or_across_the_way_is_found():
    base = scenarios.load("helsinki_sidewalk_furniture").model_dump()
    bad = [
        {"kind": "bin", "along_m": 30, "offset_m": 6.0},  # in the shop fronts
        {"kind": "bollard", "along_m": 50, "offset_m": -4.0},  # in the carriageway
        {"kind": "parked_car", "along_m": 70, "offset_m": -4.8},  # in the middle of the carriageway
        {"kind": "bench", "along_m": 90, "offset_m": 0.0, "length_m": 0.6, "width_m": 3.0},  # across the sidewalk
    ]
    base.update(obstacles=bad, agents=[])
    problems = _misplaced(build(scenarios.Scenario.model_validate(base)))
    assert any(p.startswith("bin") and "building" in p for p in problems), problems
    assert any(p.startswith("bollard") and "stands on road" in p for p in problems), problems
    assert any(p.startswith("parked_car") for p in problems), problems
    assert any(p.startswith("bench") and "to pass" in p for p in problems), problems


@pytest.mark.parametrize("name", scenarios.all_names())
def test_each_scenarios_magnetic_field_is_the_places_so_a_compass_there_is_trusted(name):
    """The heading filter rejects a compass whose field is not the place's (a disturbance). The simulator once gave
    every city Monaco's field: in Helsinki the dip was 16 deg off, no compass reading was ever used, and a walker
    that turned before its GNSS course settled had no heading at all."""
    scenario = _files()[name]
    earth = MagneticModel().at(scenario.start.lat, scenario.start.lon, dt.date(2026, 12, 24))
    total = math.hypot(scenario.field_horizontal_ut, scenario.field_down_ut)
    dip = math.degrees(math.atan2(scenario.field_down_ut, scenario.field_horizontal_ut))
    cfg = HeadingConfig()
    assert abs(total / earth.total_ut - 1) <= cfg.field_tolerance / 2, (total, earth.total_ut)
    assert abs(dip - earth.inclination_deg) <= cfg.dip_tolerance_deg / 2, (dip, earth.inclination_deg)
    assert abs(scenario.declination_deg - earth.declination_deg) <= 1.0
