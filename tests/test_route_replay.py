"""A real GPS track replayed as NMEA through the gnss driver, with the simulator's IMU model, into localization
and routing: leaving the planned route is noticed within 10 s and a new route follows.

The Korita hike (gpxpy's test track) lies outside the shared maps, so its map is made from the track itself: the
trail as a footway and a side path leaving it 40 m in. The destination is at the side path's end; the walker, as
the recording did, stays on the trail. The track is re-timed to a walking pace of 1.4 m/s."""

from __future__ import annotations

import datetime as dt
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from services.gnss import gpx
from services.localization.declination import MagneticModel
from services.routing.mapbuild import build_map
from services.sim.sensors import Imu, MagneticField
from tests.helpers import LivelinessWatch, PtyDevice, Watch, bound_s, bus_env, needs_shared, start, wait_until
from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.domain.geo import LocalFrame, heading_of, wrap_deg
from wayfinder.domain.route_line import RouteLine
from wayfinder.msgs import sensors_pb2
from wayfinder.settings import REPO_ROOT, RuntimeSettings

pytestmark = [pytest.mark.realtime, needs_shared("logs/korita-zbevnica.gpx")]

KORITA = REPO_ROOT.parent / "shared" / "data" / "logs" / "korita-zbevnica.gpx"
SPEED_MPS, JUNCTION_M, BRANCH_M = 1.4, 25.0, 120.0
STEP_HZ = 1.8


def track() -> list[gpx.TrackPoint]:
    return gpx.read(KORITA)[177:224]  # 920 m with no gap over 50 m


def map_xml(points: list[gpx.TrackPoint], frame: LocalFrame) -> tuple[str, tuple[float, float], float]:
    """The trail and a side path leaving it (to the left) at the track point nearest JUNCTION_M; returns the XML,
    the path's end and how far along the trail it leaves."""
    line = RouteLine(frame, [(p.latitude_deg, p.longitude_deg) for p in points])
    j = int(np.argmin(np.abs(line.cum_m - JUNCTION_M)))
    ax, ay = line.xy[j]
    dx, dy = line.xy[j + 1] - line.xy[j]
    left = np.array([-dy, dx]) / math.hypot(dx, dy)
    branch = [frame.to_latlon(*(np.array([ax, ay]) + left * d)) for d in (40.0, 80.0, BRANCH_M)]
    nodes = [(i + 1, p.latitude_deg, p.longitude_deg) for i, p in enumerate(points)]
    nodes += [(1000 + i, lat, lon) for i, (lat, lon) in enumerate(branch)]
    xml = ['<?xml version="1.0" encoding="UTF-8"?>', '<osm version="0.6" generator="wayfinder-test">']
    xml += [f'  <node id="{n}" version="1" lat="{lat:.7f}" lon="{lon:.7f}"/>' for n, lat, lon in nodes]
    xml.append(
        '  <way id="100" version="1">'
        + "".join(f'<nd ref="{i + 1}"/>' for i in range(len(points)))
        + '<tag k="highway" v="footway"/><tag k="name" v="Korita trail"/></way>'
    )
    xml.append(
        f'  <way id="101" version="1"><nd ref="{j + 1}"/>'
        + "".join(f'<nd ref="{1000 + i}"/>' for i in range(3))
        + '<tag k="highway" v="footway"/><tag k="name" v="Side path"/></way>'
    )
    xml.append("</osm>")
    return "\n".join(xml) + "\n", branch[-1], float(line.cum_m[j])


class Walk:
    """The recording re-timed to SPEED_MPS: position and heading at t seconds."""

    def __init__(self, points: list[gpx.TrackPoint], frame: LocalFrame) -> None:
        self.frame = frame
        self.line = RouteLine(frame, [(p.latitude_deg, p.longitude_deg) for p in points])

    def at(self, t_s: float) -> tuple[float, float, float]:
        s = min(SPEED_MPS * t_s, float(self.line.cum_m[-1]) - 1.0)
        i = int(np.searchsorted(self.line.cum_m, s, side="right")) - 1
        a, b = self.line.xy[i], self.line.xy[i + 1]
        x, y = a + (b - a) * (s - self.line.cum_m[i]) / (self.line.cum_m[i + 1] - self.line.cum_m[i])
        lat, lon = self.frame.to_latlon(float(x), float(y))
        return lat, lon, heading_of(*(b - a))


def replay(
    walk: Walk,
    device: PtyDevice,
    imu_pub: zenoh.Publisher,
    stop: threading.Event,
    field: MagneticField,
    started: list[float],
) -> None:
    """100 Hz IMU samples from the simulator's model and 1 Hz NMEA epochs, paced on the monotonic clock."""
    imu = Imu(field, np.random.default_rng(3))
    t0 = time.monotonic()
    started.append(t0)
    k = 0
    last_heading = walk.at(0.0)[2]
    when0 = dt.datetime(2010, 6, 1, 9, 0, tzinfo=dt.UTC)  # the hike's era: WMM2010 declination
    while not stop.is_set():
        t = k * 0.01
        lat, lon, heading = walk.at(t)
        rate = wrap_deg(heading - last_heading) / 0.01
        last_heading = heading
        bob = np.array([0.0, 0.0, 2.5 * math.sin(2 * math.pi * STEP_HZ * t)])
        accel, gyro, mag = imu.sample(heading, rate, bob, 0.0, 0.0, 0.0, 0.0)
        sample = sensors_pb2.ImuSample()
        for vec, value in ((sample.accel_mps2, accel), (sample.gyro_radps, gyro), (sample.mag_ut, mag)):
            vec.x, vec.y, vec.z = (float(v) for v in value)
        sample.header.stamp_ns, sample.header.valid = time.monotonic_ns(), True
        imu_pub.put(sample.SerializeToString())
        if k % 100 == 0:
            point = gpx.TrackPoint(lat, lon, 300.0, when0 + dt.timedelta(seconds=t))
            device.write(b"".join(next(gpx.sentences([point]))))
        k += 1
        stop.wait(max(0.0, t0 + k * 0.01 - time.monotonic()))


def test_leaving_the_route_on_a_replayed_track_is_noticed_within_10_s_and_a_new_route_follows(
    runtime: RuntimeSettings, tmp_path: Path
):
    points = track()
    frame = LocalFrame(points[0].latitude_deg, points[0].longitude_deg)
    xml, destination, junction_m = map_xml(points, frame)
    (tmp_path / "korita.osm").write_text(xml)
    graph = build_map(tmp_path / "korita.osm", tmp_path / "korita.graph.npz").out
    earth = MagneticModel().at(frame.lat0_deg, frame.lon0_deg, dt.date(2010, 6, 1))  # the field there and then
    field = MagneticField(
        horizontal_ut=earth.horizontal_ut,
        declination_deg=earth.declination_deg,
        down_ut=earth.total_ut * math.sin(math.radians(earth.inclination_deg)),
    )
    device = PtyDevice(tmp_path / "gnss0")
    env = bus_env(runtime)
    stop, started = threading.Event(), []
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        routes = Watch(session, runtime.rig, "routing.route", "routing")
        procs = [
            start(["run", "gnss", "--set", f"port={device.path}", "--set", "receiver=none"], env),
            start(["run", "localization"], env),
            start(
                [
                    "run",
                    "routing",
                    "--set",
                    f"map={graph}",
                    "--set",
                    f"destination={destination[0]:.7f},{destination[1]:.7f}",
                ],
                env,
            ),
        ]
        imu_pub = session.declare_publisher(registry.topic("imu.sample").key(runtime.rig))
        feeder = threading.Thread(target=replay, args=(Walk(points, frame), device, imu_pub, stop, field, started))
        try:
            for name in ("gnss", "localization", "routing"):
                alive.wait_for(name, "put", timeout_s=30)
            feeder.start()
            wait_until(lambda: routes.count() >= 1, 30, "the first route")
            first = routes.items[0]
            assert first.found and "Side path" in " ".join(i.text for i in first.instructions)
            left_at = started[0] + junction_m / SPEED_MPS
            wait_until(
                lambda: routes.count() >= 2, junction_m / SPEED_MPS + 2 * bound_s(10.0), "a new route after leaving"
            )
            noticed_s = time.monotonic() - left_at
            second = routes.items[1]
        finally:
            stop.set()
            if feeder.is_alive():
                feeder.join(5)
            for p in procs:
                p.terminate()
            outputs = [p.communicate(timeout=15)[0] for p in procs]
            device.close()
    assert 0 < noticed_s < bound_s(10.0), outputs[2][-3000:]
    assert (
        second.found
        and second.route_id != first.route_id
        and "Side path" in " ".join(i.text for i in second.instructions)
    )
