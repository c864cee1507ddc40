"""`wayfinder eval` and `wayfinder demo`: the compose stack with the simulator standing in for the
helmet and belt sensors, one scenario at a time, judged by the simulator's truth."""

from __future__ import annotations

import dataclasses
import json
import os
import secrets
import signal
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from services.routing.mapbuild import build_map, default_output
from services.sim import scenario as scenarios
from services.sim.evaluation import format_series, format_table
from services.sim.world import build as build_world
from wayfinder import registry
from wayfinder.bus import free_port, subscribe_raw, zenoh_config
from wayfinder.domain.walk_graph import MapError, load_graph
from wayfinder.mcap_log import RecordingError, read
from wayfinder.msgs import audio_pb2, truth_pb2
from wayfinder.progress import Progress
from wayfinder.settings import RuntimeSettings, SettingsError
from wayfinder.tools import compose
from wayfinder.tools import report as walk_report
from wayfinder.tools.launcher import Launcher, Supervised

SIM = "sim"
DASHBOARD = "dashboard"
SENSOR_SERVICES = ("camera", "sonar", "gnss", "imu")
# Never left out of a walk (`without`): the walk is nothing without them.
ESSENTIAL = ("router", SIM, "guidance", "audio")
# Frames are the bulk of a recording (7 MB/s at 320x240 stereo); the demo keeps everything else.
DEMO_RECORDING_EXCLUDES = "camera.stereo,camera.rgbd,camera.color,sim.truth.labels"
RIG = "eval"
# The walk's wall-clock budget (Pace). The stack's start: every service's imports, the simulator's world build.
STARTUP_S = 180.0
# Simulated time standing still this long (a hung step, a hung report) cuts the walk.
STALLED_S = 60.0
# The simulator renders both eyes in software: beside the whole stack on 2 cores it runs at 0.2-0.7 of real time.
# A walk is waited for at the pace it keeps, down to this share of real time (of the speed asked for, if below 1).
MIN_PACE = 0.1
REPORT_GRACE_S = 30.0  # a cut simulator's time, after SIGTERM, to write what it has
POLL_S = 0.25
EXIT_CUT = 1  # `wayfinder eval` and `demo` when a walk was cut short (2 stays a mistake on the command line)


@dataclass
class Pace:
    """A walk's simulated time against the wall clock (monotonic seconds): its real-time factor, its budget, and
    whether to cut it short."""

    duration_s: float
    speed: float  # asked for; 0 is flat out
    launched: float
    sim_s: float = 0.0
    first: tuple[float, float] | None = None  # (wall, simulated) time of the first step seen
    moved: float = 0.0  # when simulated time last went on

    def observe(self, sim_s: float, now: float) -> None:
        if sim_s <= self.sim_s:
            return
        if self.first is None:
            self.first = (now, sim_s)
        self.sim_s, self.moved = sim_s, now

    def real_time_factor(self, now: float) -> float | None:
        if self.first is None or now <= self.first[0]:
            return None
        return (self.sim_s - self.first[1]) / (now - self.first[0])

    def budget_s(self, now: float) -> float:
        """Wall seconds from launch for the whole walk: the start-up it took, then the rest of duration_s at the pace
        measured so far, or at MIN_PACE of the speed asked for where it is slower (the hard cap)."""
        if self.first is None:
            return STARTUP_S
        floor = MIN_PACE * min(self.speed or 1.0, 1.0)
        pace = max(self.real_time_factor(now) or floor, floor)
        return self.first[0] - self.launched + (max(self.duration_s, self.sim_s) - self.first[1]) / pace

    def cut_reason(self, now: float) -> str | None:
        """Why the walk is to be cut short now, or None while it may go on."""
        if self.first is None:
            return f"the simulator took no step within {STARTUP_S:.0f} s" if now - self.launched > STARTUP_S else None
        if now - self.moved > STALLED_S:
            return f"the simulated clock stood still for {STALLED_S:.0f} s at {self.sim_s:.1f} s"
        if now - self.launched > self.budget_s(now):
            return (
                f"the simulator ran at {self.real_time_factor(now) or 0:.2f}x real time: {self.budget_s(now):.0f} s "
                f"spent at {self.sim_s:.1f} of {self.duration_s:g} s simulated"
            )
        return None

    def note(self, now: float) -> str:
        if self.first is None:
            return "starting"
        rtf = self.real_time_factor(now)
        if rtf is None:
            return ""
        if rtf <= 0:
            return "0x real time"
        return f"{rtf:.2f}x real time, ~{max(self.duration_s - self.sim_s, 0) / rtf:.0f} s left"


def _specs(
    variables: dict[str, str], record: bool, dashboard: bool, without: tuple[str, ...] = ()
) -> list[compose.ServiceSpec]:
    specs = compose.load(variables=variables)
    replace = [f"{name}={SIM}" for name in SENSOR_SERVICES if name in specs]
    chosen = {s.name: s for s in compose.select(specs, replace=replace)}
    # A simulator restarted after a crash would walk again from the start: the crash ends the walk.
    chosen[SIM] = dataclasses.replace(chosen.get(SIM, specs[SIM]), restart="no")
    if not record:
        chosen.pop("recorder", None)
    if not dashboard:
        chosen.pop(DASHBOARD, None)
    for name in without:
        chosen.pop(name, None)
    return list(chosen.values())


def check_without(without: tuple[str, ...]) -> None:
    """A service a walk is to run without must be one compose lists and the walk can do without."""
    known = set(compose.load(variables=compose.ONE_MACHINE)) - {SIM, *SENSOR_SERVICES}
    for name in without:
        if name in ESSENTIAL or name not in known:
            allowed = ", ".join(sorted(known - set(ESSENTIAL)))
            raise SettingsError(f"--without {name!r}: not a service a walk can leave out (one of: {allowed})")


@dataclass(frozen=True)
class DashboardLogin:
    """Where the demo's dashboard listens, and its operator's password (made for this walk)."""

    port: int = field(default_factory=free_port)
    password: str = field(default_factory=lambda: secrets.token_urlsafe(9))

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}/"


def _describe(cue: audio_pb2.Cue) -> str:
    kind = audio_pb2.CueKind.Name(cue.kind).removeprefix("CUE_KIND_").lower()
    words = f' "{cue.text}"' if cue.text else ""
    return f"cue {kind}{words} azimuth {cue.azimuth_deg:+.0f} deg, {cue.distance_m:.1f} m ({cue.reason})"


def run_scenario(
    name: str,
    speed: float,
    record: bool = False,
    emit: Callable[[str], None] = print,
    report_dir: Path | None = None,
    wav: Path | None = None,
    seed: int | None = None,
    dashboard: DashboardLogin | None = None,
    without: tuple[str, ...] = (),
) -> dict:
    """Run one scenario through the whole stack and return the simulator's report; with `seed`, as that run of a
    series (the seed's sensor noise and agent start jitter). A walk cut short (Pace, or the simulator failed) is
    reported with what the simulator wrote of it, or with how far it got, as `cut` with its `cut_reason`. `without`:
    services left out of the stack (say, segmentation, to see what it changes)."""
    path = scenarios.resolve(name)
    scenario = scenarios.load(path)
    report_dir = report_dir or Path(tempfile.mkdtemp(prefix="wayfinder-eval-"))
    report_path = report_dir / f"{scenario.name}.json"
    report_path.unlink(missing_ok=True)
    port = free_port()
    variables = {
        **compose.ONE_MACHINE,
        **os.environ,
        "WAYFINDER_ROUTER_PORT": str(port),
        "WAYFINDER_BIND": "127.0.0.1",
        "WAYFINDER_CLOCK": "sim",
        "WAYFINDER_RIG": RIG,
        "WAYFINDER_SCENARIO": str(path),
        "WAYFINDER_SIM_SPEED": str(speed),
        "WAYFINDER_SIM_REPORT": str(report_path),
        "WAYFINDER_AUDIO_WAV": str(wav or ""),
        # The simulator's objects are plain shapes no COCO detector knows: the class-agnostic tracks must win.
        "WAYFINDER_DETECT_OBJECTS": os.environ.get("WAYFINDER_DETECT_OBJECTS", "false"),
    }
    variables.update(
        WAYFINDER_MAP=str(graph_for(scenario.map_path)),
        WAYFINDER_DESTINATION="{},{}".format(*_walk_end(scenario)),
    )
    if dashboard is not None:
        variables.update(WAYFINDER_DASHBOARD_PORT=str(dashboard.port), WAYFINDER_DASHBOARD_PASSWORD=dashboard.password)
    specs = _specs(variables, record, dashboard is not None, without)
    env = dict(os.environ)
    if seed is not None:
        env["WF_SIM_SEED"] = str(seed)
    if record:
        env["WF_RECORDER_EXCLUDE"] = DEMO_RECORDING_EXCLUDES
    label = scenario.name + ("" if seed is None else f"#{seed}")
    emit(f"{scenario.name}: {scenario.description.strip()}")
    emit(
        f"{scenario.name}: running {', '.join(s.name for s in specs)} at speed {speed:g}"
        + ("" if seed is None else f", seed {seed}")
    )
    with Progress(label, scenario.duration_s, "s simulated") as progress:
        emit = progress.wrap(emit)
        launcher = Launcher(specs, env, emit=lambda line: None if "| " in line and " INFO " in line else emit(line))
        pace = Pace(scenario.duration_s, speed, time.monotonic())
        reason = _walk(launcher, port, pace, progress, emit)
    if reason is not None:
        emit(f"{label}: cut: {reason}")
    report = _outcome(scenario.name, seed, report_path, launcher.services[SIM], reason, pace.sim_s)
    return {**report, "services": [s.name for s in specs]}


def _walk(launcher: Launcher, port: int, pace: Pace, progress: Progress, emit: Callable[[str], None]) -> str | None:
    """The stack through one walk, its cues and events emitted; the reason the walk was cut short, or None."""
    sim = launcher.services[SIM]
    clock = [0.0]

    def on_clock(sample: zenoh.Sample) -> None:
        clock[0] = truth_pb2.SimClock.FromString(sample.payload.to_bytes()).sim_time_s

    runtime = RuntimeSettings(rig=RIG, zenoh_mode="client", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    launcher.start()
    try:
        with zenoh.open(zenoh_config(runtime)) as session:
            subscriptions = [
                subscribe_raw(
                    session,
                    registry.topic("guidance.cue").key(RIG),
                    lambda s: emit(_describe(audio_pb2.Cue.FromString(s.payload.to_bytes()))),
                ),
                subscribe_raw(
                    session,
                    registry.topic("sim.event").key(RIG),
                    lambda s: emit(_event(truth_pb2.SimEvent.FromString(s.payload.to_bytes()))),
                ),
                subscribe_raw(session, registry.topic("sim.clock").key(RIG), on_clock),
            ]
            reason = _watch(sim, pace, clock, progress)
            if reason is not None:
                _stop_for_report(sim)
            for subscription in subscriptions:
                subscription.undeclare()
    finally:
        launcher.stop()
    return reason


def _watch(sim: Supervised, pace: Pace, clock: list[float], progress: Progress) -> str | None:
    """Wait for the simulator to end; the reason to cut its walk short (Pace.cut_reason), or None if it ended."""
    reason = None
    while reason is None and not sim.finished.wait(POLL_S):
        reason = pace.cut_reason(_observe(pace, clock, progress))
    _observe(pace, clock, progress)  # its last steps
    return reason


def _observe(pace: Pace, clock: list[float], progress: Progress) -> float:
    """The simulated time now on `pace` and `progress`; returns the wall time now."""
    now = time.monotonic()
    pace.observe(clock[0], now)
    progress.update(pace.sim_s, pace.note(now))
    return now


def _stop_for_report(sim: Supervised) -> None:
    """Stop the simulator alone, first: on SIGTERM it ends the walk and writes the report of what it has."""
    sim.signal(signal.SIGTERM)
    sim.finished.wait(REPORT_GRACE_S)


def _outcome(name: str, seed: int | None, report_path: Path, sim: Supervised, reason: str | None, sim_s: float) -> dict:
    """The simulator's report, marked `cut` where the walk was cut short or the simulator failed; for a
    simulator that wrote nothing, how far its clock got."""
    report = json.loads(report_path.read_text()) if report_path.is_file() else None
    if reason is None and sim.exit_code != 0:
        error = (report or {}).get("error")
        reason = f"the simulator failed (exit {sim.exit_code})" + (f": {error}" if error else "")
    elif reason is None and report is None:
        reason = "the simulator wrote no report"
    if report is None:
        report = {"scenario": name, "seed": seed, "sim_time_s": round(sim_s, 2)}
    return {**report, "cut": reason is not None, "cut_reason": reason}


def _walk_end(scenario: scenarios.Scenario) -> tuple[float, float]:
    """Where the scenario's walk ends, on the sidewalk of its side of the street: the destination the user asks
    for (a door is on one side of a street; the scenario's point on the street's centre line is on neither)."""
    world = build_world(scenario)
    x, y = world.walk.line.coords[-1]
    return world.frame.to_latlon(x, y)


def graph_for(pbf: Path) -> Path:
    """The routing graph of the scenario's map, built on first use and again when older than the map or the
    graph format."""
    graph = default_output(pbf)
    try:
        load_graph(graph)
        stale = graph.stat().st_mtime < pbf.stat().st_mtime
    except MapError:
        stale = True
    if stale:
        with Progress(f"map build {pbf.name}", unit="OSM objects read") as progress:
            build_map(pbf, graph, progress=progress)
    return graph


def _event(ev: truth_pb2.SimEvent) -> str:
    return f"sim: {ev.kind} {ev.detail}".strip()


def run(
    names: list[str],
    speed: float,
    output: Path | None,
    emit: Callable[[str], None] = print,
    runs: int | None = None,
    without: tuple[str, ...] = (),
) -> dict:
    """Each scenario once as written, or with `runs` as seeds 1..runs (reports keyed "name#seed", and per
    scenario how many runs a moving object hit the walker and how many arrived). Every walk is reported, those
    cut short too (marked `cut`); interrupted (Ctrl-C), the report keeps the walks that had ended."""
    for name in names:  # a misspelt name stops the evaluation before the first walk, not after the others
        scenarios.load(scenarios.resolve(name))
    check_without(without)
    reports: dict[str, dict] = {}
    series: dict[str, dict] = {}
    try:
        for name in names:
            if runs is None:
                report = run_scenario(name, speed, emit=emit, without=without)
                reports[report["scenario"]] = report
                continue
            done = []
            for seed in range(1, runs + 1):
                done.append(run_scenario(name, speed, emit=emit, seed=seed, without=without))
                reports[f"{done[-1]['scenario']}#{seed}"] = done[-1]
            series[done[0]["scenario"]] = series_summary(done)
    finally:
        if output:
            _write(output, reports, series, emit)
    emit(format_table(reports))
    if series:
        emit(format_series(series))
    return reports


def _write(output: Path, reports: dict[str, dict], series: dict[str, dict], emit: Callable[[str], None]) -> None:
    # The tracking truth (per camera frame) is bulky: beside the report, not in it.
    tracking = {name: r.pop("tracking_truth") for name, r in reports.items() if "tracking_truth" in r}
    output.parent.mkdir(parents=True, exist_ok=True)
    body = {"scenarios": reports, **({"series": series} if series else {})}
    output.write_text(json.dumps(body, indent=2) + "\n")
    if tracking:
        beside = output.with_name(f"{output.stem}.tracking.json")
        beside.write_text(json.dumps({"scenarios": tracking}) + "\n")
        emit(f"tracking truth (moving objects within 10 m, per camera frame): {beside}")


def series_summary(reports: list[dict]) -> dict:
    """How a scenario's seeded runs went: runs in which a moving object hit the walker, any collision, arrival,
    and runs cut short (counted on what they had by then)."""
    return {
        "runs": len(reports),
        "seeds": [r["seed"] for r in reports],
        "hit": sum(any(m["hit"] for m in r.get("moving_objects", [])) for r in reports),
        "collided": sum(r.get("collisions", 0) > 0 for r in reports),
        "arrived": sum(bool(r.get("arrived")) for r in reports),
        "cut": sum(bool(r["cut"]) for r in reports),
    }


def demo(name: str, speed: float, emit: Callable[[str], None] = print) -> int:
    lock = threading.Lock()

    def locked(line: str) -> None:
        with lock:
            emit(line)

    wav = (Path("recordings") / f"{RIG}-{time.strftime('%Y%m%d-%H%M%S')}.wav").resolve()
    wav.parent.mkdir(exist_ok=True)
    login = DashboardLogin()
    locked(f"watch the walk live: {login.url} (password {login.password}; the page is up once the services are)")
    report = run_scenario(name, speed, record=True, emit=locked, wav=wav, dashboard=login)
    locked(format_table({report["scenario"]: report}))
    if wav.is_file():
        locked(f"what the user heard: {wav} ({wav.stat().st_size / 1e6:.1f} MB)")
    newest = max(Path("recordings").glob(f"{RIG}-*.mcap"), key=lambda p: p.stat().st_mtime, default=None)
    if newest is not None:
        counts = Counter(r.topic.name for r in read(newest))
        locked(
            f"recording {newest} ({newest.stat().st_size / 1e6:.1f} MB): "
            + ", ".join(f"{k} x{n}" for k, n in sorted(counts.items()))
        )
        picture = newest.with_suffix(".html")
        try:
            walk_report.write(newest, picture, graph_for(scenarios.load(scenarios.resolve(name)).map_path))
            locked(f"picture of the walk: {picture}")
        except RecordingError as exc:
            locked(f"no picture of the walk: {exc}")
    return EXIT_CUT if report["cut"] else 0
