"""Chatter at a crossing (issue 16 item 3): the depth pipeline on four stereo frames the simulator rendered as the
walker of crossing_car came up to the kerb of its marked crossing (data/kerb_frames.mcap: 1 s of IMU samples
before them, each frame's truth grid beside it). Nothing stood within 4 m; the road beyond the kerb, misread by
about 2 px of disparity, rose 0.3-0.8 m over the plane 2-3 m ahead in the last frame, and that one frame made two
"obstacle ahead" bins (83 and 39 points against a threshold of 31), each a beep in the closed loop."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.depth import service as depth_service
from services.depth.pipeline import Pipeline
from wayfinder.domain.polar_grid import is_frontal
from wayfinder.mcap_log import read

pytestmark = pytest.mark.unit

KERB_FRAMES = Path(__file__).parent / "data" / "kerb_frames.mcap"


def test_approaching_a_crossing_the_misread_road_beyond_the_kerb_makes_no_obstacle_ahead() -> None:
    pipeline = Pipeline(depth_service.pipeline_config(depth_service.Settings()))
    truth: set[tuple[int, int]] = set()
    false_bins: list[tuple[int, int, int]] = []
    frames = 0
    for rec in read(KERB_FRAMES):
        msg = rec.topic.msg.FromString(rec.payload)
        if rec.topic.name == "imu.sample":
            pipeline.imu(msg)
        elif rec.topic.name == "sim.truth.grid":
            truth = {(b.sector_index, b.range_index) for b in msg.bins}
        else:
            grid = pipeline.stereo(msg).grid
            frames += 1
            false_bins += [
                (frames, b.sector_index, b.range_index)
                for b in grid.bins
                if b.occupied and is_frontal(pipeline.layout, b.sector_index)
                if (b.sector_index, b.range_index) not in truth
            ]
    assert frames == 4
    assert false_bins == []
