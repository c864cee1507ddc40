"""A service as a real process: liveliness, hang detection, clean exit on signals."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh

from tests.helpers import WAYFINDER, LivelinessWatch, Watch, bound_s, bus_env, start, wait_until
from wayfinder import registry
from wayfinder.msgs import health_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.realtime


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_service_is_alive_then_exits_cleanly_within_2_s(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path, sig
):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        proc.send_signal(sig)
        started = time.monotonic()
        rc = proc.wait(timeout=bound_s(5))
        took = time.monotonic() - started
    finally:
        proc.kill()
    output = proc.stdout.read()
    assert rc == 0, output
    assert took < bound_s(2.0), f"exit took {took:.2f} s"
    watch.wait_for("recorder", "delete", timeout_s=1)
    assert (tmp_path / "r.mcap").stat().st_size > 0


def test_hung_service_loses_liveliness_within_1_s(runtime: RuntimeSettings, session: zenoh.Session, tmp_path):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        proc.send_signal(signal.SIGSTOP)
        noticed_s = watch.wait_for("recorder", "delete", timeout_s=bound_s(3))
        proc.send_signal(signal.SIGCONT)
        watch.wait_for("recorder", "put", count=2, timeout_s=5)
    finally:
        proc.kill()
        proc.wait()
    assert noticed_s < bound_s(1.0), f"hang noticed after {noticed_s:.2f} s"


def thread_stat(pid: int, field: int) -> dict[str, int]:
    """Every thread of process `pid`, "name/tid", with field `field` of its /proc stat (numbered as in proc(5))."""
    values = {}
    for tid in os.listdir(f"/proc/{pid}/task"):
        stat = Path(f"/proc/{pid}/task/{tid}/stat").read_text()
        name, fields = stat[stat.index("(") + 1 : stat.rindex(")")], stat[stat.rindex(")") + 2 :].split()
        values[f"{name}/{tid}"] = int(fields[field - 3])  # fields counted from the state (field 3)
    return values


def zenoh_threads(values: dict[str, int]) -> list[str]:
    return [name for name in values if name.startswith(("rx-", "tx-", "net-"))]


@pytest.mark.skipif(os.geteuid() != 0, reason="real-time scheduling needs root (CAP_SYS_NICE) here")
def test_with_wf_rt_priority_every_thread_of_a_service_runs_in_real_time(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path
):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime, WF_RT_PRIORITY="10"))
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        policies = thread_stat(proc.pid, 41)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert zenoh_threads(policies), f"no zenoh threads among {sorted(policies)}"
    assert all(policy == os.SCHED_RR for policy in policies.values()), policies


def test_with_wf_nice_every_thread_of_a_service_yields_the_cpu(runtime: RuntimeSettings, session: zenoh.Session):
    watch = LivelinessWatch(session, runtime.rig)
    proc = start(["run", "segmentation"], bus_env(runtime, WF_NICE="10"))
    try:
        watch.wait_for("segmentation", "put", timeout_s=bound_s(20))
        nice = thread_stat(proc.pid, 19)
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    assert zenoh_threads(nice), f"no zenoh threads among {sorted(nice)}"
    assert set(nice.values()) == {10}, nice


@pytest.mark.skipif(shutil.which("setpriv") is None, reason="needs setpriv (util-linux) to drop CAP_SYS_NICE")
def test_a_refused_real_time_priority_is_one_line_and_the_service_runs_on_degraded(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path
):
    watch = LivelinessWatch(session, runtime.rig)
    health = Watch(
        session, runtime.rig, "health", "recorder", key=registry.topic("health").key(runtime.rig, "recorder")
    )
    env = bus_env(runtime, WF_RT_PRIORITY="10")
    args = [
        "setpriv",
        "--bounding-set",
        "-sys_nice",
        *WAYFINDER,
        "run",
        "recorder",
        "--set",
        f"output={tmp_path}/r.mcap",
    ]
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        wait_until(lambda: health.health is not None, bound_s(5), "the recorder's health")
        report = health.health
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    output = proc.stdout.read() if proc.stdout else ""
    refused = [line for line in output.splitlines() if "real-time priority 10 refused" in line]
    assert len(refused) == 1, output
    assert report.state == health_pb2.SERVICE_STATE_DEGRADED and "refused" in report.detail


# The real runtime (wayfinder.service.run) with a main that then holds the GIL for ever, as a bad pattern in a
# handler would (catastrophic backtracking: the regex engine never lets another thread run); no signal handler
# runs either, so only the watchdog, which waits outside the interpreter, can end it.
STUCK_SERVICE = """
import re, sys, types
from wayfinder import service
from wayfinder.settings import NoSettings

def main(svc, settings):
    svc.ready()
    re.match(r"(a+)+$", "a" * 64 + "b")

sys.exit(service.run("recorder", types.SimpleNamespace(Settings=NoSettings, main=main)))
"""


def test_a_service_whose_interpreter_is_stuck_exits_for_its_restart_policy(
    runtime: RuntimeSettings, session: zenoh.Session
):
    watch = LivelinessWatch(session, runtime.rig)
    health = Watch(
        session, runtime.rig, "health", "recorder", key=registry.topic("health").key(runtime.rig, "recorder")
    )
    env = bus_env(runtime, WF_WATCHDOG_S="2", WF_HEALTH_PERIOD_S="0.5")
    proc = subprocess.Popen(
        [sys.executable, "-c", STUCK_SERVICE], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        watch.wait_for("recorder", "put", timeout_s=10)
        alive_s = time.monotonic()
        rc = proc.wait(timeout=bound_s(10))
        took_s = time.monotonic() - alive_s
    finally:
        proc.kill()
    output = proc.stdout.read() if proc.stdout else ""
    assert rc != 0, output
    assert 2 <= took_s < bound_s(2 + 0.5 + 2), f"exited {took_s:.1f} s after it was alive"
    assert "Timeout" in output and "in main" in output, output  # every thread's stack: where it was stuck
    assert health.count() <= 2, "health went on while the interpreter was stuck"
