"""Re-walk recorded walks through the depth pipeline, frame by frame and without the bus: the walker follows the
recording's true poses, the simulator renders every frame again and its evaluation scores the pipeline's output.
A live walk is chaotic (guidance reacts, frames drop, a wrong ground plane can lock in or not), so two versions of
the depth code are best compared on the same re-walked paths. Writes bench/results/rewalk.json, prints a table.

    .venv/bin/wayfinder eval head_height_kerb          # records recordings/eval-*.mcap
    .venv/bin/python -m bench.rewalk recordings/eval-*.mcap
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from bench.common import write_results
from services.depth.pipeline import Pipeline
from services.depth.service import Settings, pipeline_config
from services.sim import scenario as scenarios
from services.sim.evaluation import pct
from services.sim.simulation import TRUTH_PERIOD_S, RigConfig, Simulation
from services.sim.walker import Walker, WalkerEvent
from services.sim.world import Thing, World
from wayfinder.domain.geo import wrap_deg
from wayfinder.mcap_log import read
from wayfinder.msgs import truth_pb2


@dataclass
class RecordedWalker(Walker):
    """Takes the pose the recording had at each time; its turn rate feeds the simulated IMU as the walker's did."""

    poses: tuple[truth_pb2.TruePose, ...] = ()

    def step(self, world: World, things: list[Thing], t_s: float, dt_s: float) -> list[WalkerEvent]:
        k = min(int(t_s / TRUTH_PERIOD_S), len(self.poses) - 2)
        p, after = self.poses[k], self.poses[k + 1]
        self.x_m, self.y_m, self.heading_deg, self.speed_mps = p.x_m, p.y_m, p.heading_deg, p.speed_mps
        self.yaw_rate_dps = wrap_deg(after.heading_deg - p.heading_deg) / TRUTH_PERIOD_S
        self.arrived = k == len(self.poses) - 2
        return []


def rewalk(recording: Path, scenario: str | None = None) -> dict:
    poses, ends = [], []
    for r in read(recording, ["sim.truth.pose", "sim.event"]):
        if r.topic.name == "sim.event":
            ends.append(truth_pb2.SimEvent.FromString(r.payload).detail)  # the last names the scenario
        else:
            poses.append(truth_pb2.TruePose.FromString(r.payload))
    scenario = scenario or (ends[-1] if ends else None)
    if len(poses) < 2 or scenario is None:
        raise SystemExit(f"{recording}: no simulated walk recorded (record one with `wayfinder eval`)")
    sim = Simulation(scenarios.load(scenario), RigConfig())
    first = poses[0]
    sim.walker = RecordedWalker(first.x_m, first.y_m, first.heading_deg, poses=tuple(poses))
    pipeline = Pipeline(pipeline_config(Settings()))
    while not sim.done:
        for name, msg in sim.tick():
            if name == "imu.sample":
                pipeline.imu(msg)
            elif name == "camera.stereo":
                out = pipeline.stereo(msg)
                out.grid.header.stamp_ns = out.obstacles.header.stamp_ns = msg.header.stamp_ns
                sim.saw_grid(out.grid)
                sim.saw_obstacles(out.obstacles)
    report = sim.report()
    sim.close()
    frontal = report["frontal_within_2m"] or {}
    return {
        "recording": recording.name,
        "scenario": scenario,
        "sim_time_s": report["sim_time_s"],
        "ground_plane_wrong_share": report["ground_plane_wrong_share"],
        "ground_plane_wrong_spells": report["ground_plane_wrong_spells"],
        "frontal_object_frames": frontal.get("object_frames"),
        "frontal_recall": frontal.get("recall"),
        "false_warning_frames_share": frontal.get("false_warning_frames_share"),
        "false_warning_spells": frontal.get("false_warning_spells"),
        "hazards_first_reported_at_m": report["hazards_first_reported_at_m"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("recordings", nargs="+", type=Path)
    parser.add_argument("--scenario", help="the scenario walked (default: the one the recording names at its end)")
    parser.add_argument("--name", default="rewalk", help="results file: bench/results/NAME.json")
    args = parser.parse_args()
    runs = [rewalk(path, args.scenario) for path in args.recordings]
    write_results(args.name, {"runs": runs})
    print(f"{'recording':<28}{'scenario':<20}{'plane bad':>10}{'recall':>8}{'objects':>8}{'false':>8}")
    for r in runs:
        print(
            f"{r['recording']:<28}{r['scenario']:<20}{pct(r['ground_plane_wrong_share'], '.1%'):>10}"
            f"{pct(r['frontal_recall'], '.1%'):>8}{r['frontal_object_frames'] or 0:>8}"
            f"{pct(r['false_warning_frames_share'], '.1%'):>8}"
        )


if __name__ == "__main__":
    main()
