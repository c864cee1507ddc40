"""Makes the replay tests' recorded inputs: a simulated walk through the whole stack, recorded, and cut into the
small MCAP files under tests/replay/data/.

    python -m tests.replay.record --run straight_sidewalk        # walk, record (frames kept), cut
    python -m tests.replay.record recordings/eval-X.mcap          # cut an existing recording

Then regenerate the references (`python -m tests.replay.update`) and say why in the commit message.
The recording itself (hundreds of MB: the frames) stays under recordings/, which git ignores.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterable, Iterator
from pathlib import Path

from wayfinder import registry
from wayfinder.mcap_log import McapLog, Recorded, read
from wayfinder.msgs import audio_pb2, sensors_pb2

DATA = Path(__file__).parent / "data"
GUIDANCE_FILE = DATA / "guidance_inputs.mcap"
DEPTH_FILE = DATA / "depth_frames.mcap"
# What services/guidance/service.py subscribes to (detection.obstacles: none in the simulator's stack).
GUIDANCE_TOPICS = (
    "depth.obstacles",
    "depth.grid",
    "detection.obstacles",
    "sonar.ranges",
    "routing.guidance",
    "user.command",
)
DEPTH_TOPICS = ("camera.stereo", "imu.sample")
# The recorder keeps these (and the cues, to look at; the test computes its own).
RECORDED = (*GUIDANCE_TOPICS, *DEPTH_TOPICS, "guidance.cue")
NS = 1_000_000_000
# Seconds into the recording: on straight_sidewalk the route's first phrases, the beacon, the pole and the
# bollard ahead, a kerb (in the recording used, whose simulator ran at about half speed on a loaded machine).
START_S, DURATION_S = 8.0, 45.0
# The depth frames: consecutive frames this far into the recording (five obstacles in view live), and the IMU
# samples from IMU_LEAD_S before the first one (the gravity filter settles in about 0.5 s) up to the last.
FRAMES_AT_S, FRAMES, IMU_LEAD_S = 64.0, 5, 1.0
# The simulated walk has no user; these are what a user might press, at these seconds into the stretch.
COMMANDS = (
    (15.0, audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_REPEAT_LAST)),
    (22.0, audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY, verbosity=audio_pb2.VERBOSITY_ALL)),
    (30.0, audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_REPEAT_LAST)),
    (
        36.0,
        audio_pb2.UserCommand(kind=audio_pb2.USER_COMMAND_KIND_SET_VERBOSITY, verbosity=audio_pb2.VERBOSITY_BEEPS_ONLY),
    ),
)


def run_walk(scenario: str) -> Path:
    """Runs the scenario through the stack with the recorder on (frames included) and returns the recording."""
    from wayfinder.tools import evaluate

    os.environ["WF_RECORDER_TOPICS"] = ",".join(RECORDED)
    evaluate.DEMO_RECORDING_EXCLUDES = ""  # the demo drops the frames; the depth replay needs them
    before = set(Path("recordings").glob(f"{evaluate.RIG}-*.mcap"))
    evaluate.run_scenario(scenario, 1.0, record=True)
    new = sorted(set(Path("recordings").glob(f"{evaluate.RIG}-*.mcap")) - before, key=lambda p: p.stat().st_mtime)
    if not new:
        raise SystemExit("the walk left no recording under recordings/")
    return new[-1]


def _window(messages: Iterable[Recorded], start_ns: int, end_ns: int) -> Iterator[Recorded]:
    return (m for m in messages if start_ns <= m.log_time_ns < end_ns)


def _write(path: Path, messages: Iterable[Recorded]) -> int:
    with path.open("wb") as stream:
        out = McapLog(stream)
        for m in messages:
            out.write(m.key, m.topic, m.payload, m.log_time_ns)
        out.close()
    return out.written


def _commands(messages: list[Recorded], start_ns: int) -> list[Recorded]:
    """Recorded-style user commands: keyed, stamped (header.stamp_ns on the monotonic clock of the other
    messages, header.wall_ns the log time) and logged as the dashboard's would be."""
    topic = registry.topic("user.command")
    rig, _ = registry.split_key(messages[0].key)
    sonar = next(m for m in messages if m.topic.name == "sonar.ranges")
    s = sensors_pb2.SonarRanges.FromString(sonar.payload).header
    mono_minus_wall = s.stamp_ns - s.wall_ns
    out = []
    for seq, (at_s, cmd) in enumerate(COMMANDS):
        log_ns = start_ns + int(at_s * NS)
        msg = audio_pb2.UserCommand()
        msg.CopyFrom(cmd)
        msg.header.stamp_ns, msg.header.wall_ns = log_ns + mono_minus_wall, log_ns
        msg.header.seq, msg.header.source, msg.header.valid = seq, "dashboard", True
        out.append(Recorded(topic.key(rig), topic, msg.SerializeToString(), log_ns))
    return out


def cut(recording: Path) -> None:
    guidance = list(read(recording, GUIDANCE_TOPICS))
    if not guidance:
        raise SystemExit(f"{recording}: none of {', '.join(GUIDANCE_TOPICS)}")
    first_ns = guidance[0].log_time_ns
    start_ns = first_ns + int(START_S * NS)
    end_ns = start_ns + int(DURATION_S * NS)
    stretch = list(_window(guidance, start_ns, end_ns))
    if not any(m.topic.name == "user.command" for m in stretch):
        stretch = sorted(stretch + _commands(stretch, start_ns), key=lambda m: m.log_time_ns)
    DATA.mkdir(parents=True, exist_ok=True)
    n = _write(GUIDANCE_FILE, stretch)
    print(f"{GUIDANCE_FILE}: {n} messages, {GUIDANCE_FILE.stat().st_size / 1e3:.0f} kB")

    depth = list(read(recording, DEPTH_TOPICS))
    frames = [m for m in depth if m.topic.name == "camera.stereo" and m.log_time_ns >= first_ns + FRAMES_AT_S * NS]
    frames = frames[:FRAMES]
    if len(frames) < FRAMES:
        raise SystemExit(f"{recording}: fewer than {FRAMES} stereo frames after {FRAMES_AT_S} s")
    lo, hi = frames[0].log_time_ns - int(IMU_LEAD_S * NS), frames[-1].log_time_ns
    kept = [m for m in depth if lo <= m.log_time_ns <= hi and (m.topic.name == "imu.sample" or m in frames)]
    n = _write(DEPTH_FILE, kept)
    print(f"{DEPTH_FILE}: {n} messages ({FRAMES} frames), {DEPTH_FILE.stat().st_size / 1e3:.0f} kB")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("recording", nargs="?", type=Path, help="an MCAP recording with frames (see --run)")
    p.add_argument("--run", metavar="SCENARIO", help="walk this scenario first and cut its recording")
    args = p.parse_args(argv)
    if args.run:
        recording = run_walk(args.run)
    elif args.recording:
        recording = args.recording
    else:
        p.error("give a recording or --run SCENARIO")
    print(f"cutting {recording}")
    cut(recording)
    return 0


if __name__ == "__main__":
    sys.exit(main())
