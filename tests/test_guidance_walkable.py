"""Guidance with segmentation's walkable area (issue 18 item 4): "road ahead" before the walker steps off the
sidewalk where no crossing is, and the beacon bent onto the sidewalk when the route line points onto the road."""

from __future__ import annotations

import pytest

from services.guidance.decide import Guidance
from tests.test_guidance_movers import CROSSING
from tests.test_guidance_rules import obstacle, obstacles, route_state, sonar
from wayfinder.msgs import audio_pb2, perception_pb2

pytestmark = pytest.mark.unit

S, MS = 1_000_000_000, 1_000_000


def area(road_ahead_m: float = 0.0, correction_deg: float = 0.0, **fields: object) -> perception_pb2.WalkableArea:
    msg = perception_pb2.WalkableArea(
        on_pedestrian_surface=True, road_ahead_range_m=road_ahead_m, correction_bearing_deg=correction_deg
    )
    for k, v in fields.items():
        setattr(msg, k, v)
    msg.header.valid = True
    return msg


def run(g: Guidance, seconds: float, walkable, state=None, start_s: float = 0.0) -> list[tuple[float, audio_pb2.Cue]]:
    """Ticks at 50 Hz; segmentation's areas from `walkable(t_s)` (None: none sent) at 10 Hz, routing's states at
    5 Hz (`state(t_s)`, default: on the route, the next waypoint 30 deg right)."""
    cues = []
    for k in range(int(seconds * 50)):
        t_s = start_s + k / 50
        t = round(t_s * S)
        if k % 5 == 0 and (msg := walkable(t_s)) is not None:
            g.on_walkable(msg, t)
        if k % 10 == 0:
            s = state(t_s) if state is not None else route_state()
            s.header.stamp_ns = t
            g.on_routing_state(s, t)
        cues += [(t_s, c) for c in g.tick(t)]
    return cues


def said(cues) -> list[tuple[float, str, int]]:
    return [(t, c.text, c.priority) for t, c in cues if c.kind == audio_pb2.CUE_KIND_SPEECH]


def approach(t_s: float, from_m: float = 6.0) -> perception_pb2.WalkableArea:
    """The walker at 1 m/s toward a kerb with the road beyond it, no crossing."""
    return area(road_ahead_m=max(from_m - t_s, 0.3))


def test_road_ahead_is_said_once_3_m_before_the_kerb_and_again_only_at_another_road():
    g = Guidance()
    road = [(t, text, prio) for t, text, prio in said(run(g, 6.0, approach)) if "road" in text]
    assert len(road) == 1, road
    t, text, prio = road[0]
    assert text == "road ahead, 3 metres" and prio == audio_pb2.CUE_PRIORITY_WARNING
    assert 2.9 <= t <= 3.2
    # The walker turned away along the sidewalk: no road for 6 s, then another one ahead.
    again = said(run(g, 6.0, lambda t: area(), start_s=6.0)) + said(
        run(g, 6.0, lambda t: approach(t - 12.0), start_s=12.0)
    )
    assert [text for _, text, _ in again if "road" in text] == ["road ahead, 3 metres"]


def test_road_seen_first_within_1_5_m_is_urgent():
    road = [(text, prio) for _, text, prio in said(run(Guidance(), 2.0, lambda t: area(1.2))) if "road" in text]
    assert road == [("urgent: road ahead", audio_pb2.CUE_PRIORITY_URGENT)]


def test_no_road_ahead_at_a_zebra_in_view_at_a_crossing_the_route_knows_or_off_the_sidewalk():
    zebra = lambda t: area(max(6.0 - t, 0.3), crossing_in_view=True, crossing_range_m=max(6.0 - t, 0.3))  # noqa: E731
    at_crossing = lambda t: route_state(next_instruction=CROSSING, distance_to_instruction_m=6.0 - t)  # noqa: E731
    on_road = lambda t: area(2.0, on_pedestrian_surface=False)  # noqa: E731
    for walkable, state in ((zebra, None), (approach, at_crossing), (on_road, None)):
        assert not [text for _, text, _ in said(run(Guidance(), 6.0, walkable, state)) if "road ahead" in text]
    stale = [text for _, text, _ in said(run(Guidance(), 6.0, lambda t: approach(t) if t < 1.0 else None))]
    assert not [text for text in stale if "road ahead" in text]  # the last area was 5 m ahead and is stale


def beacons(cues) -> list[audio_pb2.Cue]:
    return [c for _, c in cues if c.kind == audio_pb2.CUE_KIND_BEACON]


def test_the_beacon_is_bent_onto_the_sidewalk_where_the_route_line_points_onto_the_road():
    """The route's next waypoint 30 deg right, over the kerb (a GNSS bias): segmentation's nearest bearing that
    stays on the sidewalk is 25 deg left of it. The beacon points 5 deg right; not at a crossing the route knows,
    nor once segmentation has gone quiet."""
    bent = beacons(run(Guidance(), 3.0, lambda t: area(correction_deg=-25.0)))
    assert bent and all(c.azimuth_deg == pytest.approx(5.0) and "bent -25 deg" in c.reason for c in bent)
    plain = beacons(run(Guidance(), 3.0, lambda t: area(correction_deg=0.0)))
    assert plain and all(c.azimuth_deg == pytest.approx(30.0) for c in plain)
    crossing = lambda t: route_state(next_instruction=CROSSING, distance_to_instruction_m=5.0)  # noqa: E731
    at_crossing = beacons(run(Guidance(), 3.0, lambda t: area(correction_deg=-25.0), crossing))
    assert at_crossing and all(c.azimuth_deg == pytest.approx(30.0) for c in at_crossing)
    quiet = beacons(run(Guidance(), 4.0, lambda t: area(correction_deg=-25.0) if t < 1.0 else None))
    assert [c.azimuth_deg for c in quiet if "bent" not in c.reason][-1] == pytest.approx(30.0)
    turn = beacons(run(Guidance(), 3.0, lambda t: area(correction_deg=-60.0)))  # a turn: the route tells it
    assert turn and all(c.azimuth_deg == pytest.approx(30.0) for c in turn)


def test_segmentation_lost_after_it_was_seen_is_said_and_its_return_too():
    g = Guidance()
    texts = [text for _, text, _ in said(run(g, 5.0, lambda t: area() if t < 2.0 or t > 3.5 else None))]
    assert "road check lost, kerbs still warned" in texts and "road check back" in texts
    never = [text for _, text, _ in said(run(Guidance(), 8.0, lambda t: None))]
    assert not [text for text in never if "road check" in text]  # optional: not missed unless it was there


def test_an_unnamed_obstacle_where_the_walkable_surface_ends_at_a_pole_is_told_as_a_pole():
    """Seed 001's classes the detector lacks (pole, tree, sign, fence) come from segmentation: depth's obstacle,
    neared at 1 m/s, where the sidewalk segmentation sees ends at a pole. Only where bearing and range agree."""

    def told(bearing_deg: float, beyond_m: float, name: str) -> list[str]:
        g = Guidance()
        cues = []
        for k in range(150):
            t = k * 20 * MS
            range_m = max(0.8, 3.0 - k * 0.02)
            if k % 3 == 0:
                g.on_obstacles(obstacles(t, obstacle(0.0, range_m)), t)
            if k % 5 == 0:
                g.on_sonar(sonar(t), t)
                msg = area()
                msg.rays.add(bearing_deg=bearing_deg - 5.0, walkable_range_m=6.0, end_class="building")
                msg.rays.add(bearing_deg=bearing_deg, walkable_range_m=range_m + beyond_m, end_class=name)
                g.on_walkable(msg, t)
            cues += g.tick(t)
        return [c.text for c in cues if c.kind == audio_pb2.CUE_KIND_SPEECH]

    assert told(0.0, 0.1, "pole") == ["urgent pole ahead"]
    assert told(0.0, 0.1, "tree") == ["urgent tree ahead"]
    assert told(0.0, 2.0, "pole") == ["urgent obstacle ahead"]  # the pole is farther than what depth sees
    assert told(30.0, 0.1, "pole") == ["urgent obstacle ahead"]  # elsewhere
    assert told(0.0, 0.1, "car") == ["urgent obstacle ahead"]  # a class the detector has: not named from here
