"""Issue 17: the helmet and the backpack as two hosts joined by a link, as the compose file lays them out: a router on
each (the helmet's linked to the backpack's), every service on its own host's router, mutual TLS. The backpack is a
network namespace joined to this one, the helmet, by a veth pair; shared memory is off, as between two computers.
The simulator walks past bollards on the helmet (standing in for its sensors) while depth runs on the backpack.
The routers and the helmet's safety path run in real time as compose runs them, so that the figures hold on a busy
machine (measured at load 7-12 on 2 cores).

Cutting the link for 10 s: the sonar warnings go on, the loss is said once within 1.5 s and the return within 2 s;
the backpack's services are gone to the helmet within 1.5 s (the link's lease) and back within 1 s of the link.
Shaping it to 20 Mbit/s (tbf): safety messages within the helmet stay fast and the frames to the backpack arrive
at the link's reduced rate, not queued."""

from __future__ import annotations

import collections
import contextlib
import os
import shutil
import subprocess
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
import zenoh

from tests.helpers import (
    LOG_LISTEN_ENDPOINTS,
    WAYFINDER,
    LivelinessWatch,
    Watch,
    bound_ms,
    bound_s,
    logged_port,
    needs_shared,
    needs_simulator,
    wait_said,
    wait_until,
)
from tests.test_degraded import LINED_WALK, said, sonar_warnings
from wayfinder import realtime, registry
from wayfinder.bus import zenoh_config
from wayfinder.domain import frames
from wayfinder.link import LINK_FRAME_HZ
from wayfinder.msgs import image_pb2, sensors_pb2
from wayfinder.settings import RuntimeSettings
from wayfinder.tools import certs

pytestmark = [
    pytest.mark.realtime,
    needs_shared("osm/monaco.osm.pbf"),
    pytest.mark.skipif(
        os.geteuid() != 0 or shutil.which("ip") is None or shutil.which("tc") is None,
        reason="two hosts need network namespaces: root, ip and tc",
    ),
]
RIG = "twohosts"
CUT_S = 10.0
# A p99 needs a hundred samples: of the two dozen sweeps that 6 s of the walk gives it is their largest, one hiccup.
SHAPED_SWEEPS = 100
CAMERA_HZ = 5.0  # the simulator keeps closer to real time than at 10 or 15 Hz
CUT_FULL_S = 3.0  # long enough for TCP's retransmission to back off past a second


def sh(*args: str) -> None:
    subprocess.run(args, check=True, capture_output=True, text=True)


class Link:
    """A network namespace for the backpack, joined to this one by a veth pair; removed on exit, whatever happened."""

    def __init__(self) -> None:
        tag = os.getpid() % 100_000
        self.ns = f"wfb{tag}"
        self.helmet_if, self.backpack_if = f"wfh{tag}", f"wfb{tag}"
        octet = tag % 250
        self.helmet_ip, self.backpack_ip = f"10.77.{octet}.1", f"10.77.{octet}.2"

    def __enter__(self) -> Link:
        try:
            sh("ip", "netns", "add", self.ns)
            sh("ip", "link", "add", self.helmet_if, "type", "veth", "peer", "name", self.backpack_if)
            sh("ip", "link", "set", self.backpack_if, "netns", self.ns)
            sh("ip", "addr", "add", f"{self.helmet_ip}/30", "dev", self.helmet_if)
            sh("ip", "link", "set", self.helmet_if, "up")
            inside = ("ip", "netns", "exec", self.ns)
            sh(*inside, "ip", "addr", "add", f"{self.backpack_ip}/30", "dev", self.backpack_if)
            sh(*inside, "ip", "link", "set", self.backpack_if, "up")
            sh(*inside, "ip", "link", "set", "lo", "up")
        except BaseException:
            self.__exit__()
            raise
        return self

    def cut(self) -> None:
        sh("ip", "link", "set", self.helmet_if, "down")

    def mend(self) -> None:
        sh("ip", "link", "set", self.helmet_if, "up")

    def shape(self, rate: str) -> None:
        sh(
            "tc",
            "qdisc",
            "replace",
            "dev",
            self.helmet_if,
            "root",
            "tbf",
            "rate",
            rate,
            "burst",
            "32kb",
            "latency",
            "50ms",
        )

    def __exit__(self, *exc: object) -> None:
        subprocess.run(["ip", "link", "del", self.helmet_if], capture_output=True)
        subprocess.run(["ip", "netns", "del", self.ns], capture_output=True)


class Processes:
    """Wayfinder processes on either host, stopped on exit (SIGTERM, then SIGKILL)."""

    def __init__(self) -> None:
        self.procs: dict[str, subprocess.Popen[str]] = {}
        self.logs: dict[str, collections.deque[str]] = {}

    def start(self, name: str, args: list[str], env: dict[str, str], ns: str | None = None) -> None:
        self._drain(name, self._spawn(name, args, env, ns))

    def start_router(self, name: str, env: dict[str, str], ns: str | None = None) -> int:
        """A router started with LOG_LISTEN_ENDPOINTS; returns the port it logged."""
        proc = self._spawn(name, ["run", "router"], env, ns)
        port = logged_port(proc, 20)
        self._drain(name, proc)
        return port

    def _spawn(self, name: str, args: list[str], env: dict[str, str], ns: str | None) -> subprocess.Popen[str]:
        prefix = ["ip", "netns", "exec", ns] if ns else []  # ip execs the command: the same pid
        proc = subprocess.Popen(
            [*prefix, *WAYFINDER, *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        self.procs[name] = proc
        return proc

    def _drain(self, name: str, proc: subprocess.Popen[str]) -> None:
        self.logs[name] = log = collections.deque(maxlen=50)  # read on: a full pipe would block the process
        stdout = proc.stdout
        assert stdout is not None
        threading.Thread(target=lambda: log.extend(stdout), daemon=True).start()

    def tails(self) -> str:
        return "\n".join(f"--- {name}:\n{''.join(log)[-1500:]}" for name, log in self.logs.items())

    def check_running(self) -> None:
        for name, proc in self.procs.items():
            assert proc.poll() is None, f"{name} exited with {proc.returncode}: {''.join(self.logs[name])[-3000:]}"

    def __enter__(self) -> Processes:
        return self

    def __exit__(self, *exc: object) -> None:
        for proc in self.procs.values():
            proc.terminate()
        for proc in self.procs.values():
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def start_routers(procs: Processes, link: Link, env: dict[str, str]) -> tuple[int, int]:
    """The backpack's router (in its namespace) and the helmet's, linked to it; returns their ports."""
    router_env = {**env, "WF_ACL_STAND_INS": "true", **LOG_LISTEN_ENDPOINTS}
    backpack_port = procs.start_router(
        "backpack router",
        {
            **router_env,
            "WF_ZENOH_LISTEN": "tls/0.0.0.0:0",
            "WF_ZENOH_CONNECT": "",
            "WF_ZENOH_LINK_INTERFACES": link.backpack_if,
        },
        ns=link.ns,
    )
    helmet_port = procs.start_router(
        "helmet router",
        {
            **router_env,
            "WF_ZENOH_LISTEN": "tls/127.0.0.1:0",
            "WF_ZENOH_CONNECT": f"tls/{link.backpack_ip}:{backpack_port}",
            "WF_ZENOH_LINK_INTERFACES": link.helmet_if,
        },
    )
    return backpack_port, helmet_port


def rig_env(certs_dir: Path) -> dict[str, str]:
    base = {k: v for k, v in os.environ.items() if not k.startswith(("WF_", "WAYFINDER_"))}
    base.update(WF_RIG=RIG, WF_TLS_DIR=str(certs_dir), WF_ZENOH_SHM="false", PYTHONUNBUFFERED="1")
    return base


@pytest.fixture(scope="module")
def rig_certs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Path, Link]]:
    with Link() as link:
        out = tmp_path_factory.mktemp("certs") / "rig"
        certs.make_rig(out, RIG, router_hosts=[link.backpack_ip])
        yield out, link


class Ranges:
    """Sonar sweeps as heard on the helmet: (sent wall ns, heard wall ns)."""

    def __init__(self, session: zenoh.Session) -> None:
        self.times: list[tuple[int, int]] = []
        self._lock = threading.Lock()
        self._sub = session.declare_subscriber(registry.topic("sonar.ranges").key(RIG), self._on)

    def _on(self, sample: zenoh.Sample) -> None:
        heard = time.time_ns()
        msg = sensors_pb2.SonarRanges.FromString(sample.payload.to_bytes())
        with self._lock:
            self.times.append((msg.header.wall_ns, heard))

    def latencies_ms(self, since_ns: int) -> np.ndarray:
        with self._lock:
            return np.array([(h - s) / 1e6 for s, h in self.times if s >= since_ns])


class Frames:
    """320x240 stereo pairs as the simulator sends them (460 KB) at the camera's 15 Hz, from a thread, while the block
    runs."""

    def __init__(self, session: zenoh.Session) -> None:
        self.sent = 0
        self._stop = threading.Event()
        self._pub = session.declare_publisher(registry.topic("camera.stereo").key(RIG))
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        image = np.zeros((240, 320, 3), np.uint8)
        intrinsics = image_pb2.CameraIntrinsics(
            width_px=320, height_px=240, fx_px=280.0, fy_px=280.0, cx_px=159.5, cy_px=119.5, baseline_m=0.12
        )
        while not self._stop.wait(1 / 15):
            self._pub.put(frames.stereo_pair(image, image, intrinsics, time.time_ns()).SerializeToString())
            self.sent += 1

    def __enter__(self) -> Frames:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        self._pub.undeclare()


@contextlib.contextmanager
def measuring_in_real_time() -> Iterator[None]:
    """This process's threads (and those they start) under the safety path's scheduling while the block runs: the
    test's own session times the sweeps as a safety subscriber would, not as a normal process on a busy machine."""
    refused = realtime.enter(realtime.SAFETY_PRIORITY, whole_process=True)
    assert refused is None, refused
    try:
        yield
    finally:
        realtime.leave(whole_process=True)


def latency_p(watch: Watch, name: str, percentile: str) -> float | None:
    h = watch.health
    return next((getattr(lat, percentile) for lat in h.latencies if lat.name == name), None) if h else None


def received(watch: Watch, topic: str) -> int:
    h = watch.health
    return next((i.received for i in h.inputs if i.topic == topic), 0) if h else 0


def input_rate(watch: Watch, topic: str) -> tuple[float, float] | None:
    h = watch.health
    report = next((i for i in h.inputs if i.topic == topic), None) if h else None
    return (report.rate_hz, report.age_s) if report else None


@needs_simulator
def test_a_cut_link_keeps_the_helmets_warnings_and_says_loss_and_return_once(
    rig_certs: tuple[Path, Link], tmp_path: Path
) -> None:
    certs_dir, link = rig_certs
    scenario = tmp_path / "lined.yaml"
    scenario.write_text(yaml.safe_dump(LINED_WALK))
    wav = tmp_path / "heard.wav"
    base = {**rig_env(certs_dir), "WF_CLOCK": "sim"}
    # As compose runs them: the routers and the helmet's safety path in real time (the simulator's bus threads,
    # standing in for the sensors', too), the backpack's depth in real time below them.
    safety = {"WF_RT_PRIORITY": str(realtime.SAFETY_PRIORITY)}
    with Processes() as procs, measuring_in_real_time():
        backpack_port, helmet_port = start_routers(procs, link, {**base, **safety})
        helmet = {**base, "WF_ZENOH_CONNECT": f"tls/127.0.0.1:{helmet_port}", **safety}
        backpack = {**base, "WF_ZENOH_CONNECT": f"tls/127.0.0.1:{backpack_port}"}
        sim_args = ["--set", f"scenario={scenario}", "--set", f"camera_rate_hz={CAMERA_HZ:g}"]
        procs.start("sim", ["run", "sim", *sim_args], helmet)
        procs.start("guidance", ["run", "guidance"], helmet)
        procs.start("audio", ["run", "audio", "--set", f"wav_path={wav}"], helmet)
        procs.start("depth", ["run", "depth"], {**backpack, "WF_RT_PRIORITY": str(realtime.DEPTH_PRIORITY)}, ns=link.ns)
        runtime = RuntimeSettings(rig=RIG, tls_dir=certs_dir, zenoh_connect=[helmet["WF_ZENOH_CONNECT"]])
        with zenoh.open(zenoh_config(runtime, mode="client")) as session:
            cues = Watch(session, RIG, "guidance.cue", "guidance")
            depth = Watch(session, RIG, "depth.obstacles", "depth")
            audio = Watch(session, RIG, "guidance.cue", "audio")
            ranges = Ranges(session)
            alive = LivelinessWatch(session, RIG)
            ticks = Watch(session, RIG, "sim.clock", "sim")
            try:
                wait_until(
                    lambda: received(cues, "depth.obstacles") > 20 and received(cues, "sonar.ranges") > 20,
                    bound_s(60),
                    "guidance hearing the backpack's depth obstacles and the helmet's sonar",
                )
            except AssertionError as exc:
                raise AssertionError(f"{exc}: guidance {cues.health}, depth {depth.health}, {procs.tails()}") from None
            procs.check_running()

            cut_ns, cut_s = time.time_ns(), time.monotonic()
            link.cut()
            lost = wait_said(cues, "camera lost", cut_ns, bound_s(5), "wall_ns", lambda: f"; {procs.tails()}")
            wait_until(lambda: time.time_ns() - cut_ns > CUT_S * 1e9, CUT_S + 1, "the end of the cut")
            mended_ns, mended_s, mended_sim_ns = time.time_ns(), time.monotonic(), ticks.snapshot()[-1].header.stamp_ns
            link.mend()
            warnings_in_cut = [c for c in sonar_warnings(cues, 0) if cut_ns <= c.header.wall_ns < mended_ns]
            losses = [c for c in said_wall(cues, "camera lost", cut_ns) if c.header.wall_ns < mended_ns]
            back = wait_said(
                cues,
                "camera back",
                mended_ns,
                bound_s(10),
                "wall_ns",
                lambda: f"; depth outputs {depth.count()}, alive {alive.events[-6:]}; {procs.tails()}",
            )
            depth_events = {
                kind: [t for (name, k, _), t in alive.times.items() if name == "depth" and k == kind]
                for kind in ("put", "delete")
            }
            gone_s = min((t - cut_s for t in depth_events["delete"] if t > cut_s), default=float("inf"))
            relinked_s = max(depth_events["put"]) - mended_s
            # Belt to ear, on the wall clock, as the services timed it up to the end of the cut: a sweep to the beep
            # it brings (guidance), and that beep to its first sample (audio).
            to_beep_p95 = latency_p(cues, "sonar_to_beep_ms", "p95_ms")
            first_sample_p99 = latency_p(audio, "beep_to_first_sample_ms", "p99_ms")

            link.shape("20mbit")
            shaped_ns, depth_before = time.time_ns(), depth.count()
            wait_until(
                lambda: len(ranges.latencies_ms(shaped_ns)) >= SHAPED_SWEEPS, bound_s(60), "sweeps on the shaped link"
            )
            safety_ms = ranges.latencies_ms(shaped_ns)
            # One obstacle list per frame that crossed.
            depth_hz = (depth.count() - depth_before) / ((time.time_ns() - shaped_ns) / 1e9)
            frame_age_s = (input_rate(depth, "camera.stereo") or (0.0, float("inf")))[1]
            procs.check_running()

    loss_s, back_s = (lost.header.wall_ns - cut_ns) / 1e9, (back.header.wall_ns - mended_ns) / 1e9
    # Guidance says "back" after BACK_AFTER_S of steady input on the walk's clock, which runs slower than the wall's
    # when the simulator cannot keep up: the return is timed on the walk's clock.
    back_sim_s = (back.header.stamp_ns - mended_sim_ns) / 1e9
    print(
        f"loss said after {loss_s:.2f} s, depth gone after {gone_s:.2f} s and alive again {relinked_s:.2f} s after the "
        f"link, its return said after {back_s:.2f} s ({back_sim_s:.2f} s of the walk); {len(warnings_in_cut)} sonar "
        f"warnings in the "
        f"{CUT_S:g} s cut, sweep-to-beep p95 {to_beep_p95} ms, beep-to-first-sample p99 {first_sample_p99} ms; "
        f"shaped: sweep within the helmet p99 {np.percentile(safety_ms, 99):.2f} ms ({len(safety_ms)} sweeps), "
        f"depth at {depth_hz:.1f} Hz, its frames {frame_age_s:.2f} s old; load {os.getloadavg()[0]:.1f}"
    )
    assert loss_s < bound_s(1.5)
    assert gone_s < bound_s(1.5), "the backpack's services are gone to the helmet with the link's lease"
    assert relinked_s < bound_s(1.0), "and back as soon as the link is"
    assert len(losses) == 1, f"the loss is said once, not {[c.text for c in losses]}"
    assert back_sim_s < bound_s(2.0)
    assert warnings_in_cut, "the sonar warnings went on"
    assert to_beep_p95 is not None and first_sample_p99 is not None
    assert to_beep_p95 + first_sample_p99 <= bound_ms(30)
    assert np.percentile(safety_ms, 99) <= bound_ms(5)
    assert 0 < depth_hz <= LINK_FRAME_HZ * 1.2  # frames still cross, at most at the link's rate
    assert frame_age_s < bound_s(1.0)  # and are not queued


def said_wall(watch: Watch, words: str, after_wall_ns: int) -> list:
    return [c for c in said(watch, words) if c.header.wall_ns >= after_wall_ns]


def test_a_cut_link_full_of_frames_closes_with_its_lease_and_comes_back_with_the_link(
    rig_certs: tuple[Path, Link],
) -> None:
    """Frames cross at the link's rate as it is cut: the helmet sees the backpack's depth go with the link's lease and
    come back as soon as the link does. A link whose socket filled before its lease ran out is not closed until the
    link is back and TCP's backed-off retransmission gets through (wayfinder/link.py): without the link's send
    buffer this failed whenever TCP had not grown the socket's buffer itself."""
    certs_dir, link = rig_certs
    base = rig_env(certs_dir)
    with Processes() as procs:
        backpack_port, helmet_port = start_routers(procs, link, base)
        procs.start(
            "depth", ["run", "depth"], {**base, "WF_ZENOH_CONNECT": f"tls/127.0.0.1:{backpack_port}"}, ns=link.ns
        )
        runtime = RuntimeSettings(rig=RIG, tls_dir=certs_dir, zenoh_connect=[f"tls/127.0.0.1:{helmet_port}"])
        with (
            zenoh.open(zenoh_config(runtime, mode="client", role="sim")) as camera,
            zenoh.open(zenoh_config(runtime, mode="client")) as watcher,
            Frames(camera) as sent,
        ):
            alive = LivelinessWatch(watcher, RIG)
            depth = Watch(watcher, RIG, "depth.obstacles", "depth")
            wait_until(lambda: depth.count() > 3, bound_s(30), f"depth's obstacles from the frames; {procs.tails()}")
            cut_at = time.monotonic()
            link.cut()
            gone_s = alive.wait_for("depth", "delete", timeout_s=bound_s(1.5))
            wait_until(lambda: time.monotonic() - cut_at > CUT_FULL_S, CUT_FULL_S + 1, "the end of the cut")
            link.mend()
            back_s = alive.wait_for("depth", "put", count=2, timeout_s=bound_s(1.0))
            procs.check_running()
    print(f"{sent.sent} frames sent; depth gone {gone_s:.2f} s into the cut, back {back_s:.2f} s after it")
