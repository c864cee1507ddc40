"""The ground plane against the simulator's truth in the crossing drill (bench.tracking_sim's walk: told of the
crossing, the walker stops at the kerb, scans left and right and waits), without the bus: the depth pipeline fed
the IMU as its service is, each frame's fitted pitch and roll against the camera's true ones (standing and all), and
each grid scored by the simulator's evaluation as `wayfinder eval` scores it (the wrong-plane shares and spells: the
camera height 10 cm or the pitch 3 degrees off; the grid's false rate per bin). Issue 16: a plane tilted a degree
raises the road 3 m ahead 5 cm, and a few degrees make obstacles of it. Writes bench/results/ground_plane_sim.json.

    .venv/bin/python -m bench.ground_plane_sim [--scenario crossing_car_right crossing_car_left] [--seeds 1]
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.common import write_results
from bench.tracking_sim import crossing_drill
from services.depth.pipeline import DepthConfig, Pipeline

EVALUATION_KEYS = ("ground_plane_wrong_share", "ground_plane_off_underfoot_share", "ground_plane_wrong_spells")


def run(name: str, seed: int, seconds: float) -> dict:
    sim = crossing_drill(name, seed)
    depth = Pipeline(DepthConfig())
    rows: list[tuple[bool, float, float]] = []  # standing, pitch error, roll error
    try:
        while sim.t_s < seconds and not sim.done:
            ticked = sim.tick()
            for topic, msg in ticked:
                if topic == "imu.sample":
                    depth.imu(msg)
            pair = dict(ticked).get("camera.stereo")
            if pair is None:
                continue
            grid = depth.stereo(pair).grid
            grid.header.stamp_ns = pair.header.stamp_ns  # the evaluation matches it to its frame's truth
            sim.saw_grid(grid)
            head = sim.head()
            rows.append(
                (
                    sim.walker.speed_mps == 0.0,
                    grid.ground.pitch_deg - head.pitch_deg,
                    grid.ground.roll_deg - head.roll_deg,
                )
            )
        report = sim.report()
    finally:
        sim.close()
    false_rates = report["grid_vs_truth"]["bins"]
    return {
        "scenario": name,
        "seed": seed,
        "standing": _summary([r for r in rows if r[0]]),
        "all": _summary(rows),
        **{k: report[k] for k in EVALUATION_KEYS},
        "grid_worst_false_rate": max(
            (v for b in false_rates for v in b["false_warning_rate"] if v is not None), default=None
        ),
    }


def _summary(rows: list[tuple[bool, float, float]]) -> dict:
    if not rows:
        return {"frames": 0}
    return {
        "frames": len(rows),
        "pitch_error_deg": _spread([r[1] for r in rows]),
        "roll_error_deg": _spread([r[2] for r in rows]),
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
        f"{'run':22} {'pitch p95 standing/all':>23} {'roll p95':>8} {'plane wrong':>11} {'off underfoot':>13} "
        f"{'grid false':>10}"
    )
    for r in runs:
        print(
            f"{r['scenario'] + '#' + str(r['seed']):22} "
            f"{r['standing'].get('pitch_error_deg', {}).get('p95')!s:>11}/{r['all']['pitch_error_deg']['p95']!s:<11} "
            f"{r['all']['roll_error_deg']['p95']!s:>8} {r['ground_plane_wrong_share']!s:>11} "
            f"{r['ground_plane_off_underfoot_share']!s:>13} {r['grid_worst_false_rate']!s:>10}"
        )
    write_results("ground_plane_sim", {"runs": runs})


if __name__ == "__main__":
    main()
