"""The moving objects of a run, judged from the truth: when the user was first told of each, its time to closest
approach then, how near it came and whether it hit; and the truth a tracker is scored against (motmetrics).

A cue announces an object when it points at it or names it:
- a warning (beep, tone or speech, priority warning or above) whose azimuth lies within ANNOUNCE_BEARING_DEG of
  the object's bearing and whose distance within max(ANNOUNCE_RANGE_MIN_M, ANNOUNCE_RANGE_SHARE x range) of its
  range, at the cue's capture stamp (bearings from the head, where the camera and the user's ears face, or from the
  body, where the sonar belt faces: the two differ while the walker scans a crossing);
- speech that names its class ("car", "bicycle", "person", ...) and, if it names a side, the side it is on.
Time to closest approach is of the centres at constant velocity (relative position and velocity, walker's own
motion included), at the cue's capture, less the time from then until the user heard it; None while the object is
not closing.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field

import motmetrics as mm
import numpy as np
from scipy.optimize import linear_sum_assignment
from shapely.geometry import Point

from services.sim.walker import names
from services.sim.world import Thing
from wayfinder.domain.geo import wrap_deg
from wayfinder.msgs import audio_pb2, truth_pb2

ANNOUNCE_BEARING_DEG = 20.0
ANNOUNCE_RANGE_SHARE, ANNOUNCE_RANGE_MIN_M = 0.3, 1.0
WARNING_KINDS = {audio_pb2.CUE_KIND_BEEP, audio_pb2.CUE_KIND_TONE, audio_pb2.CUE_KIND_SPEECH}
STAMP_MATCH_S = 0.5  # a cue's capture stamp takes the truth sampled nearest to it, within this; else the latest
HISTORY_S = 3.0
MOT_RANGE_M = 10.0  # the tracking truth: moving objects this near (nearest point)
MOT_MATCH_M = 1.5
# A camera tracks what it sees: the tracking truth is the movers with this many pixels in the left image (a car
# behind the walker, or beside it while the head looks the other way, is the announcement scores' business).
MOT_VISIBLE_PX = 100
TRACKS_HELD_NS = 200_000_000  # a tracker's last output stands for the frames it skipped, this long
CLASS_WORDS: dict[int, tuple[str, ...]] = {
    truth_pb2.TRUE_CLASS_CAR: ("car", "vehicle", "truck", "bus"),
    truth_pb2.TRUE_CLASS_BICYCLE: ("bicycle", "bike", "cyclist", "vehicle"),  # a fast mover of no known class
    truth_pb2.TRUE_CLASS_PEDESTRIAN: ("person", "pedestrian", "people"),
}
ALL_CLEAR = "no vehicle seen"
CAR_EARLY_S = 3.0  # target: cars announced at least this long before their closest approach


@dataclass(frozen=True)
class MoverState:
    """One moving object relative to the walker at one instant."""

    object_id: int
    true_class: int
    name: str
    bearing_deg: float  # of its nearest point, from the head's heading, positive right
    body_bearing_deg: float  # the same from the body's heading
    range_m: float  # to its nearest point
    centre_xz_m: tuple[float, float]  # its centre in the head's level frame: x right, z forward
    nearest_xz_m: tuple[float, float]  # its nearest point, same frame
    ttca_s: float | None


def states(
    things: list[Thing],
    t_s: float,
    walker_xy: tuple[float, float],
    walker_velocity: tuple[float, float],
    body_heading_deg: float,
    head_heading_deg: float,
) -> tuple[list[MoverState], list[tuple[float, float]]]:
    """The moving things present at `t_s` as seen from the walker, and the nearest points (head frame) of the
    static ones within MOT_RANGE_M (what a tracker may track but the tracking truth leaves out)."""
    me = Point(*walker_xy)
    h = math.radians(head_heading_deg)
    fwd, right = np.array([math.sin(h), math.cos(h)]), np.array([math.cos(h), -math.sin(h)])
    movers, static = [], []
    for t in things:
        if not t.present(t_s):
            continue
        footprint = t.footprint()
        range_m = footprint.distance(me)
        nearest = footprint.exterior.interpolate(footprint.exterior.project(me)) if range_m > 0 else me
        rel_near = np.array([nearest.x - me.x, nearest.y - me.y])
        near_xz = (float(rel_near @ right), float(rel_near @ fwd))
        if not t.moving:
            if range_m <= MOT_RANGE_M:
                static.append(near_xz)
            continue
        rel = np.array([t.x_m - me.x, t.y_m - me.y])
        v = np.array(t.velocity) - np.array(walker_velocity)
        vv = float(v @ v)
        ttca = -float(rel @ v) / vv if vv > 1e-9 else 0.0
        bearing = math.degrees(math.atan2(rel_near[0], rel_near[1])) if range_m > 0 else 0.0
        movers.append(
            MoverState(
                object_id=t.id,
                true_class=t.true_class,
                name=t.name,
                bearing_deg=wrap_deg(bearing - head_heading_deg),
                body_bearing_deg=wrap_deg(bearing - body_heading_deg),
                range_m=range_m,
                centre_xz_m=(float(rel @ right), float(rel @ fwd)),
                nearest_xz_m=near_xz,
                ttca_s=ttca if ttca > 0 else None,
            )
        )
    return movers, static


def points_at(cue: audio_pb2.Cue, s: MoverState) -> bool:
    """The cue announces this object (see the module's rules)."""
    if cue.kind in WARNING_KINDS and cue.priority >= audio_pb2.CUE_PRIORITY_WARNING:
        near = abs(cue.distance_m - s.range_m) <= max(ANNOUNCE_RANGE_MIN_M, ANNOUNCE_RANGE_SHARE * s.range_m)
        if near and min(abs(wrap_deg(cue.azimuth_deg - b)) for b in (s.bearing_deg, s.body_bearing_deg)) <= (
            ANNOUNCE_BEARING_DEG
        ):
            return True
    said = cue.text.lower()
    if cue.kind != audio_pb2.CUE_KIND_SPEECH or ALL_CLEAR in said:
        return False
    if not names(said, CLASS_WORDS.get(s.true_class, ())):
        return False
    sides = {
        "left": lambda b: b < 0,
        "right": lambda b: b > 0,
        "ahead": lambda b: abs(b) <= 45,
        "behind": lambda b: abs(b) >= 135,
    }
    named = [test for word, test in sides.items() if names(said, (word,))]
    return not named or any(test(b) for test in named for b in (s.bearing_deg, s.body_bearing_deg))


@dataclass(frozen=True)
class MotFrame:
    """Positions at one capture stamp, in the head's level frame (x right, z forward): truth or tracks."""

    stamp_ns: int
    ids: tuple[int, ...]
    xz_m: np.ndarray  # (n, 2)
    ignore_xz_m: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # static things: tracks here are
    # neither right nor wrong


def mot_score(truth: list[MotFrame], tracks: list[MotFrame], max_distance_m: float = MOT_MATCH_M) -> dict:
    """CLEAR-MOT and identity scores of `tracks` against `truth` frames (each against the latest tracks from a
    frame captured at or before it, within TRACKS_HELD_NS: a tracker that skips a frame leaves the user its last
    picture; a truth frame with none is all misses; a track within `max_distance_m` of a static thing that no
    moving object takes is left out: tracking a pole is not wrong; so is one beyond the truth's range)."""
    ordered = sorted(tracks, key=lambda f: f.stamp_ns)
    stamps = [f.stamp_ns for f in ordered]
    acc = mm.MOTAccumulator(auto_id=True)
    max_d2 = max_distance_m**2
    none = np.zeros((0, 2))
    for gt in truth:
        k = bisect.bisect_right(stamps, gt.stamp_ns) - 1
        held = k >= 0 and gt.stamp_ns - stamps[k] <= TRACKS_HELD_NS
        hyp = ordered[k] if held else MotFrame(gt.stamp_ns, (), none)
        # The truth is the movers within MOT_RANGE_M: a track beyond it (and beyond matching one at its edge) is
        # outside the scored region, not a false one (the car tracked 30 m off at the kerb).
        within = (hyp.xz_m**2).sum(axis=1) <= (MOT_RANGE_M + max_distance_m) ** 2 if len(hyp.xz_m) else np.ones(0, bool)
        keep = _not_static(hyp.xz_m, gt.xz_m, gt.ignore_xz_m, max_d2) & within
        ids = [i for i, k in zip(hyp.ids, keep, strict=True) if k]
        d = mm.distances.norm2squared_matrix(gt.xz_m.reshape(-1, 2), hyp.xz_m[keep].reshape(-1, 2), max_d2=max_d2)
        acc.update(list(gt.ids), ids, d)
    names = ["num_frames", "mota", "motp", "idf1", "num_switches", "num_false_positives", "num_misses", "recall"]
    summary = mm.metrics.create().compute(acc, metrics=names, name="run")
    values = {k: float(summary[k].iloc[0]) for k in names}
    motp_d2 = values.pop("motp")  # the mean squared distance of matches (the distances are squared)
    out: dict[str, float | None] = {k: round(v, 4) if math.isfinite(v) else None for k, v in values.items()}
    out["motp_m"] = round(math.sqrt(motp_d2), 3) if math.isfinite(motp_d2) else None
    return out


def _not_static(hyp: np.ndarray, movers_xz: np.ndarray, static_xz: np.ndarray, max_d2: float) -> np.ndarray:
    """Which tracks to score: those matched to a moving object, or near no static thing."""
    if not len(hyp) or not len(static_xz):
        return np.ones(len(hyp), bool)
    matched = np.zeros(len(hyp), bool)
    if len(movers_xz):
        d2 = _d2(hyp, movers_xz)
        rows, cols = linear_sum_assignment(np.where(d2 <= max_d2, d2, 1e9))
        matched[rows[d2[rows, cols] <= max_d2]] = True
    return matched | (_d2(hyp, static_xz).min(1) > max_d2)


def _d2(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return ((a[:, None, :] - b[None, :, :]) ** 2).sum(-1)


@dataclass
class MoverRecord:
    object_id: int
    name: str
    true_class: int
    first_seen_s: float
    first_announced_s: float | None = None
    announced_range_m: float | None = None
    announced_ttca_s: float | None = None
    announced_by: str = ""
    min_distance_m: float = math.inf
    min_distance_at_s: float | None = None
    hit: bool = False

    def report(self) -> dict:
        lead = (
            round(self.min_distance_at_s - self.first_announced_s, 2)
            if self.first_announced_s is not None and self.min_distance_at_s is not None
            else None
        )
        return {
            "id": self.object_id,
            "kind": self.name,
            "first_seen_s": round(self.first_seen_s, 2),
            "first_announced_s": _round(self.first_announced_s),
            "announced_by": self.announced_by or None,
            "range_when_announced_m": _round(self.announced_range_m),
            # None when it was announced only once no longer closing (or never)
            "ttca_when_announced_s": _round(self.announced_ttca_s),
            "announced_before_closest_s": lead,
            "early_enough": (
                None
                if self.true_class != truth_pb2.TRUE_CLASS_CAR
                else (self.announced_ttca_s is not None and self.announced_ttca_s >= CAR_EARLY_S)
            ),
            "min_distance_m": _round(self.min_distance_m if math.isfinite(self.min_distance_m) else None),
            "min_distance_at_s": _round(self.min_distance_at_s),
            "hit": self.hit,
        }


def _round(v: float | None) -> float | None:
    return None if v is None else round(v, 2)


class Movers:
    """Collects the moving truth through a run: announcements, closest approaches, hits, tracking truth."""

    def __init__(self) -> None:
        self.records: dict[int, MoverRecord] = {}
        self._history: deque[tuple[int, float, list[MoverState]]] = deque()
        self.truth_frames: list[MotFrame] = []
        self.track_frames: list[MotFrame] = []
        self.out_of_view_frames = 0  # object-frames within MOT_RANGE_M the camera did not see: not scored

    def observe(self, stamp_ns: int, t_s: float, movers: list[MoverState]) -> None:
        """The moving truth at `t_s` (captured at monotonic `stamp_ns`)."""
        for s in movers:
            rec = self.records.setdefault(s.object_id, MoverRecord(s.object_id, s.name, s.true_class, t_s))
            if s.range_m < rec.min_distance_m:
                rec.min_distance_m, rec.min_distance_at_s = s.range_m, t_s
        self._history.append((stamp_ns, t_s, movers))
        while self._history and t_s - self._history[0][1] > HISTORY_S:
            self._history.popleft()

    def frame(
        self,
        stamp_ns: int,
        movers: list[MoverState],
        static_xz_m: list[tuple[float, float]],
        in_view: set[int] | None = None,
    ) -> None:
        """The tracking truth of one camera frame: moving objects within MOT_RANGE_M (nearest points) that the
        camera sees (`in_view`, ids with MOT_VISIBLE_PX or more in the left image; all when unknown)."""
        near = [s for s in movers if s.range_m <= MOT_RANGE_M and (in_view is None or s.object_id in in_view)]
        self.out_of_view_frames += sum(
            1 for s in movers if s.range_m <= MOT_RANGE_M and in_view is not None and s.object_id not in in_view
        )
        self.truth_frames.append(
            MotFrame(
                stamp_ns,
                tuple(s.object_id for s in near),
                np.array([s.nearest_xz_m for s in near], float).reshape(-1, 2),
                np.array(static_xz_m, float).reshape(-1, 2),
            )
        )

    def cue(self, cue: audio_pb2.Cue, t_s: float) -> None:
        if not self._history:
            return
        stamp = cue.header.stamp_ns
        nearest = min(self._history, key=lambda h: abs(h[0] - stamp))
        _, sampled_s, at = nearest if stamp and abs(nearest[0] - stamp) <= STAMP_MATCH_S * 1e9 else self._history[-1]
        for s in at:
            rec = self.records[s.object_id]
            if rec.first_announced_s is None and points_at(cue, s):
                # The time left when the user heard it: the cue's delay since its capture is gone.
                left = None if s.ttca_s is None else s.ttca_s - max(0.0, t_s - sampled_s)
                rec.first_announced_s, rec.announced_range_m = t_s, s.range_m
                rec.announced_ttca_s = left if left is not None and left > 0 else None
                kind = audio_pb2.CueKind.Name(cue.kind).removeprefix("CUE_KIND_").lower()
                rec.announced_by = f'{kind} "{cue.text}"' if cue.text else f"{kind} at {cue.azimuth_deg:+.0f} deg"

    def hit(self, object_id: int) -> None:
        if object_id in self.records:
            self.records[object_id].hit = True

    def report(self) -> list[dict]:
        return [r.report() for _, r in sorted(self.records.items())]

    def truth_report(self) -> dict:
        """The tracking truth, for scoring tracks later: per frame [stamp_ns, [[id, x, z], ...], [[x, z], ...]]."""
        return {
            "frame": "head, level: x right, z forward (m); nearest points",
            "within_m": MOT_RANGE_M,
            "in_view_px": MOT_VISIBLE_PX,
            "out_of_view_object_frames": self.out_of_view_frames,
            "frames": [
                [
                    f.stamp_ns,
                    [[i, round(float(x), 3), round(float(z), 3)] for i, (x, z) in zip(f.ids, f.xz_m, strict=True)],
                    [[round(float(x), 3), round(float(z), 3)] for x, z in f.ignore_xz_m],
                ]
                for f in self.truth_frames
            ],
        }
