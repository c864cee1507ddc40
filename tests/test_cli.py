"""A mistake on the command line (a bad file, a bad value) ends in one line naming it and exit 2, never a
traceback."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from mcap.writer import Writer

from tests.helpers import WAYFINDER, bus_env
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process

RECORDING = Path(__file__).parent / "replay" / "data" / "guidance_inputs.mcap"


def one_line_failure(*args: str) -> str:
    """Runs `wayfinder ARGS` off any real bus; asserts exit 2 with one line on stderr, and returns that line."""
    env = bus_env(RuntimeSettings(zenoh_connect=["tcp/127.0.0.1:1"]))
    result = subprocess.run([*WAYFINDER, *args], env=env, capture_output=True, text=True, timeout=60)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1, result.stderr[-2000:]
    return lines[0]


def written(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda d: written(d / "random.mcap", os.urandom(4096)), ["random.mcap", "MCAP"]),
        (lambda d: written(d / "empty.mcap", b""), ["empty.mcap", "empty"]),
        (lambda d: written(d / "cut.mcap", RECORDING.read_bytes()[:100]), ["cut.mcap", "MCAP"]),
        (lambda d: written(d / "tail.mcap", RECORDING.read_bytes()[:-10]), ["tail.mcap", "MCAP"]),
        (lambda d: d / "missing.mcap", ["missing.mcap"]),
    ],
    ids=["random", "empty", "cut", "tail", "missing"],
)
def test_replay_of_a_bad_recording_is_one_line_naming_it(tmp_path: Path, make, words):
    line = one_line_failure("replay", str(make(tmp_path)))
    assert line.startswith("wayfinder replay:") and all(w in line for w in words), line


@pytest.mark.parametrize("rate", ["abc", "0", "-1", "nan", ""])
def test_replay_with_a_bad_rate_is_one_line_naming_it(rate: str):
    line = one_line_failure("replay", str(RECORDING), "--rate", rate)
    assert f"--rate {rate!r}" in line and "'max'" in line, line


def test_replay_of_an_unknown_topic_is_one_line_naming_it():
    line = one_line_failure("replay", str(RECORDING), "--topics", "sonar.ranges,no.such.topic")
    assert "no.such.topic" in line and "sonar.ranges" not in line, line


def test_replay_of_a_topic_the_recording_lacks_says_there_is_nothing_to_replay():
    line = one_line_failure("replay", str(RECORDING), "--topics", "camera.stereo")
    assert f"nothing to replay in {RECORDING} on camera.stereo" in line, line


def test_replay_of_another_systems_recording_says_there_is_nothing_to_replay(tmp_path: Path):
    path = tmp_path / "ros.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        channel = writer.register_channel(topic="/camera/image_raw", message_encoding="cdr", schema_id=0)
        writer.add_message(channel, log_time=1, data=b"\x00", publish_time=1)
        writer.finish()
    env = bus_env(RuntimeSettings(zenoh_connect=["tcp/127.0.0.1:1"]))
    result = subprocess.run([*WAYFINDER, "replay", str(path)], env=env, capture_output=True, text=True, timeout=60)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and "Traceback" not in result.stderr, result.stderr[-2000:]
    assert "skipping channel /camera/image_raw" in lines[0] and lines[-1].endswith(f"nothing to replay in {path}")
