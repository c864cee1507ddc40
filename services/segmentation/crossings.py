"""Zebra crossings found on the road by their stripes (classical; CamVid and the simulator label them road).

Markings are pixels much brighter than the asphalt around them (a white top-hat on the grey image) inside the
road mask closed (holes filled where the network labelled a bar or its edge otherwise; the pavement beside the
road, brighter than asphalt too, stays out). An opening then removes thin paint: lane and
edge lines, hatching, parking-bay lines, and the side lines that join a zebra's bars. What remains are blobs, each
with its second moments (as a uniform rectangle: its extent in any direction). A zebra is a row of like bars as
wide as the gaps between them, in any orientation and foreshortening: seen from a car the bars lie side by side
across the image, seen by a walker crossing they are stacked up it. So two blobs are neighbours when, along the
line joining their centres, the gap between them is MIN_GAP..MAX_GAP of their extent on that line, and their
extents (along and across that line) agree within EXTENT_RATIO. Lane dashes (gaps twice their length and more),
a stop line (one blob) and bay lines (opened away) do not chain. MIN_STRIPES blobs chained into a group are a
crossing: the group's convex hull within the closed road.
"""

from __future__ import annotations

import cv2
import numpy as np

TOPHAT_PX = 41  # wider than the widest bar near the feet at 320x240
BRIGHT_OVER_ASPHALT = 40  # grey levels a marking stands out over its surroundings
ROAD_CLOSE_PX = 9
THIN_PAINT_PX = 4  # the opening's size: paint narrower than this goes
MIN_AREA_PX = 40
MIN_GAP, MAX_GAP = 0.4, 1.6  # the gap between neighbouring bars over their extent on the line joining them
EXTENT_RATIO = 1.7  # neighbouring bars' extents agree within this factor
GROW_ALONG_RATIO = 3.0
MIN_FILL = 0.4  # share of a crossing's hull that is bar (a zebra's is about half; 0.3 let two lanes of CamVid through)
MIN_STRIPES = 3


def bright_markings(bgr: np.ndarray, road: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(broad bright markings on the road, the closed road mask), HxW bool."""
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    tophat = cv2.morphologyEx(grey, cv2.MORPH_TOPHAT, cv2.getStructuringElement(cv2.MORPH_RECT, (TOPHAT_PX,) * 2))
    close = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (ROAD_CLOSE_PX,) * 2)
    near_road = cv2.morphologyEx(road.astype(np.uint8), cv2.MORPH_CLOSE, close) > 0
    bright = ((tophat > BRIGHT_OVER_ASPHALT) & near_road).astype(np.uint8)
    thin = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (THIN_PAINT_PX,) * 2)
    return cv2.morphologyEx(bright, cv2.MORPH_OPEN, thin) > 0, near_road


def blobs(bright: np.ndarray) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Component image and, per component of at least MIN_AREA_PX, its label, centre (x, y) and covariance."""
    n, components, stats, centres = cv2.connectedComponentsWithStats(bright.astype(np.uint8), connectivity=8)
    ys, xs = np.nonzero(components)
    lab = components[ys, xs]
    count = np.maximum(np.bincount(lab, minlength=n), 1)

    def mean(v: np.ndarray) -> np.ndarray:
        return np.bincount(lab, v, minlength=n) / count

    dx, dy = xs - centres[lab, 0], ys - centres[lab, 1]
    cov = np.stack([mean(dx * dx), mean(dx * dy), mean(dx * dy), mean(dy * dy)], axis=1).reshape(n, 2, 2)
    keep = (np.arange(n) > 0) & (stats[:, cv2.CC_STAT_AREA] >= MIN_AREA_PX)
    return components, {"label": np.nonzero(keep)[0], "centre": centres[keep], "cov": cov[keep]}


def extent(cov: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """A uniform blob's extent along unit directions (k x 2), from its covariances (k x 2 x 2)."""
    return np.sqrt(12 * np.einsum("kd,kde,ke->k", direction, cov, direction))


def neighbour_pairs(b: dict[str, np.ndarray], along_ratio: float = EXTENT_RATIO) -> np.ndarray:
    """k x 2 indices of the blob pairs that neighbour as a zebra's bars do."""
    i, j = np.triu_indices(len(b["label"]), k=1)
    d = b["centre"][j] - b["centre"][i]
    dist = np.maximum(np.linalg.norm(d, axis=1), 1e-9)
    u = d / dist[:, None]
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    along_i, along_j = extent(b["cov"][i], u), extent(b["cov"][j], u)
    across_i, across_j = extent(b["cov"][i], v), extent(b["cov"][j], v)
    along = 0.5 * (along_i + along_j)
    gap = dist - along

    def alike(a: np.ndarray, c: np.ndarray, ratio: float) -> np.ndarray:
        return np.maximum(a, c) <= ratio * np.maximum(np.minimum(a, c), 1e-9)

    ok = (gap >= MIN_GAP * along) & (gap <= MAX_GAP * along)
    ok &= alike(along_i, along_j, along_ratio) & alike(across_i, across_j, EXTENT_RATIO)
    return np.stack([i[ok], j[ok]], axis=1)


def crossing_mask(bgr: np.ndarray, road: np.ndarray) -> np.ndarray:
    """HxW bool: the zebra crossings on the road mask of the frame."""
    bright, near_road = bright_markings(bgr, road)
    components, b = blobs(bright)
    n = len(b["label"])
    parent = list(range(n))  # union-find over neighbouring bars

    def root(k: int) -> int:
        while parent[k] != k:
            parent[k] = parent[parent[k]]
            k = parent[k]
        return k

    for i, j in neighbour_pairs(b):
        parent[root(int(i))] = root(int(j))
    groups: dict[int, set[int]] = {}
    for k in range(n):
        groups.setdefault(root(k), set()).add(k)
    crossings = [g for g in groups.values() if len(g) >= MIN_STRIPES]
    loose = neighbour_pairs(b, GROW_ALONG_RATIO)
    for group in crossings:
        while True:
            joining = {int(j) for i, j in loose if i in group and j not in group}
            joining |= {int(i) for i, j in loose if j in group and i not in group}
            if not joining:
                break
            group |= joining
    mask = np.zeros(road.shape, bool)
    for group in crossings:
        ys, xs = np.nonzero(np.isin(components, b["label"][sorted(group)]))
        hull = np.zeros(road.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(np.stack([xs, ys], axis=1).astype(np.int32)), 1)
        inside = (hull > 0) & near_road
        if bright[inside].mean() >= MIN_FILL:
            mask |= inside
    return mask
