"""The ground plane against the simulator's truth in the crossing drill (bench.tracking_sim's walk: told of the
crossing, the walker stops at the kerb, scans left and right and waits), without the bus: the depth pipeline fed
the IMU as its service is, each frame's fitted pitch, roll and camera height against the true ones (the height
over the ground underfoot: off by over 10 cm is the evaluation's wrong level), and the body-height
obstacles it reports where the truth has nothing in that sector within their range + 0.5 m (issue 16: a plane
tilted a degree raises the road 3 m ahead 5 cm, and a few degrees make obstacles of it). Writes
bench/results/ground_plane_sim.json.

    .venv/bin/python -m bench.ground_plane_sim [--scenario crossing_car_right crossing_car_left] [--seeds 1]
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.common import write_results
from bench.tracking_sim import crossing_drill
from services.depth.pipeline import DepthConfig, Pipeline
from services.sim import truth
from services.sim.chatter import RANGE_TOL_M
from services.sim.evaluation import PLANE_HEIGHT_TOLERANCE_M
from wayfinder.msgs import perception_pb2

BODY = (perception_pb2.HEIGHT_BAND_BODY, perception_pb2.HEIGHT_BAND_FULL)


def run(name: str, seed: int, seconds: float) -> dict:
    sim = crossing_drill(name, seed)
    depth = Pipeline(DepthConfig())
    rows: list[tuple[bool, float, float, float, bool]] = []  # standing, pitch, roll, height errors, a false obstacle
    try:
        while sim.t_s < seconds and not sim.done:
            ticked = sim.tick()
            for topic, msg in ticked:
                if topic == "imu.sample":
                    depth.imu(msg)
            pair = dict(ticked).get("camera.stereo")
            if pair is None:
                continue
            out = depth.stereo(pair)
            head, w = sim.head(), sim.walker
            grid = truth.grid(sim.world, sim.world.things, sim.t_s, w.x_m, w.y_m, head.heading_deg, sim.layout)
            nearest: dict[int, float] = {}
            for b in grid.bins:
                nearest[b.sector_index] = min(nearest.get(b.sector_index, np.inf), b.nearest_range_m)
            false = False
            for o in out.obstacles.obstacles:
                if o.height_band in BODY and o.obstacle_class == perception_pb2.OBSTACLE_CLASS_OBSTRUCTION:
                    sector, _ = sim.layout.bin_of(np.array([o.bearing_deg]), np.array([o.range_m]))
                    false |= nearest.get(int(sector[0]), np.inf) > o.range_m + RANGE_TOL_M
            g = out.grid.ground
            rows.append(
                (
                    w.speed_mps == 0.0,
                    g.pitch_deg - head.pitch_deg,
                    g.roll_deg - head.roll_deg,
                    g.camera_height_m - head.z_m,  # over the ground underfoot
                    false,
                )
            )
    finally:
        sim.close()
    return {"scenario": name, "seed": seed, "standing": _summary([r for r in rows if r[0]]), "all": _summary(rows)}


def _summary(rows: list[tuple[bool, float, float, float, bool]]) -> dict:
    if not rows:
        return {"frames": 0}
    return {
        "frames": len(rows),
        "pitch_error_deg": _spread([r[1] for r in rows]),
        "roll_error_deg": _spread([r[2] for r in rows]),
        "height_error_m": _spread([r[3] for r in rows]),
        "frames_height_off_10cm": sum(abs(r[3]) > PLANE_HEIGHT_TOLERANCE_M for r in rows),
        "frames_with_false_body_obstacle": sum(r[4] for r in rows),
    }


def _spread(errors_deg: list[float]) -> dict[str, float]:
    a = np.abs(errors_deg)
    p50, p95 = np.percentile(a, [50, 95])
    return {"p50": round(float(p50), 2), "p95": round(float(p95), 2), "max": round(float(a.max()), 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["crossing_car_right", "crossing_car_left"])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--seconds", type=float, default=55.0)  # the wait, the crossing and the sidewalk beyond
    args = parser.parse_args()
    runs = [run(name, seed, args.seconds) for name in args.scenario for seed in args.seeds]
    print(
        f"{'run':26} {'frames':>6} {'pitch p50/p95/max':>18} {'roll p95':>8} "
        f"{'height >10cm':>12} {'false obstacle':>14}"
    )
    for r in runs:
        for part in ("standing", "all"):
            s = r[part]
            p = s.get("pitch_error_deg", {})
            print(
                f"{r['scenario'] + '#' + str(r['seed']) + ' ' + part:26} {s['frames']:>6} "
                f"{p.get('p50')}/{p.get('p95')}/{p.get('max'):>5} {s.get('roll_error_deg', {}).get('p95')!s:>8} "
                f"{s.get('frames_height_off_10cm')!s:>12} {s.get('frames_with_false_body_obstacle')!s:>14}"
            )
    write_results("ground_plane_sim", {"runs": runs})


if __name__ == "__main__":
    main()
