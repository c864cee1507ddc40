"""The user's controls and profile: what may be said when, and the per-user thresholds.

Verbosity (users asked for control over chatter, seed 002's users for beeps rather than speech):
- BEEPS_ONLY: hazard beeps and the direction beacon; speech only for urgent hazards (a beep cannot tell a car
  from a wall), degraded-mode messages and answers to the user's own commands.
- KEY_PHRASES (default): adds the navigation phrases: turn and distance at waypoints, crossings (type, whether
  the signal sounds), arrival, new route, off route.
- ALL: adds speech for non-urgent hazards (seed 004's "normal vehicle" and so on) next to their beeps.
Pause silences the beacon, navigation phrases, non-urgent beeps and non-urgent hazard speech; urgent hazard
warnings (beeps and speech), degraded-mode messages and command answers are never paused or filtered.
Profiles are YAML files of `Profile`'s fields; unknown keys are errors, reported in one line.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from wayfinder.msgs import audio_pb2
from wayfinder.settings import SettingsError

PROFILE_DIR = Path(__file__).parent / "profiles"
VERBOSITY = {
    "beeps_only": audio_pb2.VERBOSITY_BEEPS_ONLY,
    "key_phrases": audio_pb2.VERBOSITY_KEY_PHRASES,
    "all": audio_pb2.VERBOSITY_ALL,
}


class Profile(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    name: str = "default"
    verbosity: Literal["beeps_only", "key_phrases", "all"] = "key_phrases"
    beacon_muted: bool = False
    # Seed 004: urgent below this range when approaching; below immediate_range_m whatever the motion.
    urgent_range_m: float = Field(2.0, gt=0, le=10)
    immediate_range_m: float = Field(1.0, gt=0, le=5)
    # Only what lies in the walking path (this far either side of the user's line) is ever urgent: a wall or a
    # row of bollards passed at arm's length is told, not alarmed about.
    path_half_width_m: float = Field(0.5, gt=0.2, le=2.0)
    # Hazards further than this are neither beeped nor spoken (seed 004's vision-only objects sit at 5 m).
    warning_range_m: float = Field(5.0, gt=0, le=20)
    # Closing speed above which a hazard is approaching (below its negative: departing).
    approach_speed_mps: float = Field(0.2, gt=0, le=3)
    # Seed 004: speech no more often than this, except a new urgent hazard.
    speech_interval_s: float = Field(2.0, ge=0.5, le=30)
    # Seed 001: a 50 ms beacon every 500 ms.
    beacon_period_s: float = Field(0.5, ge=0.1, le=5)
    # Position error over distance to the waypoint at which the beacon turns diffuse, then silent.
    beacon_diffuse_ratio: float = Field(0.35, gt=0, le=5)
    beacon_silent_ratio: float = Field(1.0, gt=0, le=10)
    # The same hazard beeps again after this long (urgent ones after urgent_beep_period_s; one in a lateral
    # sector, a wall alongside, after lateral_beep_period_s: every extra sound masks the street).
    beep_period_s: float = Field(1.0, ge=0.1, le=10)
    urgent_beep_period_s: float = Field(0.5, ge=0.1, le=10)
    lateral_beep_period_s: float = Field(4.0, ge=0.1, le=60)
    # Seed 002 §6.3, what its users asked for: the repetition rate rising smoothly with nearness.
    beep_smooth_rate: bool = False
    # Users asked to be told when GNSS accuracy is worse than about 10 m.
    position_warn_m: float = Field(10.0, gt=0, le=100)
    crossing_announce_m: float = Field(10.0, ge=0, le=100)
    # A mover (vehicle, cyclist, person) whose closest approach is nearer than mover_pass_m and sooner than
    # mover_warn_s is urgent at any range: a car at 10 m/s must be told 3 s or more before it arrives.
    mover_warn_s: float = Field(5.0, ge=1, le=15)
    mover_pass_m: float = Field(1.5, gt=0, le=5)
    # Someone coming head-on along the user's way is passed on this side ("step right"), unless they come on it:
    # where traffic drives on the right, people keep right too.
    pass_side: Literal["left", "right"] = "right"
    # At a crossing's kerb, "no vehicle seen" once this long has passed with no vehicle approaching, the head having
    # looked both ways within it (the scan).
    crossing_scan_s: float = Field(6.0, ge=2, le=30)
    # Bin-edge hysteresis: a hazard leaves its bin only this far past an edge and after min_hold_s there.
    bearing_hysteresis_deg: float = Field(5.0, ge=0, le=20)
    range_hysteresis_m: float = Field(0.25, ge=0, le=2)
    min_hold_s: float = Field(0.5, ge=0, le=5)

    @model_validator(mode="after")
    def _ordered(self) -> Profile:
        if not self.immediate_range_m < self.urgent_range_m <= self.warning_range_m:
            raise ValueError("need immediate_range_m < urgent_range_m <= warning_range_m")
        if not self.beacon_diffuse_ratio < self.beacon_silent_ratio:
            raise ValueError("need beacon_diffuse_ratio < beacon_silent_ratio")
        if not self.urgent_beep_period_s <= self.beep_period_s <= self.lateral_beep_period_s:
            raise ValueError("need urgent_beep_period_s <= beep_period_s <= lateral_beep_period_s")
        return self


def load_profile(name_or_path: str | Path = "default") -> Profile:
    """A profile by file path or by name under services/guidance/profiles/; SettingsError in one line."""
    path = Path(name_or_path)
    if not (path.suffix in (".yaml", ".yml") and path.is_file()):
        path = PROFILE_DIR / f"{name_or_path}.yaml"
        if not path.is_file():
            known = ", ".join(sorted(p.stem for p in PROFILE_DIR.glob("*.yaml")))
            raise SettingsError(f"no guidance profile {str(name_or_path)!r} (known: {known})")
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise SettingsError(f"profile {path}: not YAML: {str(exc).splitlines()[0]}") from None
    if not isinstance(doc, dict):
        raise SettingsError(f"profile {path}: expected a mapping of settings")
    try:
        return Profile.model_validate(doc)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"]) or "profile"
        got = f" (got {err['input']!r})" if err["loc"] else ""
        raise SettingsError(f"profile {path}: {where}: {err['msg']}{got}") from None


class Category(enum.Enum):
    URGENT_HAZARD = "urgent hazard"
    HAZARD = "hazard"
    NAVIGATION = "navigation"
    DEGRADED = "degraded"
    ANSWER = "answer"  # to the user's own command, including "repeat"


ALWAYS_SPOKEN = frozenset({Category.URGENT_HAZARD, Category.DEGRADED, Category.ANSWER})


@dataclass(frozen=True)
class Controls:
    verbosity: int = audio_pb2.VERBOSITY_KEY_PHRASES
    beacon_muted: bool = False
    paused: bool = False

    @classmethod
    def of(cls, profile: Profile) -> Controls:
        return cls(VERBOSITY[profile.verbosity], profile.beacon_muted)

    def may_speak(self, category: Category) -> bool:
        if category in ALWAYS_SPOKEN:
            return True
        if self.paused:
            return False
        needed = audio_pb2.VERBOSITY_ALL if category is Category.HAZARD else audio_pb2.VERBOSITY_KEY_PHRASES
        return self.verbosity >= needed

    def may_beep(self, urgent: bool) -> bool:
        return urgent or not self.paused

    @property
    def beacon_on(self) -> bool:
        return not (self.paused or self.beacon_muted)


@dataclass(frozen=True)
class CommandResult:
    controls: Controls
    answer: str | None = None  # spoken back at once
    repeat: bool = False  # say the last message again
    error: str | None = None  # one line, for the log; the command changed nothing


_ANSWERS = {
    audio_pb2.VERBOSITY_BEEPS_ONLY: "beeps only",
    audio_pb2.VERBOSITY_KEY_PHRASES: "key phrases",
    audio_pb2.VERBOSITY_ALL: "all messages",
}


def apply(controls: Controls, cmd: audio_pb2.UserCommand) -> CommandResult:
    """The controls after a command, and what to answer. SET_DESTINATION and SET_ROUTE_PROFILE are routing's; they
    change nothing here."""
    k = cmd.kind
    if k == audio_pb2.USER_COMMAND_KIND_REPEAT_LAST:
        return CommandResult(controls, repeat=True)
    if k == audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY:
        if cmd.verbosity not in _ANSWERS:
            return CommandResult(controls, error=f"set_verbosity without a verbosity (got {cmd.verbosity})")
        return CommandResult(replace(controls, verbosity=cmd.verbosity), _ANSWERS[cmd.verbosity])
    if k == audio_pb2.USER_COMMAND_KIND_MUTE_BEACON:
        return CommandResult(replace(controls, beacon_muted=True), "beacon off")
    if k == audio_pb2.USER_COMMAND_KIND_UNMUTE_BEACON:
        return CommandResult(replace(controls, beacon_muted=False), "beacon on")
    if k == audio_pb2.USER_COMMAND_KIND_PAUSE:
        return CommandResult(replace(controls, paused=True), "paused, hazard warnings stay on")
    if k == audio_pb2.USER_COMMAND_KIND_RESUME:
        return CommandResult(replace(controls, paused=False), "guidance resumed")
    if k in (audio_pb2.USER_COMMAND_KIND_SET_DESTINATION, audio_pb2.USER_COMMAND_KIND_SET_ROUTE_PROFILE):
        return CommandResult(controls)
    return CommandResult(controls, error=f"unknown command kind {k}")
