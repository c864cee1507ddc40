"""Bad settings stop a service at start-up with one line that names the setting."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from pydantic import FilePath

from tests.helpers import WAYFINDER, bus_env
from wayfinder import settings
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
