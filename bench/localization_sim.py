"""Localization against the simulator's truth, without the bus and without rendering: every scenario's walk
(the walker told of its crossing, so it stops at the kerb and scans), its IMU samples and GNSS fixes through
the localization service's Localizer in this process, the heading and pose scored as `wayfinder eval` scores
them (services/sim/localization_score.py). No camera frames, so the walker hears no warnings: it finds
obstacles with its cane and steps around them, slow turns included. Writes bench/results/localization_sim.json.

    .venv/bin/python -m bench.localization_sim [--scenarios straight_sidewalk ...] [--seeds 1 2]
"""

from __future__ import annotations

import argparse
import json
import time

from bench.common import RESULTS_DIR, write_results
from bench.tracking_sim import crossing_phrase
from services.localization.localizer import Localizer
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from wayfinder.msgs import audio_pb2, sensors_pb2

HEADING_PERIOD_NS, POSE_PERIOD_NS = 50_000_000, 100_000_000  # the service's 20 Hz and 10 Hz
NO_FRAMES = RigConfig(camera_rate_hz=1e-6, labels=False)


def run(name: str, seed: int) -> dict:
    scenario = scenarios.for_seed(scenarios.load(name), seed)
    sim = Simulation(scenario, NO_FRAMES)
    if any(v.cross for v in scenario.via):
        phrase = crossing_phrase(scenario)
        sim.walker.hear(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text=phrase), 0.0, sim.world)
    localizer = Localizer(1.75)
    next_heading = next_pose = 0
    started = time.perf_counter()
    try:
        while not sim.done:
            for topic, msg in sim.tick():
                if topic == "imu.sample":
                    assert isinstance(msg, sensors_pb2.ImuSample)
                    est = localizer.update_imu(msg)
                    if est is not None and msg.header.stamp_ns >= next_heading:
                        next_heading = msg.header.stamp_ns + HEADING_PERIOD_NS
                        sim.saw_heading(est.to_msg())
                elif topic == "gnss.fix":
                    assert isinstance(msg, sensors_pb2.GnssFix)
                    localizer.update_fix(msg)
            now = sim.stamp_ns()
            if now >= next_pose:
                next_pose = now + POSE_PERIOD_NS
                pose = localizer.pose(now)
                if pose is not None:
                    pose.header.valid = localizer.ready
                    sim.saw_pose(pose)
        report = sim.report()
    finally:
        sim.close()
    return {
        "scenario": name,
        "seed": seed,
        "arrived": report["arrived"],
        "sim_time_s": report["sim_time_s"],
        "wall_s": round(time.perf_counter() - started, 1),
        **report["localization_vs_truth"],
    }


def _line(r: dict) -> str:
    h, p = r["heading_deg"], r["position_m"]
    cells = []
    for key in ("all", "walking", "turning", "standing"):
        s = h[key]
        cells.append(f"{s['p95']:>6.1f} {s['within_2_stated']:>5.0%}" if s["samples"] else f"{'-':>6} {'-':>5}")
    pos = f"{p['p50']:>6.1f} {p['p95']:>6.1f} {p['within_2_stated']:>5.0%}" if p["samples"] else "-"
    return f"{r['scenario'] + '#' + str(r['seed']):<26}{h['all']['p50']:>6.1f}" + "".join(cells) + f"  {pos}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="*", default=None, help="default: every scenario")
    parser.add_argument("--seeds", nargs="*", type=int, default=[1])
    args = parser.parse_args()
    names = args.scenarios or sorted(p.stem for p in scenarios.SCENARIO_DIR.glob("*.yaml"))
    print(
        f"{'scenario':<26}{'p50':>6}{'all p95 in2x':>12}{'walk p95 in2x':>12}{'turn p95 in2x':>12}"
        f"{'stand p95 in2x':>12}  position p50 p95 in2x"
    )
    runs = []
    for name in names:
        for seed in args.seeds:
            runs.append(run(name, seed))
            print(_line(runs[-1]), flush=True)
    # Runs of other scenarios and seeds from earlier invocations stay: a partial rerun updates the table.
    done = {(r["scenario"], r["seed"]) for r in runs}
    path = RESULTS_DIR / "localization_sim.json"
    earlier = json.loads(path.read_text())["runs"] if path.exists() else []
    kept = [r for r in earlier if (r["scenario"], r["seed"]) not in done]
    write_results("localization_sim", {"runs": sorted(kept + runs, key=lambda r: (r["scenario"], r["seed"]))})


if __name__ == "__main__":
    main()
