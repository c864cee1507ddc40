"""`wayfinder demo`: the whole compose stack on this machine for a while, its status, its recording."""

from __future__ import annotations

import collections
import threading
import time
from pathlib import Path

import zenoh

from services.recorder.mcap_log import read
from wayfinder import compose
from wayfinder.bus import free_port, zenoh_config
from wayfinder.launcher import Launcher
from wayfinder.settings import RuntimeSettings
from wayfinder.status import alive_services, collect, format_table


def run(seconds: float, recordings: Path) -> int:
    port = free_port()
    rig = "demo"
    variables = {"WAYFINDER_ROUTER_PORT": str(port), "WAYFINDER_BIND": "127.0.0.1", "WAYFINDER_RIG": rig}
    specs = compose.select(compose.load(variables=variables))
    names = {s.name for s in specs}
    launcher = Launcher(specs, emit=lambda line: print(line, flush=True))
    runtime = RuntimeSettings(rig=rig, zenoh_mode="client", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    started = time.monotonic()
    launcher.start()
    try:
        with zenoh.open(zenoh_config(runtime)) as session:
            while not names <= alive_services(session, rig) and time.monotonic() - started < 15:
                pass
            print(f"demo: {len(names)} services alive after {time.monotonic() - started:.1f} s; "
                  f"running {seconds:g} s", flush=True)
            threading.Event().wait(seconds)
            print(format_table(collect(session, rig, wait_s=1.5)), flush=True)
    finally:
        launcher.stop()
    newest = max(recordings.glob(f"{rig}-*.mcap"), key=lambda p: p.stat().st_mtime, default=None)
    if newest is not None:
        counts = collections.Counter(r.key for r in read(newest))
        print(f"recording {newest}: " + ", ".join(f"{k} x{n}" for k, n in sorted(counts.items())))
    return 0
