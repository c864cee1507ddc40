"""`wayfinder report RUN.mcap -o walk.html`: a recorded walk as one self-contained page. The map: the walking graph
around the walk, the routes, the true path and the estimated one, the simulator's objects, collisions and falls
marked. The timeline: every cue (by priority, speech with its words) against the true hazards, the objects truly
within HAZARD_RANGE_M ahead of the walker, and the walk's events."""

from __future__ import annotations

import html
import math
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

import numpy as np

from wayfinder.domain.geo import EARTH_RADIUS_M, LocalFrame
from wayfinder.domain.walk_graph import WalkGraph, load_graph
from wayfinder.mcap_log import RecordingError, read
from wayfinder.msgs import audio_pb2, navigation_pb2, truth_pb2
from wayfinder.settings import REPO_ROOT

DEFAULT_MAP = REPO_ROOT / "maps" / "monaco.graph.npz"
TOPICS = ("sim.truth.pose", "sim.truth.objects", "sim.event", "localization.pose", "routing.route", "guidance.cue")
HAZARD_RANGE_M = 3.0  # a true object this near ...
HAZARD_BEARING_DEG = 45.0  # ... and this far either side of straight ahead is a hazard on the timeline
HAZARD_GAP_S = 0.5  # closer in time than this, two sightings are one interval
MARGIN_M = 20.0
MAP_W, MAP_H = 900, 600
TIMELINE_W, ROW_H, LABEL_W = 900, 18, 150
PRIORITY_COLOUR = {"urgent": "#c62828", "warning": "#ef6c00", "navigation": "#1565c0", "info": "#6a1b9a"}
MARKED_EVENTS = {"collision": "#c62828", "fall": "#6a1b9a", "arrived": "#2e7d32"}


@dataclass
class WalkRecord:
    """What a recording says of a walk, on the simulator's clock (seconds from its first true pose)."""

    truth: list[tuple[float, float, float]] = field(default_factory=list)  # (t, lat, lon)
    estimate: list[tuple[float, float, float, float]] = field(default_factory=list)  # (t, lat, lon, accuracy)
    routes: list[tuple[float, navigation_pb2.Route]] = field(default_factory=list)
    cues: list[tuple[float, audio_pb2.Cue]] = field(default_factory=list)
    events: list[tuple[float, truth_pb2.SimEvent]] = field(default_factory=list)
    hazards: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # object -> [(start, end)]
    objects: list[truth_pb2.TrueObject] = field(default_factory=list)  # as first seen
    frame: LocalFrame | None = None  # the simulator's local frame (objects' x, y)
    walked_m: float = 0.0

    @property
    def duration_s(self) -> float:
        return self.truth[-1][0] if self.truth else 0.0


def _frame_of(pose: truth_pb2.TruePose) -> LocalFrame:
    """The local frame in which the pose's x_m, y_m sit at its position."""
    per_deg_lat = math.radians(1.0) * EARTH_RADIUS_M
    lat0 = pose.position.latitude_deg - pose.y_m / per_deg_lat
    lon0 = pose.position.longitude_deg - pose.x_m / (per_deg_lat * math.cos(math.radians(lat0)))
    return LocalFrame(lat0, lon0)


def load(path: Path) -> WalkRecord:
    """The walk in a recording; RecordingError for one that cannot be read or holds no true pose (not a simulated
    walk: the picture is drawn against the simulator's truth)."""
    walk = WalkRecord()
    start_ns: int | None = None
    seen: dict[str, float] = {}
    for rec in read(path, TOPICS):
        msg = rec.topic.msg.FromString(rec.payload)
        stamp = msg.header.stamp_ns
        if start_ns is None:
            if rec.topic.name != "sim.truth.pose":
                continue
            start_ns, walk.frame = stamp, _frame_of(msg)
        t = (stamp - start_ns) / 1e9
        name = rec.topic.name
        if name == "sim.truth.pose":
            walk.truth.append((t, msg.position.latitude_deg, msg.position.longitude_deg))
            walk.walked_m = msg.distance_walked_m
        elif name == "localization.pose":
            walk.estimate.append((t, msg.position.latitude_deg, msg.position.longitude_deg, msg.h_accuracy_m))
        elif name == "routing.route":
            walk.routes.append((t, msg))
        elif name == "guidance.cue":
            walk.cues.append((t, msg))
        elif name == "sim.event":
            walk.events.append((t, msg))
        elif name == "sim.truth.objects":
            _hazards(walk, t, msg, seen)
    if start_ns is None:
        raise RecordingError(f"{path} holds no sim.truth.pose: not a simulated walk")
    return walk


def _hazards(walk: WalkRecord, t: float, msg: truth_pb2.TrueObjects, seen: dict[str, float]) -> None:
    known = {o.id for o in walk.objects}
    walk.objects += [o for o in msg.objects if o.id not in known]
    for o in msg.objects:
        if o.range_m > HAZARD_RANGE_M or abs(o.bearing_deg) > HAZARD_BEARING_DEG:
            continue
        label = f"{o.name or truth_pb2.TrueClass.Name(o.true_class)} #{o.id}"
        spans = walk.hazards.setdefault(label, [])
        if spans and t - seen[label] <= HAZARD_GAP_S:
            spans[-1] = (spans[-1][0], t)
        else:
            spans.append((t, t))
        seen[label] = t


class _Plot:
    """Local metres to SVG pixels, north up, the walk's bounding box (plus a margin) fitted in."""

    def __init__(self, frame: LocalFrame, points: list[tuple[float, float]]) -> None:
        self.frame = frame
        xy = np.array([frame.to_xy(lat, lon) for lat, lon in points])
        lo, hi = xy.min(axis=0) - MARGIN_M, xy.max(axis=0) + MARGIN_M
        self.lo, self.hi = lo, hi
        self.scale = min(MAP_W / (hi[0] - lo[0]), MAP_H / (hi[1] - lo[1]))

    def px(self, x: float, y: float) -> tuple[float, float]:
        return (x - self.lo[0]) * self.scale, MAP_H - (y - self.lo[1]) * self.scale

    def of(self, lat: float, lon: float) -> tuple[float, float]:
        return self.px(*self.frame.to_xy(lat, lon))

    def line(self, points: list[tuple[float, float]], style: str) -> str:
        d = " ".join(f"{x:.1f},{y:.1f}" for x, y in (self.of(lat, lon) for lat, lon in points))
        return f'<polyline points="{d}" {style}/>' if len(points) > 1 else ""

    def graph_lines(self, graph: WalkGraph) -> list[str]:
        """The edges whose extent overlaps the plot (an edge may cross it with no point inside)."""
        xs, ys = self.frame.to_xy(cast(float, graph.g_lat), cast(float, graph.g_lon))  # elementwise on arrays
        x, y = np.asarray(xs), np.asarray(ys)
        starts = graph.g_ptr[:-1]
        overlaps = (
            (np.maximum.reduceat(x, starts) >= self.lo[0])
            & (np.minimum.reduceat(x, starts) <= self.hi[0])
            & (np.maximum.reduceat(y, starts) >= self.lo[1])
            & (np.minimum.reduceat(y, starts) <= self.hi[1])
        )
        out = []
        for e in np.flatnonzero(overlaps):
            a, b = int(graph.g_ptr[e]), int(graph.g_ptr[e + 1])
            pts = " ".join(f"{px:.1f},{py:.1f}" for px, py in (self.px(x[i], y[i]) for i in range(a, b)))
            out.append(f'<polyline points="{pts}" class="graph"/>')
        return out


def _map_svg(walk: WalkRecord, graph: WalkGraph | None) -> str:
    assert walk.frame is not None
    points = [(lat, lon) for _, lat, lon in walk.truth] + [(lat, lon) for _, lat, lon, _ in walk.estimate]
    points += [(w.position.latitude_deg, w.position.longitude_deg) for _, r in walk.routes for w in r.waypoints]
    plot = _Plot(walk.frame, points)
    parts = plot.graph_lines(graph) if graph is not None else []
    for o in walk.objects:
        x, y = plot.px(o.x_m, o.y_m)
        size = max(3.0, max(o.length_m, o.width_m) * plot.scale)
        name = html.escape(o.name or truth_pb2.TrueClass.Name(o.true_class))
        parts.append(
            f'<rect x="{x - size / 2:.1f}" y="{y - size / 2:.1f}" width="{size:.1f}" height="{size:.1f}" '
            f'class="object"><title>{name} #{o.id}</title></rect>'
        )
    for k, (_, route) in enumerate(walk.routes):
        pts = [(w.position.latitude_deg, w.position.longitude_deg) for w in route.waypoints]
        latest = k == len(walk.routes) - 1
        parts.append(plot.line(pts, 'class="route"' if latest else 'class="route old"'))
    parts.append(plot.line([(lat, lon) for _, lat, lon, _ in walk.estimate], 'class="estimate"'))
    parts.append(plot.line([(lat, lon) for _, lat, lon in walk.truth], 'class="truth"'))
    for t, ev in walk.events:
        if ev.kind not in MARKED_EVENTS:
            continue
        x, y = plot.px(ev.x_m, ev.y_m) if (ev.x_m or ev.y_m) else plot.of(*_truth_at(walk, t))
        parts.append(
            f'<circle cx="{x:.1f}" cy="{y:.1f}" r="7" fill="none" stroke="{MARKED_EVENTS[ev.kind]}" '
            f'stroke-width="3"><title>{html.escape(ev.kind)} at {t:.1f} s: {html.escape(ev.detail)}</title></circle>'
        )
    body = "\n".join(p for p in parts if p)
    return f'<svg viewBox="0 0 {MAP_W} {MAP_H}" role="img" aria-label="map of the walk">{body}</svg>'


def _truth_at(walk: WalkRecord, t: float) -> tuple[float, float]:
    times = [p[0] for p in walk.truth]
    _, lat, lon = walk.truth[min(int(np.searchsorted(times, t)), len(times) - 1)]
    return lat, lon


def _timeline_svg(walk: WalkRecord) -> str:
    rows = ["cues", *sorted(walk.hazards)]
    height = (len(rows) + 1) * ROW_H + 20
    span = max(walk.duration_s, 1.0)

    def x(t: float) -> float:
        return LABEL_W + t / span * (TIMELINE_W - LABEL_W - 10)

    parts = [f'<text x="4" y="{(k + 1) * ROW_H}" class="label">{html.escape(r)}</text>' for k, r in enumerate(rows)]
    for t, cue in walk.cues:
        priority = audio_pb2.CuePriority.Name(cue.priority).removeprefix("CUE_PRIORITY_").lower()
        kind = audio_pb2.CueKind.Name(cue.kind).removeprefix("CUE_KIND_").lower()
        tall = cue.kind == audio_pb2.CUE_KIND_SPEECH
        words = f' "{cue.text}"' if cue.text else ""
        parts.append(
            f'<line x1="{x(t):.1f}" x2="{x(t):.1f}" y1="{ROW_H * (0.2 if tall else 0.5):.1f}" y2="{ROW_H * 1.2:.1f}" '
            f'stroke="{PRIORITY_COLOUR.get(priority, "#555")}" stroke-width="{2 if tall else 1}">'
            f"<title>{t:.1f} s {kind} {priority}{html.escape(words)}: {html.escape(cue.reason)}</title></line>"
        )
    for k, row in enumerate(rows[1:], start=1):
        for a, b in walk.hazards[row]:
            parts.append(
                f'<rect x="{x(a):.1f}" y="{k * ROW_H + 5}" width="{max(x(b) - x(a), 2):.1f}" height="{ROW_H - 6}" '
                f'class="hazard"><title>{html.escape(row)} within {HAZARD_RANGE_M:g} m ahead, {a:.1f}-{b:.1f} s'
                "</title></rect>"
            )
    for t, ev in walk.events:
        colour = MARKED_EVENTS.get(ev.kind)
        if colour:
            parts.append(
                f'<line x1="{x(t):.1f}" x2="{x(t):.1f}" y1="0" y2="{height - 20}" stroke="{colour}" stroke-width="2" '
                f'stroke-dasharray="4 3"><title>{html.escape(ev.kind)} at {t:.1f} s: {html.escape(ev.detail)}</title>'
                "</line>"
            )
    for s in range(0, int(span) + 1, max(10, int(round(span / 8, -1)))):
        parts.append(f'<text x="{x(s):.1f}" y="{height - 4}" class="tick">{s} s</text>')
    body = "\n".join(parts)
    return f'<svg viewBox="0 0 {TIMELINE_W} {height}" role="img" aria-label="timeline of cues and hazards">{body}</svg>'


STYLE = """body{font:14px/1.4 system-ui,sans-serif;margin:1rem;color:#111}svg{width:100%;max-width:900px;
background:#fafaf7;border:1px solid #ccc}.graph{fill:none;stroke:#bbb;stroke-width:2}.route{fill:none;
stroke:#1565c0;stroke-width:5;opacity:.6}.route.old{stroke-dasharray:6 4;opacity:.3}.truth{fill:none;
stroke:#2e7d32;stroke-width:2.5}.estimate{fill:none;stroke:#d32f2f;stroke-width:1.5;stroke-dasharray:3 2}
.object{fill:#777;opacity:.8}.hazard{fill:#ef6c00;opacity:.6}.label,.tick{font-size:11px;fill:#333}
table{border-collapse:collapse}td,th{padding:2px 8px;border-bottom:1px solid #ddd;text-align:left}"""


def render(walk: WalkRecord, graph: WalkGraph | None, title: str) -> str:
    kinds = Counter(audio_pb2.CueKind.Name(c.kind).removeprefix("CUE_KIND_").lower() for _, c in walk.cues)
    urgent = sum(c.priority == audio_pb2.CUE_PRIORITY_URGENT for _, c in walk.cues)
    events = Counter(ev.kind for _, ev in walk.events)
    rows = [
        ("simulated time", f"{walk.duration_s:.1f} s"),
        ("walked", f"{walk.walked_m:.1f} m"),
        ("arrived", "yes" if events["arrived"] else "no"),
        ("collisions", str(events["collision"])),
        ("falls", str(events["fall"])),
        ("cues", ", ".join(f"{k} {n}" for k, n in sorted(kinds.items())) + f"; {urgent} urgent"),
        ("routes", str(len(walk.routes))),
        ("true hazards", f"{len(walk.hazards)} objects within {HAZARD_RANGE_M:g} m ahead"),
    ]
    table = "".join(f"<tr><th>{k}</th><td>{html.escape(v)}</td></tr>" for k, v in rows)
    said = "".join(
        f"<li>{t:.1f} s: {html.escape(c.text)}"
        + (f" <small>({html.escape(c.reason)})</small>" if c.reason else "")
        + "</li>"
        for t, c in walk.cues
        if c.text
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<meta name="viewport" content="width=device-width, initial-scale=1"><style>{STYLE}</style></head>
<body><h1>{html.escape(title)}</h1><table>{table}</table>
<h2>Map</h2><p>true path (green), estimated (red, dashed), route (blue; earlier ones dashed), the simulator's objects
(grey), collisions (red rings), falls (purple), arrival (green)</p>{_map_svg(walk, graph)}
<h2>Timeline</h2><p>cues by priority (urgent red, warning orange, navigation blue, info purple; speech taller) against
the objects truly within {HAZARD_RANGE_M:g} m and {HAZARD_BEARING_DEG:g} degrees of straight ahead; collisions and falls
dashed</p>{_timeline_svg(walk)}
<h2>What was said</h2><ol>{said}</ol></body></html>
"""


def write(recording: Path, output: Path, map_path: Path | None) -> WalkRecord:
    """The page for a recording, with the walking graph around the walk drawn from `map_path` (MapError if it does
    not load)."""
    walk = load(recording)
    graph = load_graph(map_path) if map_path is not None else None
    output.parent.mkdir(parents=True, exist_ok=True)
    output.write_text(render(walk, graph, f"Walk {recording.name}"))
    return walk
