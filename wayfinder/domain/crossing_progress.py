"""Whether the user has walked over a crossing of the route: the distance walked in the crossing's direction since
its near kerb came within reach (the poses' speed along their heading, integrated), not where the fix lies. In a
street 10-12 m wide a fix 4 m uncertain lies as near the far sidewalk as the near one: a route planned from such a
fix went 2 m to a crossing and up the far side, the user's estimate projected onto the far side's leg, the crossing
was passed without a word and the user walked the near sidewalk to the end (andorra_crossing_people)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from wayfinder.domain.geo import wrap_deg

# Walked this share of a crossing's length across the road. A map's crossing runs about 1 m into each sidewalk
# (services/routing/sidewalks.py): at half of it andorra_crossing_people's walker, 3.3 m short of the far kerb, was
# told "turn right, 35 metres", turned along the zebra in the road and edged about there for 8 s. At 0.75 the far
# kerb of a 7 m street is 0.25 m on (the steps' speed 13 % low: 0.8 m past it, before the corner's 1 m).
CROSSED_SHARE = 0.75
# Walking counts toward a crossing only this near its direction, and against it this near the opposite one: along
# the sidewalk at 70 degrees to a crossing just behind the route's start, a third of each step counted and the
# crossing was behind in 17 s; dithering at its kerb, toward the road and back, added up to a crossing in 74 s.
ACROSS_DEG = 50.0
MAX_STEP_S = 1.0  # a gap in the poses longer than this counts as this long
# Projected this far past a crossing's far kerb, the user is taken to have crossed it whatever the walking said (no
# speed in the poses): by then the crossing has been told and the beacon has pointed back at its far kerb for as long.
PAST_FAR_KERB_M = 15.0


@dataclass
class CrossingLeg:
    near_waypoint: int
    near_m: float  # along the route
    far_m: float
    heading_deg: float  # across the road, near kerb to far
    walked_m: float = 0.0

    @property
    def crossed(self) -> bool:
        return self.walked_m >= CROSSED_SHARE * (self.far_m - self.near_m)


class CrossingProgress:
    """The route's crossings, in route order, and how far the user has walked over each."""

    def __init__(self, legs: list[CrossingLeg]) -> None:
        self.legs = sorted(legs, key=lambda leg: leg.near_m)
        self._last_ns: int | None = None

    def walk(self, along_m: float, reach_m: float, speed_mps: float, heading_deg: float, stamp_ns: int) -> None:
        """One pose: the walking it stands for counts toward the first crossing not yet crossed, once its near kerb
        is within `reach_m` along the route."""
        dt_s = 0.0 if self._last_ns is None else min(MAX_STEP_S, max(0.0, (stamp_ns - self._last_ns) / 1e9))
        self._last_ns = stamp_ns
        leg = self._next()
        if leg is not None and along_m >= leg.far_m + PAST_FAR_KERB_M:
            leg.walked_m = leg.far_m - leg.near_m
        elif leg is not None and along_m >= leg.near_m - reach_m:
            off_deg = abs(wrap_deg(heading_deg - leg.heading_deg))
            if off_deg <= ACROSS_DEG or off_deg >= 180.0 - ACROSS_DEG:
                leg.walked_m = max(0.0, leg.walked_m + speed_mps * math.cos(math.radians(off_deg)) * dt_s)

    def limit(self, along_m: float) -> float:
        """Progress along the route stops short of the far kerb of the first crossing not yet crossed."""
        leg = self._next()
        return along_m if leg is None else min(along_m, leg.far_m - 0.01)

    def holds(self, waypoint_index: int) -> bool:
        """The waypoint is the far kerb of the first crossing not yet crossed: neither reached nor passed."""
        leg = self._next()
        return leg is not None and waypoint_index == leg.near_waypoint + 1

    def _next(self) -> CrossingLeg | None:
        return next((leg for leg in self.legs if not leg.crossed), None)
