"""`wayfinder report`: a recorded simulated walk as a page, from a recording written here with the walk's truth,
estimate, route, cues, a collision and a fall; and a bad recording said in one line."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from services.routing.mapbuild import build_map
from tests.helpers import TEST_DATA, WAYFINDER, bus_env
from wayfinder import registry
from wayfinder.domain.geo import LocalFrame
from wayfinder.mcap_log import McapLog, RecordingError
from wayfinder.msgs import audio_pb2, header_pb2, navigation_pb2, truth_pb2
from wayfinder.settings import RuntimeSettings
from wayfinder.tools import report

SMALL_OSM = TEST_DATA / "routing_small.osm"
FRAME = LocalFrame(43.73, 7.42)  # the small map's origin: Rue Grimaldi along y = 0
RIG = "recorded"


def _stamped(msg, t_s: float):
    msg.header.CopyFrom(header_pb2.Header(stamp_ns=int(10e9 + t_s * 1e9)))
    return msg


def write_walk(path: Path, truth: bool = True) -> None:
    """A 20 s walk east along the south sidewalk (y = -10), a pole 2 m ahead at 10 s, a collision, a fall."""
    messages = []
    for k in range(201):
        t = k / 10
        x, y = t, -10.0
        lat, lon = FRAME.to_latlon(x, y)
        if truth:
            pose = truth_pb2.TruePose(x_m=x, y_m=y, position=navigation_pb2.LatLon(latitude_deg=lat, longitude_deg=lon))
            pose.distance_walked_m = t
            messages.append(("sim.truth.pose", _stamped(pose, t)))
        est = navigation_pb2.Pose(position=navigation_pb2.LatLon(latitude_deg=lat, longitude_deg=lon), h_accuracy_m=3)
        messages.append(("localization.pose", _stamped(est, t)))
        behind = 180.0 if x > 12 else 0.0
        pole = truth_pb2.TrueObject(id=7, name="pole", x_m=12.0, y_m=-10.0, range_m=abs(12.0 - x), bearing_deg=behind)
        messages.append(("sim.truth.objects", _stamped(truth_pb2.TrueObjects(objects=[pole]), t)))
    route = navigation_pb2.Route(found=True, route_id=1, length_m=20)
    for x in (0.0, 20.0):
        lat, lon = FRAME.to_latlon(x, -10.0)
        route.waypoints.add(position=navigation_pb2.LatLon(latitude_deg=lat, longitude_deg=lon))
    messages.append(("routing.route", _stamped(route, 0.5)))
    urgent = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_SPEECH, priority=audio_pb2.CUE_PRIORITY_URGENT, text="pole ahead")
    messages.append(("guidance.cue", _stamped(urgent, 10.5)))
    messages.append(("guidance.cue", _stamped(audio_pb2.Cue(kind=audio_pb2.CUE_KIND_BEEP, reason="sonar"), 10.6)))
    messages.append(("sim.event", _stamped(truth_pb2.SimEvent(kind="collision", detail="pole", x_m=12, y_m=-10), 12)))
    messages.append(("sim.event", _stamped(truth_pb2.SimEvent(kind="fall", detail="kerb"), 15)))
    with path.open("wb") as stream:
        log = McapLog(stream)
        for name, msg in sorted(messages, key=lambda m: m[1].header.stamp_ns):
            topic = registry.topic(name)
            log.write(topic.key(RIG), topic, msg.SerializeToString(), msg.header.stamp_ns)
        log.close()


@pytest.mark.unit
def test_the_walk_is_read_on_the_simulators_clock_with_hazards_against_truth(tmp_path: Path):
    write_walk(tmp_path / "walk.mcap")
    walk = report.load(tmp_path / "walk.mcap")
    assert walk.duration_s == pytest.approx(20.0) and walk.walked_m == pytest.approx(20.0)
    assert [(round(t, 1), c.text) for t, c in walk.cues] == [(10.5, "pole ahead"), (10.6, "")]
    ((start, end),) = walk.hazards["pole #7"]  # within 3 m ahead from x = 9 until it is passed at x = 12
    assert start == pytest.approx(9.0) and end == pytest.approx(12.0)
    assert [ev.kind for _, ev in walk.events] == ["collision", "fall"]


@pytest.mark.unit
def test_the_page_marks_the_route_paths_objects_collision_fall_and_cues(tmp_path: Path):
    write_walk(tmp_path / "walk.mcap")
    graph = build_map(SMALL_OSM, tmp_path / "small.graph.npz").out
    walk = report.write(tmp_path / "walk.mcap", tmp_path / "walk.html", graph)
    page = (tmp_path / "walk.html").read_text()
    assert len(re.findall(r"class=\"graph\"", page)) >= 3  # the sidewalk and the street beside the walk
    assert 'class="route"' in page and 'class="truth"' in page and 'class="estimate"' in page
    assert "<title>pole #7</title>" in page
    assert "<title>collision at 12.0 s: pole</title>" in page and "<title>fall at 15.0 s: kerb</title>" in page
    assert "10.5 s speech urgent &quot;pole ahead&quot;" in page
    assert "pole #7 within 3 m ahead, 9.0-12.0 s" in page
    assert "<th>collisions</th><td>1</td>" in page and "<th>falls</th><td>1</td>" in page
    assert walk.routes and "http" not in page.replace("http://www.w3.org", "")  # nothing fetched from elsewhere


@pytest.mark.unit
def test_a_recording_without_the_simulators_truth_is_refused(tmp_path: Path):
    write_walk(tmp_path / "rig.mcap", truth=False)
    with pytest.raises(RecordingError, match=r"holds no sim\.truth\.pose"):
        report.load(tmp_path / "rig.mcap")


@pytest.mark.process
def test_the_command_writes_the_page_or_says_in_one_line_why_not(tmp_path: Path):
    write_walk(tmp_path / "walk.mcap")
    env = bus_env(RuntimeSettings(zenoh_connect=["tcp/127.0.0.1:1"]))
    ok = subprocess.run([*WAYFINDER, "report", str(tmp_path / "walk.mcap")], env=env, capture_output=True, text=True)
    assert ok.returncode == 0 and (tmp_path / "walk.html").is_file(), ok.stderr
    assert "20 s walk, 2 cues, 1 true hazards" in ok.stdout
    bad = subprocess.run(
        [*WAYFINDER, "report", str(tmp_path / "missing.mcap"), "-o", str(tmp_path / "x.html")],
        env=env,
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 2 and bad.stderr.strip() == f"wayfinder report: no recording at {tmp_path}/missing.mcap"
