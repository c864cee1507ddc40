"""`wayfinder eval` and `wayfinder demo`: the compose stack with the simulator standing in for the
helmet and belt sensors, one scenario at a time, judged by the simulator's truth."""

from __future__ import annotations

import json
import os
import tempfile
import threading
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import zenoh

from services.routing.mapbuild import build_map, default_output
from services.sim import scenario as scenarios
from services.sim.evaluation import format_series, format_table
from wayfinder import registry
from wayfinder.bus import free_port, subscribe_raw, zenoh_config
from wayfinder.mcap_log import read
from wayfinder.msgs import audio_pb2, truth_pb2
from wayfinder.settings import RuntimeSettings, SettingsError
from wayfinder.tools import compose
from wayfinder.tools.launcher import Launcher

SIM = "sim"
SENSOR_SERVICES = ("camera", "sonar", "gnss", "imu")
# Frames are the bulk of a recording (7 MB/s at 320x240 stereo); the demo keeps everything else.
DEMO_RECORDING_EXCLUDES = "camera.stereo,camera.rgbd,camera.color,sim.truth.labels"
RIG = "eval"
# The simulator renders both eyes in software; beside the whole stack on 2 cores it runs at about half speed.
SIM_SLOWDOWN = 2.5


def _specs(variables: dict[str, str], record: bool) -> list[compose.ServiceSpec]:
    specs = compose.load(variables=variables)
    replace = [f"{name}={SIM}" for name in SENSOR_SERVICES if name in specs]
    chosen = {s.name: s for s in compose.select(specs, replace=replace)}
    chosen.setdefault(SIM, specs[SIM])
    if not record:
        chosen.pop("recorder", None)
    return list(chosen.values())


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
) -> dict:
    """Run one scenario through the whole stack and return the simulator's report; with `seed`, as that run of a
    series (the seed's sensor noise and agent start jitter)."""
    path = scenarios.resolve(name)
    scenario = scenarios.load(path)
    report_dir = report_dir or Path(tempfile.mkdtemp(prefix="wayfinder-eval-"))
    report_path = report_dir / f"{scenario.name}.json"
    report_path.unlink(missing_ok=True)
    port = free_port()
    variables = {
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
        WAYFINDER_MAP=str(_graph_for(scenario.map_path)),
        WAYFINDER_DESTINATION=f"{scenario.destination.lat},{scenario.destination.lon}",
    )
    specs = _specs(variables, record)
    env = dict(os.environ)
    if seed is not None:
        env["WF_SIM_SEED"] = str(seed)
    if record:
        env["WF_RECORDER_EXCLUDE"] = DEMO_RECORDING_EXCLUDES
    launcher = Launcher(specs, env, emit=lambda line: None if "| " in line and " INFO " in line else emit(line))
    runtime = RuntimeSettings(rig=RIG, zenoh_mode="client", zenoh_connect=[f"tcp/127.0.0.1:{port}"])
    emit(f"{scenario.name}: {scenario.description.strip()}")
    emit(
        f"{scenario.name}: running {', '.join(s.name for s in specs)} at speed {speed:g}"
        + ("" if seed is None else f", seed {seed}")
    )
    launcher.start()
    try:
        with zenoh.open(zenoh_config(runtime)) as session:
            cues = subscribe_raw(
                session,
                registry.topic("guidance.cue").key(RIG),
                lambda s: emit(_describe(audio_pb2.Cue.FromString(s.payload.to_bytes()))),
            )
            events = subscribe_raw(
                session,
                registry.topic("sim.event").key(RIG),
                lambda s: emit(_event(truth_pb2.SimEvent.FromString(s.payload.to_bytes()))),
            )
            wall_budget = scenario.duration_s / (speed or 4) * SIM_SLOWDOWN + 120
            if not launcher.services[SIM].finished.wait(wall_budget):
                raise SettingsError(f"{scenario.name}: the simulator did not finish within {wall_budget:.0f} s")
            cues.undeclare()
            events.undeclare()
    finally:
        launcher.stop()
    if launcher.services[SIM].exit_code != 0 or not report_path.is_file():
        raise SettingsError(f"{scenario.name}: the simulator failed (exit {launcher.services[SIM].exit_code})")
    return json.loads(report_path.read_text())


def _graph_for(pbf: Path) -> Path:
    """The routing graph of the scenario's map, built on first use."""
    graph = default_output(pbf)
    if not graph.is_file() or graph.stat().st_mtime < pbf.stat().st_mtime:
        build_map(pbf, graph)
    return graph


def _event(ev: truth_pb2.SimEvent) -> str:
    return f"sim: {ev.kind} {ev.detail}".strip()


def run(
    names: list[str],
    speed: float,
    output: Path | None,
    emit: Callable[[str], None] = print,
    runs: int | None = None,
) -> dict:
    """Each scenario once as written, or with `runs` as seeds 1..runs (reports keyed "name#seed", and per
    scenario how many runs a moving object hit the walker and how many arrived)."""
    reports: dict[str, dict] = {}
    series: dict[str, dict] = {}
    for name in names:
        if runs is None:
            report = run_scenario(name, speed, emit=emit)
            reports[report["scenario"]] = report
            continue
        done = [run_scenario(name, speed, emit=emit, seed=seed) for seed in range(1, runs + 1)]
        for r in done:
            reports[f"{r['scenario']}#{r['seed']}"] = r
        series[done[0]["scenario"]] = series_summary(done)
    # The tracking truth (per camera frame) is bulky: beside the report, not in it.
    tracking = {name: r.pop("tracking_truth") for name, r in reports.items() if "tracking_truth" in r}
    if output:
        output.parent.mkdir(parents=True, exist_ok=True)
        body = {"scenarios": reports, **({"series": series} if series else {})}
        output.write_text(json.dumps(body, indent=2) + "\n")
        if tracking:
            beside = output.with_name(f"{output.stem}.tracking.json")
            beside.write_text(json.dumps({"scenarios": tracking}) + "\n")
            emit(f"tracking truth (moving objects within 10 m, per camera frame): {beside}")
    emit(format_table(reports))
    if series:
        emit(format_series(series))
    return reports


def series_summary(reports: list[dict]) -> dict:
    """How a scenario's seeded runs went: runs in which a moving object hit the walker, any collision, arrival."""
    return {
        "runs": len(reports),
        "seeds": [r["seed"] for r in reports],
        "hit": sum(any(m["hit"] for m in r.get("moving_objects", [])) for r in reports),
        "collided": sum(r["collisions"] > 0 for r in reports),
        "arrived": sum(bool(r["arrived"]) for r in reports),
    }


def demo(name: str, speed: float, emit: Callable[[str], None] = print) -> int:
    lock = threading.Lock()

    def locked(line: str) -> None:
        with lock:
            emit(line)

    wav = (Path("recordings") / f"{RIG}-{time.strftime('%Y%m%d-%H%M%S')}.wav").resolve()
    wav.parent.mkdir(exist_ok=True)
    report = run_scenario(name, speed, record=True, emit=locked, wav=wav)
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
    return 0
