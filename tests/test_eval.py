"""`wayfinder eval` end to end: the stack with the simulator, a short walk, the report from the truth."""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest
import yaml

from tests.helpers import WAYFINDER, needs_shared
from wayfinder.settings import REPO_ROOT

pytestmark = [pytest.mark.e2e, needs_shared("osm/monaco.osm.pbf")]

EVAL_TIMEOUT_S = 300  # over pyproject's 120 s per test: the test's own timeout mark is above it
SHORT_WALK = {
    "name": "short_walk",
    "description": "15 m of the straight sidewalk with a pole and a head-height sign.",
    "start": {"lat": 43.7416925, "lon": 7.4281807},
    "destination": {"lat": 43.7418, "lon": 7.42828},
    "duration_s": 40,
    "obstacles": [
        {"kind": "pole", "along_m": 5, "offset_m": 0.1},
        {"kind": "sign_board", "along_m": 10, "offset_m": 0.0},
    ],
}


@pytest.mark.timeout(EVAL_TIMEOUT_S + 60)  # past the subprocess's own limit, so that one reports the overrun
def test_eval_reports_every_item_from_the_truth(tmp_path: Path):
    scenario = tmp_path / "short_walk.yaml"
    scenario.write_text(yaml.safe_dump(SHORT_WALK))
    out = tmp_path / "report.json"
    # Seed 000's path chooses the free direction here, so its worker runs in the real service too.
    env = {**os.environ, "WF_DEPTH_FREE_DIRECTION": "disparity"}
    result = subprocess.run(
        [*WAYFINDER, "eval", str(scenario), "--speed", "1", "-o", str(out)],
        cwd=REPO_ROOT,
        capture_output=True,
        text=True,
        timeout=EVAL_TIMEOUT_S,
        env=env,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    report = json.loads(out.read_text())["scenarios"]["short_walk"]
    for key in (
        "arrived",
        "time_s",
        "path_length_m",
        "route_length_m",
        "collisions",
        "falls",
        "pedestrian_surface_share",
        "warnings_per_minute",
        "warnings_vs_truth",
        "cue_latency_ms",
    ):
        assert key in report, key
    assert report["arrived"] and 10 < report["route_length_m"] < 25
    # The whole loop: guidance warns of the pole and the head-height sign ahead. (Whether the walker then clears
    # both is the closed-loop evaluation's to report, bench/results/eval.json.)
    assert report["falls"] == 0 and report["cane_contacts"] >= 1
    assert report["cues"].get("beep", 0) > 0 and report["cues"].get("speech", 0) > 0
    table = report["warnings_vs_truth"]
    assert table["layout"] == "seed002_6x2" and len(table["bins"]) == 6 and table["frames"] > 50
    frontal = table["bins"][3]
    assert frontal["truth_share"][0] > 0 and frontal["recall"][0] > 0.5
    assert report["frontal_within_2m"]["frames"] > 50 and report["frontal_within_2m"]["object_frames"] > 0
    assert "short_walk" in result.stdout and "arrived" in result.stdout
