"""Killing the depth service while the simulator walks: the user hears the loss within 1.5 s, sonar warnings go
on, and the recovery is said after the restart. Real processes on the bus, the audio into a WAV. Every service
keeps the simulator's clock (WF_CLOCK=sim): the 80 bollards' renders and depth fill both cores, the lock-step
simulator falls behind real time, and on the host's clock its inputs would flap stale (camera lost, back, lost...)
until nothing was left to say at the kill. The loss is timed on both clocks."""

from __future__ import annotations

import contextlib
import json
import signal
import subprocess
import time
from pathlib import Path

import pytest
import yaml
import zenoh

from tests.helpers import (
    LivelinessWatch,
    Watch,
    bound_s,
    bus_env,
    needs_shared,
    needs_simulator,
    start,
    wait_said,
    wait_until,
)
from wayfinder.bus import zenoh_config
from wayfinder.msgs import audio_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = [pytest.mark.realtime, needs_shared("osm/monaco.osm.pbf"), needs_simulator]

HEARD_WITHIN_S = 1.5
# Sonar warnings go on within this much simulated time after the loss: a bollard alongside (a lateral bin) beeps
# again every lateral_beep_period_s (4 s). On the wall clock that is up to 40 s when the loaded simulator runs at
# 0.1x, so the wait follows the simulator's clock.
SONAR_GOES_ON_S = 5.0
# The straight sidewalk lined with bollards on both sides: the belt's side sensors have one in view all along.
LINED_WALK = {
    "name": "bollard_lined_walk",
    "start": {"lat": 43.7416925, "lon": 7.4281807},
    "destination": {"lat": 43.7423051, "lon": 7.4285268},
    "duration_s": 120,
    "obstacles": [
        {"kind": "bollard", "along_m": 2 + 1.5 * i, "offset_m": side * 0.9} for i in range(40) for side in (-1, 1)
    ],
}


def said(watch: Watch, words: str, after_ns: int = 0) -> list[audio_pb2.Cue]:
    return [
        c
        for c in watch.snapshot()
        if c.kind == audio_pb2.CUE_KIND_SPEECH and words in c.text and c.header.stamp_ns >= after_ns
    ]


def sonar_warnings(watch: Watch, after_ns: int) -> list[audio_pb2.Cue]:
    return [
        c
        for c in watch.snapshot()
        if c.kind == audio_pb2.CUE_KIND_BEEP and "range from sonar" in c.reason and c.header.stamp_ns >= after_ns
    ]


def test_depth_killed_is_heard_within_1_5_s_sonar_goes_on_and_its_return_is_said(
    runtime: RuntimeSettings, tmp_path: Path
):
    wav = tmp_path / "heard.wav"
    scenario = tmp_path / "lined.yaml"
    scenario.write_text(yaml.safe_dump(LINED_WALK))
    env = bus_env(runtime, WF_CLOCK="sim")
    procs = {}
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        cues = Watch(session, runtime.rig, "guidance.cue", "guidance")
        ticks = Watch(session, runtime.rig, "sim.clock", "sim")
        try:
            # At 15 Hz the lock-step simulator falls to 0.2-0.5 of real time; at 5 Hz it keeps closer to it.
            procs["sim"] = start(["run", "sim", "--set", f"scenario={scenario}", "--set", "camera_rate_hz=5"], env)
            procs["depth"] = start(["run", "depth"], env)
            procs["guidance"] = start(["run", "guidance"], env)
            procs["audio"] = start(["run", "audio", "--set", f"wav_path={wav}"], env)
            for name in procs:
                alive.wait_for(name, "put", timeout_s=40)
            wait_until(
                lambda: (
                    cues.health is not None
                    and any(i.topic == "depth.obstacles" and i.received > 20 for i in cues.health.inputs)
                ),
                40,
                "guidance receiving depth obstacles",
            )
            killed_ns, killed_wall_ns = ticks.snapshot()[-1].header.stamp_ns, time.time_ns()
            procs["depth"].send_signal(signal.SIGKILL)
            procs["depth"].wait(5)
            lost = wait_said(cues, "camera lost", killed_ns, bound_s(5))
            assert (lost.header.stamp_ns - killed_ns) / 1e9 < bound_s(HEARD_WITHIN_S)
            assert (lost.header.wall_ns - killed_wall_ns) / 1e9 < bound_s(HEARD_WITHIN_S)
            sonar_by_ns = lost.header.stamp_ns + int(SONAR_GOES_ON_S * 1e9)
            wait_until(
                lambda: (
                    sonar_warnings(cues, lost.header.stamp_ns) or ticks.snapshot()[-1].header.stamp_ns > sonar_by_ns
                ),
                120,
                f"a sonar warning or {SONAR_GOES_ON_S} s of simulated time after the loss",
            )
            first = sonar_warnings(cues, lost.header.stamp_ns)
            assert first and first[0].header.stamp_ns <= sonar_by_ns, (
                f"no sonar warning within {SONAR_GOES_ON_S} s (simulated) after the loss"
            )
            procs["depth"] = start(["run", "depth"], env)
            wait_until(lambda: said(cues, "camera back", killed_ns), 40, "the return said")
        finally:
            for p in procs.values():
                p.terminate()
            outputs = {}
            for name, p in procs.items():
                try:
                    outputs[name] = p.communicate(timeout=15)[0]
                except subprocess.TimeoutExpired:
                    p.send_signal(signal.SIGUSR1)  # every thread's stack into its output: where it hangs
                    with contextlib.suppress(subprocess.TimeoutExpired):
                        p.wait(1)
                    p.kill()
                    outputs[name] = p.communicate()[0]
                    raise AssertionError(f"{name} did not stop on SIGTERM: {outputs[name][-8000:]}") from None
    assert procs["audio"].returncode == 0, outputs["audio"][-2000:]
    # What the user heard: the speech cue's first sample in the WAV, on the same (simulated) clock.
    log = json.loads(wav.with_suffix(".cues.json").read_text())
    heard = [c for c in log["cue_starts"] if c["stamp_ns"] == lost.header.stamp_ns and c["kind"] == "CUE_KIND_SPEECH"]
    assert heard, f"the loss message was never played: {log['cue_starts'][-10:]}"
    delays = {
        "said (sim clock)": (lost.header.stamp_ns - killed_ns) / 1e9,
        "said (wall clock)": (lost.header.wall_ns - killed_wall_ns) / 1e9,
        "heard": (heard[0]["first_sample_ns"] - killed_ns) / 1e9,
    }
    print("depth killed: " + ", ".join(f"{k} after {v:.2f} s" for k, v in delays.items()))  # for a series under load
    assert delays["heard"] < bound_s(HEARD_WITHIN_S)
