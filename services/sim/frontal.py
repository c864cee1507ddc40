"""The depth targets in front of the user: per-object recall within 2 m in the frontal sectors, and the share of
frames with a false frontal warning there.

Per object, not per bin: an object is recalled when the grid reports a bin the object touches (within a margin);
a frontal bin is a false warning only when no object lies within that margin of it. The margin absorbs what a
bin-exact score cannot: a box 1.98 m away that stereo puts at 2.03 m, or a pole on a sector edge."""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass

from wayfinder.domain.polar_grid import Layout
from wayfinder.msgs import truth_pb2

FRONTAL_DEG = 20.0
NEAR_M = 2.0
MARGIN_M = 0.15  # a reported bin this close to an object is that object (stereo error at 2 m, footprint outline)

Bins = frozenset[tuple[int, int]]
SPELL_GAP_S = 0.5


def spells(times_s: list[float], gap_s: float = SPELL_GAP_S) -> list[list[int]]:
    """Indices of time-ordered events grouped into spells: runs with no gap longer than gap_s."""
    out: list[list[int]] = []
    for i, t in enumerate(times_s):
        if out and t - times_s[out[-1][-1]] <= gap_s:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def bins_by_object(grid: truth_pb2.TrueGrid) -> dict[int, Bins]:
    out: dict[int, set[tuple[int, int]]] = defaultdict(set)
    for b in grid.bins:
        for obj in b.object_ids:
            out[obj].add((b.sector_index, b.range_index))
    return {k: frozenset(v) for k, v in out.items()}


@dataclass(frozen=True)
class FrameTruth:
    strict: dict[int, Bins]  # object -> bins it lies in
    near: dict[int, Bins]  # object -> bins within MARGIN_M of it
    visible: frozenset[int] | None  # objects the camera had in view; None when unknown

    @classmethod
    def of(cls, strict: truth_pb2.TrueGrid, near: truth_pb2.TrueGrid, visible: set[int] | None) -> FrameTruth:
        return cls(bins_by_object(strict), bins_by_object(near), None if visible is None else frozenset(visible))


class FrontalScore:
    def __init__(self, layout: Layout) -> None:
        edges, bands = layout.sector_edges_deg, layout.range_edges_m
        self.zone = frozenset(
            (s, b)
            for s in range(layout.sectors)
            for b in range(layout.ranges)
            if edges[s] >= -FRONTAL_DEG and edges[s + 1] <= FRONTAL_DEG and bands[b + 1] <= NEAR_M
        )
        self.objects = self.recalled = self.frames = 0
        self.false_at_s: list[float] = []

    def add(self, truth: FrameTruth, detected: set[tuple[int, int]], t_s: float) -> None:
        self.frames += 1
        for obj, bins in truth.strict.items():
            if (truth.visible is not None and obj not in truth.visible) or not bins & self.zone:
                continue
            self.objects += 1
            self.recalled += bool(truth.near.get(obj, bins) & detected)
        near_any = frozenset().union(*truth.near.values()) if truth.near else frozenset()
        if (detected & self.zone) - near_any:
            self.false_at_s.append(t_s)

    def report(self) -> dict:
        return {
            "frontal_deg": FRONTAL_DEG,
            "within_m": NEAR_M,
            "margin_m": MARGIN_M,
            "object_frames": self.objects,
            "recall": round(self.recalled / self.objects, 4) if self.objects else None,
            "frames": self.frames,
            "false_warning_frames_share": round(len(self.false_at_s) / self.frames, 4) if self.frames else None,
            "false_warning_spells": [
                {"from_s": round(self.false_at_s[g[0]], 2), "frames": len(g)} for g in spells(self.false_at_s)
            ],
        }
