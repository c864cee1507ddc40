"""The depth pipeline's disparity on real pairs with ground truth, against plain OpenCV SGBM at the same size:
bad-2px (of the pixels with ground truth, the share whose disparity is missing or more than 2 px off), with the
pipeline's row binning on and off, and the time per frame. The real pair with ground truth here is Middlebury
2014's motorcycle as scikit-image ships it (offline), scaled to 640 and 320 px wide (the ground truth with it).
Writes bench/results/depth_real.json and prints a table.

    .venv/bin/python -m bench.depth_real [--frames 5]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass, replace

import cv2
import numpy as np
import skimage.data

from bench.common import percentiles_ms, write_results
from services.depth import service as depth_service
from services.depth.pipeline import DepthConfig, Outputs, Pipeline
from services.sim.scene import CameraModel
from wayfinder.domain.frames import stereo_pair
from wayfinder.domain.rig import STEREO_BASELINE_M
from wayfinder.domain.stereo import disparity_range
from wayfinder.msgs import image_pb2

# The motorcycle as scikit-image ships it (741x500): its calibration (from scikit-image's docstring) and its
# disparity range (Middlebury's ndisp, 270 at the full 2964 px, a quarter of it here).
MOTORCYCLE_WIDTH_PX = 741
MOTORCYCLE_FX_PX, MOTORCYCLE_CX_PX, MOTORCYCLE_CY_PX = 994.978, 311.193, 254.877
MOTORCYCLE_BASELINE_M = 0.193
MOTORCYCLE_NDISP_PX = 270 / 4
WIDTHS_PX = (640, 320)
BAD_PX = 2.0


@dataclass(frozen=True)
class RealPair:
    name: str
    left: np.ndarray  # BGR
    right: np.ndarray
    truth: np.ndarray  # disparity in pixels, NaN without ground truth
    intrinsics: image_pb2.CameraIntrinsics
    ndisp_px: float  # the dataset's disparity range at this size: what plain SGBM searches


def motorcycle(width_px: int) -> RealPair:
    """Scaled to `width_px` wide by area (as a camera of that resolution sees it); the ground truth scaled in
    size and value, kept only where every pixel it comes from has one."""
    left, right, truth = skimage.data.stereo_motorcycle()
    s = width_px / MOTORCYCLE_WIDTH_PX
    size = (width_px, round(truth.shape[0] * s))
    known = np.isfinite(truth)
    whole = cv2.resize(known.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0.999
    scaled = cv2.resize(np.where(known, truth, 0.0).astype(np.float32), size, interpolation=cv2.INTER_AREA) * s
    bgr = [cv2.resize(cv2.cvtColor(im, cv2.COLOR_RGB2BGR), size, interpolation=cv2.INTER_AREA) for im in (left, right)]
    k = image_pb2.CameraIntrinsics(
        width_px=size[0],
        height_px=size[1],
        fx_px=MOTORCYCLE_FX_PX * s,
        fy_px=MOTORCYCLE_FX_PX * s,
        cx_px=(MOTORCYCLE_CX_PX + 0.5) * s - 0.5,
        cy_px=(MOTORCYCLE_CY_PX + 0.5) * s - 0.5,
        baseline_m=MOTORCYCLE_BASELINE_M,
    )
    return RealPair(f"motorcycle_{width_px}", *bgr, np.where(whole, scaled, np.nan), k, MOTORCYCLE_NDISP_PX * s)


def scores(disp: np.ndarray, pair: RealPair) -> dict[str, float]:
    """Bad-2px over all the ground truth, and over the columns right of the strip plain SGBM leaves unmatched."""
    matched = pair.truth.copy()
    matched[:, : plain_range(pair)] = np.nan
    return {
        "bad2_percent": round(bad_percent(disp, pair.truth), 2),
        "bad2_beyond_plain_strip_percent": round(bad_percent(disp, matched), 2),
    }


def bad_percent(disp: np.ndarray, truth: np.ndarray) -> float:
    """Of the pixels with ground truth, the share (%) with no disparity or one more than BAD_PX off."""
    known = np.isfinite(truth)
    bad = ~np.isfinite(disp[known]) | (np.abs(disp[known] - truth[known]) > BAD_PX)
    return 100.0 * float(bad.mean())


def plain_range(pair: RealPair) -> int:
    return int(np.ceil(pair.ndisp_px / 16)) * 16


def plain_sgbm(pair: RealPair) -> np.ndarray:
    """OpenCV's SGBM as its documentation sets it up (block 5, P1 8·b², P2 32·b², everything else default) over
    the dataset's range, on the full grey pair; NaN where it finds nothing."""
    block = 5
    sgbm = cv2.StereoSGBM.create(0, plain_range(pair), block, P1=8 * block**2, P2=32 * block**2)
    raw = sgbm.compute(*(cv2.cvtColor(im, cv2.COLOR_BGR2GRAY) for im in (pair.left, pair.right)))
    return np.where(raw > 0, raw / 16.0, np.nan).astype(np.float32)


def pipeline_disparity(pipe: Pipeline, pair: RealPair) -> np.ndarray:
    return at_full_rows(pipe.stereo(as_message(pair)), pair)


def as_message(pair: RealPair) -> image_pb2.StereoPair:
    return stereo_pair(pair.left, pair.right, pair.intrinsics)


def at_full_rows(out: Outputs, pair: RealPair) -> np.ndarray:
    """The pipeline's disparity at the pair's size: a row it matched binned stands for each of its rows."""
    assert out.disparity is not None
    rows = pair.truth.shape[0] // out.disparity.shape[0]
    full = np.full(pair.truth.shape, np.nan, np.float32)
    full[: out.disparity.shape[0] * rows] = np.repeat(out.disparity, rows, axis=0)
    return full


def default_config() -> DepthConfig:
    return depth_service.pipeline_config(depth_service.Settings())


def judge_pipeline(config: DepthConfig, pair: RealPair, frames: int) -> dict:
    pipe, msg = Pipeline(config), as_message(pair)
    frame_ms, disparity_ms = [], []
    for _ in range(frames):
        t0 = time.perf_counter()
        out = pipe.stereo(msg)
        frame_ms.append((time.perf_counter() - t0) * 1e3)
        disparity_ms.append(out.timings_ms["disparity_ms"])
    k = pair.intrinsics
    return {
        **scores(at_full_rows(out, pair), pair),
        "num_disparities": disparity_range(k.fx_px, k.baseline_m, config.nearest_m),
        "too_near_px": out.too_near_px,  # the scene is 1.9 m away and more: any is a false alarm
        "frame_ms": percentiles_ms(frame_ms),
        "disparity_ms": percentiles_ms(disparity_ms),
    }


def judge_plain(pair: RealPair, frames: int) -> dict:
    times = []
    for _ in range(frames):
        t0 = time.perf_counter()
        disp = plain_sgbm(pair)
        times.append((time.perf_counter() - t0) * 1e3)
    return {**scores(disp, pair), "num_disparities": plain_range(pair), "frame_ms": percentiles_ms(times)}


def helmet_range(pair: RealPair) -> RealPair:
    """The pair with the helmet rig's f·B at its width (the simulator's 60-degree camera, the 12 cm baseline),
    so that the pipeline searches the range it does on the helmet (the motorcycle's rig has 3.4 times the f·B)."""
    k = image_pb2.CameraIntrinsics()
    k.CopyFrom(pair.intrinsics)
    helmet_fx = CameraModel(k.width_px, k.width_px * 3 // 4).fx_px
    k.baseline_m = helmet_fx * STEREO_BASELINE_M / k.fx_px
    return replace(pair, intrinsics=k)


def judge(pair: RealPair, frames: int) -> dict:
    return {
        "size": f"{pair.left.shape[1]}x{pair.left.shape[0]}",
        "ndisp_px": round(pair.ndisp_px, 1),
        "pipeline": judge_pipeline(default_config(), pair, frames),
        "pipeline_row_binning": judge_pipeline(replace(default_config(), row_binning=True), pair, frames),
        "pipeline_helmet_range": judge_pipeline(default_config(), helmet_range(pair), frames),
        "plain_sgbm": judge_plain(pair, frames),
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--frames", type=int, default=5)
    args = parser.parse_args()
    rows = {pair.name: judge(pair, args.frames) for pair in (motorcycle(w) for w in WIDTHS_PX)}
    # Timings on a shared machine mean little without its load.
    load = round(os.getloadavg()[0], 2)
    path = write_results("depth_real", {"pairs": rows, "bad_px": BAD_PX, "frames": args.frames, "load_1min": load})
    keys = ("pipeline", "pipeline_row_binning", "pipeline_helmet_range", "plain_sgbm")
    print(f"{'pair':<16}{'size':<9}" + "".join(f"{k:>22}{'ms p50':>9}" for k in keys) + "  (bad-2px %, time per frame)")
    for name, r in rows.items():
        cells = "".join(f"{r[k]['bad2_percent']:>22.2f}{r[k]['frame_ms']['p50_ms']:>9.1f}" for k in keys)
        print(f"{name:<16}{r['size']:<9}{cells}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
