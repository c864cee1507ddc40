"""`wayfinder eval` end to end: the stack with the simulator, a short walk, the report from the truth; and a walk
cut short (too slow, stalled, died), reported with what it had beside the walks that ended."""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import subprocess
import sys
import threading
from pathlib import Path
from types import SimpleNamespace

import pytest
import yaml

from services.sim import service as sim_service
from services.sim.evaluation import Evaluation
from tests.helpers import WAYFINDER, needs_shared
from wayfinder.domain.polar_grid import LAYOUTS
from wayfinder.msgs import audio_pb2
from wayfinder.settings import REPO_ROOT, SettingsError
from wayfinder.tools import cli, evaluate
from wayfinder.tools.evaluate import Pace

MONACO = "osm/monaco.osm.pbf"

EVAL_TIMEOUT_S = 300  # over pyproject's 120 s per test: the test's own timeout mark is above it
SHORT_WALK = {
    "name": "short_walk",
    "description": "15 m of the straight sidewalk with a pole and a head-height sign.",
    "start": {"lat": 43.7416925, "lon": 7.4281807},
    "destination": {"lat": 43.7418, "lon": 7.42828},
    "duration_s": 40,
    "obstacles": [
        {"kind": "pole", "along_m": 5, "offset_m": 0.1},
        {"kind": "sign_board", "along_m": 10, "offset_m": 0.0},
    ],
}


@pytest.mark.e2e
@needs_shared(MONACO)
@pytest.mark.timeout(EVAL_TIMEOUT_S + 60)  # past the subprocess's own limit, so that one reports the overrun
def test_eval_reports_every_item_from_the_truth(tmp_path: Path):
    scenario = tmp_path / "short_walk.yaml"
    scenario.write_text(yaml.safe_dump(SHORT_WALK))
    out = tmp_path / "report.json"
    # Seed 000's path chooses the free direction here, so its worker runs in the real service too.
    env = {**os.environ, "WF_DEPTH_FREE_DIRECTION": "disparity"}
    result = subprocess.run(
        [*WAYFINDER, "eval", str(scenario), "--speed", "1", "-o", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=EVAL_TIMEOUT_S,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    report = json.loads(out.read_text())["scenarios"]["short_walk"]
    for key in (
        "arrived",
        "time_s",
        "path_length_m",
        "route_length_m",
        "collisions",
        "falls",
        "pedestrian_surface_share",
        "warnings_per_minute",
        "warnings_vs_truth",
        "cue_latency_ms",
    ):
        assert key in report, key
    assert report["arrived"] and 10 < report["route_length_m"] < 25
    # The whole loop: guidance warns of the pole and the head-height sign ahead, the sign before the walker is within
    # 1.5 m of it. (Whether the walker then clears both, its cane touching the pole or not, is the closed-loop
    # evaluation's to report, bench/results/eval.json: the cane touched it in 5 of 6 runs, and a frontal bin's
    # recall over the 3-10 frames an object stands in it was 0.5 in 1 of 9: no bound for a test.)
    assert report["falls"] == 0 and report["cane_contacts"] >= 0
    chatter = report["chatter"]
    # Every object that came into the frontal 2 m was warned of, and both obstacles were warned of: a walker that
    # stepped aside from the pole when told of it never had it in that zone (path_objects 1 in CI's run of 3365a85).
    assert chatter["path_objects"] >= 1 and chatter["path_recall"] == 1.0, chatter
    assert chatter["objects_warned"] >= 2, chatter  # the pole, the sign
    assert report["hazards_reported_early"] is True, report["hazards_first_reported_at_m"]
    assert report["cues"].get("beep", 0) > 0 and report["cues"].get("speech", 0) > 0
    table = report["warnings_vs_truth"]
    assert table["layout"] == "seed002_6x2" and len(table["bins"]) == 6 and table["frames"] > 50
    frontal = table["bins"][3]
    assert frontal["truth_share"][0] > 0 and frontal["recall"][0] > 0
    assert report["frontal_within_2m"]["frames"] > 50 and report["frontal_within_2m"]["object_frames"] > 0
    assert "short_walk" in result.stdout and "arrived" in result.stdout
    heading = report["localization_vs_truth"]["heading_deg"]["all"]
    assert heading["samples"] > 100 and heading["p95"] < 10 and heading["within_2_stated"] >= 0.9
    assert report["localization_vs_truth"]["position_m"]["samples"] > 50 and 0 < report["real_time_factor"] <= 1.5
    assert report["speech"] and report["inputs_lost_said"] == []  # nothing was lost on this walk


@pytest.mark.unit
def test_the_report_lists_what_was_said_and_when_an_input_was_said_lost():
    evaluation = Evaluation(100.0, LAYOUTS["seed002_6x2"])
    for t_s, text in ((3.0, "camera lost, sonar only"), (5.0, "camera back"), (6.0, "sonar back, camera still lost")):
        evaluation.cue(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text=text), t_s, None)
    evaluation.cue(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text="camera back"), 9.0, None)
    report = evaluation.report()
    assert report["speech"] == {"camera back": 2, "camera lost, sonar only": 1, "sonar back, camera still lost": 1}
    assert report["inputs_lost_said"] == [{"t_s": 3.0, "text": "camera lost, sonar only"}]


def walked(pace: Pace, rtf: float, until_s: float, step_s: float = 1.0, start_s: float = 20.0) -> str | None:
    """Feed `pace` a simulator at `rtf` times real time that takes its first step `start_s` after launch; the cut
    reason at the first wall time it has one, up to `until_s`."""
    now = start_s
    while now <= until_s:
        pace.observe((now - start_s) * rtf + 0.01, now)
        reason = pace.cut_reason(now)
        if reason is not None:
            return f"{now:.0f}: {reason}"
        now += step_s
    return None


@pytest.mark.unit
def test_a_slow_simulator_is_waited_for_at_the_pace_it_keeps():
    # The 240 s walk on a loaded machine: at 0.69x real time it needs 368 s (the old fixed budget was 360 s).
    pace = Pace(240.0, 1.0, launched=0.0)
    assert walked(pace, 0.69, until_s=20 + 240 / 0.69 + 1) is None
    assert pace.sim_s >= 240 and pace.real_time_factor(368.0) == pytest.approx(0.69, rel=0.01)
    halfway = Pace(240.0, 1.0, launched=0.0)
    walked(halfway, 0.5, until_s=260)
    assert halfway.note(260.0) == "0.50x real time, ~240 s left"
    # Before the first step the budget is the start-up; below a tenth of real time it is the hard cap.
    assert Pace(240.0, 4.0, 0.0).budget_s(0.0) == evaluate.STARTUP_S
    crawl = walked(Pace(240.0, 1.0, launched=0.0), 0.05, until_s=5000)
    assert crawl is not None and crawl.startswith("2420: the simulator ran at 0.05x real time: 2420 s spent at 120")
    assert walked(Pace(240.0, 0.05, launched=0.0), 0.05, until_s=5000) is None  # slow motion, as asked


@pytest.mark.unit
def test_a_simulator_that_takes_no_step_or_stands_still_is_cut():
    never = Pace(40.0, 1.0, launched=0.0)
    assert never.cut_reason(evaluate.STARTUP_S) is None
    assert never.cut_reason(evaluate.STARTUP_S + 1) == "the simulator took no step within 180 s"
    stuck = Pace(40.0, 1.0, launched=0.0)
    stuck.observe(12.5, 30.0)
    stuck.observe(12.5, 80.0)  # the same simulated time again is no progress
    assert stuck.cut_reason(30.0 + evaluate.STALLED_S) is None
    assert stuck.cut_reason(31.0 + evaluate.STALLED_S) == "the simulated clock stood still for 60 s at 12.5 s"
    assert never.note(10.0) == "starting" and stuck.note(80.0) == "0x real time"


def fake_walks(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, names: list[str], duration_s: float = 2.0) -> list[str]:
    """Scenarios for tests/fake_sim.py, which stands in for the simulator in a stack of itself and the router."""
    real_specs = evaluate._specs
    fake = (sys.executable, "-m", "tests.fake_sim")

    def specs(variables: dict[str, str], record: bool, dashboard: bool, without: tuple[str, ...] = ()) -> list:
        chosen = [s for s in real_specs(variables, record, dashboard, without) if s.name in ("router", "sim")]
        return [dataclasses.replace(s, command=fake) if s.name == "sim" else s for s in chosen]

    monkeypatch.setattr(evaluate, "_specs", specs)
    monkeypatch.setattr(evaluate, "graph_for", lambda pbf: pbf)  # the stand-in routes nothing
    monkeypatch.setattr(evaluate, "STALLED_S", 2.0)
    paths = []
    for name in names:
        path = tmp_path / f"{name}.yaml"
        path.write_text(yaml.safe_dump({**SHORT_WALK, "name": name, "duration_s": duration_s, "obstacles": []}))
        paths.append(str(path))
    return paths


@pytest.mark.process
@needs_shared(MONACO)
def test_a_walk_cut_short_is_reported_with_what_it_had_beside_the_walks_that_ended(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    out = tmp_path / "report.json"
    walks = fake_walks(monkeypatch, tmp_path, ["finishes", "stalls", "dies"])
    args = cli.parser().parse_args(["eval", *walks, "--speed", "0", "-o", str(out)])
    assert args.func(args) == evaluate.EXIT_CUT
    reports = json.loads(out.read_text())["scenarios"]
    assert list(reports) == ["finishes", "stalls", "dies"]
    assert reports["finishes"]["cut"] is False and reports["finishes"]["arrived"] and reports["finishes"]["time_s"] == 2
    stalled = reports["stalls"]
    assert stalled["cut"] and stalled["cut_reason"] == "the simulated clock stood still for 2 s at 1.0 s"
    assert stalled["time_s"] == 1.0 and not stalled["arrived"]  # its own report, written when it was stopped
    died = reports["dies"]
    assert died["cut"] and died["cut_reason"] == "the simulator failed (exit 3)" and 0.9 < died["sim_time_s"] <= 1.0
    assert set(died) == {"scenario", "seed", "sim_time_s", "cut", "cut_reason", "services"}  # wrote nothing: how far
    printed = capsys.readouterr()
    table = printed.out[printed.out.index("scenario ") :]
    rows = {line.split()[0]: line.split()[1] for line in table.splitlines()[2:] if line and not line.startswith(" ")}
    assert rows == {"finishes": "yes", "stalls": "cut", "dies": "cut"}
    assert "    cut short at 1.0 s simulated: the simulated clock stood still for 2 s at 1.0 s" in table
    assert "wayfinder eval: dies cut short: the simulator failed (exit 3)" in printed.err
    # Off a terminal, each walk's progress is a plain line on stderr: simulated seconds of the walk's duration.
    assert "finishes: 100% 2 of 2 s simulated, " in printed.err and "\r" not in printed.err


@pytest.mark.process
@needs_shared(MONACO)
def test_a_series_keeps_the_runs_that_ended_beside_one_cut_short(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
):
    out = tmp_path / "report.json"
    walks = fake_walks(monkeypatch, tmp_path, ["seed_2_dies"])
    reports = evaluate.run(walks, 0.0, out, runs=3)
    assert [(k, r["cut"]) for k, r in reports.items()] == [
        ("seed_2_dies#1", False),
        ("seed_2_dies#2", True),
        ("seed_2_dies#3", False),
    ]
    body = json.loads(out.read_text())
    assert body["series"]["seed_2_dies"] == {
        "runs": 3,
        "seeds": [1, 2, 3],
        "hit": 0,
        "collided": 0,
        "arrived": 2,
        "cut": 1,
    }
    assert "seed_2_dies: 3 runs (seeds 1..3): " in capsys.readouterr().out


@pytest.mark.unit
def test_a_misspelt_scenario_stops_the_evaluation_before_the_first_walk(monkeypatch: pytest.MonkeyPatch):
    walked_names: list[str] = []
    monkeypatch.setattr(evaluate, "run_scenario", lambda name, *a, **k: walked_names.append(name))
    with pytest.raises(SettingsError, match="nosuch"):
        evaluate.run(["straight_sidewalk", "nosuch"], 1.0, None)
    assert walked_names == []


@pytest.mark.unit
def test_an_interrupted_evaluation_keeps_the_walks_that_had_ended(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    def run_scenario(name: str, *args: object, **kwargs: object) -> dict:
        if name == "crossing_car":
            raise KeyboardInterrupt
        return {"scenario": name, "seed": None, "sim_time_s": 3.0, "cut": True, "cut_reason": "stopped"}

    monkeypatch.setattr(evaluate, "run_scenario", run_scenario)
    out = tmp_path / "report.json"
    with pytest.raises(KeyboardInterrupt):
        evaluate.run(["straight_sidewalk", "crossing_car"], 1.0, out)
    assert list(json.loads(out.read_text())["scenarios"]) == ["straight_sidewalk"]


@pytest.mark.unit
def test_a_demo_cut_short_exits_non_zero(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    report = {"scenario": "straight_sidewalk", "seed": None, "sim_time_s": 3.0, "cut": True, "cut_reason": "stopped"}
    monkeypatch.setattr(evaluate, "run_scenario", lambda *args, **kwargs: report)
    monkeypatch.chdir(tmp_path)  # the demo's recordings/
    lines: list[str] = []
    assert evaluate.demo("straight_sidewalk", 1.0, emit=lines.append) == evaluate.EXIT_CUT
    assert lines[0].startswith("watch the walk live: http://127.0.0.1:") and " (password " in lines[0]
    assert "    cut short at 3.0 s simulated: stopped" in lines[1]


@pytest.mark.unit
def test_the_demo_runs_the_dashboard_with_the_login_it_prints_and_an_evaluation_runs_none():
    login = evaluate.DashboardLogin()
    variables = {"WAYFINDER_DASHBOARD_PORT": str(login.port), "WAYFINDER_DASHBOARD_PASSWORD": login.password}
    demo = {s.name: s for s in evaluate._specs(variables, record=True, dashboard=True)}
    env = demo["dashboard"].environment
    assert (env["WF_DASHBOARD_PORT"], env["WF_DASHBOARD_OPERATOR_PASSWORD"]) == (str(login.port), login.password)
    assert login.url == f"http://{env['WF_DASHBOARD_HOST']}:{login.port}/" and len(login.password) >= 8
    assert login.password != evaluate.DashboardLogin().password  # made for each walk, never a default one
    assert "dashboard" not in {s.name for s in evaluate._specs(variables, record=False, dashboard=False)}


@pytest.mark.unit
def test_a_walk_runs_segmentation_unless_told_to_run_without_it():
    assert "segmentation" in {s.name for s in evaluate._specs({}, record=False, dashboard=False)}
    without = {s.name for s in evaluate._specs({}, record=False, dashboard=False, without=("segmentation",))}
    assert "segmentation" not in without and {"sim", "depth", "guidance", "audio"} <= without
    evaluate.check_without(("segmentation", "detection"))
    for name in ("nosuch", "guidance", "sim", "camera"):
        with pytest.raises(SettingsError, match=f"--without {name!r}: not a service a walk can leave out"):
            evaluate.check_without((name,))


class FailingSimulation:
    """Stands in for services.sim.simulation.Simulation: three steps, then a step that raises."""

    def __init__(self, scenario: object, rig: object) -> None:
        self.world = SimpleNamespace(walk=SimpleNamespace(length_m=10.0), things=[])
        self.origin_ns = 0
        self.t_s = 0.0
        self.done = False

    def tick(self) -> list:
        if self.t_s >= 0.03 - 1e-9:
            raise ValueError("no such thing")
        self.t_s += 0.01
        return []

    def report(self) -> dict:
        return {"scenario": "straight_sidewalk", "sim_time_s": round(self.t_s, 2), "arrived": False}


@pytest.mark.unit
def test_a_simulator_that_fails_mid_walk_still_writes_its_report(monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    monkeypatch.setattr(sim_service, "Simulation", FailingSimulation)
    quiet = SimpleNamespace(put=lambda msg: None, observe_ms=lambda ms: None)
    service = SimpleNamespace(
        publisher=lambda topic: quiet,
        subscribe=lambda *args, **kwargs: None,
        ready=lambda: None,
        latency=lambda name: quiet,
        bulk_work=contextlib.nullcontext,
        stop=threading.Event(),
    )
    report_path = tmp_path / "report.json"
    with pytest.raises(ValueError, match="no such thing"):
        sim_service.main(service, sim_service.Settings(speed=0, report=report_path))  # type: ignore[arg-type]
    report = json.loads(report_path.read_text())
    assert report["sim_time_s"] == 0.03 and report["error"] == "ValueError: no such thing"
    assert list(tmp_path.iterdir()) == [report_path]  # written whole, then moved into place
