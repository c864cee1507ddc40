"""A mistake on the command line (a bad file, a bad value, a bad setting) ends in one line naming it and exit 2,
never a traceback, and leaves no stray files; long work says how far it has come on stderr."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from mcap.writer import Writer

from tests.helpers import SHARED_DATA, TEST_DATA, WAYFINDER, bus_env, needs_shared
from wayfinder import registry
from wayfinder.mcap_log import McapLog
from wayfinder.msgs import sensors_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process

SMALL_OSM = TEST_DATA / "routing_small.osm"
RECORDING = Path(__file__).parent / "replay" / "data" / "guidance_inputs.mcap"
MONACO = SHARED_DATA / "osm" / "monaco.osm.pbf"
PYROSM_TEST = SHARED_DATA / "osm" / "pyrosm_test.osm.pbf"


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


@pytest.mark.parametrize(
    ("make", "words"),
    [
        (lambda d: written(d / "x.pbf", os.urandom(100)), ["x.pbf", "cannot read", "as OSM"]),
        (lambda d: written(d / "zeros.osm.pbf", bytes(100)), ["zeros.osm.pbf", "cannot read", "as OSM"]),
        (lambda d: written(d / "empty.osm.pbf", b""), ["empty.osm.pbf", "cannot read", "as OSM"]),
        (lambda d: written(d / "cut.osm", SMALL_OSM.read_bytes()[:300]), ["cut.osm", "cannot read", "as OSM"]),
        (lambda d: d / "missing.osm.pbf", ["missing.osm.pbf", "not found"]),
    ],
    ids=["random", "zeros", "empty", "cut-xml", "missing"],
)
def test_map_build_of_a_broken_extract_says_it_cannot_be_read(tmp_path: Path, make, words):
    line = one_line_failure("map", "build", str(make(tmp_path)), "-o", str(tmp_path / "out.graph.npz"))
    assert line.startswith("wayfinder map:") and all(w in line for w in words), line
    assert "walkable" not in line and not (tmp_path / "out.graph.npz").exists()


@needs_shared("osm/monaco.osm.pbf")
@pytest.mark.parametrize("size", [100, 200_000])
def test_map_build_of_a_truncated_pbf_says_it_cannot_be_read(tmp_path: Path, size: int):
    cut = written(tmp_path / "cut.osm.pbf", MONACO.read_bytes()[:size])
    line = one_line_failure("map", "build", str(cut), "-o", str(tmp_path / "out.graph.npz"))
    assert "cut.osm.pbf" in line and "cannot read" in line and "as OSM" in line, line


@needs_shared("osm/monaco.osm.pbf")
def test_map_build_of_a_pbf_cut_between_blocks_says_what_it_read(tmp_path: Path):
    """Cut after its header block a .pbf is still well-formed (osmium cannot tell): say that it holds nothing."""
    cut = written(tmp_path / "cut.osm.pbf", MONACO.read_bytes()[:203])
    line = one_line_failure("map", "build", str(cut), "-o", str(tmp_path / "out.graph.npz"))
    assert "no walkable ways in" in line and "cut.osm.pbf" in line and "ways read: 0" in line, line


@pytest.mark.parametrize("out", ["/proc/nope/x.npz", "/proc/version"])
def test_map_build_to_an_unwritable_path_is_one_line_naming_it(out: str):
    line = one_line_failure("map", "build", str(SMALL_OSM), "-o", out)
    assert line.startswith("wayfinder map:") and f"cannot write map file {out}:" in line, line


def test_map_build_to_a_directory_is_one_line_and_leaves_nothing(tmp_path: Path):
    folder = tmp_path / "maps"
    folder.mkdir()
    line = one_line_failure("map", "build", str(SMALL_OSM), "-o", str(folder))
    assert str(folder) in line and "directory" in line, line
    assert sorted(tmp_path.rglob("*")) == [folder]


def test_run_routing_with_an_unknown_profile_lists_the_profiles():
    line = one_line_failure("run", "routing", "--set", "profile=nosuch")
    assert line.startswith("wayfinder routing:") and "'nosuch'" in line, line
    assert "cautious" in line and "default" in line, line


@needs_shared("osm/pyrosm_test.osm.pbf")
def test_map_build_off_a_terminal_says_on_stderr_how_much_it_read(tmp_path: Path):
    out = tmp_path / "test.graph.npz"
    result = subprocess.run(
        [*WAYFINDER, "map", "build", str(PYROSM_TEST), "-o", str(out)], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 0 and "walkable ways kept" in result.stdout, result.stderr[-2000:]
    lines = result.stderr.splitlines()
    assert "\r" not in result.stderr and lines, result.stderr
    assert lines[-1].startswith("map build pyrosm_test.osm.pbf: 16,875 OSM objects read, 14,222 nodes and 2,653 ways")


def test_replay_off_a_terminal_says_on_stderr_how_many_messages_it_put(tmp_path: Path, runtime: RuntimeSettings):
    path = tmp_path / "walk.mcap"
    topic = registry.topic("sonar.ranges")
    with path.open("wb") as stream:
        log = McapLog(stream)
        for i in range(1, 51):
            log.write(topic.key("recorded"), topic, sensors_pb2.SonarRanges().SerializeToString(), i * 10_000_000)
        log.close()
    result = subprocess.run(
        [*WAYFINDER, "replay", str(path), "--rate", "max"],
        env=bus_env(runtime),
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 0 and "replayed 50 messages" in result.stdout, result.stderr[-2000:]
    progress = [line for line in result.stderr.splitlines() if line.startswith("replay walk.mcap:")]
    assert "\r" not in result.stderr and progress, result.stderr
    assert progress[-1].startswith("replay walk.mcap: 100% 50 of 50 messages, ")
