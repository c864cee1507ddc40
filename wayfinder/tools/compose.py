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


# The compose file's variables for every service on one machine (`wayfinder up`, `wayfinder eval`): a router on
# loopback, plain TCP, no certificates (a rig sets WAYFINDER_CERTS and WAYFINDER_TRANSPORT=tls), and no real-time
# scheduling: the safety path ahead of everything is for a rig's own computers, not a machine shared with the rest
# (every healthcheck of `wayfinder up` took 42 s on 2 cores at load 21-26 without it, 66 s with it).
NO_REAL_TIME = {"WAYFINDER_RT_PRIORITY": "0", "WAYFINDER_DEPTH_RT_PRIORITY": "0"}
ONE_MACHINE = {
    "WAYFINDER_BIND": "127.0.0.1",
    "WAYFINDER_TRANSPORT": "tcp",
    "WAYFINDER_CERTS": "",
    **NO_REAL_TIME,
}


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    command: tuple[str, ...]
    environment: Mapping[str, str] = field(default_factory=dict)
    profiles: tuple[str, ...] = ()
    # compose's restart policy: "no", "on-failure", "always" or "unless-stopped".
    restart: str = "unless-stopped"
    health: HealthCheck | None = None


@dataclass(frozen=True)
class HealthCheck:
    """A service's compose healthcheck: `test` (argv, without CMD) every `interval_s`; unhealthy after `retries`
    failures in a row, failures in the first `start_period_s` not counted."""

    test: tuple[str, ...]
    interval_s: float = 30.0
    retries: int = 3
    start_period_s: float = 0.0

    @property
    def unhealthy_after_s(self) -> float:
        return self.interval_s * self.retries


_DURATION = re.compile(r"(\d+(?:\.\d+)?)(us|ms|s|m|h)")
_UNIT_S = {"us": 1e-6, "ms": 1e-3, "s": 1.0, "m": 60.0, "h": 3600.0}


def duration_s(text: str) -> float:
    """Compose's durations: 5s, 1m30s, 500ms."""
    parts = _DURATION.findall(text)
    if not parts or "".join(n + u for n, u in parts) != text.replace(" ", ""):
        raise SettingsError(f"bad compose duration {text!r}: e.g. 5s, 1m30s, 500ms")
    return sum(float(n) * _UNIT_S[u] for n, u in parts)


def _health(raw: object, variables: Mapping[str, str]) -> HealthCheck | None:
    if not isinstance(raw, Mapping) or raw.get("disable"):
        return None
    test = raw.get("test")
    if isinstance(test, str):
        argv = ["sh", "-c", test]
    elif isinstance(test, list) and test and test[0] in ("CMD", "CMD-SHELL"):
        argv = [str(a) for a in test[1:]] if test[0] == "CMD" else ["sh", "-c", " ".join(map(str, test[1:]))]
    else:
        return None  # NONE, or inherited from the image
    return HealthCheck(
        test=tuple(interpolate(a, variables) for a in argv),
        interval_s=duration_s(str(raw.get("interval", "30s"))),
        retries=int(raw.get("retries", 3)),
        start_period_s=duration_s(str(raw.get("start_period", "0s"))),
    )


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
            health=_health(body.get("healthcheck"), variables),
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
