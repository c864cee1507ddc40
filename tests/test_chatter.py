"""The evaluation's chatter counts (services/sim/chatter.py): false cues, false kerb cues, warnings over a clear
corridor, with crafted cues and truth."""

from __future__ import annotations

import pytest

from services.sim.chatter import Chatter, chatter_line, is_kerb_cue, is_sonar_cue
from services.sim.evaluation import Evaluation
from services.sim.truth import WALL_ID
from wayfinder.domain.polar_grid import GRID_6X2
from wayfinder.msgs import audio_pb2, truth_pb2

pytestmark = pytest.mark.unit

WALL = 7


def grid(*bins: tuple[int, int, float, int]) -> truth_pb2.TrueGrid:
    """(sector, band, nearest range m, object id) per bin."""
    g = truth_pb2.TrueGrid(layout=GRID_6X2.name)
    for s, b, r, obj in bins:
        g.bins.add(sector_index=s, range_index=b, nearest_range_m=r, object_ids=[obj])
    return g


def beep(azimuth_deg: float, distance_m: float, reason: str = "obstacle ahead") -> audio_pb2.Cue:
    return audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_BEEP,
        priority=audio_pb2.CUE_PRIORITY_WARNING,
        azimuth_deg=azimuth_deg,
        distance_m=distance_m,
        reason=f"{reason} {distance_m:.1f} m, range from camera",
    )


def walk(truths: list[truth_pb2.TrueGrid], clear: bool = False) -> Chatter:
    c = Chatter(GRID_6X2)
    for i, g in enumerate(truths):
        c.truth(g, i * 0.1, clear)
    return c


def test_a_cue_where_an_object_is_is_true_and_one_where_nothing_is_is_false():
    c = walk([grid((3, 0, 1.2, WALL))] * 5)  # sector 3 is 0..20 deg
    c.cue(beep(10.0, 1.3), 0.45)
    assert c.false == 0 and c.warned_objects == {WALL}
    c.cue(beep(-35.0, 1.3), 0.45)  # sector 1 (-50..-20): empty
    c.cue(beep(10.0, 0.5), 0.45)  # the object is 0.7 m beyond what the cue says: a near alarm for nothing
    assert c.false == 2
    r = c.report()
    assert (
        r["false_cues"] == 2 and r["scored"] == 3 and r["false_cues_per_minute"] == pytest.approx(2 / (0.4 / 60), 0.01)
    )


def test_each_false_cue_is_listed_with_the_nearest_true_thing_in_its_direction():
    c = walk([grid((3, 0, 1.2, WALL))] * 5)
    c.cue(beep(10.0, 0.5), 0.45)  # the wall is there, 0.7 m farther than said
    c.cue(beep(-35.0, 1.3), 0.45)  # nothing there at all
    assert c.report()["false_cue_list"] == [
        {"t_s": 0.5, "cue": "obstacle ahead 0.5 m, range from camera", "nearest_true_m": 1.2},
        {"t_s": 0.5, "cue": "obstacle ahead 1.3 m, range from camera", "nearest_true_m": None},
    ]


def test_the_neighbouring_sector_counts_only_near_the_shared_edge():
    c = walk([grid((4, 0, 1.5, WALL))])  # sector 4 is 20..50 deg
    c.cue(beep(15.0, 1.5), 0.0)  # 5 deg from the edge at 20: tolerated
    assert c.false == 0
    c.cue(beep(5.0, 1.5), 0.0)  # 15 deg from it: false
    assert c.false == 1


def test_truth_older_than_the_lag_does_not_excuse_a_cue():
    c = Chatter(GRID_6X2)
    c.truth(grid((3, 0, 1.0, WALL)), 0.0, False)
    c.truth(grid(), 0.3, False)
    c.cue(beep(10.0, 1.0), 0.4)  # the object was there 0.4 s ago: within the lag
    assert c.false == 0
    c.truth(grid(), 0.7, False)
    c.cue(beep(10.0, 1.0), 0.7)  # gone 0.7 s ago
    assert c.false == 1


def test_a_cue_heard_before_the_first_truth_is_judged_by_that_truth():
    # crossing_car, crowded_walkway: "obstacle left 1.7 m, range from sonar" at 0.0 s, before the simulator's first
    # truth tick, was judged against no truth at all: false whatever was there.
    c = Chatter(GRID_6X2)
    c.cue(beep(10.0, 1.3), 0.0)
    c.cue(beep(-35.0, 1.3), 0.0)
    assert c.warnings == 0 and c.false == 0
    c.truth(grid((3, 0, 1.2, WALL)), 0.0, False)
    assert c.warnings == 2 and c.false == 1 and c.warned_objects == {WALL}


def test_cues_outside_the_grid_are_unscored():
    c = walk([grid()])
    c.cue(beep(80.0, 1.0), 0.0)
    c.cue(beep(0.0, 9.0), 0.0)
    assert c.false == 0 and c.unscored == 2 and c.scored == 0


def test_kerb_cues_are_judged_by_the_ground_probe_not_the_grid():
    kerb = beep(0.0, 1.8, "kerb ahead")
    spoken = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_SPEECH,
        priority=audio_pb2.CUE_PRIORITY_URGENT,
        text="urgent kerb ahead",
        reason="x",
        distance_m=1.8,
    )
    assert is_kerb_cue(kerb) and is_kerb_cue(spoken) and not is_kerb_cue(beep(0.0, 1.0))
    assert is_kerb_cue(beep(0.0, 1.0, "drop-off ahead"))
    c = walk([grid((3, 0, 1.0, WALL))])
    c.cue(kerb, 0.0, level_change=True)
    c.cue(kerb, 0.0, level_change=False)
    c.cue(spoken, 0.0, level_change=False)
    r = c.report()
    assert r["kerb_cues"] == 3 and r["false_kerb_cues"] == 2 and r["false_kerb_cues_spoken"] == 1
    assert r["false_cues"] == 2


def test_a_sonar_cue_at_the_grids_edge_is_judged_by_the_beams_true_echo_where_the_grid_has_nothing():
    sonar = beep(60.0, 0.8, "obstacle right")
    sonar.reason = "obstacle right 0.8 m, range from sonar"
    assert is_sonar_cue(sonar) and not is_sonar_cue(beep(60.0, 0.8))
    c = walk([grid()])
    c.cue(sonar, 0.0, echo_m=0.72)  # a facade 0.7 m right, echoing at 70 degrees: beyond the grid's 60
    assert c.false == 0 and c.report()["sonar_cues_true_by_echo_beyond_grid"] == 1
    c.cue(sonar, 0.0, echo_m=2.0)  # the beam's nearest echo is 2 m: nothing at 0.8
    c.cue(sonar, 0.0, echo_m=None)  # not probed: the grid alone judges
    assert c.false == 2


def test_warnings_per_minute_over_the_clear_corridor_only():
    c = Chatter(GRID_6X2)
    for i in range(601):  # 60 s clear, at 10 Hz
        c.truth(grid(), i * 0.1, True)
        if i % 20 == 10:
            c.cue(beep(0.0, 1.0), i * 0.1)  # 30 warnings in the clear minute
    for i in range(601, 1202):  # 60 s with something in the corridor
        c.truth(grid((3, 0, 1.0, WALL)), i * 0.1, False)
        if i % 10 == 5:
            c.cue(beep(10.0, 1.0), i * 0.1)
    r = c.report()
    assert r["clear_corridor_s"] == pytest.approx(60.0, abs=0.2)
    assert r["clear_corridor_warnings"] == 30
    assert r["warnings_per_minute_clear"] == pytest.approx(30.0, abs=0.2)


def test_warnings_per_minute_where_nothing_is_within_2_m_of_the_corridor_either():
    """Issue 16's measure: a wall 1.2 m beside the walk leaves the corridor clear, but its lateral beeps are true;
    where nothing lies within 2 m of the corridor, every warning is for nothing."""
    c = Chatter(GRID_6X2)
    for i in range(601):  # 60 s beside a wall (clear, not open), then 60 s in the open
        c.truth(grid((5, 0, 1.2, WALL)), i * 0.1, True, False)
        if i % 30 == 15:
            c.cue(beep(45.0, 1.2), i * 0.1)  # 20 lateral beeps for the wall
    for i in range(601, 1202):
        c.truth(grid(), i * 0.1, True, True)
        if i % 60 == 30:
            c.cue(beep(0.0, 1.0), i * 0.1)  # 10 warnings for nothing
    r = c.report()
    assert r["clear_corridor_warnings"] == 30 and r["open_warnings"] == 10
    assert r["open_s"] == pytest.approx(60.0, abs=0.2)
    assert r["warnings_per_minute_open"] == pytest.approx(10.0, abs=0.2)
    assert "10.0 over 60 s with nothing within 2 m of it" in chatter_line(r)


def test_path_recall_counts_objects_in_the_frontal_near_zone_a_true_cue_pointed_at():
    c = walk([grid((2, 0, 1.0, 1), (3, 0, 1.5, 2), (5, 0, 1.0, 3))])  # 1 and 2 in the path, 3 lateral
    c.cue(beep(-15.0, 1.0), 0.0)  # sector 2, 15 deg from the edge with sector 3
    r = c.report()
    assert r["path_objects"] == 2 and r["path_objects_warned"] == 1 and r["path_recall"] == 0.5
    assert r["objects_warned"] == 1  # object 1 (sector 2): sector 3 lies 15 deg off, past the bearing tolerance


def test_objects_warned_counts_obstacles_a_true_cue_was_about_walls_aside():
    c = walk([grid((5, 0, 1.2, WALL_ID), (5, 0, 1.0, 3), (0, 0, 1.0, 4))])  # 4: never warned of
    c.cue(beep(45.0, 1.2), 0.0)
    assert c.report()["objects_warned"] == 1


def test_a_notice_with_no_place_is_no_warning_about_a_place():
    lost = audio_pb2.Cue(
        kind=audio_pb2.CUE_KIND_SPEECH,
        priority=audio_pb2.CUE_PRIORITY_URGENT,
        text="all obstacle sensors lost, stop and use your cane",
        reason="depth down, sonar down",
    )
    c = walk([grid()], clear=True)
    c.cue(lost, 0.0)
    r = c.report()
    assert r["false_cues"] == 0 and r["placeless_notices"] == 1 and r["clear_corridor_warnings"] == 0
    e = Evaluation(100.0, GRID_6X2)
    e.cue(lost, 0.0, None)
    e.truth_frame(grid(), 0.1)
    assert e.cue_table.warned.sum() == 0  # it used to hold the frontal near bin (azimuth 0, 0 m) for a second


def test_the_cue_table_leaves_kerb_cues_to_the_ground_probe_and_a_newer_warning_ends_an_older_one():
    e = Evaluation(100.0, GRID_6X2)
    e.cue(beep(0.0, 1.6, "kerb ahead"), 0.0, None)  # a kerb is no object of the truth grid: it was always "false"
    e.truth_frame(grid(), 0.1)
    assert e.cue_table.warned.sum() == 0
    e.cue(beep(10.0, 2.3), 0.2, None)  # a pole at 2.3 m ...
    e.truth_frame(grid((3, 1, 2.3, WALL)), 0.3)
    e.cue(beep(10.0, 1.8), 0.8, None)  # ... now within 2 m: the user's picture of that sector is the new beep
    e.truth_frame(grid((3, 0, 1.8, WALL)), 0.9)
    assert e.cue_table.warned[3, 1] == 1 and e.cue_table.warned[3, 0] == 1
    assert e.cue_table.hit[3, 1] == 1  # no false 2-4 m frame after the walker came within 2 m
