"""Depth service stages on simulator stereo pairs (320x240 and 640x480) and disparity accuracy on
Middlebury (scikit-image's stereo_motorcycle). Writes bench/results/depth.json and prints a table.

    .venv/bin/python -m bench.depth [--frames 40]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np
import skimage.data

from bench.common import percentiles_ms, write_results
from bench.depth_real import bad_percent
from bench.eemd2d import eemd2d_remove_first
from services.depth import disparity_avoidance
from services.depth.phemd import filter_disparity
from services.depth.pipeline import DepthConfig, Pipeline
from services.sim import scenario as scenarios
from services.sim.simulation import RigConfig, Simulation
from wayfinder.domain.stereo import Matcher, bin_rows, disparity_range

TARGETS_MS = {"320x240": 15.0, "640x480": 40.0}


def pairs(width: int, height: int, n: int) -> list:
    sim = Simulation(scenarios.load("straight_sidewalk"), RigConfig(width_px=width, height_px=height, labels=False))
    out = []
    for _ in range(n):
        for _ in range(7):
            sim.walker.step(sim.world, sim.world.things, sim.t_s, 0.01)
            sim.t_s += 0.01
        out.append(next(m for name, m in sim._frames() if name == "camera.stereo"))
    sim.close()
    return out


def stages(frames: list, method: str) -> dict:
    pipe = Pipeline(DepthConfig(method=method))
    per_stage: dict[str, list[float]] = {}
    totals, avoidance_ms, too_near = [], [], []
    for pair in frames:
        t0 = time.perf_counter()
        out = pipe.stereo(pair)
        totals.append((time.perf_counter() - t0) * 1e3)
        too_near.append(out.too_near_px)
        for k, v in out.timings_ms.items():
            per_stage.setdefault(k, []).append(v)
        if out.plane is not None:  # seed 000's path, as its worker runs it beside the grid
            t0 = time.perf_counter()
            disparity_avoidance.decide(out.disparity, out.intrinsics, out.plane, pipe.config.height_limit_m)
            avoidance_ms.append((time.perf_counter() - t0) * 1e3)
    k = frames[0].intrinsics
    return {
        "method": method,
        "num_disparities": disparity_range(k.fx_px, k.baseline_m, pipe.config.nearest_m),
        "too_near_px_max": max(too_near),
        "total": percentiles_ms(totals[3:]),
        "disparity_avoidance": percentiles_ms(avoidance_ms[3:]),
        "stages_p50_ms": {k: round(float(np.median(v[3:])), 2) for k, v in per_stage.items()},
        "plane_failures": pipe.plane_failures,
    }


def row_binning(frames: int = 12) -> dict:
    """At 640x480, rows matched at full height against rows binned in pairs (the pipeline's `row_binning`), both
    judged against the renderer's depth at the points the pipeline takes (every 4th row and column)."""
    sim = Simulation(scenarios.load("straight_sidewalk"), RigConfig(width_px=640, height_px=480, labels=False))
    k, matcher = sim.intrinsics(), Matcher("sgbm", 96, 5)
    found: dict[str, list] = {"full": [], "binned": []}
    for _ in range(frames):
        for _ in range(60):
            sim.walker.step(sim.world, sim.world.things, sim.t_s, 0.01)
            sim.t_s += 0.01
        left, right = (sim.render_eye(s * sim.rig.baseline_m / 2, False) for s in (-1, 1))
        gray = [cv2.cvtColor(np.ascontiguousarray(e.rgb[..., ::-1]), cv2.COLOR_BGR2GRAY) for e in (left, right)]
        truth = left.depth_m[::4, ::4]
        near = np.isfinite(truth) & (truth < 5.0)
        binned = [bin_rows(g, 2) for g in gray]
        for key, disp in (
            ("full", matcher.disparity(*gray)[::4, ::4]),
            ("binned", matcher.disparity(*binned)[::2, ::4]),
        ):
            with np.errstate(divide="ignore", invalid="ignore"):
                z = k.fx_px * k.baseline_m / disp
                valid = near & np.isfinite(z)
                wrong = valid & (np.abs(z - truth) > 0.05 * truth)
            found[key].append((valid.sum() / near.sum(), wrong.sum() / max(1, valid.sum())))
    sim.close()
    return {
        key: {
            "valid_percent": round(100 * float(np.mean([v for v, _ in rows])), 2),
            "off_by_5_percent_of_valid": round(100 * float(np.mean([w for _, w in rows])), 3),
        }
        for key, rows in found.items()
    }


def middlebury() -> dict:
    left, right, truth = skimage.data.stereo_motorcycle()
    bgr = [cv2.cvtColor(im, cv2.COLOR_RGB2BGR) for im in (left, right)]
    out = {}
    for method in ("sgbm", "bm"):
        disp = Matcher(method, 64, 5).disparity(*bgr)
        outside_strip = truth.copy()
        outside_strip[:, :64] = np.nan
        out[method] = {
            "bad2_percent": round(bad_percent(disp, truth), 2),
            "bad2_outside_left_strip_percent": round(bad_percent(disp, outside_strip), 2),
        }
    return out


def table1(sizes: tuple[int, ...] = (64, 128, 256)) -> dict:
    """Seed 000 Table 1 as ratios: PH-EEMD against a 2D EEMD of the same disparity image."""
    left, right, _ = skimage.data.stereo_motorcycle()
    disp = Matcher("sgbm", 64, 5).disparity(*[cv2.cvtColor(im, cv2.COLOR_RGB2BGR) for im in (left, right)])
    h = disp.shape[0]
    square = disp[:, (disp.shape[1] - h) // 2 : (disp.shape[1] + h) // 2]
    square = np.where(np.isfinite(square), square, np.nanmedian(square)).astype(np.float32)
    filter_disparity(cv2.resize(square, (32, 32)))  # compile once, outside the timing
    rows = []
    for n in sizes:
        img = cv2.resize(square, (n, n), interpolation=cv2.INTER_AREA)
        ph = []
        for _ in range(5):
            t0 = time.perf_counter()
            filter_disparity(img)
            ph.append((time.perf_counter() - t0) * 1e3)
        t0 = time.perf_counter()
        eemd2d_remove_first(img.astype(float))
        two_d_ms = (time.perf_counter() - t0) * 1e3
        rows.append(
            {
                "size_px": n,
                "ph_eemd_ms": round(float(np.median(ph)), 1),
                "eemd_2d_ms": round(two_d_ms, 1),
                "speedup": round(two_d_ms / float(np.median(ph)), 1),
            }
        )
    return {
        "rows": rows,
        "seed_claim_speedup": "10-22x",
        "target_128_ms": 100.0,
        "method": "8 trials, noise 0.1 std, first 2 IMFs removed, 10 sifting passes, both methods",
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=40)
    args = parser.parse_args()
    results = {}
    for w, h in ((320, 240), (640, 480)):
        frames = pairs(w, h, args.frames)
        results[f"{w}x{h}"] = [stages(frames, m) for m in ("sgbm", "bm")]
    accuracy = middlebury()
    binning = row_binning()
    ph = table1()
    path = write_results(
        "depth",
        {
            "pipeline": results,
            "middlebury_motorcycle": accuracy,
            "targets_ms": TARGETS_MS,
            "row_binning_640x480": binning,
            "ph_eemd_table1": ph,
        },
    )
    print(f"{'size':<9}{'method':<7}{'disp':>5}{'p50 ms':>8}{'p95 ms':>8}  stages (p50 ms)")
    for size, rows in results.items():
        for r in rows:
            stages_txt = ", ".join(f"{k.removesuffix('_ms')} {v}" for k, v in r["stages_p50_ms"].items())
            print(
                f"{size:<9}{r['method']:<7}{r['num_disparities']:>5}{r['total']['p50_ms']:>8.1f}"
                f"{r['total']['p95_ms']:>8.1f}  {stages_txt}; "
                f"seed 000 path (own thread) p50 {r['disparity_avoidance'].get('p50_ms', float('nan')):.1f}"
            )
        for r in (r for r in rows if r["method"] == "sgbm"):
            sgbm = r["total"]["p50_ms"]
            print(
                f"{size} SGBM ({r['num_disparities']} disparities) pair to grid: {sgbm:.1f} ms "
                f"(target <= {TARGETS_MS[size]:g}) {'ok' if sgbm <= TARGETS_MS[size] else 'MISSED'}"
            )
    for method, a in accuracy.items():
        print(
            f"Middlebury motorcycle {method}: bad-2px {a['bad2_percent']}% (outside the left strip "
            f"{a['bad2_outside_left_strip_percent']}%, target <= 12%)"
        )
    for key, b in binning.items():
        print(
            f"640x480 rows {key:<7} within 5 m: {b['valid_percent']}% of points matched, "
            f"{b['off_by_5_percent_of_valid']}% of them off by over 5% (renderer's depth)"
        )
    print(f"{'PH-EEMD':<9}{'size':>6}{'PH ms':>9}{'2D ms':>11}{'speedup':>9}")
    for r in ph["rows"]:
        print(f"{'':<9}{r['size_px']:>6}{r['ph_eemd_ms']:>9.1f}{r['eemd_2d_ms']:>11.1f}{r['speedup']:>8.1f}x")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
