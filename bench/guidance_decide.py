"""Guidance decision time: `Guidance.tick` (fusion, tracks, seed-002 beeps, speech policy, beacon) on a simulated
walk at 50 ticks/s with realistic inputs, and the input handlers. Two scenes: a street (6 depth bins occupied,
one head-level, a kerb; 3 detected objects; 2-3 sonar echoes) and a crowd (all 12 bins, 15 detected objects,
4 echoes). Writes bench/results/guidance_decide.json and prints a table.

    .venv/bin/python -m bench.guidance_decide [--seconds 60]
"""

from __future__ import annotations

import argparse
import math
import random
import time
from collections import Counter
from collections.abc import Callable
from itertools import pairwise

from bench.common import percentiles_ms, write_results
from services.guidance.commands import Profile
from services.guidance.decide import Guidance
from wayfinder.domain.polar_grid import GRID_6X2
from wayfinder.domain.rig import BELT, SONAR_FOV_DEG
from wayfinder.msgs import audio_pb2, navigation_pb2, perception_pb2, sensors_pb2

P = perception_pb2
S, MS = 1_000_000_000, 1_000_000
TICK_MS = 20
CENTRES = [(a + b) / 2 for a, b in pairwise(GRID_6X2.sector_edges_deg)]


def depth_list(rng: random.Random, t_s: float, bins: int, t_ns: int) -> perception_pb2.ObstacleList:
    msg = P.ObstacleList()
    msg.header.stamp_ns, msg.header.valid = t_ns, True
    cells = [(s, b) for s in range(6) for b in range(2)][:bins]
    for k, (s, b) in enumerate(cells):
        r = 0.6 + 2.0 * b + (1.2 * t_s + 0.7 * k) % 1.9 + rng.gauss(0, 0.03)  # walking past things
        band = P.HEIGHT_BAND_HEAD if k == 1 else P.HEIGHT_BAND_BODY
        msg.obstacles.add(
            id=1 + s * 2 + b,
            obstacle_class=P.OBSTACLE_CLASS_OBSTRUCTION,
            bearing_deg=CENTRES[s],
            range_m=r,
            height_band=band,
            seen_by=[P.SENSOR_KIND_STEREO],
        )
    msg.obstacles.add(
        id=1000,
        obstacle_class=P.OBSTACLE_CLASS_KERB,
        range_m=2.5 + math.sin(t_s / 3),
        height_band=P.HEIGHT_BAND_NEGATIVE,
    )
    return msg


def detection_list(rng: random.Random, t_s: float, objects: int, t_ns: int) -> perception_pb2.ObstacleList:
    msg = P.ObstacleList()
    msg.header.stamp_ns, msg.header.valid = t_ns, True
    classes = (P.OBSTACLE_CLASS_PERSON, P.OBSTACLE_CLASS_VEHICLE, P.OBSTACLE_CLASS_BICYCLE)
    for k in range(objects):
        bearing = -50 + 100 * ((0.37 * k + 0.02 * t_s) % 1.0) + rng.gauss(0, 1.0)
        msg.obstacles.add(
            id=k + 1,
            obstacle_class=classes[k % 3],
            bearing_deg=bearing,
            range_m=0.0 if k % 2 else 1.0 + (4.0 - 0.8 * t_s + k) % 5.0,
        )
    return msg


def sweep(rng: random.Random, t_s: float, echoes: int, t_ns: int) -> sensors_pb2.SonarRanges:
    msg = sensors_pb2.SonarRanges()
    msg.header.stamp_ns, msg.header.valid = t_ns, True
    for k, m in enumerate(BELT):
        valid = k < echoes or (k == echoes and int(t_s) % 2 == 0)
        msg.readings.add(
            sensor_id=m.sensor_id,
            azimuth_deg=m.azimuth_deg,
            fov_deg=SONAR_FOV_DEG,
            valid=valid,
            range_m=0.8 + (2.5 - 1.2 * t_s + k) % 3.5 + rng.gauss(0, 0.02) if valid else 0.0,
            min_range_m=0.2,
            max_range_m=4.5,
        )
    return msg


def route(t_s: float, t_ns: int) -> navigation_pb2.GuidanceState:
    msg = navigation_pb2.GuidanceState(
        route_id=1,
        next_waypoint_index=1 + int(t_s // 15),
        distance_to_waypoint_m=20 - (t_s % 15) * 1.2,
        relative_bearing_deg=12.0,
        distance_remaining_m=400 - 1.2 * t_s,
        on_route=True,
        h_accuracy_m=3.5,
    )
    msg.header.stamp_ns, msg.header.valid = t_ns, True
    return msg


def run(scene: str, seconds: float, bins: int, objects: int, echoes: int) -> dict:
    rng = random.Random(7)
    g = Guidance(Profile(verbosity="all"))
    tick_ms: list[float] = []
    handler_ms: list[float] = []
    kinds: Counter[str] = Counter()
    for k in range(int(seconds * 1000 / TICK_MS)):
        t_ns = k * TICK_MS * MS
        t_s = t_ns / S
        inputs: list[tuple[Callable[..., None], tuple]] = []
        if k % 3 == 0:
            inputs.append((g.on_obstacles, (depth_list(rng, t_s, bins, t_ns), t_ns)))
        if k % 5 == 0:
            inputs.append((g.on_obstacles, (detection_list(rng, t_s, objects, t_ns), t_ns, "detection")))
            inputs.append((g.on_sonar, (sweep(rng, t_s, echoes, t_ns), t_ns)))
        if k % 10 == 0:
            inputs.append((g.on_route_state, (route(t_s, t_ns), t_ns)))
        for handler, handler_args in inputs:
            t0 = time.perf_counter()
            handler(*handler_args)
            handler_ms.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        cues = g.tick(t_ns)
        tick_ms.append((time.perf_counter() - t0) * 1e3)
        for c in cues:
            kinds[audio_pb2.CueKind.Name(c.kind).removeprefix("CUE_KIND_").lower()] += 1
    return {
        "scene": scene,
        "depth_bins": bins,
        "detected_objects": objects,
        "sonar_echoes": echoes,
        "ticks_per_s": 1000 / TICK_MS,
        "tick": percentiles_ms(tick_ms),
        "input_handlers": percentiles_ms(handler_ms),
        "cues": dict(kinds),
        "hazards_at_end": len(g.hazards),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    args = ap.parse_args()
    results = [run("street", args.seconds, 6, 3, 2), run("crowd", args.seconds, 12, 15, 4)]
    path = write_results("guidance_decide", {"simulated_s": args.seconds, "scenes": results})
    print(f"{'scene':<8}{'ticks':>7}{'tick p50 ms':>13}{'p95':>8}{'p99':>8}{'max':>8}{'handler p50':>13}  cues")
    for r in results:
        t, h = r["tick"], r["input_handlers"]
        print(
            f"{r['scene']:<8}{t['count']:>7}{t['p50_ms']:>13.3f}{t['p95_ms']:>8.3f}{t['p99_ms']:>8.3f}"
            f"{t['max_ms']:>8.3f}{h['p50_ms']:>13.3f}  {r['cues']}"
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
