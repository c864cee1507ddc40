"""Bad settings stop a service at start-up with one line that names the setting."""

from __future__ import annotations

import importlib
import subprocess
import types
import typing
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

import pytest
from pydantic import BaseModel, FilePath, ValidationError
from pydantic.types import PathType

from tests.helpers import WAYFINDER, bus_env
from wayfinder import registry, settings
from wayfinder.settings import RuntimeSettings, SettingsError, StrictModel


class MapSettings(StrictModel):
    map_file: FilePath
    speed_mps: float = 1.0
    profiles: list[str] = []
    report: Path | None = None


def load(environ: dict[str, str], overrides: tuple[str, ...] = ()) -> MapSettings:
    return settings.load(MapSettings, "routing", overrides, environ)


@pytest.mark.unit
def test_environment_and_overrides_are_typed(tmp_path: Path):
    graph = tmp_path / "monaco.graph"
    graph.write_bytes(b"")
    got = load({"WF_ROUTING_MAP_FILE": str(graph), "WF_ROUTING_PROFILES": "default, no_steps"}, ("speed_mps=1.4",))
    assert got.map_file == graph and got.speed_mps == 1.4 and got.profiles == ["default", "no_steps"]
    assert settings.load(RuntimeSettings, None, environ={"WF_ZENOH_CONNECT": ""}).zenoh_connect == []
    assert load({"WF_ROUTING_MAP_FILE": str(graph), "WF_ROUTING_REPORT": ""}).report is None


@pytest.mark.parametrize(
    ("environ", "overrides", "names"),
    [
        ({"WF_ROUTING_MAP_FILE": "/no/such/monaco.graph"}, (), "WF_ROUTING_MAP_FILE"),
        ({"WF_ROUTING_MAP_FLIE": "x"}, (), "WF_ROUTING_MAP_FLIE"),
        ({"WF_ROUTING_MAP_FILE": "/etc/hostname", "WF_ROUTING_SPEED_MPS": "fast"}, (), "WF_ROUTING_SPEED_MPS"),
        ({"WF_ROUTING_MAP_FILE": "/etc/hostname"}, ("speed=2",), "'speed'"),
        ({"WF_ROUTING_MAP_FILE": "/etc/hostname"}, ("speed_mps",), "speed_mps"),
    ],
)
@pytest.mark.unit
def test_bad_setting_is_one_line_naming_it(environ, overrides, names):
    with pytest.raises(SettingsError) as err:
        load(environ, overrides)
    message = str(err.value)
    assert names in message and "\n" not in message


def _options(annotation: object) -> tuple[object, ...]:
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    return typing.get_args(annotation) if union else (annotation,)


def _text(value: object) -> str:
    """A value as it is written in WF_* or --set: lists comma-separated, None as nothing."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list):
        return ",".join(_text(item) for item in value)
    return "" if value is None else str(value)


def _valid_alone(model: type[BaseModel], field: str, value: object) -> bool:
    """Whether `value` is a valid setting with every other at its default (a stereo layout needs a calibration)."""
    try:
        model.model_validate({field: value})
    except ValidationError:
        return False
    return True


def _values(model: type[BaseModel]) -> Iterator[tuple[str, object]]:
    """Per field: its default, and one other choice of a Literal that is valid alone. An existing file stands in for
    a file's default (it may not be on this machine), and [] for a list's None (nothing written is the empty list)."""
    for field, info in model.model_fields.items():
        options = _options(info.annotation)
        if any(isinstance(m, PathType) and m.path_type == "file" for m in info.metadata):
            yield field, Path(__file__)
        elif info.default is None and any(typing.get_origin(o) is list for o in options):
            yield field, []
        else:
            yield field, info.default
        choices = [c for o in options if typing.get_origin(o) is Literal for c in typing.get_args(o)]
        yield from [(field, c) for c in choices if c != info.default and _valid_alone(model, field, c)][:1]


# Settings a service has no default for, on purpose (it refuses to start without them): given to every load.
NEEDED = {"dashboard": {"operator_password": "correct-horse-battery"}}


@pytest.mark.parametrize("scope", [None, *registry.SERVICES])
@pytest.mark.unit
def test_every_setting_of_every_service_can_be_set_from_text(scope):
    model = RuntimeSettings if scope is None else importlib.import_module(f"services.{scope}.service").Settings
    needed = NEEDED.get(scope, {})
    for field, default in _values(model):
        value = needed.get(field, default)
        text = _text(value)
        others = {k: v for k, v in needed.items() if k != field}
        environ = {settings.env_name(scope, k): v for k, v in others.items()}
        from_env = settings.load(model, scope, environ={**environ, settings.env_name(scope, field): text})
        from_set = settings.load(
            model, scope, [*(f"{k}={v}" for k, v in others.items()), f"{field}={text}"], environ={}
        )
        for got in (getattr(from_env, field), getattr(from_set, field)):
            assert (got, type(got)) == (value, type(value)), f"{field}={text!r}"


class SerialSettings(StrictModel):
    baudrate: Literal[9600, 115200] = 9600


@pytest.mark.parametrize(
    ("environ", "overrides", "names"),
    [({"WF_GNSS_BAUDRATE": "115201"}, (), "WF_GNSS_BAUDRATE"), ({}, ("baudrate=fast",), "--set baudrate")],
)
@pytest.mark.unit
def test_a_choice_outside_its_literal_is_one_line_naming_it_and_the_choices(environ, overrides, names):
    with pytest.raises(SettingsError) as err:
        settings.load(SerialSettings, "gnss", overrides, environ)
    message = str(err.value)
    assert names in message and "9600 or 115200" in message and "\n" not in message


@pytest.mark.unit
def test_runtime_settings_ignore_service_scopes_but_not_typos():
    env = {"WF_RIG": "helmet2", "WF_ROUTING_MAP_FILE": "x", "WF_HEALTH_PERIOD_S": "0.5"}
    got = settings.load(RuntimeSettings, None, environ=env, known_scopes=["routing"])
    assert got.rig == "helmet2" and got.health_period_s == 0.5
    with pytest.raises(SettingsError, match="WF_RGI"):
        settings.load(RuntimeSettings, None, environ={"WF_RGI": "x"}, known_scopes=["routing"])
    with pytest.raises(SettingsError, match="WF_RIG"):
        settings.load(RuntimeSettings, None, environ={"WF_RIG": "Bad Rig!"})


@pytest.mark.parametrize(
    ("extra_env", "args", "names"),
    [
        ({"WF_RECORDER_QUEUE_DEPTH": "lots"}, [], "WF_RECORDER_QUEUE_DEPTH"),
        ({"WF_RECORDER_COLOUR": "red"}, [], "WF_RECORDER_COLOUR"),
        ({"WF_ZENOH_CONFIG": "/no/such/zenoh.json5"}, [], "WF_ZENOH_CONFIG"),
        ({}, ["--set", "topics=camera.stereo,no.such.topic"], "no.such.topic"),
    ],
)
@pytest.mark.process
def test_service_with_bad_setting_exits_non_zero_with_one_line(extra_env, args, names):
    env = bus_env(RuntimeSettings(zenoh_connect=["tcp/127.0.0.1:1"]), **extra_env)
    result = subprocess.run([*WAYFINDER, "run", "recorder", *args], env=env, capture_output=True, text=True, timeout=30)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and names in lines[0] and lines[0].startswith("wayfinder recorder:"), lines
