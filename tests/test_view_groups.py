"""Compact groups standing across the camera's view (services/detection/view_groups.py), from a disparity image:
people are found at their range and bearing; walls along the walk, posts and things cut by the view's edge are not
(a street that climbs is tested on the simulator's walk, tests/test_detection_sim.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from services.detection.view_groups import ViewConfig, groups_in_view, view_bounds
from tests.test_corridor import PLANE, H, K, W, disparity_of

pytestmark = pytest.mark.unit

C = ViewConfig()


def groups(disp: np.ndarray):
    x0, y0, x1, y1 = bounds = view_bounds(K, W, H, PLANE, C)
    return groups_in_view(disp[y0:y1, x0:x1], bounds, K, PLANE, C)


def person(right_m: float, forward_m: float) -> tuple[float, float, float, float]:
    return (right_m, forward_m, 0.5, 1.75)


def test_people_across_the_view_are_found_nearest_first_and_the_ground_is_not():
    assert groups(disparity_of([])) == []
    found = groups(disparity_of([person(1.5, 6.0), person(-1.2, 4.0)]))
    assert len(found) == 2
    for g, (right, forward) in zip(found, [(-1.2, 4.0), (1.5, 6.0)], strict=True):
        assert g.range_m == pytest.approx(math.hypot(right, forward), abs=0.3)
        assert g.bearing_deg == pytest.approx(math.degrees(math.atan2(right, forward)), abs=2.0)


def test_a_wall_along_the_walk_is_no_group_a_person_walking_beside_it_is():
    wall = [(2.2, 4.5 + 0.1 * i, 0.12, 2.5) for i in range(55)]  # a facade 2.2 m to the right, 4.5-10 m ahead
    assert groups(disparity_of(wall)) == []
    (g,) = groups(disparity_of([*wall, person(1.0, 6.0)]))
    assert g.range_m == pytest.approx(math.hypot(1.0, 6.0), abs=0.3)


def test_a_post_and_a_person_cut_by_the_views_edge_are_no_groups():
    assert groups(disparity_of([(0.5, 4.0, 0.2, 3.0)])) == []
    edge_m = 5.0 * (W - 1 - K.cx) / K.fx  # the right edge's column, 5 m ahead
    assert groups(disparity_of([person(edge_m, 5.0)])) == []
