"""Typed settings for every service, validated once at start-up.

Sources, later ones winning: field defaults, environment variables, ``--set key=value`` arguments.
Runtime settings shared by all services read ``WF_<FIELD>``; a service's own settings read
``WF_<SERVICE>_<FIELD>``. Unknown keys are errors, so a typo never silently falls back to a default.
"""

from __future__ import annotations

import os
import types
import typing
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Literal, TypeVar

from pydantic import AfterValidator, BaseModel, ConfigDict, DirectoryPath, Field, FilePath, ValidationError

REPO_ROOT = Path(__file__).resolve().parents[1]
ZENOH_CONFIG_DIR = REPO_ROOT / "deploy" / "zenoh"
ENV_PREFIX = "WF_"
RIG_PATTERN = r"^[a-z0-9][a-z0-9_-]{0,31}$"

M = TypeVar("M", bound=BaseModel)


class SettingsError(Exception):
    """A setting that cannot be used; the message is one line naming it."""


def loads_with(load: Callable[[str], object], error: type[Exception]) -> AfterValidator:
    """A setting that names something `load` must load (a profile): its error is the setting's one line."""

    def check(name: str) -> str:
        try:
            load(name)
        except error as exc:
            raise ValueError(str(exc)) from None
        return name

    return AfterValidator(check)


class StrictModel(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class RuntimeSettings(StrictModel):
    rig: str = Field("rig0", pattern=RIG_PATTERN)
    zenoh_config: FilePath = ZENOH_CONFIG_DIR / "peer.json5"
    zenoh_mode: Literal["peer", "client", "router"] | None = None
    # None keeps the config file's endpoints; an empty value means none.
    zenoh_connect: list[str] | None = None
    zenoh_listen: list[str] | None = None
    zenoh_shm: bool = True
    # A router's network interfaces to the other host: what crosses them is droppable, frames downsampled
    # (wayfinder/link.py).
    zenoh_link_interfaces: list[str] = []
    # A rig's certificates (`wayfinder certs`): set, every session speaks TLS with mutual authentication to its
    # host's router (tls/ endpoints, client mode), as the role `tls_role` (default: the service's name).
    tls_dir: DirectoryPath | None = None
    tls_role: str | None = Field(None, pattern=RIG_PATTERN)
    # A TLS router lets the simulator publish the sensors' topics in their place (a simulated rig only).
    acl_stand_ins: bool = False
    health_period_s: float = Field(1.0, gt=0, le=60)
    # An input older than this many of its nominal periods is stale, and never sooner than stale_min_s: a 100 Hz
    # IMU 30 ms late (a scheduler hiccup) does not make a position invalid.
    stale_after_periods: float = Field(3.0, ge=1)
    stale_min_s: float = Field(0.2, ge=0, le=10)
    log_format: Literal["text", "json"] = "text"
    # "sim": take the time from the simulator's sim.clock (set for every service of a simulated walk).
    clock: Literal["host", "sim"] = "host"
    log_level: Literal["debug", "info", "warning", "error"] = "info"
    # SCHED_RR priority of the service's threads (wayfinder/realtime.py); 0: normal scheduling. The safety path's.
    rt_priority: int = Field(0, ge=0, le=99)
    # Niceness of the service's threads (0: normal): advisory work (segmentation) yields a busy CPU to depth's.
    nice: int = Field(0, ge=0, le=19)
    # A service process whose health loop has not run for this long (the interpreter stuck: a C call holding the GIL,
    # a deadlock) prints every thread's stack and exits 1, for the launcher or compose's restart policy to start it
    # again; 0: never. Compose alone does not restart a container that is only unhealthy.
    watchdog_s: float = Field(15.0, ge=0, le=600)


class NoSettings(StrictModel):
    pass


def env_name(service: str | None, field: str) -> str:
    scope = f"{service.upper()}_" if service else ""
    return f"{ENV_PREFIX}{scope}{field.upper()}"


def _options(model: type[BaseModel], field: str) -> tuple[object, ...]:
    """The types a field accepts: the members of a union, or the one annotation."""
    annotation = model.model_fields[field].annotation
    is_union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    return typing.get_args(annotation) if is_union else (annotation,)


def _is_list(model: type[BaseModel], field: str) -> bool:
    return any(typing.get_origin(a) is list for a in _options(model, field))


def _optional(model: type[BaseModel], field: str) -> bool:
    return type(None) in _options(model, field)


def _choice(model: type[BaseModel], field: str, raw: str) -> object:
    """The choice of a Literal that is written `raw`, else `raw`. Pydantic matches a Literal strictly, even in lax
    mode: the text "115200" is not the choice 115200, so no int choice could be set from text."""
    choices = (c for a in _options(model, field) if typing.get_origin(a) is Literal for c in typing.get_args(a))
    return next((c for c in choices if str(c) == raw), raw)


def _coerce(model: type[BaseModel], field: str, raw: str) -> object:
    """Lists are comma-separated ("" is an empty list); "" leaves any other optional setting unset; a Literal's
    choices are their text."""
    if _is_list(model, field) and not raw.lstrip().startswith("["):
        return [part.strip() for part in raw.split(",") if part.strip()]
    if raw == "" and _optional(model, field):
        return None  # compose's ${VAR:-} for a setting that is not given
    return _choice(model, field, raw)


def _validate(model: type[M], values: dict[str, object], names: dict[str, str]) -> M:
    try:
        return model.model_validate(values)
    except ValidationError as exc:
        err = exc.errors()[0]
        field = str(err["loc"][0]) if err["loc"] else "?"
        name = names.get(field, field)
        got = f" (got {err['input']!r})" if field in values else ""
        raise SettingsError(f"bad setting {name}: {err['msg']}{got}") from None


def load(
    model: type[M],
    service: str | None,
    overrides: Iterable[str] = (),
    environ: Mapping[str, str] | None = None,
    known_scopes: Iterable[str] = (),
) -> M:
    """Build `model` for `service` (None for runtime settings) from the environment and overrides.

    `known_scopes` are the other prefixes that may legitimately appear under WF_ (service names);
    any other WF_ variable in this scope is reported as unknown.
    """
    environ = os.environ if environ is None else environ
    fields = set(model.model_fields)
    values: dict[str, object] = {}
    names: dict[str, str] = {}
    scope_prefix = env_name(service, "")
    foreign = tuple(f"{ENV_PREFIX}{s.upper()}_" for s in known_scopes if s != service)
    for var, raw in environ.items():
        if not var.startswith(scope_prefix) or (service is None and var.startswith(foreign)):
            continue
        field = var[len(scope_prefix) :].lower()
        if field not in fields:
            raise SettingsError(f"unknown setting {var} (known: {', '.join(sorted(fields)) or 'none'})")
        values[field] = _coerce(model, field, raw)
        names[field] = var
    for item in overrides:
        key, sep, raw = item.partition("=")
        if not sep:
            raise SettingsError(f"bad --set {item!r}: expected key=value")
        field = key.strip().lower()
        if field not in fields:
            raise SettingsError(f"unknown setting {key!r} (known: {', '.join(sorted(fields)) or 'none'})")
        values[field] = _coerce(model, field, raw)
        names[field] = f"--set {field}"
    return _validate(model, values, names)
