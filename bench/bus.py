"""Bus latency between two processes: 640x480x3 frames at 30 Hz, and 1 kB safety messages at 100 Hz
while the frames flow. Writes bench/results/bus.json and prints a table.

    .venv/bin/python -m bench.bus [--seconds 10]

Each case runs a publisher process and a subscriber process (Wayfinder services on a local router,
as `wayfinder up` runs them); latency is the subscriber handler's monotonic time minus the header's
capture stamp, so it includes serialisation, transport, the latest-wins hand-off and decoding.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time

import psutil
import zenoh

from bench.common import percentiles_ms, write_results
from wayfinder import registry
from wayfinder.bus import free_port, zenoh_config
from wayfinder.msgs import image_pb2, perception_pb2
from wayfinder.service import Service
from wayfinder.settings import RuntimeSettings

FRAMES = registry.topic("camera.color")
SAFETY = registry.topic("depth.obstacles")
FRAME_HZ, SAFETY_HZ = 30, 100
WARMUP_S = 1.0
TARGETS = {"frame_p99_ms": 5.0, "safety_p99_ms": 1.0}


def frame() -> image_pb2.Image:
    return image_pb2.Image(
        width_px=640, height_px=480, format=image_pb2.PIXEL_FORMAT_BGR8, step_bytes=1920, data=os.urandom(640 * 480 * 3)
    )


def safety_message() -> perception_pb2.ObstacleList:
    """About 1 kB: eight obstacles as the depth service reports them."""
    msg = perception_pb2.ObstacleList()
    for i in range(8):
        msg.obstacles.add(
            id=i,
            obstacle_class=perception_pb2.OBSTACLE_CLASS_OBSTRUCTION,
            label="bollard" * 8,
            hazard_level=perception_pb2.HAZARD_LEVEL_HIGH,
            bearing_deg=-30 + 8 * i,
            range_m=1.0 + i,
            height_band=perception_pb2.HEIGHT_BAND_BODY,
            width_m=0.3,
            height_m=1.0,
            urgent=i == 0,
            ttc_s=2.0,
            seen_by=[perception_pb2.SENSOR_KIND_STEREO, perception_pb2.SENSOR_KIND_SONAR],
        )
    return msg


def runtime_for(port: int, shm: bool) -> RuntimeSettings:
    return RuntimeSettings(
        rig="bench", zenoh_connect=[f"tcp/127.0.0.1:{port}"], zenoh_listen=["tcp/127.0.0.1:0"], zenoh_shm=shm
    )


def cpu_percent_since(proc: psutil.Process, start_cpu: float, start_wall: float) -> float:
    t = proc.cpu_times()
    return 100 * (t.user + t.system - start_cpu) / (time.monotonic() - start_wall)


def role_sub(port: int, shm: bool) -> None:
    """Subscriber: prints 'ready', collects latencies until stdin closes, prints them as JSON."""
    lat: dict[str, list[float]] = {FRAMES.name: [], SAFETY.name: []}
    started = time.monotonic()

    def handler(name: str):
        def on_msg(msg) -> None:
            now = time.monotonic_ns()
            if now / 1e9 - started > WARMUP_S:
                lat[name].append((now - msg.header.stamp_ns) / 1e6)

        return on_msg

    me = psutil.Process()
    with Service("guidance", runtime_for(port, shm)) as svc:
        svc.subscribe(FRAMES, handler(FRAMES.name), required=False)
        svc.subscribe(SAFETY, handler(SAFETY.name), required=False)
        print("ready", flush=True)
        cpu0, wall0 = sum(me.cpu_times()[:2]), time.monotonic()
        sys.stdin.read()
        cpu = cpu_percent_since(me, cpu0, wall0)
    print(json.dumps({"latency_ms": lat, "cpu_percent": cpu}), flush=True)


def role_pub(port: int, shm: bool, seconds: float, frames: bool, safety: bool) -> None:
    me = psutil.Process()
    with Service("camera", runtime_for(port, shm)) as svc:
        pubs = []
        if frames:
            pubs.append((svc.publisher(FRAMES), frame(), 1 / FRAME_HZ))
        if safety:
            pubs.append((svc.bus.publisher(SAFETY), safety_message(), 1 / SAFETY_HZ))
        deadline = time.monotonic() + 10
        while not all(p.matched for p, _, _ in pubs):
            if time.monotonic() > deadline:
                raise SystemExit("no subscriber matched within 10 s")
            time.sleep(0.01)
        cpu0, wall0 = sum(me.cpu_times()[:2]), time.monotonic()
        threads = [threading.Thread(target=_pace, args=(p, m, period, wall0 + seconds)) for p, m, period in pubs]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        print(json.dumps({"cpu_percent": cpu_percent_since(me, cpu0, wall0)}), flush=True)


def _pace(pub, msg, period: float, until: float) -> None:
    next_t = time.monotonic()
    while next_t < until:
        time.sleep(max(0.0, next_t - time.monotonic()))
        msg.header.Clear()
        pub.put(msg)
        next_t += period


def run_case(name: str, port: int, shm: bool, seconds: float, frames: bool, safety: bool) -> dict:
    me = [sys.executable, "-m", "bench.bus", "--port", str(port), "--shm", str(int(shm))]
    sub = subprocess.Popen([*me, "--role", "sub"], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert sub.stdout.readline().strip() == "ready"
    pub = subprocess.run(
        [*me, "--role", "pub", "--seconds", str(seconds), "--frames", str(int(frames)), "--safety", str(int(safety))],
        capture_output=True,
        text=True,
        check=True,
    )
    out, _ = sub.communicate("", timeout=30)
    got = json.loads(out.strip().splitlines()[-1])
    result = {
        "case": name,
        "shm": shm,
        "seconds": seconds,
        "publisher_cpu_percent": round(json.loads(pub.stdout.strip().splitlines()[-1])["cpu_percent"], 1),
        "subscriber_cpu_percent": round(got["cpu_percent"], 1),
    }
    if frames:
        result["frame"] = percentiles_ms(got["latency_ms"][FRAMES.name])
    if safety:
        result["safety"] = percentiles_ms(got["latency_ms"][SAFETY.name])
    return result


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--role", choices=["sub", "pub"])
    parser.add_argument("--port", type=int)
    parser.add_argument("--shm", type=int, default=1)
    parser.add_argument("--frames", type=int, default=1)
    parser.add_argument("--safety", type=int, default=1)
    args = parser.parse_args()
    if args.role == "sub":
        return role_sub(args.port, bool(args.shm))
    if args.role == "pub":
        return role_pub(args.port, bool(args.shm), args.seconds, bool(args.frames), bool(args.safety))

    port = free_port()
    router = RuntimeSettings(zenoh_mode="router", zenoh_listen=[f"tcp/127.0.0.1:{port}"], zenoh_connect=[])
    cases = [
        ("frames 30 Hz", True, True, False),
        ("safety 100 Hz alone", True, False, True),
        ("frames + safety", True, True, True),
        ("frames + safety, SHM off", False, True, True),
    ]
    with zenoh.open(zenoh_config(router)):
        results = [run_case(name, port, shm, args.seconds, f, s) for name, shm, f, s in cases]
    mixed = results[2]
    summary = {"frame_p99_ms": mixed["frame"]["p99_ms"], "safety_p99_ms": mixed["safety"]["p99_ms"]}
    path = write_results("bus", {"cases": results, "summary": summary, "targets": TARGETS})
    print(
        f"{'case':<28}{'stream':<8}{'n':>6}{'p50 ms':>9}{'p95 ms':>9}{'p99 ms':>9}{'max ms':>9}"
        f"{'pub cpu%':>10}{'sub cpu%':>10}"
    )
    for r in results:
        for stream in ("frame", "safety"):
            if stream in r:
                s = r[stream]
                print(
                    f"{r['case']:<28}{stream:<8}{s['count']:>6}{s['p50_ms']:>9.2f}{s['p95_ms']:>9.2f}"
                    f"{s['p99_ms']:>9.2f}{s['max_ms']:>9.2f}{r['publisher_cpu_percent']:>10.1f}"
                    f"{r['subscriber_cpu_percent']:>10.1f}"
                )
    for key, target in TARGETS.items():
        print(f"{key}: {summary[key]:.2f} (target <= {target}) {'ok' if summary[key] <= target else 'MISSED'}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
