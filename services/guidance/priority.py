"""What to tell first.

Beeps follow seed 002 §5 over the polar grid, whatever the class: only the closest band; in it the most frontal
sector; two sectors equally frontal on either side both, one beep per ear (wayfinder/domain/polar_grid.py's
`bins_to_announce`, which depth uses for its grid too).
Speech follows seed 004's Table 2 across classes: urgent vehicle, urgent bicycle, normal vehicle, urgent people,
urgent obstruction, normal bicycle, normal people, normal obstruction; head-level obstacles and drop-offs or
kerbs rank as urgent obstructions even before they are urgent (a cane misses the one and finds the other too
late). Within a rank seed 002's order breaks the tie: nearer first, then more frontal.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from services.guidance.fusion import Hazard
from wayfinder.domain.polar_grid import Layout, bins_to_announce

# Seed 004 Table 2: (family, urgent) -> order of relevance, 1 first.
SPEECH_RANK = {
    ("vehicle", True): 1,
    ("bicycle", True): 2,
    ("vehicle", False): 3,
    ("person", True): 4,
    ("obstruction", True): 5,
    ("bicycle", False): 6,
    ("person", False): 7,
    ("obstruction", False): 8,
}

Bin = tuple[int, int]  # (sector index, band index) of a polar grid layout


def rank(h: Hazard) -> int:
    urgent = h.urgent or (h.family == "obstruction" and (h.head_level or h.drop))
    return SPEECH_RANK[(h.family, urgent)]


def speech_order(hazards: Iterable[Hazard]) -> list[Hazard]:
    return sorted(hazards, key=lambda h: (rank(h), h.range_m, abs(h.bearing_deg), h.track_id))


@dataclass(frozen=True)
class BeepTarget:
    sector: int
    band: int
    hazard: Hazard  # the one the beep is about: an urgent one first, else the nearest in the bin


def beep_targets(placed: Sequence[tuple[Hazard, Bin | None]], layout: Layout) -> list[BeepTarget]:
    """Seed 002's choice among the hazards placed in grid bins (None: outside the grid, never beeped)."""
    occupied = np.zeros((layout.sectors, layout.ranges), bool)
    in_bin: dict[Bin, list[Hazard]] = {}
    for h, b in placed:
        if b is not None:
            occupied[b] = True
            in_bin.setdefault(b, []).append(h)
    return [
        BeepTarget(s, b, min(in_bin[(s, b)], key=lambda h: (not h.urgent, h.range_m)))
        for s, b in sorted(bins_to_announce(occupied, layout))
    ]
