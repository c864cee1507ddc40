"""Scenario files: which map, where the walk starts and ends, what stands and moves along the way."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from wayfinder.settings import REPO_ROOT, SettingsError

SCENARIO_DIR = REPO_ROOT / "maps" / "scenarios"
# A scenario's map: in the repository's maps/ (Monaco, so a clone runs the demo), else in the shared data.
OSM_DIRS = (REPO_ROOT / "maps", REPO_ROOT.parent / "shared" / "data" / "osm")

StaticKind = Literal["pole", "bollard", "tree", "bench", "bin", "parked_car", "sign_board", "branch", "drop_off"]
MovingKind = Literal["pedestrian", "car", "bicycle"]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LatLonPoint(_Strict):
    lat: float = Field(ge=-90, le=90)
    lon: float = Field(ge=-180, le=180)


class ViaPoint(LatLonPoint):
    # Cross the road here: the walker changes to the sidewalk on the other side.
    cross: bool = False


class StaticObstacle(_Strict):
    """Placed relative to the planned walk: `along_m` from its start, `offset_m` to its right."""

    kind: StaticKind
    along_m: float = Field(ge=0)
    offset_m: float = 0.0
    # Overrides of the kind's default size: footprint length (along the walk) and width, height.
    length_m: float | None = Field(None, gt=0)
    width_m: float | None = Field(None, gt=0)
    height_m: float | None = Field(None, gt=0)
    # Height above the sidewalk of the lowest part (sign boards, branches: head level); for a drop-off,
    # height_m is its depth.
    bottom_m: float | None = Field(None, ge=0)


class MovingAgent(_Strict):
    """Starts at `along_m`/`offset_m` of the walk at `start_s`, moving with `velocity_mps` given as
    (forward, right) in the walk's frame at that point; it disappears after `travel_m`. It moves in a straight
    line, or with `follow_road` along the nearest road at its start's distance from the centreline (its lane)."""

    kind: MovingKind
    along_m: float = Field(ge=0)
    offset_m: float = 0.0
    velocity_mps: tuple[float, float]
    start_s: float = Field(0.0, ge=0)
    travel_m: float = Field(60.0, gt=0)
    # Steps aside when the walker is in its way (most pedestrians do); set false for a distracted one.
    yields: bool = False
    follow_road: bool = False
    # With it, `start_s` counts from when the walker has come this far along the walk (not from the walk's start):
    # a car timed to a crossing meets the walker there however long the walk before it took.
    after_walked_m: float | None = Field(None, ge=0)


class GnssBias(_Strict):
    """While the walker is between `from_m` and `to_m` along the planned walk, every fix is moved `right_m` to the
    right of the walk (negative: left) on top of its noise, with nothing in its stated accuracy to say so: the
    biased stretch a receiver has in a street canyon, where reflections off the facades pull it one way."""

    from_m: float = Field(ge=0)
    to_m: float = Field(gt=0)
    right_m: float


class Scenario(_Strict):
    name: str
    description: str = ""
    map: str = "monaco.osm.pbf"
    start: LatLonPoint
    destination: LatLonPoint
    # Optional points the walk must pass, in order (to pick a particular crossing or side of the street).
    via: list[ViaPoint] = []
    # Which side of a road the walker keeps to while walking along it.
    keep_side: Literal["right", "left"] = "right"
    duration_s: float = Field(180.0, gt=0)
    obstacles: list[StaticObstacle] = []
    agents: list[MovingAgent] = []
    seed: int = 1
    # Run `seed` of a series starts each agent up to this many seconds early or late (see `for_seed`).
    agent_start_jitter_s: float = Field(0.0, ge=0)
    # Local magnetic declination (east positive); Monaco 2026: about +2.9 degrees.
    declination_deg: float = 2.9
    # The Earth's field there, horizontal and downward (a compass checks its reading against the place's field):
    # Monaco's by default; Helsinki's is weaker across and steeper (14.8 and 50.5 uT).
    field_horizontal_ut: float = Field(24.5, gt=0, le=70)
    field_down_ut: float = Field(38.5, ge=-70, le=70)
    gnss_sigma_m: float = Field(3.5, gt=0)
    gnss_bias: GnssBias | None = None
    # How the simulated user keeps direction: "shoreline", a cane user along the walkway who takes the beacon's word
    # only at a turn or a wrong way and never off a kerb; "beacon", one who walks where the beacon points (an open
    # square, a new place, a user who trusts the device), kerb or not.
    walker_steers_by: Literal["shoreline", "beacon"] = "shoreline"

    @property
    def map_path(self) -> Path:
        path = Path(self.map)
        if path.is_absolute():
            return path
        return next((d / path for d in OSM_DIRS if (d / path).exists()), OSM_DIRS[-1] / path)


def for_seed(scenario: Scenario, seed: int) -> Scenario:
    """The scenario as run `seed` of a series: that seed for the sensor noise, and each agent's start shifted by
    a value in [-agent_start_jitter_s, +agent_start_jitter_s] drawn from the seed (never before 0 s)."""
    shifts = np.random.default_rng(seed).uniform(-1.0, 1.0, len(scenario.agents)) * scenario.agent_start_jitter_s
    agents = [
        a.model_copy(update={"start_s": max(0.0, a.start_s + float(d))})
        for a, d in zip(scenario.agents, shifts, strict=True)
    ]
    return scenario.model_copy(update={"seed": seed, "agents": agents})


def resolve(name_or_path: str | Path) -> Path:
    """A scenario by file path, or by name under maps/scenarios/."""
    path = Path(name_or_path)
    if path.suffix in (".yaml", ".yml") and path.is_file():
        return path
    candidate = SCENARIO_DIR / f"{name_or_path}.yaml"
    if candidate.is_file():
        return candidate
    known = ", ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))
    raise SettingsError(f"no scenario {str(name_or_path)!r} (known: {known})")


def load(name_or_path: str | Path) -> Scenario:
    path = resolve(name_or_path)
    try:
        scenario = Scenario.model_validate(yaml.safe_load(path.read_text()))
    except yaml.YAMLError as exc:
        raise SettingsError(f"scenario {path}: not YAML: {str(exc).splitlines()[0]}") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise SettingsError(f"scenario {path}: {where}: {err['msg']}") from None
    if not scenario.map_path.is_file():
        raise SettingsError(f"scenario {path}: map file {scenario.map_path} not found")
    return scenario


def all_names() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
