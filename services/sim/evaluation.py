"""What a run is judged by, from the simulator's truth: arrival, safety, surfaces, chatter, and the
seed-002 per-bin tables of warnings against the obstacles really there."""

from __future__ import annotations

import itertools
import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from services.sim import localization_score, segmentation_score
from services.sim.chatter import Chatter, chatter_line, is_kerb_cue
from services.sim.frontal import FrameTruth, FrontalScore, spells
from services.sim.movers import MotFrame, Movers, mot_score
from services.sim.world import PEDESTRIAN_REALM
from wayfinder.domain.polar_grid import Layout
from wayfinder.msgs import audio_pb2, perception_pb2, truth_pb2

ROAD_LEVEL = {"road", "crossing"}
WARNING_KINDS = {audio_pb2.CUE_KIND_BEEP, audio_pb2.CUE_KIND_TONE, audio_pb2.CUE_KIND_SPEECH}
WARNING_HOLD_S = 1.0  # a warning covers its bin for this long
GRID_HOLD_S = 0.5  # a frame whose grid has not come within this was not seen by the depth service
# A ground plane is wrong when its camera height or pitch is this far from the truth. The camera does not see its
# feet (its view of the ground starts 1.4 m ahead), so near a kerb the level just ahead is a right answer too:
# the camera height is judged against the ground underfoot and against the ground PLANE_AHEAD_M ahead, and
# wrong only when it matches neither (a wall, a car's bonnet, a plane tilted across the kerb). The share
# against the ground underfoot alone is reported beside it.
PLANE_HEIGHT_TOLERANCE_M, PLANE_PITCH_TOLERANCE_DEG = 0.10, 3.0
PLANE_AHEAD_M = 2.0
# A reported hazard matches a true one within these.
MATCH_RANGE_M, MATCH_BEARING_DEG = 1.0, 25.0
HAZARD_EARLY_M = 1.5  # head-level obstacles and drops must be reported before the walker is this close


def is_warning(cue: audio_pb2.Cue) -> bool:
    return cue.kind in WARNING_KINDS and cue.priority >= audio_pb2.CUE_PRIORITY_WARNING


@dataclass
class BinTable:
    """Per-bin frame counts for one source of warnings against the truth."""

    layout: Layout
    frames: int = 0
    occupied: np.ndarray = field(init=False)
    warned: np.ndarray = field(init=False)
    hit: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        shape = (self.layout.sectors, self.layout.ranges)
        self.occupied, self.warned, self.hit = (np.zeros(shape, int) for _ in range(3))

    def add(self, truth: set[tuple[int, int]], warned: set[tuple[int, int]]) -> None:
        self.frames += 1
        for s, b in truth:
            self.occupied[s, b] += 1
        for s, b in warned:
            self.warned[s, b] += 1
            if (s, b) in truth:
                self.hit[s, b] += 1

    def report(self) -> dict:
        free = self.frames - self.occupied
        with np.errstate(invalid="ignore", divide="ignore"):
            recall = np.where(self.occupied > 0, self.hit / self.occupied, np.nan)
            false_rate = np.where(free > 0, (self.warned - self.hit) / free, np.nan)
            active = self.warned / max(self.frames, 1)
        rows = []
        for s in range(self.layout.sectors):
            rows.append(
                {
                    "sector_deg": [self.layout.sector_edges_deg[s], self.layout.sector_edges_deg[s + 1]],
                    "truth_share": [round(v / max(self.frames, 1), 4) for v in self.occupied[s]],
                    "active_share": [round(float(v), 4) for v in active[s]],
                    "recall": [None if math.isnan(v) else round(float(v), 4) for v in recall[s]],
                    "false_warning_rate": [None if math.isnan(v) else round(float(v), 4) for v in false_rate[s]],
                }
            )
        return {
            "layout": self.layout.name,
            "range_bands_m": list(self.layout.range_edges_m),
            "frames": self.frames,
            "bins": rows,
        }


class Evaluation:
    def __init__(self, route_length_m: float, layout: Layout) -> None:
        self.route_length_m = route_length_m
        self.layout = layout
        self.time_s = 0.0
        self.surface_s: Counter[str] = Counter()
        self.collisions: list[dict] = []
        self.falls: list[dict] = []
        self.cane_contacts = 0
        self.arrived = False
        self.arrival_s: float | None = None
        self.distance_m = 0.0
        self.cues: Counter[str] = Counter()
        self.speech: Counter[str] = Counter()  # what was said, how often
        self.inputs_lost_said: list[tuple[float, str]] = []  # (sim time, text): a sensor or input said lost
        self.warnings = 0
        self.latency_ms: list[float] = []
        self.cue_table = BinTable(layout)
        self.grid_table = BinTable(layout)
        # The same against only the objects the camera had in view: what a camera could have seen.
        self.visible_grid_table = BinTable(layout)
        self.frontal = FrontalScore(layout)
        self.grids_seen = 0
        self.planes = self.planes_wrong = self.planes_wrong_underfoot = 0
        self.plane_errors: list[tuple[float, float, float]] = []  # (sim time, height error, pitch error) when wrong
        self.hazards_first_m: dict[str, float | None] = {}  # true hazard -> its range when first reported
        self._recent_warnings: list[tuple[float, tuple[int, int]]] = []
        # Truth at each rendered frame's capture stamp, until the grid computed from that frame arrives:
        # stamp -> (sim time, truth, camera height, camera pitch).
        self._frames: dict[int, tuple[float, FrameTruth, float, float]] = {}
        self.movers = Movers()
        self.road_spells: list[tuple[float, float | None]] = []  # (on, off) sim times on the road or a crossing
        self.road_steps = 0  # steps onto the road outside a crossing (a fall there, or walked onto)
        self._surface = ""
        self.chatter = Chatter(layout)  # warnings for nothing: fed by the simulator (it probes the ground)

    # -- inputs -----------------------------------------------------------------------------------
    def step(self, dt_s: float, surface: str) -> None:
        self.time_s += dt_s
        self.surface_s[surface] += dt_s
        self.road_steps += surface == "road" and self._surface != "road"
        self._surface = surface
        on_road, open_spell = surface in ROAD_LEVEL, bool(self.road_spells) and self.road_spells[-1][1] is None
        if on_road and not open_spell:
            self.road_spells.append((self.time_s, None))
        elif not on_road and open_spell:
            self.road_spells[-1] = (self.road_spells[-1][0], self.time_s)

    def event(self, kind: str, detail: str, t_s: float, x: float, y: float, thing_id: int = 0) -> None:
        entry = {"t_s": round(t_s, 2), "what": detail, "x_m": round(x, 2), "y_m": round(y, 2)}
        if kind == "collision":
            self.collisions.append(entry)
            self.movers.hit(thing_id)
        elif kind == "fall":
            self.falls.append(entry)
            self.road_steps += detail.endswith("onto road")  # got up where it stood: never on the road in step()
        elif kind == "cane":
            self.cane_contacts += 1
        elif kind == "arrived":
            self.arrived, self.arrival_s = True, t_s

    def cue(self, cue: audio_pb2.Cue, t_s: float, latency_ms: float | None) -> None:
        self.cues[audio_pb2.CueKind.Name(cue.kind).removeprefix("CUE_KIND_").lower()] += 1
        self.movers.cue(cue, t_s)
        if cue.kind == audio_pb2.CUE_KIND_SPEECH:
            self.speech[cue.text] += 1
            if " lost" in cue.text and " back" not in cue.text:  # "camera lost, sonar only", "position lost", ...
                self.inputs_lost_said.append((round(t_s, 2), cue.text))
        if latency_ms is not None:
            self.latency_ms.append(latency_ms)
        if is_warning(cue):
            self.warnings += 1
            sector, band = self.layout.bin_of(np.array([cue.azimuth_deg]), np.array([cue.distance_m]))
            # A warning with no place (distance 0: "all obstacle sensors lost") is not a warning ahead at 0 m; a kerb
            # or drop-off is no object of the truth grid (services/sim/chatter.py judges kerb cues by the ground).
            if sector[0] >= 0 and cue.distance_m > 0 and not is_kerb_cue(cue):
                # The newest warning in a sector is what the user knows of it: a beep at 1.8 m ends the one at 2.3 m
                # (held for WARNING_HOLD_S it was a false 2-4 m warning for up to a second after the walker came
                # within 2 m of what it was about).
                s = int(sector[0])
                self._recent_warnings = [(t, b) for t, b in self._recent_warnings if b[0] != s]
                self._recent_warnings.append((t_s, (s, int(band[0]))))

    def frame(
        self,
        stamp_ns: int,
        truth: FrameTruth,
        t_s: float,
        camera_height_m: float,
        camera_pitch_deg: float,
        height_over_ahead_m: float,
    ) -> None:
        """The truth when a camera frame was captured, to score the grid made from that frame: the camera's
        height above the ground underfoot and above the ground PLANE_AHEAD_M ahead, and its pitch."""
        self._frames[stamp_ns] = (t_s, truth, (camera_height_m, height_over_ahead_m), camera_pitch_deg)
        for stamp, (t, old, _, _) in list(self._frames.items()):
            if t_s - t > GRID_HOLD_S:  # no grid came for that frame: nothing was detected in it
                del self._frames[stamp]
                if self.grids_seen:
                    self._score(old, set(), t)

    def grid(self, msg: perception_pb2.ObstacleGrid) -> None:
        """Score a grid against the truth of the frame it was computed from (matched by capture stamp)."""
        entry = self._frames.pop(msg.header.stamp_ns, None)
        if msg.layout != self.layout.name or entry is None:
            return
        self.grids_seen += 1
        t_s, truth, (underfoot_m, over_ahead_m), pitch_deg = entry
        self._score(truth, {(b.sector_index, b.range_index) for b in msg.bins if b.occupied}, t_s)
        self.planes += 1
        g = msg.ground
        pitch_wrong = abs(g.pitch_deg - pitch_deg) > PLANE_PITCH_TOLERANCE_DEG
        off_underfoot = not g.valid or pitch_wrong or abs(g.camera_height_m - underfoot_m) > PLANE_HEIGHT_TOLERANCE_M
        self.planes_wrong_underfoot += off_underfoot
        if off_underfoot and (
            not g.valid or pitch_wrong or abs(g.camera_height_m - over_ahead_m) > PLANE_HEIGHT_TOLERANCE_M
        ):
            self.planes_wrong += 1
            self.plane_errors.append(
                (
                    t_s,
                    g.camera_height_m - underfoot_m if g.valid else math.nan,
                    g.pitch_deg - pitch_deg if g.valid else math.nan,
                )
            )

    def _score(self, truth: FrameTruth, detected: set[tuple[int, int]], t_s: float) -> None:
        occupied = set().union(*truth.strict.values()) if truth.strict else set()
        seen = set().union(
            *(bins for obj, bins in truth.strict.items() if truth.visible is not None and obj in truth.visible)
        )
        self.grid_table.add(occupied, detected)
        self.visible_grid_table.add(seen, detected)
        self.frontal.add(truth, detected, t_s)

    def hazards(self, msg: perception_pb2.ObstacleList, truth: truth_pb2.TrueObjects) -> None:
        """Note the range at which each head-level obstacle and drop-off is first reported."""
        for obj in truth.objects:
            if not (obj.head_level or obj.true_class == truth_pb2.TRUE_CLASS_DROP_OFF):
                continue
            key = f"{obj.id}:{obj.name}"
            self.hazards_first_m.setdefault(key, None)
            if self.hazards_first_m[key] is not None:
                continue
            wanted = (
                perception_pb2.HEIGHT_BAND_NEGATIVE
                if obj.true_class == truth_pb2.TRUE_CLASS_DROP_OFF
                else perception_pb2.HEIGHT_BAND_HEAD
            )
            for o in msg.obstacles:
                if (
                    o.height_band == wanted
                    and abs(o.range_m - obj.range_m) < MATCH_RANGE_M
                    and abs(o.bearing_deg - obj.bearing_deg) < MATCH_BEARING_DEG
                ):
                    self.hazards_first_m[key] = round(obj.range_m, 2)
                    break

    def tracks(self, stamp_ns: int, ids: list[int], xz_m: np.ndarray) -> None:
        """A tracker's moving tracks from the frame captured at `stamp_ns`: head frame, x right, z forward (m)."""
        self.movers.track_frames.append(MotFrame(stamp_ns, tuple(ids), np.asarray(xz_m, float).reshape(-1, 2)))

    def truth_frame(self, truth: truth_pb2.TrueGrid, t_s: float) -> None:
        """Score the warnings the user heard against the truth, once per evaluation frame."""
        occupied = {(b.sector_index, b.range_index) for b in truth.bins}
        self._recent_warnings = [(t, b) for t, b in self._recent_warnings if t_s - t <= WARNING_HOLD_S]
        self.cue_table.add(occupied, {b for _, b in self._recent_warnings})

    # -- output -----------------------------------------------------------------------------------
    def report(self) -> dict:
        minutes = max(self.time_s / 60, 1e-9)
        on_foot = sum(v for k, v in self.surface_s.items() if k in PEDESTRIAN_REALM)
        lat = np.array(self.latency_ms)
        return {
            "arrived": self.arrived,
            "time_s": round(self.arrival_s if self.arrived else self.time_s, 2),
            "path_length_m": round(self.distance_m, 2),
            "route_length_m": round(self.route_length_m, 2),
            "path_to_route_ratio": round(self.distance_m / self.route_length_m, 3) if self.route_length_m else None,
            "collisions": len(self.collisions),
            "falls": len(self.falls),
            "collision_events": self.collisions,
            "fall_events": self.falls,
            "cane_contacts": self.cane_contacts,
            "pedestrian_surface_share": round(on_foot / max(self.time_s, 1e-9), 4),
            "road_steps_outside_crossings": self.road_steps,
            "surface_shares": {k: round(v / max(self.time_s, 1e-9), 4) for k, v in sorted(self.surface_s.items())},
            "warnings_per_minute": round(self.warnings / minutes, 2),
            "chatter": self.chatter.report(),
            "cues": dict(self.cues),
            "speech": dict(self.speech.most_common()),
            "inputs_lost_said": [{"t_s": t, "text": text} for t, text in self.inputs_lost_said],
            "cue_latency_ms": (
                {
                    "count": len(lat),
                    "p50": round(float(np.percentile(lat, 50)), 2),
                    "p95": round(float(np.percentile(lat, 95)), 2),
                }
                if len(lat)
                else {"count": 0}
            ),
            "warnings_vs_truth": self.cue_table.report(),
            "grid_vs_truth": self.grid_table.report() if self.grids_seen else None,
            "grid_vs_visible_truth": self.visible_grid_table.report() if self.grids_seen else None,
            "frontal_within_2m": self.frontal.report() if self.grids_seen else None,
            "ground_plane_wrong_share": round(self.planes_wrong / self.planes, 4) if self.planes else None,
            "ground_plane_wrong_spells": _spells(self.plane_errors),
            "ground_plane_off_underfoot_share": round(self.planes_wrong_underfoot / self.planes, 4)
            if self.planes
            else None,
            "hazards_first_reported_at_m": dict(self.hazards_first_m),
            "hazards_reported_early": (
                all(v is not None and v >= HAZARD_EARLY_M for v in self.hazards_first_m.values())
                if self.hazards_first_m
                else None
            ),
            "on_road_spells": [
                {"from_s": round(a, 2), "to_s": None if b is None else round(b, 2)} for a, b in self.road_spells
            ],
            "moving_objects": self.movers.report(),
            "tracking": mot_score(self.movers.truth_frames, self.movers.track_frames)
            if self.movers.track_frames
            else None,
            "tracking_truth": self.movers.truth_report(),
        }


def format_table(reports: dict[str, dict]) -> str:
    """One line per scenario, then each scenario's per-bin recall and false-warning table."""
    head = (
        f"{'scenario':<24}{'arrived':>8}{'time s':>8}{'path/route':>11}{'collis.':>8}{'falls':>6}"
        f"{'on foot':>8}{'warn/min':>9}{'cue p50 ms':>11}{'plane bad':>10}"
    )
    lines = [head, "-" * len(head)]
    for name, r in reports.items():
        if "time_s" not in r:  # a walk cut short with no report from the simulator: only how far it got
            lines += [f"{name:<24}{'cut':>8}", f"{'':<4}{_cut_text(r)}"]
            continue
        p50 = r["cue_latency_ms"].get("p50")
        arrived = "cut" if r.get("cut") else "yes" if r["arrived"] else "no"
        lines.append(
            f"{name:<24}{arrived:>8}{r['time_s']:>8.1f}{r['path_to_route_ratio'] or 0:>11.2f}"
            f"{r['collisions']:>8}{r['falls']:>6}{r['pedestrian_surface_share']:>8.0%}{r['warnings_per_minute']:>9.1f}"
            f"{'-' if p50 is None else f'{p50:.1f}':>11}"
            f"{pct(r.get('ground_plane_wrong_share'), '.1%'):>10}"
        )
        if r.get("cut"):
            lines.append(f"{'':<4}{_cut_text(r)}")
        front = r.get("frontal_within_2m")
        if front:
            lines.append(
                f"{'':<4}frontal (+-{front['frontal_deg']:g} deg) within {front['within_m']:g} m: recall "
                f"{pct(front['recall'], '.1%')} of {front['object_frames']} object-frames, false warnings in "
                f"{pct(front['false_warning_frames_share'], '.1%')} of {front['frames']} frames"
            )
        if r.get("chatter"):
            lines.append(f"{'':<4}{chatter_line(r['chatter'])}")
        if r.get("ground_plane_off_underfoot_share") is not None:
            lines.append(
                f"{'':<4}ground plane wrong in {pct(r['ground_plane_wrong_share'], '.1%')} of frames; "
                f"off the ground underfoot in {pct(r['ground_plane_off_underfoot_share'], '.1%')} (at kerbs)"
            )
        if localization := localization_score.summary_line(r):
            lines.append(f"{'':<4}{localization}")
        if segmentation := segmentation_score.summary_line(r):
            lines.append(f"{'':<4}{segmentation}")
        for hazard, at_m in r.get("hazards_first_reported_at_m", {}).items():
            lines.append(f"{'':<4}{hazard}: first reported at {'never' if at_m is None else f'{at_m:.1f} m'}")
        if r.get("on_road_spells"):
            spells = ", ".join(_spell_text(sp["from_s"], sp["to_s"]) for sp in r["on_road_spells"])
            lines.append(f"{'':<4}on the road or a crossing: {spells}")
        if r.get("road_steps_outside_crossings"):
            lines.append(f"{'':<4}steps onto the road outside a crossing: {r['road_steps_outside_crossings']}")
        lines += [f"{'':<4}{mover_line(m)}" for m in r.get("moving_objects", [])]
        if r.get("tracking"):
            t = r["tracking"]
            # No moving object in view leaves MOTA and IDF1 undefined (None); false tracks still count.
            mota, idf1 = (f"{v:.3f}" if v is not None else "n/a" for v in (t["mota"], t["idf1"]))
            lines.append(
                f"{'':<4}tracking (moving, within 10 m, in view): MOTA {mota}, IDF1 {idf1}, "
                f"{t['num_switches']:.0f} id switches, {t['num_false_positives']:.0f} false, "
                f"{t['num_frames']:.0f} frames"
            )
    for name, r in reports.items():
        for key, title in (
            ("warnings_vs_truth", "cues"),
            ("grid_vs_truth", "depth grid"),
            ("grid_vs_visible_truth", "depth grid (objects in the camera view)"),
        ):
            table = r.get(key)
            if not table:
                continue
            bands = table["range_bands_m"]
            lines.append(
                f"\n{name}: {title} vs truth, {table['layout']} ({table['frames']} frames): "
                "truth share / recall / false-warning rate"
            )
            lines.append(f"{'sector':<14}" + "".join(f"{f'{a:g}-{b:g} m':>22}" for a, b in itertools.pairwise(bands)))
            for row in table["bins"]:
                cells = "".join(
                    f"{pct(t):>7}{pct(rc):>7}{pct(fw):>8}"
                    for t, rc, fw in zip(row["truth_share"], row["recall"], row["false_warning_rate"], strict=True)
                )
                lines.append(f"{row['sector_deg'][0]:>5g}..{row['sector_deg'][1]:<6g}" + cells)
    return "\n".join(lines)


def _cut_text(r: dict) -> str:
    return f"cut short at {r['sim_time_s']:.1f} s simulated: {r['cut_reason']}"


def _spell_text(from_s: float, to_s: float | None) -> str:
    return f"{from_s:.1f}-{'end' if to_s is None else f'{to_s:.1f}'} s"


def mover_line(m: dict) -> str:
    """One moving object: when first announced, the time to closest approach then, how near it came."""
    if m["first_announced_s"] is None:
        told = "never announced"
    else:
        ttca = m["ttca_when_announced_s"]
        told = (
            f"first announced at {m['first_announced_s']:.1f} s ({m['range_when_announced_m']:.1f} m, "
            f"TTCA {'-' if ttca is None else f'{ttca:.1f} s'}) by {m['announced_by']}"
        )
    closest = "-" if m["min_distance_m"] is None else f"{m['min_distance_m']:.2f} m at {m['min_distance_at_s']:.1f} s"
    return f"{m['kind']} {m['id']}: {told}; closest {closest}; {'HIT' if m['hit'] else 'not hit'}"


def format_series(series: dict[str, dict]) -> str:
    """One line per scenario run with several seeds: how many runs hit, arrived, were cut short."""
    return "\n".join(
        f"{name}: {s['runs']} runs (seeds {s['seeds'][0]}..{s['seeds'][-1]}): hit by a moving object in {s['hit']}, "
        f"any collision in {s['collided']}, arrived in {s['arrived']}"
        + (f", cut short in {s['cut']}" if s["cut"] else "")
        for name, s in series.items()
    )


def _spells(errors: list[tuple[float, float, float]]) -> list[dict]:
    """Wrong-plane frames grouped into spells: when, how long, and the worst height and pitch errors."""

    def worst(values: list[float]) -> float | None:
        finite = [v for v in values if math.isfinite(v)]
        return round(max(finite, key=abs), 3) if finite else None

    return [
        {
            "from_s": round(errors[g[0]][0], 2),
            "frames": len(g),
            "worst_height_m": worst([errors[i][1] for i in g]),
            "worst_pitch_deg": worst([errors[i][2] for i in g]),
        }
        for g in spells([e[0] for e in errors])
    ]


def pct(value: float | None, spec: str = ".0%") -> str:
    return "-" if value is None else format(value, spec)
