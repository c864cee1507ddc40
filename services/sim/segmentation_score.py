"""Segmentation's walkable mask against the simulator's truth, frame by frame (issue 18): each rendered frame's
walkable truth (pavement, and road on a crossing) at a quarter of its size, kept until segmentation's area for that
frame (matched by capture stamp) arrives or SEGMENTATION_HOLD_S passes."""

from __future__ import annotations

import numpy as np

from wayfinder.msgs import perception_pb2

SEGMENTATION_HOLD_S = 5.0
IOU_FLOOR = 0.85  # issue 18: walkable-vs-not IoU on the simulator's labels


class SegmentationScore:
    def __init__(self) -> None:
        self._truth: dict[int, tuple[float, np.ndarray, bool]] = {}  # stamp -> (sim time, walkable, on foot)
        self.ious: list[float] = []
        self.surface_right: list[bool] = []  # segmentation's "on a pedestrian surface" against the truth
        self.unmatched = 0

    def frame(self, stamp_ns: int, walkable: np.ndarray, on_foot: bool, t_s: float) -> None:
        self._truth[stamp_ns] = (t_s, walkable, on_foot)
        for stamp, (t, _, _) in list(self._truth.items()):
            if t_s - t > SEGMENTATION_HOLD_S:
                del self._truth[stamp]

    def area(self, msg: perception_pb2.WalkableArea) -> None:
        entry = self._truth.pop(msg.header.stamp_ns, None)
        shape = (msg.mask_height_px, msg.mask_width_px)
        if entry is None or len(msg.walkable_mask) != shape[0] * shape[1]:
            self.unmatched += 1
            return
        _, truth, on_foot = entry
        found = np.frombuffer(msg.walkable_mask, np.uint8).reshape(shape) > 0
        if found.shape != truth.shape:
            self.unmatched += 1
            return
        union = int((found | truth).sum())
        self.ious.append(float((found & truth).sum() / union) if union else 1.0)
        self.surface_right.append(msg.on_pedestrian_surface == on_foot)

    def report(self) -> dict | None:
        if not self.ious:
            return None
        iou = np.array(self.ious)
        return {
            "frames": len(iou),
            "walkable_iou_mean": round(float(iou.mean()), 4),
            "walkable_iou_p10": round(float(np.percentile(iou, 10)), 4),
            "walkable_iou_p50": round(float(np.percentile(iou, 50)), 4),
            "frames_at_floor": round(float(np.mean(iou >= IOU_FLOOR)), 4),
            "floor": IOU_FLOOR,
            "on_pedestrian_surface_right": round(float(np.mean(self.surface_right)), 4),
            "unmatched": self.unmatched,
        }


def summary_line(report: dict) -> str | None:
    s = report.get("segmentation_vs_truth")
    if not s:
        return None
    return (
        f"segmentation: walkable IoU mean {s['walkable_iou_mean']:.2f} (p10 {s['walkable_iou_p10']:.2f}), "
        f"{s['frames_at_floor']:.0%} of {s['frames']} frames at >= {s['floor']:g}; underfoot right in "
        f"{s['on_pedestrian_surface_right']:.0%}"
    )
