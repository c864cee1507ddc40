"""The depth pipeline on recorded stereo frames and IMU samples: grid, obstacles and free direction of every
frame, field by field, as the committed reference has them (README.md)."""

from __future__ import annotations

import pytest

from tests.replay import harness

pytestmark = pytest.mark.unit


def test_depth_outputs_match_the_reference() -> None:
    outputs = harness.depth_outputs()
    assert len(outputs) >= 5
    failure = harness.check("depth outputs", harness.DEPTH_OUTPUTS, outputs, "frame")
    if failure:
        pytest.fail(failure, pytrace=False)
