"""A user's routing preferences, one YAML file per profile in maps/profiles/ (default.yaml, cautious.yaml, ...).
Factors multiply an edge's cost per metre and are >= 1; penalties are metres added once per crossing and are
>= 0: so no preference makes an edge cheaper than its length, which keeps the A* distance heuristic admissible.
Unknown keys are rejected so a typo does not silently do nothing."""

from __future__ import annotations

from pathlib import Path

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError

PROFILES_DIR = Path(__file__).resolve().parents[2] / "maps" / "profiles"
DEFAULT_PROFILE = "default"


class ProfileError(Exception):
    """A profile that is missing or invalid; the message is one line."""


class Profile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = DEFAULT_PROFILE
    description: str = ""
    steps_factor: float = Field(2.0, ge=1.0, description="per metre of highway=steps")
    steps_without_handrail_factor: float = Field(1.0, ge=1.0, description="more, on steps with handrail=no")
    unlit_factor: float = Field(1.0, ge=1.0, description="per metre of lit=no")
    unpaved_factor: float = Field(1.2, ge=1.0, description="per metre of an unpaved surface")
    crossing_penalty_m: float = Field(5.0, ge=0.0, description="every crossing")
    crossing_without_signals_penalty_m: float = Field(10.0, ge=0.0, description="not known to be signalised")
    crossing_without_sound_penalty_m: float = Field(
        10.0, ge=0.0, description="every crossing but a signalised one with traffic_signals:sound=yes"
    )
    crossing_without_tactile_penalty_m: float = Field(0.0, ge=0.0, description="no tactile_paving=yes")
    large_uncontrolled_crossing_penalty_m: float = Field(
        50.0, ge=0.0, description="uncontrolled or unmarked crossing of a large or fast road"
    )
    large_crossing_lanes: int = Field(3, ge=1, description="a road this wide (lanes) is large")
    large_crossing_maxspeed_kmh: float = Field(50.0, ge=0.0, description="a road faster than this is fast")


def _one_line(exc: ValidationError) -> str:
    return "; ".join(f"{'.'.join(str(p) for p in e['loc']) or 'profile'}: {e['msg']}" for e in exc.errors())


def load_profile(name_or_path: str | Path = DEFAULT_PROFILE, profiles_dir: Path = PROFILES_DIR) -> Profile:
    """A profile by name (maps/profiles/<name>.yaml; "" is the default) or by path to a YAML file."""
    text = str(name_or_path) or DEFAULT_PROFILE
    path = Path(text) if text.endswith((".yaml", ".yml")) or "/" in text else profiles_dir / f"{text}.yaml"
    if not path.is_file():
        known = ", ".join(sorted(p.stem for p in profiles_dir.glob("*.yaml"))) or "none"
        raise ProfileError(f"profile {text!r} not found (profiles in {profiles_dir}: {known})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise ProfileError(f"profile {path} is not valid YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ProfileError(f"profile {path} must be a mapping of preference names to values")
    try:
        return Profile.model_validate({"name": path.stem, **data})
    except ValidationError as exc:
        raise ProfileError(f"profile {path}: {_one_line(exc)}") from None
