"""Vision and sonar into one hazard list (seed 004 §3.1.2), then tracks that tell approaching from departing.

Merging: a classified object without a range (the detector) takes the range of the depth bin it stands in, and
that bin is not reported twice. An object in a sonar beam takes the beam's echo as its range when the echo is
below 3 m (the sonar is trusted there, vision beyond), or when it has no range of its own; an echo more than
`SONAR_MATCH_M` from vision's range is another object, and an echo is one object: of the vision objects in its
beam it is the range of the one it matches best. Head-level obstacles and drop-offs never take a sonar
range: a waist-high beam sees neither. An echo no vision object claims is still a hazard, an obstruction in the
part of its beam that the beams which did not hear it do not cover (between two overlapping beams that both see
it), unless it lies at 3 m or beyond while vision is
fresh (vision is trusted there, and saw nothing at that range); a vision object with no range at all is put at
5 m. Nothing is dropped because another sensor missed it.

Tracking: measurements are associated with tracks of the same class family by bearing and range (not by bin,
so an object crossing a bin edge stays one track); a least-squares slope of each track's range history gives
the closing speed, hence approaching/departing and time to collision. Urgent (seed 004): below the urgent range
and approaching (a drop-off: whatever the motion), or below the immediate range whatever the motion; held for
`min_hold_s` so it does not flap. A drop-off or kerb is a hazard from its second frame (DROP_CONFIRM_FRAMES), and
its track is never an obstruction's.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from services.guidance.commands import Profile
from wayfinder.domain.geo import wrap_deg
from wayfinder.msgs import perception_pb2, sensors_pb2

TRUST_SONAR_BELOW_M = 3.0  # seed 004: below this the sonar's range wins, beyond it vision's
VISION_DEFAULT_RANGE_M = 5.0  # seed 004: beyond the sonar's reliable range
# Vision and sonar ranges further apart than this are two objects. Stereo is off by 0.1-0.3 m at 2-3 m; at 1.0 m a
# wall's echo in the side of a 60-degree beam became the range of the obstacle 0.8 m farther ahead (issue 16).
SONAR_MATCH_M = 0.5
SONAR_SAME_M = 0.3  # two overlapping beams with echoes this close see one object
CLASSIFIED_GATE_DEG = 15.0  # a detected object and a depth bin this close in bearing are one thing
GATE_DEG, GATE_M = 25.0, 1.0  # association of a measurement with a track (a depth bin is 20-30 degrees wide)
TRACK_KEEP_S = 0.6  # a track outlives a missed detection this long
SPEED_WINDOW_S, MIN_SPAN_S, MIN_SAMPLES = 1.0, 0.3, 3
VEHICLE_SPEED_MPS = 3.0  # faster over the ground than a running person
# A drop-off or kerb is told once it is seen in this many frames (within TRACK_KEEP_S of each other): the depth
# service's single-frame drops on flat ground (noise at the near edge of the ground's view, 1.5 m) were 3 of
# straight_sidewalk's 52 kerb cues, while a real kerb is seen from 4 m in frame after frame (issue 16).
DROP_CONFIRM_FRAMES = 2

NS = 1_000_000_000
MOVER_CLASSES = frozenset(
    {
        perception_pb2.OBSTACLE_CLASS_VEHICLE,
        perception_pb2.OBSTACLE_CLASS_BICYCLE,
        perception_pb2.OBSTACLE_CLASS_PERSON,
        perception_pb2.OBSTACLE_CLASS_ANIMAL,
    }
)
SONAR_BLIND_BANDS = frozenset({perception_pb2.HEIGHT_BAND_HEAD, perception_pb2.HEIGHT_BAND_NEGATIVE})
DROP_CLASSES = frozenset(
    {perception_pb2.OBSTACLE_CLASS_DROP_OFF, perception_pb2.OBSTACLE_CLASS_KERB, perception_pb2.OBSTACLE_CLASS_STEPS}
)
_FAMILY = {
    perception_pb2.OBSTACLE_CLASS_VEHICLE: "vehicle",
    perception_pb2.OBSTACLE_CLASS_BICYCLE: "bicycle",
    perception_pb2.OBSTACLE_CLASS_PERSON: "person",
}


def family(obstacle_class: int) -> str:
    """Seed 004's four categories: vehicle, bicycle, person; everything else is an obstruction."""
    return _FAMILY.get(obstacle_class, "obstruction")


def unclassified(obstacle_class: int) -> bool:
    return obstacle_class in (perception_pb2.OBSTACLE_CLASS_UNSPECIFIED, perception_pb2.OBSTACLE_CLASS_OBSTRUCTION)


@dataclass(frozen=True)
class Measurement:
    obstacle_class: int
    label: str
    bearing_deg: float  # positive right of the user's forward direction
    range_m: float
    range_source: str  # "sonar", "vision" or "default" (seed 004's 5 m)
    stamp_ns: int  # capture time of whatever gave the range
    height_band: int = perception_pb2.HEIGHT_BAND_BODY
    seen_by: tuple[int, ...] = ()
    approaching_hint: bool = False  # the producer's own tracker says so; used while our history is too short
    # The producer's ground track (detection): moving over the ground, and its constant-velocity closest approach.
    moving: bool = False
    closest_s: float | None = None
    closest_m: float | None = None
    producer_id: int = 0  # the producer's own track id when it tracks (detection), else 0
    seen_as: str = ""  # what segmentation's walkable surface ends at there ("pole", "tree"), for a thing unnamed

    @property
    def drop(self) -> bool:
        return self.height_band == perception_pb2.HEIGHT_BAND_NEGATIVE or self.obstacle_class in DROP_CLASSES


@dataclass(frozen=True)
class Hazard(Measurement):
    track_id: int = 0
    closing_mps: float | None = None  # positive when the range shrinks; None while unknown
    approaching: bool = False
    departing: bool = False
    ttc_s: float | None = None
    urgent: bool = False

    @property
    def family(self) -> str:
        return family(self.obstacle_class)

    @property
    def head_level(self) -> bool:
        return self.height_band == perception_pb2.HEIGHT_BAND_HEAD


def _vision_measurements(lists: Sequence[perception_pb2.ObstacleList]) -> list[Measurement]:
    """Every obstacle; a range of 0 means the producer has none (kept as a negative range until fused)."""
    out = []
    for lst in lists:
        for o in lst.obstacles:
            obstacle_class, label = o.obstacle_class, o.label
            if o.moving and unclassified(o.obstacle_class):
                # Something no detector named, moving over the ground as fast as only a vehicle or a cyclist
                # does: seed 004's top rank is for it.
                if math.hypot(o.ground_velocity_x_mps, o.ground_velocity_z_mps) >= VEHICLE_SPEED_MPS:
                    obstacle_class, label = perception_pb2.OBSTACLE_CLASS_VEHICLE, "vehicle"
            out.append(
                Measurement(
                    obstacle_class,
                    label,
                    wrap_deg(o.bearing_deg),
                    o.range_m if o.range_m > 0 else -1.0,
                    "vision",
                    lst.header.stamp_ns,
                    o.height_band,
                    tuple(o.seen_by),
                    o.approaching,
                    o.moving,
                    o.closest_approach_s if o.moving and o.approaching else None,
                    o.closest_distance_m if o.moving and o.approaching else None,
                    o.id if o.moving or perception_pb2.SENSOR_KIND_DETECTOR in o.seen_by else 0,
                )
            )
    return out


def _merge_classified(ms: list[Measurement]) -> list[Measurement]:
    """A detected object without range takes the nearest-bearing depth bin's range; bins that are a detected
    object (close in bearing and, where known, in range) are dropped as duplicates."""
    bins = [
        i
        for i, m in enumerate(ms)
        if unclassified(m.obstacle_class) and not m.moving and m.range_m > 0 and m.height_band not in SONAR_BLIND_BANDS
    ]
    absorbed: set[int] = set()
    out: list[Measurement] = []
    for c in (m for m in ms if not unclassified(m.obstacle_class) or m.moving):
        near = [
            (abs(wrap_deg(ms[i].bearing_deg - c.bearing_deg)), i)
            for i in bins
            if abs(wrap_deg(ms[i].bearing_deg - c.bearing_deg)) <= CLASSIFIED_GATE_DEG
            and (c.range_m < 0 or abs(ms[i].range_m - c.range_m) <= SONAR_MATCH_M)
        ]
        if near:
            i = min(near)[1]
            absorbed.add(i)
            if c.range_m < 0:
                c = replace(c, range_m=ms[i].range_m, stamp_ns=ms[i].stamp_ns, seen_by=(*c.seen_by, *ms[i].seen_by))
        out.append(c)
    return out + [m for i, m in enumerate(ms) if unclassified(m.obstacle_class) and not m.moving and i not in absorbed]


def _echoes_for(m: Measurement, readings: Sequence[sensors_pb2.SonarReading]) -> list[int]:
    """Indices of the valid readings whose beam covers the object and whose echo can be it (any echo for an
    object without range, else one within SONAR_MATCH_M: a farther echo is something else), most central first."""
    covering = [
        (abs(wrap_deg(m.bearing_deg - r.azimuth_deg)), i)
        for i, r in enumerate(readings)
        if r.valid
        and abs(wrap_deg(m.bearing_deg - r.azimuth_deg)) <= r.fov_deg / 2
        and (m.range_m < 0 or abs(r.range_m - m.range_m) <= SONAR_MATCH_M)
    ]
    return [i for _, i in sorted(covering)]


def _sonar_only(
    free: list[sensors_pb2.SonarReading], readings: Sequence[sensors_pb2.SonarReading], stamp_ns: int
) -> list[Measurement]:
    """Echoes no vision object claimed; overlapping beams with about the same echo are one object between them."""
    groups: list[list[sensors_pb2.SonarReading]] = []
    for r in sorted(free, key=lambda r: r.azimuth_deg):
        last = groups[-1][-1] if groups else None
        if (
            last is not None
            and r.azimuth_deg - last.azimuth_deg < (r.fov_deg + last.fov_deg) / 2
            and abs(r.range_m - last.range_m) <= SONAR_SAME_M
        ):
            groups[-1].append(r)
        else:
            groups.append([r])
    return [
        Measurement(
            perception_pb2.OBSTACLE_CLASS_OBSTRUCTION,
            "obstacle",
            _echo_bearing_deg(g, readings),
            min(r.range_m for r in g),
            "sonar",
            stamp_ns,
            perception_pb2.HEIGHT_BAND_BODY,
            (perception_pb2.SENSOR_KIND_SONAR,),
        )
        for g in groups
    ]


def _echo_bearing_deg(group: list[sensors_pb2.SonarReading], readings: Sequence[sensors_pb2.SonarReading]) -> float:
    """Where an echo heard by `group` comes from: the middle of the part of the view all of them cover and no beam
    that did not hear it covers (a sonar reports its nearest echo: a beam with none, or a farther one, does not hold
    it); their axes' mean where nothing is left (a beam's edge is not sharp). A facade 1.2 m right echoes in the
    right beam's outer part (15..75 degrees) while the beam inside it hears nothing there: placed on its axis, 45
    degrees, it was a false cue at a place 2 m off the facade (issue 16)."""
    echo_m = min(r.range_m for r in group)
    heard = {id(r) for r in group}  # a chained group's farthest member is still one that heard it
    pieces = [(max(r.azimuth_deg - r.fov_deg / 2 for r in group), min(r.azimuth_deg + r.fov_deg / 2 for r in group))]
    for r in readings:
        if id(r) in heard or not _did_not_hear(r, echo_m):
            continue
        lo, hi = r.azimuth_deg - r.fov_deg / 2, r.azimuth_deg + r.fov_deg / 2
        pieces = [p for a, b in pieces for p in ((a, min(b, lo)), (max(a, hi), b)) if p[1] - p[0] > 1e-6]
    if not pieces:
        return wrap_deg(sum(r.azimuth_deg for r in group) / len(group))
    lo, hi = max(pieces, key=lambda p: p[1] - p[0])
    return wrap_deg((lo + hi) / 2)


def _did_not_hear(r: sensors_pb2.SonarReading, echo_m: float) -> bool:
    """Whether a beam had nothing at `echo_m`: no echo within its range, or only a farther one."""
    if r.valid:
        return r.range_m > echo_m + SONAR_SAME_M
    return r.range_m <= 0 or 0 < r.max_range_m <= r.range_m


def _echo_owners(ms: list[Measurement], readings: Sequence[sensors_pb2.SonarReading]) -> dict[int, int]:
    """Reading index -> the one vision measurement its echo is: of those in its beam and within SONAR_MATCH_M of
    the echo (or without a range), the nearest in range (one without a range last). An echo is one object: given to
    every object in a 60-degree beam it put a wall's range on a pole ahead too (issue 16)."""
    owners: dict[int, int] = {}
    for i, r in enumerate(readings):
        if not r.valid:
            continue
        candidates = [
            (
                abs(r.range_m - m.range_m) if m.range_m >= 0 else SONAR_MATCH_M,
                abs(wrap_deg(m.bearing_deg - r.azimuth_deg)),
                j,
            )
            for j, m in enumerate(ms)
            if m.height_band not in SONAR_BLIND_BANDS and _echoes_for(m, [r])
        ]
        if candidates:
            owners[i] = min(candidates)[2]
    return owners


def fuse(vision: Sequence[perception_pb2.ObstacleList], sonar: sensors_pb2.SonarRanges | None) -> list[Measurement]:
    """One measurement per object from the fresh obstacle lists and the fresh sonar sweep (None when stale).

    With fresh vision, an echo no vision object claims at TRUST_SONAR_BELOW_M or beyond is not a hazard of its own:
    there vision's range is the one trusted (seed 004), and vision saw nothing at that range in the beam; placed
    on the beam's axis it warned of nothing in a sector 30 degrees from what echoed (issue 16). Nearer, or with
    vision stale, every unclaimed echo still warns."""
    readings = list(sonar.readings) if sonar is not None else []
    sonar_ns = sonar.header.stamp_ns if sonar is not None else 0
    merged = _merge_classified(_vision_measurements(vision))
    owners = _echo_owners(merged, readings)
    out: list[Measurement] = []
    for j, m in enumerate(merged):
        beams = sorted(
            (i for i, owner in owners.items() if owner == j),
            key=lambda i: abs(wrap_deg(m.bearing_deg - readings[i].azimuth_deg)),
        )
        if beams:
            echo_m = readings[beams[0]].range_m
            seen = (*m.seen_by, perception_pb2.SENSOR_KIND_SONAR)
            if m.range_m < 0 or echo_m < TRUST_SONAR_BELOW_M:
                m = replace(m, range_m=echo_m, range_source="sonar", stamp_ns=sonar_ns, seen_by=seen)
            else:
                m = replace(m, seen_by=seen)
        elif m.range_m < 0:
            m = replace(m, range_m=VISION_DEFAULT_RANGE_M, range_source="default")
        out.append(m)
    free = [r for i, r in enumerate(readings) if r.valid and i not in owners]
    if vision:
        free = [r for r in free if r.range_m < TRUST_SONAR_BELOW_M]
    return out + _sonar_only(free, readings, sonar_ns)


@dataclass
class _Track:
    track_id: int
    last: Measurement
    history: deque[tuple[int, float]] = field(default_factory=deque)
    approaching: bool = False
    urgent_until_ns: int = -1

    def add(self, m: Measurement) -> None:
        if m.range_source != self.last.range_source:
            self.history.clear()  # another sensor's range: a jump, not motion
        if not self.history or m.stamp_ns > self.history[-1][0]:
            self.history.append((m.stamp_ns, m.range_m))
        while self.history and self.history[-1][0] - self.history[0][0] > SPEED_WINDOW_S * NS:
            self.history.popleft()
        self.last = m

    def closing_mps(self) -> float | None:
        if len(self.history) < MIN_SAMPLES or self.history[-1][0] - self.history[0][0] < MIN_SPAN_S * NS:
            return None
        t = [(s - self.history[0][0]) / NS for s, _ in self.history]
        r = [v for _, v in self.history]
        tm, rm = sum(t) / len(t), sum(r) / len(r)
        slope = sum((a - tm) * (b - rm) for a, b in zip(t, r, strict=True)) / sum((a - tm) ** 2 for a in t)
        return -slope


class Tracker:
    """Tracks across ticks; `update` with the fused measurements of one tick gives the hazards."""

    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self._tracks: dict[int, _Track] = {}
        self._next_id = 1

    def _associate(self, ms: list[Measurement]) -> list[tuple[Measurement, _Track | None]]:
        pairs = []
        for mi, m in enumerate(ms):
            for t in self._tracks.values():
                if m.producer_id and m.producer_id == t.last.producer_id:
                    pairs.append((-1.0, mi, t.track_id))  # the producer says it is the same object: first
                    continue
                d_deg = abs(wrap_deg(m.bearing_deg - t.last.bearing_deg))
                d_m = abs(m.range_m - t.last.range_m)
                same = family(m.obstacle_class) == family(t.last.obstacle_class) and m.drop == t.last.drop
                if same and d_deg <= GATE_DEG and d_m <= GATE_M:
                    pairs.append((d_deg / GATE_DEG + d_m / GATE_M, mi, t.track_id))
        taken_m: set[int] = set()
        taken_t: set[int] = set()
        out: list[tuple[Measurement, _Track | None]] = []
        for _, mi, tid in sorted(pairs):
            if mi not in taken_m and tid not in taken_t:
                taken_m.add(mi)
                taken_t.add(tid)
                out.append((ms[mi], self._tracks[tid]))
        out += [(m, None) for mi, m in enumerate(ms) if mi not in taken_m]
        return out

    def update(self, measurements: list[Measurement], now_ns: int) -> list[Hazard]:
        seen: set[int] = set()
        for m, track in self._associate(measurements):
            if track is None:
                track = self._tracks[self._next_id] = _Track(self._next_id, m)
                self._next_id += 1
            track.add(m)
            seen.add(track.track_id)
        keep_ns = int(TRACK_KEEP_S * NS)
        for tid in [tid for tid, t in self._tracks.items() if tid not in seen and now_ns - t.last.stamp_ns > keep_ns]:
            del self._tracks[tid]
        return [
            self._hazard(t, now_ns)
            for t in self._tracks.values()
            if not (t.last.drop and len(t.history) < DROP_CONFIRM_FRAMES)
        ]

    def _hazard(self, t: _Track, now_ns: int) -> Hazard:
        p, m = self.profile, t.last
        closing = t.closing_mps()
        if closing is None:
            t.approaching = t.approaching or m.approaching_hint
        elif closing > p.approach_speed_mps:
            t.approaching = True
        elif closing < -p.approach_speed_mps:
            t.approaching = False  # between the two: keep the last verdict (dead band against noise)
        # Movers come into the path; what stands beside it does not.
        in_path = (
            m.range_m * abs(math.sin(math.radians(m.bearing_deg))) <= p.path_half_width_m
            or m.obstacle_class in MOVER_CLASSES
        )
        # A drop-off in the path is urgent below the urgent range however slowly the user nears it: it cannot move
        # away, and the camera never sees it nearer than ~1.4 m (the immediate range is out of its sight).
        near = m.range_m < p.urgent_range_m and (t.approaching or m.drop)
        if in_path and (near or m.range_m < p.immediate_range_m):
            t.urgent_until_ns = now_ns + int(p.min_hold_s * NS)
        ttc = m.range_m / closing if t.approaching and closing is not None and closing > 0 else None
        if m.closest_s is not None and m.closest_m is not None:
            # The producer tracked it over the ground: its closest approach, not a range slope, says whether
            # and when it comes (a car passing the kerb closes in fast but never meets the user).
            t.approaching = True
            ttc = m.closest_s if m.closest_m <= p.mover_pass_m else None
            if ttc is not None and ttc <= p.mover_warn_s:
                t.urgent_until_ns = now_ns + int(p.min_hold_s * NS)
        departing = not t.approaching and closing is not None and closing < -p.approach_speed_mps
        return Hazard(
            **vars(m),
            track_id=t.track_id,
            closing_mps=closing,
            approaching=t.approaching,
            departing=departing,
            ttc_s=ttc,
            urgent=now_ns <= t.urgent_until_ns,
        )
