"""The depth pipeline on recorded stereo frames and IMU samples: grid, obstacles and free direction of every
frame, field by field, as the committed reference has them (README.md)."""

from __future__ import annotations

import json

import pytest

from tests.replay import harness

pytestmark = pytest.mark.unit


def test_depth_outputs_match_the_reference() -> None:
    outputs = harness.depth_outputs()
    assert len(outputs) >= 5
    failure = harness.check("depth outputs", harness.DEPTH_OUTPUTS, outputs, "frame", harness.DEPTH_SLACK)
    if failure:
        pytest.fail(failure, pytrace=False)


def test_the_slack_forgives_another_cpus_last_bits_but_no_change_of_behaviour() -> None:
    reference = harness.load(harness.DEPTH_OUTPUTS)
    other_cpu = json.loads(json.dumps(reference))
    other_cpu[3]["grid"]["ground"]["inliers"] += 4
    other_cpu[3]["grid"]["ground"]["pitch_deg"] += 0.015
    assert harness.check("depth", harness.DEPTH_OUTPUTS, other_cpu, "frame", harness.DEPTH_SLACK) is None
    changed = json.loads(json.dumps(reference))
    changed[2]["obstacles"]["obstacles"][0]["range_m"] += 0.05
    assert "range_m" in (harness.check("depth", harness.DEPTH_OUTPUTS, changed, "frame", harness.DEPTH_SLACK) or "")
    assert harness.check("depth", harness.DEPTH_OUTPUTS, other_cpu, "frame") is not None  # guidance's: exact
