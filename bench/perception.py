"""Perception's costs on this machine: the detector per frame at its input size (CamVid val), seed 004's motion path
per 320x240 frame (vtest.avi), the walking corridor's fix and the view's groups per 320x240 simulator pair, a SORT
step at 10 and 100 tracks, and frame-to-sound through the running services with detection beside depth, then with
segmentation too, scheduled as on a rig (the safety path and depth in real time) and as on one machine. Also the
corridor's half-pixel-shifted match against plain SGBM on a real pair with ground truth (Middlebury's motorcycle at
320 px): mean absolute error and bad-0.5px where both have a disparity. Writes bench/results/perception.json and
prints a table.

    .venv/bin/python -m bench.perception [--seconds 240]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bench import detector_camvid, guidance_audio, motion_path
from bench.common import percentiles_ms, write_results
from bench.depth import pairs
from bench.depth_real import motorcycle
from services.detection.corridor import CorridorConfig, groups_in_corridor, strip_bounds
from services.detection.ranging import StereoRanger
from services.detection.sort import Sort
from services.detection.view_groups import ViewConfig, groups_in_view, view_bounds
from wayfinder.domain.ground_plane import GroundPlane
from wayfinder.domain.images import image_array
from wayfinder.domain.stereo import Intrinsics, disparity_range
from wayfinder.msgs import image_pb2

TARGETS_MS = {
    "detector_p50": 60.0,
    "motion_path_p50": 30.0,
    "frame_to_sound_with_detection_p95": 50.0,
    "frame_to_sound_with_detection_and_segmentation_p95": 50.0,
}
DETECTOR_SIZE_PX, DETECTOR_FRAMES = 320, 40
SORT_STEPS = 200
STEREO_GROUP_FRAMES = 40


def sort_step(tracks: int) -> dict:
    """One SORT step with `tracks` boxes drifting across a 640x480 image, each matched every frame."""
    rng = np.random.default_rng(0)
    start = rng.uniform([0, 0], [600, 400], (tracks, 2))
    velocity = rng.uniform(-2, 2, (tracks, 2))
    sort, ms = Sort(), []
    for k in range(SORT_STEPS):
        xy = start + velocity * k
        boxes = np.hstack([xy, xy + 30.0])
        t0 = time.perf_counter()
        sort.step(boxes)
        ms.append((time.perf_counter() - t0) * 1e3)
    return percentiles_ms(ms[10:])


def stereo_groups(path: str, frames: int = STEREO_GROUP_FRAMES) -> dict:
    """The corridor's fixes or the view's groups (both matches of their part of the image, then the groups) per
    320x240 simulator pair."""
    plane = GroundPlane.level(1.7, 20.0)
    ms = []
    for pair in pairs(320, 240, frames):
        k = pair.intrinsics
        ki = Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.baseline_m)
        left, right = (image_array(im, image_pb2.PIXEL_FORMAT_BGR8) for im in (pair.left, pair.right))
        ranger = StereoRanger(ki, disparity_range(ki.fx, ki.baseline_m, 0.5))
        t0 = time.perf_counter()
        if path == "corridor":
            bounds = strip_bounds(ki, 320, 240, plane, CorridorConfig())
            groups_in_corridor(ranger.fine_disparity_in(bounds, left, right), bounds, ki, plane, CorridorConfig())
        else:
            bounds = view_bounds(ki, 320, 240, plane, ViewConfig())
            groups_in_view(ranger.fine_disparity_in(bounds, left, right), bounds, ki, plane, ViewConfig())
        ms.append((time.perf_counter() - t0) * 1e3)
    return percentiles_ms(ms[2:])


def shifted_match_on_real() -> dict:
    """Plain SGBM and the half-pixel-shifted pair of matches on the motorcycle at 320 px, where both match."""
    pair = motorcycle(320)
    k = pair.intrinsics
    ranger = StereoRanger(Intrinsics(k.fx_px, k.fy_px, k.cx_px, k.cy_px, k.baseline_m), 80)
    whole = (0, 0, pair.left.shape[1], pair.left.shape[0])
    plain, fine = (
        ranger.disparity_in(whole, pair.left, pair.right),
        ranger.fine_disparity_in(whole, pair.left, pair.right),
    )
    both = np.isfinite(pair.truth) & np.isfinite(plain) & np.isfinite(fine)
    both[:, : ranger.matcher.num_disparities] = False  # the strip a search this wide leaves unmatched
    out = {"pixels": int(both.sum())}
    for name, disp in (("plain", plain), ("shifted_pair", fine)):
        err = np.abs(disp[both] - pair.truth[both])
        out[name] = {
            "mean_abs_px": round(float(err.mean()), 3),
            "bad_0_5px_percent": round(100 * float((err > 0.5).mean()), 2),
        }
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=240.0, help="length of each frame-to-sound run")
    args = parser.parse_args()
    camvid = detector_camvid.frames()[:DETECTOR_FRAMES]
    results = {
        "detector_320_1_thread": detector_camvid.timing(camvid, DETECTOR_SIZE_PX, 1),
        "motion_path_320x240": motion_path.time_motion_path(motion_path.vtest_frames(150), threads=1)["wall"],
        "corridor_fix_320x240": stereo_groups("corridor"),
        "view_groups_320x240": stereo_groups("view"),
        "sort_step_10_tracks": sort_step(10),
        "sort_step_100_tracks": sort_step(100),
        "with_detection": guidance_audio.measure(args.seconds, with_detection=True),
        "with_detection_and_segmentation": guidance_audio.measure(
            args.seconds, with_detection=True, with_segmentation=True
        ),
        **{
            f"{key}_one_machine": guidance_audio.measure(
                args.seconds, with_detection=True, with_segmentation=segmentation, rig_scheduling=False
            )
            for key, segmentation in (("with_detection", False), ("with_detection_and_segmentation", True))
        },
        "targets_ms": TARGETS_MS,
        "corridor_match_on_motorcycle_320": shifted_match_on_real(),
    }
    path = write_results("perception", results)
    print(f"{'stage':<40}{'count':>6}{'p50 ms':>9}{'p95 ms':>9}")
    rows = {
        k: v
        for k, v in results.items()
        if not k.startswith("with_") and k not in ("targets_ms", "corridor_match_on_motorcycle_320")
    }
    for key, label in (
        ("with_detection", "detection"),
        ("with_detection_and_segmentation", "+ segmentation"),
        ("with_detection_one_machine", "detection, 1 machine"),
        ("with_detection_and_segmentation_one_machine", "+ segm., 1 machine"),
    ):
        rows[f"frame_to_sound ({label})"] = results[key]["frame_to_sound_320x240"]
        rows[f"sonar_to_sound ({label})"] = results[key]["sonar_to_sound"]
        rows[f"depth frame_to_outputs ({label})"] = (
            results[key]["services_ms"].get("depth", {}).get("frame_to_outputs_ms", {})
        )
    for name, r in rows.items():
        if r.get("count"):
            print(f"{name:<40}{r['count']:>6}{r['p50_ms']:>9.1f}{r['p95_ms']:>9.1f}")
    real = results["corridor_match_on_motorcycle_320"]
    for name in ("plain", "shifted_pair"):
        r = real[name]
        print(
            f"motorcycle 320 px, {name:<13}: |error| {r['mean_abs_px']:.3f} px, bad-0.5px {r['bad_0_5px_percent']:.1f}%"
        )
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
