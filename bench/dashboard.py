"""Does watching slow the warnings? bench.guidance_audio's frame-to-sound and sonar-to-sound through the running
depth, guidance and audio services, three times: without the dashboard, with it and no page watching, and with it
and N pages watching (each fetches the map once, then follows the server-sent events, as the page does; plain HTTP
clients in this process, not browsers, whose drawing would run on the watchers' own devices). Also what the pages
get: the update latency (a cue's publication, its header's wall_ns, to its arrival in a watcher's event stream; the
backlog a page is sent when it connects left out) and the rate of updates each watcher receives (at most push_hz);
and the dashboard service's own CPU while they watch. Writes bench/results/dashboard.json and prints a table.

    .venv/bin/python -m bench.dashboard [--seconds 40] [--watchers 10]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import httpx2
import psutil

from bench.common import percentiles_ms, write_results
from bench.guidance_audio import measure
from wayfinder.bus import free_port

PASSWORD = "bench-operator"
BUDGET = 1.10  # the bound: watched, frame-to-sound p95 within 10 % of unwatched


@dataclass
class Watched:
    watchers: int
    updates: list[int] = field(default_factory=list)  # server-sent events received, per watcher
    latencies_ms: list[list[float]] = field(default_factory=list)  # per watcher: cue published to received
    cpu_percent: float | None = None  # of one core, the dashboard process, while watched
    seconds: float = 0.0


def _watch(url: str, token: str, stop: threading.Event, counts: list[int], latencies_ms: list[float]) -> None:
    headers = {"Authorization": f"Bearer {token}", "Accept-Encoding": "gzip"}
    httpx2.get(f"{url}/api/map", headers=headers, timeout=10).raise_for_status()
    with httpx2.stream("GET", f"{url}/api/events", headers=headers, timeout=10) as r:
        for line in r.iter_lines():
            if line.startswith("data: "):
                received_ns = time.time_ns()
                counts[0] += 1
                cues = json.loads(line.removeprefix("data: ")).get("cues", []) if counts[0] > 1 else []
                latencies_ms.extend((received_ns - c["wall_ns"]) / 1e6 for c in cues if c["wall_ns"])
            if stop.is_set():
                return


@contextmanager
def dashboard(watched: Watched, env: dict[str, str]) -> Iterator[None]:
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "wayfinder", "run", "dashboard", "--set", f"port={port}"],
        env={**env, "WF_DASHBOARD_OPERATOR_PASSWORD": PASSWORD},
    )
    stop = threading.Event()
    counts = [[0] for _ in range(watched.watchers)]
    watched.latencies_ms = [[] for _ in range(watched.watchers)]
    threads = []
    try:
        deadline = time.monotonic() + 30
        while True:
            try:
                token = httpx2.post(f"{url}/api/login", json={"password": PASSWORD}, timeout=1).json()["token"]
                break
            except httpx2.HTTPError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        threads = [
            threading.Thread(target=_watch, args=(url, token, stop, counts[k], watched.latencies_ms[k]), daemon=True)
            for k in range(watched.watchers)
        ]
        for t in threads:
            t.start()
        process, started = psutil.Process(proc.pid), time.monotonic()
        cpu = process.cpu_times()
        yield
        used = process.cpu_times()
        watched.seconds = time.monotonic() - started
        watched.cpu_percent = round(100 * (used.user + used.system - cpu.user - cpu.system) / watched.seconds, 1)
    finally:
        stop.set()
        proc.terminate()
        proc.wait(15)
        for t in threads:
            t.join(5)
        watched.updates = [c[0] for c in counts]


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=40.0)
    parser.add_argument("--watchers", type=int, default=10)
    args = parser.parse_args()
    runs: dict[str, dict] = {"no_dashboard": measure(args.seconds)}
    for watchers in (0, args.watchers):
        watched = Watched(watchers)
        runs[f"dashboard_{watchers}_watching"] = {
            **measure(args.seconds, beside=lambda env, w=watched: dashboard(w, env)),
            "dashboard_cpu_percent": watched.cpu_percent,
            "dashboard_seconds": round(watched.seconds, 1),
            "updates_per_watcher": watched.updates,
            "update_hz_per_watcher": [round(n / watched.seconds, 2) for n in watched.updates]
            if watched.seconds
            else [],
            "update_latency": percentiles_ms([ms for each in watched.latencies_ms for ms in each]),
        }
    base = runs["dashboard_0_watching"]["frame_to_sound_320x240"].get("p95_ms")
    loaded = runs[f"dashboard_{args.watchers}_watching"]["frame_to_sound_320x240"].get("p95_ms")
    ratio = round(loaded / base, 3) if base and loaded else None
    results = {
        "watchers": args.watchers,
        "seconds": args.seconds,
        "runs": runs,
        "frame_to_sound_p95_ratio": ratio,
        "budget_ratio": BUDGET,
    }
    path = write_results("dashboard", results)
    nan = float("nan")
    print(
        f"{'run':<24}{'frame p50':>10}{'frame p95':>10}{'sonar p95':>10}{'dash CPU %':>11}"
        f"{'update p50':>11}{'update p95':>11}{'updates/s':>10}"
    )
    for name, r in runs.items():
        frame, sonar, update = r["frame_to_sound_320x240"], r["sonar_to_sound"], r.get("update_latency", {})
        cpu, rates = r.get("dashboard_cpu_percent"), r.get("update_hz_per_watcher")
        print(
            f"{name:<24}{frame.get('p50_ms', nan):>10.1f}{frame.get('p95_ms', nan):>10.1f}"
            f"{sonar.get('p95_ms', nan):>10.1f}{'' if cpu is None else cpu:>11}"
            f"{update.get('p50_ms', nan):>11.1f}{update.get('p95_ms', nan):>11.1f}"
            f"{statistics.median(rates) if rates else nan:>10.2f}"
        )
    verdict = "within" if ratio is not None and ratio <= BUDGET else "NOT within"
    print(f"frame-to-sound p95 watched / unwatched: {ratio} ({verdict} {BUDGET:g}); wrote {path}")


if __name__ == "__main__":
    main()
