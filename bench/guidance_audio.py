"""Warning latency through the running services: sonar sweeps and 320x240 stereo frames in, sound out.
Runs router, depth, guidance and audio (into a WAV) as processes, as `wayfinder up` does but scheduled as on a rig
(the safety path and depth in real time; `--one-machine`: as `wayfinder up`); this process plays the belt and the
camera, at normal priority. Writes bench/results/guidance_audio.json and prints a table.

    .venv/bin/python -m bench.guidance_audio [--seconds 20]

- sonar-to-cue: an echo appears in a sweep (stamped when sent) -> the first beep guidance sends for it;
- frame-to-cue: a stereo pair's capture stamp -> a cue made from it (guidance ticks on each obstacle list, so
  the cue follows the depth.obstacles that carried the frame's stamp);
- cue-to-first-sample: the cue's stamp -> its first sample in the WAV (the audio service's cue log);
- to-sound: the two joined per cue. Decision and render times per cue are bench.guidance_decide and
  bench.audio_render.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

import zenoh

from bench.common import percentiles_ms, write_results
from bench.depth import pairs
from wayfinder import realtime, registry
from wayfinder.bus import free_port, zenoh_config
from wayfinder.domain.rig import BELT, SONAR_FOV_DEG, SONAR_MAX_M, SONAR_MIN_M
from wayfinder.msgs import audio_pb2, health_pb2, image_pb2, perception_pb2, sensors_pb2
from wayfinder.settings import RuntimeSettings
from wayfinder.tools import compose

RIG = "bench"
TARGETS_MS = {"sonar_to_sound_p95": 30.0, "frame_to_sound_p95": 50.0}
SWEEP_HZ, FRAME_HZ = 10, 15
TRIGGERED_NS = 10_000_000
CLIP_FRAMES = 600  # 42 s of walking, 50 m


def sweep(echo_m: float | None) -> sensors_pb2.SonarRanges:
    """One belt sweep: an echo on the centre-left sensor when echo_m is given, nothing elsewhere."""
    msg = sensors_pb2.SonarRanges()
    for i, sensor in enumerate(BELT):
        near = echo_m is not None and i == 1
        msg.readings.add(
            sensor_id=sensor.sensor_id,
            range_m=echo_m if near else 0.0,
            valid=near,
            fov_deg=SONAR_FOV_DEG,
            azimuth_deg=sensor.azimuth_deg,
            min_range_m=SONAR_MIN_M,
            max_range_m=SONAR_MAX_M,
        )
    return msg


class Log:
    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.cues: list[tuple[int, audio_pb2.Cue]] = []  # (arrival ns, cue)
        self.obstacles: list[tuple[int, int]] = []  # (arrival ns, frame stamp)
        self.health: dict[str, health_pb2.ServiceHealth] = {}  # the last from each service

    def on_cue(self, sample: zenoh.Sample) -> None:
        with self.lock:
            self.cues.append((time.monotonic_ns(), audio_pb2.Cue.FromString(sample.payload.to_bytes())))

    def on_health(self, sample: zenoh.Sample) -> None:
        msg = health_pb2.ServiceHealth.FromString(sample.payload.to_bytes())
        with self.lock:
            self.health[msg.service] = msg

    def stages_ms(self) -> dict[str, dict[str, dict[str, float]]]:
        """Each service's own latencies (its last 1000 of each, from its health): where a frame's time went."""
        with self.lock:
            return {
                name: {
                    w.name: {"count": w.count, "p50_ms": round(w.p50_ms, 2), "p95_ms": round(w.p95_ms, 2)}
                    for w in h.latencies
                }
                for name, h in sorted(self.health.items())
            }

    def on_obstacles(self, sample: zenoh.Sample) -> None:
        msg = perception_pb2.ObstacleList.FromString(sample.payload.to_bytes())
        with self.lock:
            self.obstacles.append((time.monotonic_ns(), msg.header.stamp_ns))


def pace(period_s: float, until: float, send) -> None:
    k, t0 = 0, time.monotonic()
    while time.monotonic() < until:
        send(k)
        k += 1
        time.sleep(max(0.0, t0 + k * period_s - time.monotonic()))


def measure(
    seconds: float,
    with_detection: bool = False,
    beside: Callable[[dict[str, str]], AbstractContextManager[object]] | None = None,
    with_segmentation: bool = False,
    rig_scheduling: bool = True,
) -> dict:
    """The latencies of one run, `seconds` long (half sonar, half frames); with the detection service (its detector
    on) and the segmentation service beside depth when asked, and with whatever `beside(env)` runs (given the
    services' environment) around the measured part; the services scheduled as on a rig unless told not to (or
    refused real time: the result's `scheduling` says which)."""
    # A walk along the straight sidewalk past its pole, bollard, parked car, bin and tree, rendered, and played over
    # and over: the frames' cues come from each obstacle coming into view.
    frames = pairs(320, 240, min(int(FRAME_HZ * seconds / 2), CLIP_FRAMES))
    port = free_port()
    runtime = RuntimeSettings(rig=RIG, zenoh_mode="client", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    wav = Path(tempfile.mkdtemp(prefix="wayfinder-bench-")) / "heard.wav"
    env = {
        "WF_RIG": RIG,
        "WF_ZENOH_CONNECT": f"tcp/127.0.0.1:{port}",
        "WF_ZENOH_LISTEN": "tcp/127.0.0.1:0",
        "PATH": "/usr/bin:/bin",
    }
    # Each service with its settings as compose gives them on one machine (segmentation's niceness, say), and with a
    # rig's scheduling (the safety path and depth in real time) where this process may grant it.
    scheduling = "rig" if rig_scheduling and real_time_allowed() else "one machine"
    variables = {**compose.ONE_MACHINE, "WAYFINDER_RIG": RIG, "WAYFINDER_ROUTER_PORT": str(port)}
    if scheduling == "rig":  # compose's own priorities
        variables = {k: v for k, v in variables.items() if k not in compose.NO_REAL_TIME}
    specs = compose.load(variables=variables)
    router_env = {
        **env,
        "WF_ZENOH_CONNECT": "",
        "WF_ZENOH_LISTEN": f"tcp/127.0.0.1:{port}",
        "WF_RT_PRIORITY": specs["router"].environment["WF_RT_PRIORITY"],
    }
    run = [sys.executable, "-m", "wayfinder", "run"]
    procs = [subprocess.Popen([*run, "router"], env=router_env)]
    time.sleep(1.0)
    procs += [
        subprocess.Popen([*run, name, *extra], env={**env, **specs[name].environment})
        for name, extra in (
            ("depth", []),
            ("guidance", []),
            ("audio", ["--set", f"wav_path={wav}"]),
            *([("detection", [])] if with_detection else []),
            *([("segmentation", [])] if with_segmentation else []),
        )
    ]
    log, sent_echo = Log(), []
    try:
        with zenoh.open(zenoh_config(runtime)) as session, beside(env) if beside else nullcontext():
            subs = [
                session.declare_subscriber(registry.topic("guidance.cue").key(RIG), log.on_cue),
                session.declare_subscriber(registry.topic("depth.obstacles").key(RIG), log.on_obstacles),
                session.declare_subscriber(registry.topic("health").pattern(RIG), log.on_health),
            ]
            sonar_pub = session.declare_publisher(
                registry.topic("sonar.ranges").key(RIG), priority=zenoh.Priority.REAL_TIME, express=True
            )
            frame_pub = session.declare_publisher(registry.topic("camera.stereo").key(RIG))
            time.sleep(8.0)  # services up and compiled (numba) before measuring

            def send_sweep(k: int) -> None:
                echo = 1.5 if (k // 10) % 2 else None  # 1 s with an echo, 1 s without
                msg = sweep(echo)
                msg.header.stamp_ns, msg.header.valid = time.monotonic_ns(), True
                if echo is not None and (k % 10) == 0:
                    sent_echo.append(msg.header.stamp_ns)
                sonar_pub.put(msg.SerializeToString())

            pace(1 / SWEEP_HZ, time.monotonic() + seconds / 2, send_sweep)

            def send_frame(k: int) -> None:
                pair: image_pb2.StereoPair = frames[k % len(frames)]
                pair.header.stamp_ns, pair.header.valid = time.monotonic_ns(), True
                frame_pub.put(pair.SerializeToString())

            frames_from = time.monotonic_ns()
            pace(1 / FRAME_HZ, time.monotonic() + seconds / 2, send_frame)
            time.sleep(1.0)
            for s in subs:
                s.undeclare()
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(15)
    heard: dict[int, dict] = {}
    for c in json.loads(wav.with_suffix(".cues.json").read_text())["cue_starts"]:
        heard.setdefault(c["stamp_ns"], c)  # the first cue of a tick to start playing
    sonar_cue, sonar_sound, frame_cue, frame_sound = [], [], [], []
    for sent in sent_echo:
        first = next(
            (
                c
                for _, c in log.cues
                if c.header.stamp_ns >= sent and c.kind == audio_pb2.CUE_KIND_BEEP and "sonar" in c.reason
            ),
            None,
        )
        if first is not None and first.header.stamp_ns - sent < 1e9:
            sonar_cue.append((first.header.stamp_ns - sent) / 1e6)
            if first.header.stamp_ns in heard:
                sonar_sound.append((heard[first.header.stamp_ns]["first_sample_ns"] - sent) / 1e6)
    ticks: dict[int, list[audio_pb2.Cue]] = {}
    for _, cue in log.cues:
        if cue.header.stamp_ns >= frames_from and "camera" in cue.reason:
            ticks.setdefault(cue.header.stamp_ns, []).append(cue)
    for stamp in ticks:
        # Made from a frame: sent on the tick that an obstacle list triggered (within TRIGGERED_NS of its
        # arrival here), not on a later 50 Hz tick that repeats a beep. The warning sounds with the first of
        # that tick's cues to play (the beep, before the phrase).
        made_from = [frame for arrived, frame in log.obstacles if 0 <= stamp - arrived + 2_000_000 <= TRIGGERED_NS]
        if made_from:
            frame_cue.append((stamp - made_from[-1]) / 1e6)
            if stamp in heard:
                frame_sound.append((heard[stamp]["first_sample_ns"] - made_from[-1]) / 1e6)
    return {
        "sonar_to_cue": percentiles_ms(sonar_cue),
        "sonar_to_sound": percentiles_ms(sonar_sound),
        "frame_to_cue_320x240": percentiles_ms(frame_cue),
        "frame_to_sound_320x240": percentiles_ms(frame_sound),
        "cue_to_first_sample": percentiles_ms([c["latency_ms"] for c in heard.values()]),
        "cue_to_first_sample_beeps": percentiles_ms(
            [c["latency_ms"] for c in heard.values() if c["kind"] == "CUE_KIND_BEEP"]
        ),
        "scheduling": scheduling,
        "services_ms": log.stages_ms(),
        "targets_ms": TARGETS_MS,
    }


def real_time_allowed() -> bool:
    """Whether this process may put threads under real-time scheduling (root, CAP_SYS_NICE or an rtprio limit):
    tried on a thread of its own, which takes its scheduling with it when it ends."""
    refused: list[str | None] = []
    probe = threading.Thread(target=lambda: refused.append(realtime.enter(realtime.SAFETY_PRIORITY)))
    probe.start()
    probe.join()
    if refused[0]:
        print(f"{refused[0]}: measured with one machine's scheduling", file=sys.stderr)
    return refused[0] is None


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--one-machine", action="store_true", help="no real-time scheduling, as `wayfinder up`")
    args = parser.parse_args()
    results = measure(args.seconds, rig_scheduling=not args.one_machine)
    path = write_results("guidance_audio", results)
    print_table(results)
    print(f"wrote {path}")


def print_table(results: dict) -> None:
    print(f"scheduling: {results['scheduling']}")
    print(f"{'path':<26}{'count':>6}{'p50 ms':>9}{'p95 ms':>9}{'p99 ms':>9}")
    for name, r in results.items():
        if isinstance(r, dict) and name != "targets_ms" and r.get("count"):
            print(f"{name:<26}{r['count']:>6}{r['p50_ms']:>9.1f}{r['p95_ms']:>9.1f}{r['p99_ms']:>9.1f}")
    for key, target in TARGETS_MS.items():
        got = results[key.removesuffix("_p95") + ("_320x240" if key.startswith("frame") else "")].get("p95_ms")
        print(f"{key}: {got} ms (target <= {target:g}) {'ok' if got is not None and got <= target else 'MISSED'}")


if __name__ == "__main__":
    main()
