"""Class-agnostic tracking on the simulator's crossings, without the bus: the walker is told of the crossing,
stops at the kerb, scans and waits while the car passes; every camera frame goes through depth and detection's
pipeline in this process, and the moving tracks are scored with motmetrics against the moving truth (as
`wayfinder eval` does), with the range and time to closest approach at which each mover was first tracked.
Position and heading are the truth's (this judges perception, not localization). Writes
bench/results/tracking_sim.json.

    .venv/bin/python -m bench.tracking_sim [--scenario crossing_car_left] [--seeds 1 2 3]
"""

from __future__ import annotations

import argparse
import itertools
import math
import time

import numpy as np

from bench.common import percentiles_ms, write_results
from services.depth.pipeline import DepthConfig, Pipeline
from services.detection.pipeline import Config, Perception
from services.guidance.crossing import crossing_announcement
from services.routing.planner import Planner
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from wayfinder.msgs import audio_pb2, navigation_pb2, sensors_pb2
from wayfinder.tools.evaluate import graph_for

BEFORE_KERB_M = 12.0  # the walk starts this far before the crossing
TRACK_MATCH_M = 1.5
TRACK_MATCH_SHARE = 0.15  # farther off, a track within this share of the mover's range is it (a far mover's
# range from where it meets the ground is good to a few metres at 30 m)
MOVER_KEYS = ("id", "kind", "first_seen_s", "first_tracked_s", "tracked_range_m", "tracked_ttca_s", "min_distance_m")


def crossing_along_m(sim: Simulation) -> float:
    walk = sim.world.walk
    return next(a for a in np.arange(0.0, walk.length_m, 0.1) if sim.world.surface(*walk.point(a)) == "crossing")


def crossing_phrase(scenario: scenarios.Scenario) -> str:
    """What guidance says of the scenario's first crossing: the route's, so a one-way road's side comes first."""
    planner = Planner(graph_for(scenario.map_path))
    points = [scenario.start, *scenario.via, scenario.destination]
    for a, b in itertools.pairwise(points):
        route = planner.answer(
            navigation_pb2.RouteRequest(
                origin=navigation_pb2.LatLon(latitude_deg=a.lat, longitude_deg=a.lon),
                destination=navigation_pb2.LatLon(latitude_deg=b.lat, longitude_deg=b.lon),
            )
        )
        for ins in route.instructions:
            if ins.kind == navigation_pb2.INSTRUCTION_KIND_CROSSING:
                return crossing_announcement("Crossing ahead", ins.traffic_from)
    return crossing_announcement("Crossing ahead", "")


def crossing_drill(name: str, seed: int, before_kerb_m: float = BEFORE_KERB_M) -> Simulation:
    """The scenario with its walker `before_kerb_m` before the crossing and told of it as guidance tells it: it
    stops at the kerb, scans both ways (a one-way road's traffic side first) and waits."""
    scenario = scenarios.load(name)
    phrase = crossing_phrase(scenario)
    sim = Simulation(scenarios.for_seed(scenario, seed), RigConfig())
    w = sim.walker
    w.x_m, w.y_m = sim.world.walk.point(max(0.0, crossing_along_m(sim) - before_kerb_m))
    w._safe_xy = (w.x_m, w.y_m)
    w.hear(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, text=phrase), 0.0, sim.world)
    return sim


def run(name: str, seed: int, seconds: float, before_kerb_m: float = BEFORE_KERB_M) -> dict:
    sim = crossing_drill(name, seed, before_kerb_m)
    w = sim.walker
    depth, perception = Pipeline(DepthConfig()), Perception(Config(), detector=None)
    first_tracked: dict[int, dict] = {}
    step_ms: list[float] = []
    last_xy, last_t = (w.x_m, w.y_m), 0.0
    try:
        while sim.t_s < seconds and not sim.done:
            out = dict(sim.tick())
            if sim.t_s - last_t >= 0.05:
                dt = sim.t_s - last_t
                pose = navigation_pb2.Pose(
                    speed_mps=math.hypot(w.x_m - last_xy[0], w.y_m - last_xy[1]) / dt, heading_deg=w.heading_deg
                )
                pose.header.stamp_ns = sim.stamp_ns()
                perception.pose(pose)
                last_xy, last_t = (w.x_m, w.y_m), sim.t_s
            heading = sensors_pb2.Heading(heading_deg=sim.head().heading_deg)
            heading.header.stamp_ns = sim.stamp_ns()
            perception.heading(heading)
            pair = out.get("camera.stereo")
            if pair is None:
                continue
            t0 = time.perf_counter()
            obstacles = depth.stereo(pair).obstacles
            obstacles.header.stamp_ns = pair.header.stamp_ns
            perception.depth_obstacles(obstacles)
            perception.track(perception.stereo(pair))
            tracks = perception.obstacles(pair.header.stamp_ns)
            step_ms.append((time.perf_counter() - t0) * 1e3)
            sim.saw_tracks(tracks)
            _note_first(first_tracked, sim, tracks)
        report = sim.report()
    finally:
        sim.close()
    by_id = {m["id"]: m for m in report["moving_objects"]}
    for oid, first in first_tracked.items():
        by_id.get(oid, {}).update(first)
    return {
        "scenario": name,
        "seed": seed,
        "sim_time_s": report["sim_time_s"],
        "tracking": report["tracking"],
        "movers": [{k: m.get(k) for k in MOVER_KEYS} for m in report["moving_objects"]],
        "pipeline_step_ms": percentiles_ms(step_ms),
    }


def _note_first(first: dict[int, dict], sim: Simulation, tracks) -> None:
    """The first moving track within TRACK_MATCH_M of each mover (head frame), with its range and time to
    closest approach then."""
    now, _ = sim.moving_truth(sim.head())
    for s in now:
        if s.object_id in first:
            continue
        for o in tracks.obstacles:
            x, z = o.range_m * math.sin(math.radians(o.bearing_deg)), o.range_m * math.cos(math.radians(o.bearing_deg))
            if math.dist((x, z), s.nearest_xz_m) <= max(TRACK_MATCH_M, TRACK_MATCH_SHARE * s.range_m):
                first[s.object_id] = {
                    "first_tracked_s": round(sim.t_s, 2),
                    "tracked_range_m": round(s.range_m, 2),
                    "tracked_ttca_s": None if s.ttca_s is None else round(s.ttca_s, 2),
                }
                break


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["crossing_car_left", "crossing_car_right"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--seconds", type=float, default=40.0)
    args = parser.parse_args()
    runs = [run(name, seed, args.seconds) for name in args.scenario for seed in args.seeds]
    print(f"{'run':28} {'MOTA':>6} {'IDF1':>6} {'FP':>4} {'miss':>5} {'sw':>3}  first tracked (range m, ttca s)")
    for r in runs:
        t = r["tracking"] or {}
        firsts = ", ".join(f"{m['kind']} {m.get('tracked_range_m')} m/{m.get('tracked_ttca_s')} s" for m in r["movers"])
        print(
            f"{r['scenario'] + '#' + str(r['seed']):28} {t.get('mota')!s:>6} {t.get('idf1')!s:>6} "
            f"{t.get('num_false_positives')!s:>4} {t.get('num_misses')!s:>5} {t.get('num_switches')!s:>3}  {firsts}"
        )
    write_results("tracking_sim", {"runs": runs})


if __name__ == "__main__":
    main()
