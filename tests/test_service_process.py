"""A service as a real process: liveliness, hang detection, clean exit on signals."""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
import zenoh

from tests.helpers import WAYFINDER, LivelinessWatch, Watch, bound_s, bus_env, start, wait_until
from wayfinder import registry
from wayfinder.settings import REPO_ROOT, RuntimeSettings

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


def thread_nices(pid: int) -> set[int]:
    """The nice level of every thread of a process (field 19 of /proc/<pid>/task/<tid>/stat)."""
    nices = set()
    for task in Path(f"/proc/{pid}/task").iterdir():
        with contextlib.suppress(FileNotFoundError):
            nices.add(int(task.joinpath("stat").read_text().rsplit(")", 1)[1].split()[16]))
    return nices


@pytest.mark.skipif(os.geteuid() != 0, reason="raising a priority needs root or CAP_SYS_NICE")
def test_the_safety_path_runs_above_what_can_wait_in_every_thread(
    runtime: RuntimeSettings, session: zenoh.Session, tmp_path: Path
):
    watch = LivelinessWatch(session, runtime.rig)
    base = os.nice(0)
    procs = {
        "guidance": start(["run", "guidance"], bus_env(runtime)),
        "recorder": start(["run", "recorder", "--set", f"output={tmp_path}/r.mcap"], bus_env(runtime)),
    }
    try:
        for name in procs:
            watch.wait_for(name, "put", timeout_s=bound_s(30))
        assert thread_nices(procs["guidance"].pid) == {base + registry.NICE["guidance"]}
        assert thread_nices(procs["recorder"].pid) == {base}
        assert registry.NICE["guidance"] < 0 and "recorder" not in registry.NICE
    finally:
        for p in procs.values():
            p.terminate()
            p.communicate(timeout=15)


def test_a_service_denied_a_higher_priority_says_so_counts_it_and_runs(
    runtime: RuntimeSettings, session: zenoh.Session
):
    watch = LivelinessWatch(session, runtime.rig)
    health = Watch(session, runtime.rig, "guidance.cue", "guidance")
    no_nice = ["setpriv", "--bounding-set=-sys_nice", "--inh-caps=-sys_nice"] if os.geteuid() == 0 else []
    proc = subprocess.Popen(
        [*no_nice, *WAYFINDER, "run", "guidance"],
        env=bus_env(runtime),
        cwd=REPO_ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        watch.wait_for("guidance", "put", timeout_s=bound_s(20))
        wait_until(
            lambda: health.health is not None and health.health.errors.get("priority_denied") == 1,
            bound_s(10),
            "priority_denied in guidance's health",
        )
    finally:
        proc.terminate()
        output = proc.communicate(timeout=15)[0]
    assert proc.returncode == 0, output
    assert "cannot change the CPU priority by -5 nice levels (needs CAP_SYS_NICE)" in output
