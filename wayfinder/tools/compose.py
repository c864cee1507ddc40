"""docker-compose.yml as the launcher reads it: services, their profiles, commands and environment."""

from __future__ import annotations

import re
import shlex
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from wayfinder.settings import REPO_ROOT, SettingsError

COMPOSE_FILE = REPO_ROOT / "docker-compose.yml"
_VARIABLE = re.compile(r"\$(?:\$|\{(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:(?P<op>:?-)(?P<default>[^}]*))?\})")


# Profile of stand-in services (the simulator): they run only when asked for, by profile or --replace.
STAND_IN_PROFILE = "sim"


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    command: tuple[str, ...]
    environment: Mapping[str, str] = field(default_factory=dict)
    profiles: tuple[str, ...] = ()
    # compose's restart policy: "no", "on-failure", "always" or "unless-stopped".
    restart: str = "unless-stopped"


def interpolate(text: str, variables: Mapping[str, str]) -> str:
    """Compose's ${VAR}, ${VAR:-default}, ${VAR-default} and $$."""

    def substitute(match: re.Match[str]) -> str:
        if match.group(0) == "$$":
            return "$"
        value = variables.get(match["name"])
        if match["op"] == ":-" and not value:
            return match["default"]
        if match["op"] == "-" and value is None:
            return match["default"]
        return value or ""

    return _VARIABLE.sub(substitute, text)


def _environment(raw: object, variables: Mapping[str, str]) -> dict[str, str]:
    if isinstance(raw, list):
        raw = dict(item.split("=", 1) if "=" in item else (item, variables.get(item, "")) for item in raw)
    if raw is None:
        return {}
    if not isinstance(raw, Mapping):
        raise SettingsError(f"compose environment must be a list or a mapping, not {raw!r}")
    return {str(k): interpolate(str(v), variables) for k, v in raw.items()}


def load(path: Path = COMPOSE_FILE, variables: Mapping[str, str] | None = None) -> dict[str, ServiceSpec]:
    variables = variables or {}
    try:
        document = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise SettingsError(f"cannot read compose file {path}: {exc}".splitlines()[0]) from None
    specs = {}
    for name, body in (document.get("services") or {}).items():
        command = body.get("command")
        if command is None:
            raise SettingsError(f"compose service {name!r} in {path} has no command")
        argv = shlex.split(command) if isinstance(command, str) else [str(a) for a in command]
        specs[name] = ServiceSpec(
            name=name,
            command=tuple(interpolate(a, variables) for a in argv),
            environment=_environment(body.get("environment"), variables),
            profiles=tuple(body.get("profiles") or ()),
            restart=str(body.get("restart", "unless-stopped")),
        )
    return specs


def select(
    specs: Mapping[str, ServiceSpec], profiles: Iterable[str] = (), replace: Iterable[str] = ()
) -> list[ServiceSpec]:
    """Services to run: without --profile every service but the stand-ins; with it, the unprofiled
    ones plus those profiles (as `docker compose --profile`).

    `replace` items are `old=new`: service `new` (from the same file) runs in place of `old`; several
    services may be replaced by the same one.
    """
    wanted = set(profiles)

    def selected(spec: ServiceSpec) -> bool:
        if not spec.profiles:
            return True
        return bool(wanted & set(spec.profiles)) if wanted else STAND_IN_PROFILE not in spec.profiles

    chosen = {name: spec for name, spec in specs.items() if selected(spec)}
    for item in replace:
        old, sep, new = item.partition("=")
        if not sep or old not in specs or new not in specs:
            raise SettingsError(f"bad --replace {item!r}: expected old=new with both in the compose file")
        chosen.pop(old, None)
        chosen[new] = specs[new]
    return list(chosen.values())
