"""A synthetic city for routing benchmarks, written as a real .osm.pbf (pyosmium) so it goes through the same
map build: an n x n grid of intersections about 80 m apart (jittered), one bent geometry node per block side,
streets split into ways of 2-8 blocks with a mix of residential, tertiary and secondary roads, sidewalks, speeds,
pedestrian streets, steps and diagonal footpaths, 5 % of block sides missing (detours), and signalised or
uncontrolled crossing nodes at a fifth of the intersections. n = 316 gives about 100k vertices."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import osmium

BLOCK_M = 80.0
LAT0, LON0 = 48.85, 2.35
ROAD_TAGS = (
    ({"highway": "residential", "maxspeed": "30"}, 0.35),
    ({"highway": "residential", "maxspeed": "50", "sidewalk": "both"}, 0.3),
    ({"highway": "tertiary", "maxspeed": "50", "lanes": "2", "sidewalk": "both", "lit": "yes"}, 0.15),
    ({"highway": "secondary", "maxspeed": "50", "lanes": "4"}, 0.08),
    ({"highway": "pedestrian", "surface": "paving_stones"}, 0.06),
    ({"highway": "footway", "surface": "gravel", "lit": "no"}, 0.05),
    ({"highway": "steps", "step_count": "20"}, 0.01),
)
CROSSING_TAGS = (
    {"highway": "crossing", "crossing": "traffic_signals", "traffic_signals:sound": "yes"},
    {"highway": "crossing", "crossing": "traffic_signals"},
    {"highway": "crossing", "crossing": "uncontrolled"},
)


def write_grid(path: Path, n: int = 316, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    m_lat = math.radians(1) * 6_371_008.8
    m_lon = m_lat * math.cos(math.radians(LAT0))
    xy = np.stack(np.meshgrid(np.arange(n), np.arange(n), indexing="ij"), -1) * BLOCK_M
    xy = xy + rng.uniform(-8, 8, xy.shape)
    writer = osmium.SimpleWriter(str(path), overwrite=True)
    for i in range(n):
        for j in range(n):
            r = rng.random()
            tags = CROSSING_TAGS[int(r * 15)] if r < 0.2 else {}
            writer.add_node(
                osmium.osm.mutable.Node(
                    id=1 + i * n + j, tags=tags, location=(LON0 + xy[i, j, 0] / m_lon, LAT0 + xy[i, j, 1] / m_lat)
                )
            )
    next_node, next_way = n * n + 1, 1
    kinds = [tags for tags, _ in ROAD_TAGS]
    weights = np.array([w for _, w in ROAD_TAGS]) / sum(w for _, w in ROAD_TAGS)
    missing = rng.random((2, n, n - 1)) < 0.05  # block sides with no way: detours
    for axis in (0, 1):
        for line in range(n):
            corners = [1 + (k * n + line if axis == 0 else line * n + k) for k in range(n)]
            k = 0
            while k < n - 1:
                if missing[axis, line, k]:
                    k += 1
                    continue
                refs, end, stop = [corners[k]], k, min(k + int(rng.integers(2, 9)), n - 1)
                while end < stop and not missing[axis, line, end]:
                    a = xy[(end, line) if axis == 0 else (line, end)]
                    b = xy[(end + 1, line) if axis == 0 else (line, end + 1)]
                    mid = (a + b) / 2 + rng.uniform(-4, 4, 2)
                    writer.add_node(
                        osmium.osm.mutable.Node(id=next_node, location=(LON0 + mid[0] / m_lon, LAT0 + mid[1] / m_lat))
                    )
                    refs += [next_node, corners[end + 1]]
                    next_node, end = next_node + 1, end + 1
                tags = kinds[rng.choice(len(kinds), p=weights)]
                writer.add_way(osmium.osm.mutable.Way(id=next_way, nodes=refs, tags=tags))
                next_way, k = next_way + 1, end
    for _ in range(n * n // 30):  # diagonal footpaths across blocks
        i, j = rng.integers(0, n - 1, 2)
        writer.add_way(
            osmium.osm.mutable.Way(
                id=next_way, nodes=[1 + i * n + j, 1 + (i + 1) * n + j + 1], tags={"highway": "footway"}
            )
        )
        next_way += 1
    writer.close()
    return path
