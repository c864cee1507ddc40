"""Ingest costs: the camera service's per-frame cost (rectify, build, publish) for a 640x480 stereo
pair and an RGB-D frame, and sonar line-to-bus latency through the real driver on a pseudo-terminal.
Writes bench/results/ingest.json and prints a table.

    .venv/bin/python -m bench.ingest [--frames 200] [--lines 200]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import threading
import time
import tty
from pathlib import Path

import cv2
import numpy as np
import zenoh

from bench.common import percentiles_ms, write_results
from services.camera.calibration import Rectifier, StereoCalibration
from services.camera.service import Framer, Settings
from services.sonar.protocol import encode_wfson
from wayfinder import registry
from wayfinder.bus import free_port, subscribe_raw, zenoh_config
from wayfinder.domain.frames import depth_frame
from wayfinder.msgs import image_pb2, sensors_pb2
from wayfinder.service import Service
from wayfinder.settings import REPO_ROOT, RuntimeSettings

CALIBRATION = REPO_ROOT / "deploy" / "calibration" / "opencv_sample_stereo.json"
SAMPLE = REPO_ROOT.parent / "shared" / "data" / "stereo_calib"


def camera_costs(runtime: RuntimeSettings, frames: int) -> dict:
    rectifier = Rectifier.from_calibration(StereoCalibration.load(CALIBRATION))
    framer = Framer(Settings(layout="side_by_side", calibration=CALIBRATION), rectifier)
    left, right = cv2.imread(str(SAMPLE / "left01.jpg")), cv2.imread(str(SAMPLE / "right01.jpg"))
    color = left
    depth = (np.random.default_rng(0).random((480, 640)) * 8000).astype(np.uint16)
    out: dict[str, list[float]] = {
        "stereo_rectify_build_ms": [],
        "stereo_publish_ms": [],
        "rgbd_build_ms": [],
        "rgbd_publish_ms": [],
    }
    with Service("camera", runtime) as svc, zenoh.open(zenoh_config(runtime)) as sink:
        got = []
        subs = [
            subscribe_raw(sink, registry.topic(n).key(runtime.rig), lambda s: got.append(1))
            for n in ("camera.stereo", "camera.rgbd")
        ]
        stereo, rgbd = svc.publisher(registry.topic("camera.stereo")), svc.publisher(registry.topic("camera.rgbd"))
        while not (stereo.matched and rgbd.matched):
            time.sleep(0.01)
        for _ in range(frames):
            t0 = time.perf_counter()
            _, pair, _ = framer.messages([left, right], None)
            t1 = time.perf_counter()
            stereo.put(pair)
            t2 = time.perf_counter()
            k = image_pb2.CameraIntrinsics(width_px=640, height_px=480, fx_px=615.0, fy_px=615.0, cx_px=320, cy_px=240)
            frame = depth_frame(depth, color, k, depth_scale_m=0.001, min_range_m=0.2, max_range_m=10.0)
            t3 = time.perf_counter()
            rgbd.put(frame)
            t4 = time.perf_counter()
            for key, a, b in (
                ("stereo_rectify_build_ms", t0, t1),
                ("stereo_publish_ms", t1, t2),
                ("rgbd_build_ms", t2, t3),
                ("rgbd_publish_ms", t3, t4),
            ):
                out[key].append((b - a) * 1e3)
            time.sleep(1 / 30)
        for sub in subs:
            sub.undeclare()
    result = {key: percentiles_ms(values[5:]) for key, values in out.items()}
    for kind in ("stereo", "rgbd"):
        build = "stereo_rectify_build_ms" if kind == "stereo" else "rgbd_build_ms"
        result[f"{kind}_total_p50_ms"] = round(result[build]["p50_ms"] + result[f"{kind}_publish_ms"]["p50_ms"], 3)
    return result


def sonar_latency(runtime: RuntimeSettings, lines: int) -> dict:
    tmp = Path(tempfile.mkdtemp())
    master, slave = os.openpty()
    tty.setraw(slave)
    link = tmp / "belt"
    link.symlink_to(os.ttyname(slave))
    env = {k: v for k, v in os.environ.items() if not k.startswith("WF_")}
    env.update(
        WF_RIG=runtime.rig, WF_ZENOH_CONNECT=",".join(runtime.zenoh_connect or []), WF_ZENOH_LISTEN="tcp/127.0.0.1:0"
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "wayfinder", "run", "sonar", "--set", f"port={link}"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    sent: dict[int, int] = {}
    latencies: list[float] = []
    arrived = threading.Event()

    def on_sweep(sample: zenoh.Sample) -> None:
        now = time.monotonic_ns()
        msg = sensors_pb2.SonarRanges.FromString(sample.payload.to_bytes())
        seq = round(msg.readings[0].range_m * 1000) - 1000
        if seq in sent:
            latencies.append((now - sent[seq]) / 1e6)
        arrived.set()

    with zenoh.open(zenoh_config(runtime)) as session:
        sub = subscribe_raw(session, registry.topic("sonar.ranges").key(runtime.rig), on_sweep)
        deadline = time.monotonic() + 15
        while not arrived.is_set() and time.monotonic() < deadline:  # until the driver is up
            os.write(master, encode_wfson(0, [1000, 1000, 1000, 1000]))
            arrived.wait(0.1)
        latencies.clear()
        for seq in range(1, lines + 1):
            sent[seq] = time.monotonic_ns()
            os.write(master, encode_wfson(seq, [1000 + seq % 3000, 1500, 1500, 1500]))
            time.sleep(0.05)
        time.sleep(0.3)
        sub.undeclare()
    proc.terminate()
    proc.wait(5)
    os.close(master)
    return {"lines": lines, "received": len(latencies), **percentiles_ms(latencies)}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=200)
    parser.add_argument("--lines", type=int, default=200)
    args = parser.parse_args()
    port = free_port()
    router = RuntimeSettings(zenoh_mode="router", zenoh_listen=[f"tcp/127.0.0.1:{port}"], zenoh_connect=[])
    runtime = RuntimeSettings(rig="bench", zenoh_connect=[f"tcp/127.0.0.1:{port}"], zenoh_listen=["tcp/127.0.0.1:0"])
    with zenoh.open(zenoh_config(router)):
        camera = camera_costs(runtime, args.frames)
        sonar = sonar_latency(runtime, args.lines)
    path = write_results("ingest", {"camera": camera, "sonar_line_to_bus": sonar})
    print(f"{'measure':<34}{'p50 ms':>9}{'p95 ms':>9}{'p99 ms':>9}")
    for key in ("stereo_rectify_build_ms", "stereo_publish_ms", "rgbd_build_ms", "rgbd_publish_ms"):
        s = camera[key]
        print(f"{'camera ' + key.removesuffix('_ms'):<34}{s['p50_ms']:>9.2f}{s['p95_ms']:>9.2f}{s['p99_ms']:>9.2f}")
    print(
        f"{'sonar line to bus':<34}{sonar['p50_ms']:>9.2f}{sonar['p95_ms']:>9.2f}{sonar['p99_ms']:>9.2f}"
        f"   ({sonar['received']} of {sonar['lines']} lines)"
    )
    print(
        f"640x480 stereo pair: {camera['stereo_total_p50_ms']:.2f} ms per frame; RGB-D frame: "
        f"{camera['rgbd_total_p50_ms']:.2f} ms (medians)"
    )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
