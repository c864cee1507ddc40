"""The polar cumulative grids of seed 002: sectors of azimuth times bands of range ahead of the camera, and the
rule that picks which occupied bins to tell the user about.

Azimuths are degrees positive to the right of forward (the seed's tables put negative angles on the
right; its layouts are mirrored into this convention). Both layouts cover -60..60 degrees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np


@dataclass(frozen=True)
class Layout:
    name: str
    sector_edges_deg: tuple[float, ...]
    range_edges_m: tuple[float, ...]

    @property
    def sectors(self) -> int:
        return len(self.sector_edges_deg) - 1

    @property
    def ranges(self) -> int:
        return len(self.range_edges_m) - 1

    def bin_of(self, azimuth_deg: np.ndarray, range_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Sector and range index of each point; -1 where a point lies outside the grid.

        Edges belong to the bin on their right (upper) side, the last edge to the last bin; floor, not
        truncation, so points just outside the field of view never land in an edge sector.
        """
        az = np.asarray(azimuth_deg, dtype=float)
        rg = np.asarray(range_m, dtype=float)
        sector = np.searchsorted(self.sector_edges_deg, az, side="right") - 1
        sector = np.where(az == self.sector_edges_deg[-1], self.sectors - 1, sector)
        band = np.searchsorted(self.range_edges_m, rg, side="right") - 1
        band = np.where(rg == self.range_edges_m[-1], self.ranges - 1, band)
        outside = (sector < 0) | (sector >= self.sectors) | (band < 0) | (band >= self.ranges)
        return np.where(outside, -1, sector), np.where(outside, -1, band)


# Seed 002 Fig. 2 / Table 1: four 30-degree sectors, three bands to 4.5 m.
GRID_4X3 = Layout("seed002_4x3", (-60.0, -30.0, 0.0, 30.0, 60.0), (0.0, 1.5, 3.0, 4.5))
# Seed 002 Fig. 11 / Table 6: the redesign users asked for, narrower frontal sectors, two 2 m bands.
GRID_6X2 = Layout("seed002_6x2", (-60.0, -50.0, -20.0, 0.0, 20.0, 50.0, 60.0), (0.0, 2.0, 4.0))
LAYOUTS = {layout.name: layout for layout in (GRID_4X3, GRID_6X2)}
LayoutName = Literal["seed002_4x3", "seed002_6x2"]  # for settings; a test keeps it equal to LAYOUTS


def is_frontal(layout: Layout, sector: int) -> bool:
    """A sector with an edge straight ahead."""
    return 0.0 in (layout.sector_edges_deg[sector], layout.sector_edges_deg[sector + 1])


def sector_centres_deg(layout: Layout) -> np.ndarray:
    edges = np.array(layout.sector_edges_deg)
    return (edges[:-1] + edges[1:]) / 2


def bins_to_announce(occupied: np.ndarray, layout: Layout) -> list[tuple[int, int]]:
    """(sector, band) of the bins to tell the user about, given the (sectors, bands) occupancy.

    Seed 002 §5 and its three examples: the closest band first; within it the most frontal sector; two sectors
    equally frontal on either side both (one beep per ear), so the user does not swerve from one into the other.
    """
    bands = np.flatnonzero(occupied.any(axis=0))
    if len(bands) == 0:
        return []
    band = int(bands[0])
    sectors = np.flatnonzero(occupied[:, band])
    centres = np.abs(sector_centres_deg(layout))
    best = centres[sectors].min()
    return [(int(s), band) for s in sectors if np.isclose(centres[s], best)]
