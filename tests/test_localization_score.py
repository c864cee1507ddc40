"""The localization score: errors against the truth nearest each estimate's stamp, split by activity, and the
share within twice the stated accuracy."""

from __future__ import annotations

import pytest

from services.sim.localization_score import MATCH_NS, LocalizationScore, TrueState, summary_line

pytestmark = pytest.mark.unit
MS = 1_000_000


def walk_north(score: LocalizationScore, seconds: float, turn_dps: float = 0.0) -> None:
    for i in range(round(seconds * 100)):
        score.truth(i * 10 * MS, TrueState(0.0, i * 0.01, (turn_dps * i / 100) % 360, turn_dps, 1.0))


def test_heading_errors_are_taken_against_the_truth_at_the_estimates_stamp_across_north():
    score = LocalizationScore()
    walk_north(score, 2.0, turn_dps=-30.0)  # from 0 through 330 deg
    score.heading(1000 * MS, 330.0 + 4.0, 2.0)  # truth at 1 s: 330
    score.heading(100 * MS, 357.0 + 5.0, 2.0)  # truth 357, estimate 2 (across north): 5 off, beyond 2 sigma
    report = score.report()["heading_deg"]
    assert report["all"]["samples"] == 2
    assert report["all"]["max"] == pytest.approx(5.0, abs=1e-6)
    assert report["all"]["within_2_stated"] == 0.5
    assert report["turning"]["samples"] == 2 and report["walking"]["samples"] == 0


def test_activities_and_estimates_without_truth():
    score = LocalizationScore()
    for i in range(100):
        speed = 1.0 if i < 50 else 0.0
        score.truth(i * 10 * MS, TrueState(0.0, 0.0, 90.0, 0.0, speed))
    score.heading(100 * MS, 91.0, 1.0)
    score.heading(900 * MS, 93.0, 1.0)
    score.heading(990 * MS + MATCH_NS + MS, 90.0, 1.0)  # past the truth kept: not scored
    report = score.report()
    assert report["unmatched"] == 1
    assert report["heading_deg"]["walking"]["p50"] == 1.0 and report["heading_deg"]["standing"]["p50"] == 3.0
    assert report["heading_deg"]["moving"]["samples"] == 1


def test_position_and_speed_error_and_honesty():
    score = LocalizationScore()
    walk_north(score, 1.0)
    score.position(500 * MS, 3.0, 0.5 + 4.0, 2.5, 1.3)  # 5 m off, stated 2.5: within twice; 0.3 m/s fast
    score.position(600 * MS, 0.0, 0.6 + 6.0, 2.5, 0.9)  # 6 m off: not; 0.1 m/s slow
    report = score.report()
    p, v = report["position_m"], report["speed_mps"]
    assert (p["samples"], p["max"], p["within_2_stated"]) == (2, 6.0, 0.5)
    assert (v["samples"], v["max"], v["bias"]) == (2, 0.3, 0.1)


def test_the_evaluation_table_has_a_localization_line():
    score = LocalizationScore()
    walk_north(score, 1.0)
    score.heading(500 * MS, 3.0, 2.0)
    score.position(500 * MS, 0.0, 0.5, 2.5, 1.2)
    line = summary_line({"localization_vs_truth": score.report(), "real_time_factor": 0.41})
    assert line == (
        "heading moving p50 3.0, p95 3.0 deg, 100% within 2x stated; position p50 0.0, p95 0.0 m, 100% within 2x"
        " stated; speed p50 0.20, p95 0.20 m/s; simulator at 0.41x real time"
    )
