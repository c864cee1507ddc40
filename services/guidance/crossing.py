"""A crossing the route knows (issue 15 item 7): announced with "stop at the kerb, then look left and right" (of a
one-way road "one-way traffic from the right: ..., then look right and left", its traffic's side first); at its
kerb, "no vehicle seen" once the user has stood there for `crossing_scan_s` with nothing approaching, looking both
ways along the road meanwhile: what the system saw, never that it is safe. The looks are the head's turns, while
standing, from the direction across the road (the route's, from the crossing's waypoint to the next). The kerb ahead
is said once there, then neither said nor beeped while the user stands at it (the scan takes it out of view and
back; the user listens for traffic)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field, replace

from services.guidance.commands import Profile
from services.guidance.fusion import NS, Hazard
from wayfinder.domain.geo import wrap_deg
from wayfinder.msgs import navigation_pb2

CROSSING_ADVICE = "stop at the kerb, then look left and right"
# The head turned this far to each side of the direction across the road within the scan's window: it looked both
# ways along the road, the camera (75 deg wide) then seeing along it.
LOOKED_ASIDE_DEG = 45.0
# Slower than this the user stands. Only then do turns count as looks: the body turning the corner to the crossing
# swept the heading 90 deg, and "no vehicle seen" was said before the user had stopped or looked (issue 15).
STANDING_MPS = 0.1
KERB_SEEN_M, KERB_SEEN_DEG = 2.5, 30.0  # a kerb or step down this near ahead: the user stands at it
AT_KERB_M = 3.0  # the crossing's waypoint this near, or within the position's uncertainty: the user is at its kerb
TRAFFIC_AHEAD_DEG = 20.0  # at the kerb, traffic this near the direction across the road comes from ahead


@dataclass
class CrossingScan:
    crossing: tuple[int, int]  # route id, the crossing instruction's waypoint index
    across_deg: float | None = None  # the route's heading over the crossing, when known
    facing_deg: float | None = None  # across the road: across_deg, else the head's heading when the user first stood
    at_kerb_ns: int | None = None
    standing_ns: int | None = None  # first stood still at the kerb: the scan is timed from here
    looks: deque[tuple[int, float]] = field(default_factory=deque)  # the head's turn from facing_deg, standing
    vehicle_ns: int = 0
    cleared: bool = False  # "no vehicle seen" said, and no vehicle approaching since
    kerb_said: bool = False  # a kerb or drop ahead was said while standing here


def crossing_announcement(crossing: str, traffic_from: str) -> str:
    """The crossing (its kind, signals, tactile paving) and what to do at its kerb. Of a one-way road, look first
    where its traffic comes from (a car from the right, looked for left first, was seen 1 s before it passed: issue
    15), and still both ways (a cyclist against the flow, a map out of date)."""
    if traffic_from not in ("left", "right"):
        return f"{crossing}: {CROSSING_ADVICE}"
    other = "right" if traffic_from == "left" else "left"
    return (
        f"{crossing}, one-way traffic from the {traffic_from}: stop at the kerb, then look {traffic_from} and {other}"
    )


def is_traffic(h: Hazard) -> bool:
    return h.approaching and h.family in ("vehicle", "bicycle")


def kerb_traffic(h: Hazard) -> Hazard:
    """At the kerb, a vehicle or cyclist approaching at any range, whatever its predicted pass distance, is told
    at once as "approaching, wait": the user is about to step into its lane, so the distance it would pass the
    kerb at says nothing."""
    if not is_traffic(h):
        return h
    ttc_s = h.ttc_s if h.ttc_s is not None else h.closest_s
    if ttc_s is None and h.closing_mps is not None and h.closing_mps > 0:
        ttc_s = h.range_m / h.closing_mps
    return replace(h, urgent=True, ttc_s=ttc_s, closest_s=h.closest_s if h.closest_s is not None else ttc_s)


def head_heading_deg(s: navigation_pb2.GuidanceState) -> float:
    """The head's heading, as localization gave it to routing."""
    return s.bearing_to_waypoint_deg - s.relative_bearing_deg


def crossing_key(s: navigation_pb2.GuidanceState) -> tuple[int, int]:
    return s.route_id, s.next_instruction.waypoint_index


class CrossingDrill:
    def __init__(self, profile: Profile) -> None:
        self.profile = profile
        self._said: set[tuple[int, int]] = set()
        self.scan: CrossingScan | None = None

    def announce_due(self, s: navigation_pb2.GuidanceState, across_deg: float | None = None) -> bool:
        """A crossing instruction next, not yet announced, and within the announcement distance or possibly so (a
        position 8 m behind would tell it at the kerb): True once, and its scan starts, facing `across_deg` (the
        route's heading over the crossing) when known."""
        key = crossing_key(s)
        due = (
            s.next_instruction.kind == navigation_pb2.INSTRUCTION_KIND_CROSSING
            and key not in self._said
            and s.distance_to_instruction_m <= self.profile.crossing_announce_m + s.h_accuracy_m
        )
        if due:
            self._said.add(key)
            self.scan = CrossingScan(key, across_deg)
        return due

    @property
    def ahead(self) -> bool:
        """A crossing announced and not yet behind: its road is no surprise, and the route crosses it on purpose."""
        return self.scan is not None

    @property
    def at_kerb(self) -> CrossingScan | None:
        """The scan of the crossing at whose kerb the user stands, if any."""
        scan = self.scan
        return scan if scan is not None and scan.at_kerb_ns is not None else None

    def kerb_known(self) -> bool:
        """Standing at the kerb and told of it already: a kerb or drop ahead is neither said nor beeped again."""
        scan = self.at_kerb
        return scan is not None and scan.kerb_said

    def said(self, hazards: list[Hazard]) -> None:
        """The hazards an utterance was about: a kerb or drop among them, at the kerb, is told."""
        scan = self.at_kerb
        if scan is not None and any(h.drop for h in hazards):
            scan.kerb_said = True

    def update(
        self, s: navigation_pb2.GuidanceState | None, hazards: list[Hazard], now_ns: int, standing: bool
    ) -> str | None:
        """The reason for "no vehicle seen" when it is due now, else None. `standing`: the user stands still."""
        scan = self.scan
        if scan is None or s is None:
            return None
        if crossing_key(s) != scan.crossing:
            self.scan = None  # crossed or re-routed
            return None
        if scan.at_kerb_ns is None:
            if not self._reached_kerb(s, hazards):
                return None
            scan.at_kerb_ns = now_ns  # from here until the crossing is behind: the scan takes the kerb out of view
        if any(is_traffic(h) for h in hazards):
            scan.vehicle_ns, scan.cleared = now_ns, False  # a clear said before this one no longer holds
        if scan.standing_ns is None:
            if not standing:
                return None
            scan.standing_ns = now_ns
        heading = head_heading_deg(s)
        if scan.facing_deg is None:
            scan.facing_deg = heading if scan.across_deg is None else scan.across_deg
        window_ns = self.profile.crossing_scan_s * NS
        if standing:
            scan.looks.append((now_ns, wrap_deg(heading - scan.facing_deg)))
        while scan.looks and now_ns - scan.looks[0][0] > window_ns:
            scan.looks.popleft()
        quiet = now_ns - max(scan.standing_ns, scan.vehicle_ns) >= window_ns
        turns = [look for _, look in scan.looks]
        # Across the road known, a look each way from it; else a sweep as wide, from wherever the head was.
        if not turns:
            looked = False
        elif scan.across_deg is None:
            looked = max(turns) - min(turns) >= 2 * LOOKED_ASIDE_DEG
        else:
            looked = max(turns) >= LOOKED_ASIDE_DEG and min(turns) <= -LOOKED_ASIDE_DEG
        if not (quiet and looked) or scan.cleared:
            return None
        scan.cleared = True  # once; the scan stays until the crossing is behind
        return f"crossing {scan.crossing[1]}: looked both ways, none approaching in {window_ns / NS:g} s"

    def traffic_side(self, h: Hazard, s: navigation_pb2.GuidanceState | None) -> str | None:
        """At the kerb, the side a vehicle or cyclist comes from as the user stands facing across the road ("left",
        "ahead", "right"), not as the head, turned to look along the road, sees it: a car from the right seen with
        the head turned right is on the head's left. None elsewhere, or for anything else."""
        scan = self.at_kerb
        if scan is None or scan.facing_deg is None or s is None or not is_traffic(h):
            return None
        rel = wrap_deg(h.bearing_deg + head_heading_deg(s) - scan.facing_deg)
        return "ahead" if abs(rel) <= TRAFFIC_AHEAD_DEG else ("left" if rel < 0 else "right")

    def _reached_kerb(self, s: navigation_pb2.GuidanceState, hazards: list[Hazard]) -> bool:
        """At the announced crossing's kerb: its waypoint within AT_KERB_M or the position's accuracy, or a kerb
        seen just ahead while the crossing may be near (a position 10 m behind the truth, its accuracy saying 4 m,
        was seen at a zebra's kerb)."""
        if s.distance_to_instruction_m <= max(AT_KERB_M, s.h_accuracy_m):
            return True
        near = s.distance_to_instruction_m <= self.profile.crossing_announce_m + s.h_accuracy_m
        return near and any(
            h.drop and h.range_m <= KERB_SEEN_M and abs(h.bearing_deg) <= KERB_SEEN_DEG for h in hazards
        )
