"""Which obstacle to tell the user about (seed 002 §5 and its three examples): the closest depth band
first; within it the most frontal sector; two sectors equally frontal on either side both (one beep
per ear), so the user does not swerve from one into the other."""

from __future__ import annotations

import numpy as np

from wayfinder.polar_grid import Layout


def sector_centres_deg(layout: Layout) -> np.ndarray:
    edges = np.array(layout.sector_edges_deg)
    return (edges[:-1] + edges[1:]) / 2


def announce(occupied: np.ndarray, layout: Layout) -> list[tuple[int, int]]:
    """(sector, band) of the bins to announce, given the (sectors, bands) occupancy."""
    bands = np.flatnonzero(occupied.any(axis=0))
    if len(bands) == 0:
        return []
    band = int(bands[0])
    sectors = np.flatnonzero(occupied[:, band])
    centres = np.abs(sector_centres_deg(layout))
    best = centres[sectors].min()
    return [(int(s), band) for s in sectors if np.isclose(centres[s], best)]
