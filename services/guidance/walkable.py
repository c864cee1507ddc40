"""Segmentation's walkable area in guidance (issue 18 item 4, seed 001 §3.2): "road ahead" before the walker steps
off the pedestrian surface where no crossing is, and the direction beacon bent onto the walkable surface when the
route line (a map's error, a GNSS bias) points onto the road.

- **Road ahead**: segmentation's nearest road in the walking corridor (not a zebra it found) within `ROAD_WARN_M`
  while the walker stands on a pedestrian surface: said once ("road ahead, 3 metres", a key phrase as "off route"
  is; urgent within `ROAD_URGENT_M`), again only once the road has been out of the corridor for `ROAD_REARM_S`.
  Not while a crossing the route knows is announced and not yet behind (its kerb drill tells the road), nor when a
  crossing seen in view reaches about as near as the road (the road ahead is that crossing).
- **Names**: a static obstacle no detector named ("obstacle ahead") where segmentation's walkable surface ends at a
  pole, tree, sign or fence, at its bearing (within a ray's step) and range (within `NAME_RANGE_M`), is told by
  that name: "pole ahead". Only the word changes; how it is tracked, ranked and beeped does not.
- **Beacon**: while segmentation is fresh (its input's timeout, 1 s) and the walker on a pedestrian surface, its
  correction (the rectified bearing minus the route's: the nearest bearing whose walkable range reaches its clear
  distance) is added to the beacon's azimuth, so the beacon points along the sidewalk instead of across the kerb.
  Not at a crossing the route knows (the route crosses the road there on purpose), and never more than
  `MAX_CORRECTION_DEG`: a larger one is a turn, which the route tells.
"""

from __future__ import annotations

from dataclasses import replace

from services.guidance.commands import Category
from services.guidance.fusion import NS, Hazard, unclassified
from services.guidance.speech_policy import Utterance, metres
from wayfinder.msgs import audio_pb2, perception_pb2

ROAD_WARN_M = 3.0  # at 1 m/s, 3 s before the kerb: time to stop without a cane's probe
ROAD_URGENT_M = 1.5
ROAD_REARM_S = 5.0
CROSSING_SAME_M = 1.0  # a crossing seen this much nearer or farther than the road ahead is that road
MAX_CORRECTION_DEG = 45.0
NAMED_CLASSES = ("pole", "tree", "sign", "fence")  # what seed 001's 22 classes have and the detector does not
NAME_RANGE_M = 1.0  # depth's range of a thing and where the walkable surface ends at it
NAME_BEARING_DEG = 5.0  # segmentation's ray step


class WalkableGuide:
    """Each call takes segmentation's latest area while it is fresh (guidance's input health decides), else None."""

    def __init__(self) -> None:
        self._said = False  # "road ahead" said for the road now in the corridor
        self._road_gone_ns: int | None = None  # since when no road has been in the corridor

    def road_warning(
        self, area: perception_pb2.WalkableArea | None, now_ns: int, at_known_crossing: bool
    ) -> Utterance | None:
        """ "road ahead" when it is due now, else None."""
        if area is None or area.road_ahead_range_m <= 0:
            if self._road_gone_ns is None:
                self._road_gone_ns = now_ns
            if now_ns - self._road_gone_ns >= ROAD_REARM_S * NS:
                self._said = False
            return None
        self._road_gone_ns = None
        road_m = area.road_ahead_range_m
        zebra = area.crossing_in_view and abs(area.crossing_range_m - road_m) <= CROSSING_SAME_M
        if self._said or road_m > ROAD_WARN_M or not area.on_pedestrian_surface or zebra or at_known_crossing:
            return None
        self._said = True
        urgent = road_m <= ROAD_URGENT_M
        return Utterance(
            "urgent: road ahead" if urgent else f"road ahead, {metres(road_m)}",
            # "kerb" first: the evaluation judges it by the ground, as the kerb cues it is (services/sim/chatter.py).
            f"kerb to the road ahead {road_m:.1f} m, no crossing seen, from segmentation",
            audio_pb2.CUE_PRIORITY_URGENT if urgent else audio_pb2.CUE_PRIORITY_WARNING,
            # A key phrase, as "off route" is: spoken at the default verbosity, where hazards are only beeped.
            Category.URGENT_HAZARD if urgent else Category.NAVIGATION,
            immediate=True,
            distance_m=road_m,
        )


def beacon_correction_deg(area: perception_pb2.WalkableArea | None, at_known_crossing: bool) -> float:
    """What to add to the beacon's azimuth to keep it on the walkable surface; 0 when nothing is to be added."""
    if area is None or at_known_crossing or not area.on_pedestrian_surface:
        return 0.0
    c = area.correction_bearing_deg
    return c if abs(c) <= MAX_CORRECTION_DEG else 0.0


def named_by_segmentation(hazards: list[Hazard], area: perception_pb2.WalkableArea | None) -> list[Hazard]:
    """Each unnamed static hazard with the name of what segmentation's walkable surface ends at where it stands."""
    if area is None:
        return hazards
    out = []
    for h in hazards:
        if unclassified(h.obstacle_class) and not h.moving and not h.drop and h.range_m > 0:
            near = [
                (abs(r.bearing_deg - h.bearing_deg), r.end_class)
                for r in area.rays
                if r.end_class in NAMED_CLASSES
                and abs(r.bearing_deg - h.bearing_deg) <= NAME_BEARING_DEG
                and abs(r.walkable_range_m - h.range_m) <= NAME_RANGE_M
            ]
            h = replace(h, seen_as=min(near)[1] if near else "")
        out.append(h)
    return out
