"""Localization logic: tilt-compensated compass, WMM declination, the heading filter through the simulator's IMU
with head bob, step detection on a real walking log, and the GNSS + PDR position filter with the simulator's
GNSS error model."""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Iterator

import numpy as np
import pytest
from pygeomag import GeoMag
from scipy.signal import find_peaks

from services.localization.compass import CompassError, tilt_compensated
from services.localization.declination import DeclinationError, EarthField, MagneticModel
from services.localization.heading_filter import HeadingFilter
from services.localization.pdr import Step, StepDetector
from services.localization.position_filter import PositionFilter
from services.sim.gait import Gait, cadence_hz
from services.sim.sensors import Gnss, Imu, MagneticField, _world_to_sensor
from services.sim.simulation import HEAD_SWAY_DEG, HEAD_SWAY_HZ
from tests.bno055_emulator import xsens_samples
from tests.helpers import needs_shared
from wayfinder.domain.geo import LocalFrame, wrap_deg
from wayfinder.domain.route_line import RouteLine
from wayfinder.msgs import sensors_pb2
from wayfinder.settings import REPO_ROOT

pytestmark = pytest.mark.unit

XSENS = REPO_ROOT.parent / "shared" / "data" / "logs" / "walking_xsens_lowerLeg.txt"
MONACO = (43.7384, 7.4246)
SIM_FIELD = MagneticField()
# The simulator's field as the model would give it (the sim has no place: horizontal 24.5 uT, down 38.5 uT).
SIM_EARTH = EarthField(
    SIM_FIELD.declination_deg,
    math.degrees(math.atan2(SIM_FIELD.down_ut, SIM_FIELD.horizontal_ut)),
    math.hypot(SIM_FIELD.horizontal_ut, SIM_FIELD.down_ut),
    SIM_FIELD.horizontal_ut,
    0.35,
)


def _v(a) -> sensors_pb2.Vector3:
    return sensors_pb2.Vector3(x=float(a[0]), y=float(a[1]), z=float(a[2]))


# -- compass ---------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dip_deg", [57.5, 73.7, -30.0])  # the simulator's, Helsinki's, the southern hemisphere
def test_tilt_compensation_recovers_yaw_at_any_yaw_with_roll_and_pitch_to_35_degrees(dip_deg):
    field = 50.0 * np.array([0.0, math.cos(math.radians(dip_deg)), -math.sin(math.radians(dip_deg))])
    worst = 0.0
    for yaw in range(0, 360, 7):
        for pitch in range(-35, 36, 7):
            for roll in range(-35, 36, 7):
                r = _world_to_sensor(yaw, pitch, roll)
                reading = tilt_compensated(r @ np.array([0, 0, 9.81]), r @ field)
                worst = max(worst, abs(wrap_deg(reading.heading_deg - yaw)))
                assert reading.pitch_deg == pytest.approx(pitch, abs=1e-6)
                assert reading.roll_deg == pytest.approx(roll, abs=1e-6)
                assert reading.dip_deg == pytest.approx(dip_deg, abs=1e-6)
    assert worst < 1.0


def test_tilt_compensation_is_seed_001_eq_2_in_its_own_axes():
    """Eq. 2 as printed works in x forward, y right, z down with pitch nose up; ours is the same formula."""
    field = 50.0 * np.array([0.0, 0.5, -math.sqrt(0.75)])
    for yaw, pitch, roll in [(10.0, 20.0, -30.0), (200.0, -33.0, 25.0), (300.0, 5.0, 35.0)]:
        r = _world_to_sensor(yaw, pitch, roll)
        mag = r @ field
        mx, my, mz = mag[0], -mag[1], -mag[2]
        phi, theta = math.radians(roll), math.radians(-pitch)
        x = mz * math.sin(phi) - my * math.cos(phi)
        y = mx * math.cos(theta) + my * math.sin(theta) * math.sin(phi) + mz * math.sin(theta) * math.cos(phi)
        ours = tilt_compensated(r @ np.array([0, 0, 9.81]), mag).heading_deg
        assert wrap_deg(math.degrees(math.atan2(x, y)) - ours) == pytest.approx(0.0, abs=1e-9)


def test_compass_with_the_simulators_noisy_imu_and_its_declination():
    imu = Imu(SIM_FIELD, np.random.default_rng(3))
    for heading in (0.0, 95.0, 200.0, 333.0):
        errors = []
        for _ in range(50):
            accel, _, mag = imu.sample(heading, 0.0, np.zeros(3), 25.0, -30.0, 0.0, 0.0)
            magnetic = tilt_compensated(accel, mag).heading_deg
            errors.append(wrap_deg(magnetic + SIM_FIELD.declination_deg - heading))
        assert abs(np.mean(errors)) < 1.0


def test_compass_refuses_samples_without_gravity_or_field():
    with pytest.raises(CompassError, match="no gravity"):
        tilt_compensated((0.0, 0.1, 0.0), (20.0, 0.0, -40.0))
    with pytest.raises(CompassError, match="no field"):
        tilt_compensated((0.0, 0.0, 9.8), (0.0, 0.0, 0.0))


# -- declination -----------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("place", "when", "coefficients"),
    [
        ((43.7384, 7.4246), dt.date(2026, 1, 1), "wmm/WMM_2025.COF"),  # Monaco
        ((60.1699, 24.9384), dt.date(2026, 6, 15), "wmm/WMM_2025.COF"),  # Helsinki
        ((42.5063, 1.5218), dt.date(2028, 3, 1), "wmm/WMM_2025.COF"),  # Andorra
        ((45.3806, 14.1445), dt.date(2010, 10, 3), "wmm/WMM_2010.COF"),  # the Korita GPX walk
        ((-33.87, 151.21), dt.date(2022, 7, 1), "wmm/WMM_2020.COF"),  # Sydney
    ],
)
def test_declination_matches_the_world_magnetic_model(place, when, coefficients):
    field = MagneticModel().at(*place, when)
    year = when.year + (when.timetuple().tm_yday - 1) / 365.25
    expected = GeoMag(coefficients_file=coefficients).calculate(glat=place[0], glon=place[1], alt=0.0, time=year)
    assert field.declination_deg == pytest.approx(expected.d, abs=0.05)  # the ~1 km cache cell moves it a little
    assert field.inclination_deg == pytest.approx(expected.i, abs=0.05)
    assert field.total_ut == pytest.approx(expected.f / 1000.0, rel=0.005)
    assert 0.2 < field.declination_sigma_deg < 1.0 and not field.extrapolated


def test_declination_is_sane_where_the_maps_are():
    model = MagneticModel()
    assert model.at(*MONACO, dt.date(2026, 5, 1)).declination_deg == pytest.approx(2.9, abs=0.5)
    assert model.at(60.1699, 24.9384, dt.date(2026, 5, 1)).declination_deg == pytest.approx(10.4, abs=1.0)
    monaco = model.at(*MONACO, dt.date(2026, 5, 1))
    assert 45.0 < monaco.total_ut < 50.0 and 55.0 < monaco.inclination_deg < 65.0


def test_declination_is_cached_per_kilometre_and_day_and_refuses_bad_places():
    model = MagneticModel()
    a = model.at(*MONACO, dt.datetime(2026, 5, 1, 9, tzinfo=dt.UTC))
    assert model.at(MONACO[0] + 0.003, MONACO[1] - 0.003, dt.date(2026, 5, 1)) is a
    assert model.at(*MONACO, dt.date(2026, 5, 2)) is not a
    late = model.at(*MONACO, dt.date(2034, 1, 1))
    assert late.extrapolated and late.declination_sigma_deg > a.declination_sigma_deg
    with pytest.raises(DeclinationError, match="latitude 91"):
        model.at(91.0, 0.0, dt.date(2026, 1, 1))


# -- heading filter --------------------------------------------------------------------------------------------
def head_bob_walk(
    seed: int,
    duration_s: float,
    start_deg: float = 30.0,
    turns: tuple = ((40.0, 90.0),),
    gyro_bias_dps: float = 0.0,
    disturbance: tuple[float, float, np.ndarray] | None = None,
    field: MagneticField = SIM_FIELD,
    speed_mps: float | Callable[[float], float] = 1.0,
) -> Iterator[tuple[int, sensors_pb2.ImuSample, float, float]]:
    """(stamp, sample, head heading, body heading) at 100 Hz from the simulator's IMU model, with its head bob,
    nods and sway (as Simulation._imu drives it), 4-second turns, and optionally a constant disturbing field
    (start s, end s, uT in the sensor frame)."""
    imu, gait = Imu(field, np.random.default_rng(seed)), Gait()
    body, dt_s = start_deg, 0.01
    for k in range(1, int(duration_s / dt_s) + 1):
        t = k * dt_s
        speed = speed_mps(t) if callable(speed_mps) else speed_mps
        gait.advance(speed, dt_s)
        steps = gait.head()
        yaw_rate = sum(angle / 4.0 for at, angle in turns if at <= t < at + 4.0)
        body = (body + yaw_rate * dt_s) % 360
        head = (body + HEAD_SWAY_DEG * math.sin(2 * math.pi * HEAD_SWAY_HZ * t)) % 360
        h = math.radians(body)
        centripetal = speed * math.radians(yaw_rate)
        accel_world = np.array([math.cos(h) * centripetal, -math.sin(h) * centripetal, steps.accel_up_mps2])
        accel, gyro, mag = imu.sample(
            head,
            yaw_rate + HEAD_SWAY_DEG * 2 * math.pi * HEAD_SWAY_HZ * math.cos(2 * math.pi * HEAD_SWAY_HZ * t),
            accel_world,
            steps.pitch_deg,
            steps.roll_deg,
            steps.pitch_rate_dps,
            steps.roll_rate_dps,
        )
        gyro[2] -= math.radians(gyro_bias_dps)
        if disturbance and disturbance[0] <= t < disturbance[1]:
            mag = mag + disturbance[2]
        yield int(t * 1e9), sensors_pb2.ImuSample(accel_mps2=_v(accel), gyro_radps=_v(gyro), mag_ut=_v(mag)), head, body


def walking_fix(course_deg: float, speed_mps: float = 1.2) -> sensors_pb2.GnssFix:
    return sensors_pb2.GnssFix(
        latitude_deg=MONACO[0],
        longitude_deg=MONACO[1],
        fix_type=sensors_pb2.FIX_TYPE_3D,
        h_accuracy_m=4.0,
        course_deg=course_deg,
        speed_mps=speed_mps,
    )


def test_heading_through_head_bob_and_a_turn_stays_within_two_degrees_with_honest_accuracy():
    f = HeadingFilter(SIM_EARTH)
    errors, accuracies = [], []
    for stamp, sample, head, _ in head_bob_walk(1, 80.0):
        est = f.update_imu(sample, stamp)
        assert est is not None
        if stamp > 2e9:
            errors.append(abs(wrap_deg(est.heading_deg - head)))
            accuracies.append(est.accuracy_deg)
    errors_a, acc_a = np.array(errors), np.array(accuracies)
    assert errors_a.max() < 2.0
    assert (errors_a < 3 * acc_a).all() and np.median(acc_a) < 5.0  # the compass's lasting error is in it
    assert est.declination_deg == SIM_FIELD.declination_deg and not est.magnetic_disturbance
    assert abs(est.pitch_deg) < 3.0 and abs(est.roll_deg) < 3.0
    msg = est.to_msg()
    assert 0.0 <= msg.heading_deg < 360.0 and msg.source == sensors_pb2.HEADING_SOURCE_FUSED


def test_heading_filter_learns_a_gyro_bias_and_rides_out_a_magnetic_disturbance():
    f = HeadingFilter(SIM_EARTH)
    disturbance = (30.0, 45.0, np.array([25.0, -10.0, 5.0]))  # a parked car's steel beside the walker
    disturbed, worst = [], 0.0
    for stamp, sample, head, _ in head_bob_walk(2, 60.0, turns=(), gyro_bias_dps=0.8, disturbance=disturbance):
        est = f.update_imu(sample, stamp)
        if 31e9 < stamp < 45e9:
            disturbed.append(est.magnetic_disturbance)
        if stamp > 20e9:
            worst = max(worst, abs(wrap_deg(est.heading_deg - head)))
    assert all(disturbed)
    assert est.gyro_bias_dps == pytest.approx(0.8, abs=0.2)
    assert worst < 3.0


def test_course_over_ground_steers_the_heading_when_the_compass_is_unusable():
    wrong_place = EarthField(2.9, 20.0, 30.0, 28.0, 0.35)  # the model disagrees with every sample: no compass
    f = HeadingFilter(wrong_place)
    used, est, last_head = [], None, 0.0
    for stamp, sample, head, body in head_bob_walk(4, 40.0, start_deg=250.0, turns=((20.0, -60.0),)):
        est, last_head = f.update_imu(sample, stamp), head
        if stamp % 100_000_000 == 0:
            used.append(f.update_gnss(walking_fix(body), stamp))
    assert est is not None and est.magnetic_disturbance
    assert abs(wrap_deg(est.heading_deg - last_head)) < 5.0
    assert 8.0 < est.accuracy_deg < 15.0  # honest: the head may be turned from the walking direction
    assert not any(used[:29])  # not before three seconds of straight walking, nor during the turn
    assert not any(used[205:230])


def test_no_course_update_while_standing_or_out_of_fix():
    f = HeadingFilter(SIM_EARTH)
    for stamp, sample, _, _ in head_bob_walk(5, 5.0, turns=()):
        f.update_imu(sample, stamp)
        assert not f.update_gnss(walking_fix(0.0, speed_mps=0.3), stamp)
    assert not f.update_gnss(sensors_pb2.GnssFix(fix_type=sensors_pb2.FIX_TYPE_NONE, speed_mps=1.2), stamp + 1)


# -- pedestrian dead reckoning ---------------------------------------------------------------------------------
@needs_shared("logs/walking_xsens_lowerLeg.txt")
def test_steps_counted_on_the_real_lower_leg_walking_log():
    rate, samples = xsens_samples(XSENS)
    # The reference: each stride swings the instrumented shank once, a peak of its sagittal rate (gyro z,
    # ~5 rad/s); each stride is two steps.
    swings, _ = find_peaks(np.radians([s.gyro_dps[2] for s in samples]), height=2.0, distance=int(0.5 * rate))
    assert len(swings) == 20
    detector = StepDetector()
    steps = [
        s
        for i, sample in enumerate(samples)
        if (s := detector.update(_v(sample.accel_mps2), int(i * 1e9 / rate))) is not None
    ]
    assert abs(len(steps) - 2 * len(swings)) <= 3
    assert steps[0].stamp_ns > 3.5e9  # standing still for the first 3.5 s
    cadence = (len(steps) - 1) / ((steps[-1].stamp_ns - steps[0].stamp_ns) / 1e9)
    assert 1.3 < cadence < 1.9
    assert all(0.5 < s.length_m < 0.9 for s in steps)


@pytest.mark.parametrize("speed_mps", [1.0, 0.4])  # walking, and edging round an obstacle
def test_steps_through_the_simulators_head_bob_and_none_standing(speed_mps):
    detector = StepDetector()
    steps = [
        s
        for stamp, sample, _, _ in head_bob_walk(6, 30.0, turns=(), speed_mps=speed_mps)
        if (s := detector.update(sample.accel_mps2, stamp))
    ]
    assert len(steps) / 30.0 == pytest.approx(cadence_hz(speed_mps), rel=0.05)
    imu, still = Imu(SIM_FIELD, np.random.default_rng(7)), StepDetector()
    for k in range(3000):
        accel, _, _ = imu.sample(10.0, 0.0, np.zeros(3), 0.0, 0.0, 0.0, 0.0)
        assert still.update(_v(accel), k * 10_000_000) is None


def test_a_walker_slowing_to_edge_round_an_obstacle_is_still_counted_and_their_cadence_follows():
    """From 1.0 to 0.4 m/s and back: the steps soften from 2 to 0.5 m/s2 and slow from 1.6 to 1.0 a second. The
    pedometer misses at most one step at the change (the recent peaks' mean decays when a step is overdue) and its
    cadence is within 10 % of the new one three seconds on (before, nothing was counted at 0.4 m/s)."""
    detector = StepDetector()
    walk = head_bob_walk(3, 30.0, turns=(), speed_mps=lambda t: 0.4 if 10.0 <= t < 20.0 else 1.0)
    steps = [s for stamp, sample, _, _ in walk if (s := detector.update(sample.accel_mps2, stamp))]
    gaps = np.diff([s.stamp_ns / 1e9 for s in steps if s.stamp_ns > 2e9])
    assert gaps.max() < 2.2 / cadence_hz(0.4)
    for at_s, speed in ((13.0, 0.4), (19.5, 0.4), (23.0, 1.0), (29.5, 1.0)):
        cadence = next(s.cadence_hz for s in reversed(steps) if s.stamp_ns <= at_s * 1e9)
        assert cadence == pytest.approx(cadence_hz(speed), rel=0.1)


# -- position filter -------------------------------------------------------------------------------------------
PDR_CADENCE_HZ = 1.8  # the steps gnss_walk feeds the filter: the cadence model's 0.714 m, 1.29 m/s for a 1 m/s walk


def gnss_walk(
    seed: int,
    duration_s: float,
    jump: tuple[float, float, tuple[float, float]] | None = None,
    sigma_m: float = 3.5,
    gnss_hz: float = 10.0,
    steps: bool = True,
) -> tuple[PositionFilter, LocalFrame, list[tuple]]:
    """Walk at 1 m/s with two turns; the simulator's GNSS error model (h_accuracy as the driver reports it,
    radial); PDR steps of the cadence model's length (0.71 m, the truth is 0.56 m) along a heading with 3
    degrees of noise; optionally a GNSS jump (start s, duration s, east/north m). Returns the filter and per-fix
    (t, estimate x, y, truth x, y, h_accuracy)."""
    rng = np.random.default_rng(seed)
    frame = LocalFrame(*MONACO)
    gnss, pf = Gnss(frame, sigma_m, rng), PositionFilter()
    x = y = 0.0
    heading, out = 30.0, []
    next_step = next_fix = 0.0
    for k in range(1, int(duration_s * 100) + 1):
        t = k / 100
        heading += ((90 / 4 if 100 < t <= 104 else 0.0) - (60 / 3 if 200 < t <= 203 else 0.0)) / 100
        x += 0.01 * math.sin(math.radians(heading))
        y += 0.01 * math.cos(math.radians(heading))
        if steps and t >= next_step:
            next_step += 1 / PDR_CADENCE_HZ
            pf.update_step(Step(int(t * 1e9), 0.714, PDR_CADENCE_HZ, 3.0), heading + rng.normal(0, 3), 3.0)
        if t >= next_fix:
            next_fix += 1 / gnss_hz
            lat, lon, _, _ = gnss.fix(x, y, 1 / gnss_hz, 100.0)
            if jump and jump[0] <= t < jump[0] + jump[1]:
                lat, lon = frame.to_latlon(*(np.array(frame.to_xy(lat, lon)) + jump[2]))
            fix = sensors_pb2.GnssFix(
                latitude_deg=lat,
                longitude_deg=lon,
                fix_type=sensors_pb2.FIX_TYPE_3D,
                h_accuracy_m=gnss.sigma_m(100.0) * math.sqrt(2),
                course_deg=heading,
                speed_mps=1.0,
            )
            assert pf.update_gnss(fix, int(t * 1e9)) == ""
            ex, ey = frame.to_xy(*pf.latlon())
            out.append((t, ex, ey, x, y, pf.h_accuracy_m))
    return pf, frame, out


def _shift_m(a: list[tuple], b: list[tuple]) -> np.ndarray:
    return np.array([math.hypot(p[1] - q[1], p[2] - q[2]) for p, q in zip(a, b, strict=True)])


@pytest.mark.parametrize(("seconds", "limit_m"), [(0.1, 0.5), (1.0, 1.0), (3.0, 2.0)])
def test_a_5_m_gnss_jump_moves_the_estimate_less_than_2_m(seconds, limit_m):
    _, _, plain = gnss_walk(3, 200.0)
    for direction in ((5.0, 0.0), (0.0, -5.0)):
        _, _, jumped = gnss_walk(3, 200.0, jump=(150.0, seconds, direction))
        assert _shift_m(plain, jumped).max() < limit_m


def test_a_lasting_gnss_shift_is_followed_and_a_large_one_pulls_the_estimate_over_at_once():
    _, _, plain = gnss_walk(3, 240.0)
    _, _, shifted = gnss_walk(3, 240.0, jump=(150.0, 90.0, (5.0, 0.0)))
    assert _shift_m(plain, shifted)[-1] > 3.5
    _, _, far = gnss_walk(3, 240.0, jump=(150.0, 90.0, (30.0, 0.0)))
    shift = _shift_m(plain, far)
    t = np.array([p[0] for p in plain])
    assert shift[t < 153.0].max() < 2.0  # a 30 m jump is distrusted for a few seconds
    assert shift[(t > 165.0)].min() > 25.0  # then the filter admits it is lost and follows the fixes


def test_position_accuracy_is_honest_and_the_step_scale_is_learned():
    errors, reported = [], []
    for seed in range(5):
        pf, _, out = gnss_walk(seed, 300.0, gnss_hz=5.0)
        errors += [math.hypot(p[1] - p[3], p[2] - p[4]) for p in out if p[0] > 20]
        reported += [p[5] for p in out if p[0] > 20]
        assert pf.step_scale == pytest.approx(0.556 / 0.714, abs=0.06)
    rms, acc = math.sqrt(np.mean(np.square(errors))), float(np.mean(reported))
    assert 0.6 < rms / acc < 1.1, (rms, acc)
    assert np.mean(np.array(errors) < 2 * np.array(reported)) > 0.95


def test_without_steps_the_gnss_velocity_carries_the_estimate():
    errors = []
    for seed in range(3):
        pf, _, out = gnss_walk(seed, 250.0, gnss_hz=1.0, steps=False)
        errors += [math.hypot(p[1] - p[3], p[2] - p[4]) for p in out if p[0] > 20]
        assert pf.speed_mps == 1.0
    assert math.sqrt(np.mean(np.square(errors))) < 5.0  # no lag behind the walker beyond the GNSS's own error
    pf, _, _ = gnss_walk(0, 30.0)
    assert pf.speed_mps == pytest.approx(0.714 * PDR_CADENCE_HZ * pf.step_scale, rel=0.01)  # from the steps
    assert pf.pose(int(35e9)).speed_mps == 0.0  # no steps, no fresh fix: standing, as far as it knows


def test_map_matching_snaps_within_the_uncertainty_only():
    pf, frame, _ = gnss_walk(8, 30.0)
    here = pf.latlon()
    x, y = frame.to_xy(*here)
    near = [frame.to_latlon(x - 50, y + 2.0), frame.to_latlon(x + 50, y + 2.0)]
    pf.set_route(near)
    m = pf.match()
    assert m.matched and m.cross_track_m == pytest.approx(2.0, abs=0.01)
    assert frame.to_xy(m.latitude_deg, m.longitude_deg) == pytest.approx((x, y + 2.0), abs=0.01)
    pose = pf.pose(int(30.1e9), 45.0, 2.0)
    assert pose.map_matched and pose.heading_deg == 45.0 and 3.0 < pose.h_accuracy_m < 8.0
    pf.set_route([frame.to_latlon(x - 50, y + 30.0), frame.to_latlon(x + 50, y + 30.0)])
    assert not pf.match().matched and not pf.pose(int(30.2e9)).map_matched
    pf.set_route(None)
    assert pf.match() is None


def test_position_filter_reports_bad_fixes_and_waits_for_the_first():
    pf = PositionFilter()
    assert pf.pose(0) is None
    pf.update_step(Step(1, 0.7, 1.8, 3.0), 0.0, 2.0)  # before any fix: nothing to move
    assert pf.update_gnss(sensors_pb2.GnssFix(fix_type=sensors_pb2.FIX_TYPE_NONE), 2) == "no fix"
    bad = sensors_pb2.GnssFix(latitude_deg=95.0, fix_type=sensors_pb2.FIX_TYPE_3D)
    assert pf.update_gnss(bad, 3).startswith("position out of range")
    good = sensors_pb2.GnssFix(
        latitude_deg=MONACO[0], longitude_deg=MONACO[1], fix_type=sensors_pb2.FIX_TYPE_3D, hdop=1.2
    )
    assert pf.update_gnss(good, 10) == ""
    assert pf.pose(20).position.latitude_deg == pytest.approx(MONACO[0])
    assert pf.update_gnss(good, 5) == ""  # a few ns late: the receiver's latency, used as of now
    assert pf.update_gnss(good, int(1.2e9)) == ""
    pf.update_step(Step(int(3e9), 0.7, 1.8, 3.0), 0.0, 2.0)
    assert pf.update_gnss(good, int(1.5e9)).startswith("too late: 1.5 s")


def test_route_line_projects_with_signed_offsets():
    frame = LocalFrame(*MONACO)
    line = RouteLine(frame, [frame.to_latlon(0, 0), frame.to_latlon(100, 0), frame.to_latlon(100, 50)])
    assert line.length_m == pytest.approx(150.0, abs=1e-6)
    right = line.project(40.0, -3.0)  # south of an eastward leg: on its right
    assert (right.segment, right.offset_m) == (0, pytest.approx(3.0)) and right.along_m == pytest.approx(40.0)
    left = line.project(97.0, 20.0)
    assert (left.segment, left.offset_m, left.along_m) == (1, pytest.approx(-3.0), pytest.approx(120.0))
    with pytest.raises(ValueError, match="two points"):
        RouteLine(frame, [MONACO])


def scanning_head_bursts(seed: int, seconds: float) -> Iterator[tuple[int, sensors_pb2.ImuSample, float]]:
    """(stamp, sample, head heading): the head scanning left and right at a kerb (+-60 deg, 4 s a sweep, up to
    94 deg/s) next to a parked car's steel (the compass disturbed throughout), polled by a busy serial link: runs
    of 10 ms polls broken by stalls of 50-300 ms, each sample stamped when it was taken."""
    rng = np.random.default_rng(seed)
    imu = Imu(SIM_FIELD, rng)
    steel_world = np.array([20.0, -10.0, -15.0])  # east, north, up: the car's field where the head is
    t = 0.0
    while t < seconds:
        t += 0.01 if rng.random() < 0.8 else rng.uniform(0.05, 0.3)
        phase = 2 * math.pi * 0.25 * t
        ramp, ramp_rate = (math.sin(math.pi * t / 2) ** 2, math.pi / 2 * math.sin(math.pi * t)) if t < 1 else (1.0, 0.0)
        head = (90.0 + 60.0 * math.sin(phase) * ramp) % 360
        rate = 60.0 * (2 * math.pi * 0.25 * math.cos(phase) * ramp + math.sin(phase) * ramp_rate)
        accel, gyro, mag = imu.sample(head, rate, np.zeros(3), 0.0, 0.0, 0.0, 0.0)
        mag = mag + _world_to_sensor(head, 0.0, 0.0) @ steel_world
        yield round(t * 1e9), sensors_pb2.ImuSample(accel_mps2=_v(accel), gyro_radps=_v(gyro), mag_ut=_v(mag)), head


def test_heading_over_bursty_samples_integrates_each_rate_over_its_own_interval_and_says_how_unsure_it_is():
    f = HeadingFilter(SIM_EARTH)
    for stamp, sample, _, _ in head_bob_walk(3, 5.0, start_deg=90.0, turns=()):
        f.update_imu(sample, stamp)  # the compass sets the heading, then a stretch of gyro alone
    errors, accuracies = [], []
    offset = 5_000_000_000
    for stamp, sample, head in scanning_head_bursts(4, 30.0):
        est = f.update_imu(sample, offset + stamp)
        assert est is not None
        errors.append(abs(wrap_deg(est.heading_deg - head)))
        accuracies.append(est.accuracy_deg)
    errors_a, acc_a = np.array(errors), np.array(accuracies)
    assert np.percentile(errors_a, 95) < 5.0, np.percentile(errors_a, [50, 95, 100])
    assert np.mean(errors_a <= 2 * acc_a) >= 0.9


def test_a_walker_who_stops_is_standing_after_two_step_periods():
    """Steps at 1.8 Hz, then none, and a standing GNSS fix (speed 0): the speed is the steps' for a missed step, and
    0 from 2 step periods on (1.1 s), not after the 1.5 s GNSS fallback: detection's far movers need a standing
    user, and its odometry would walk on."""
    pf = PositionFilter()
    pf.update_gnss(walking_fix(0.0, speed_mps=0.0), 0)
    period_ns = int(1e9 / 1.8)
    last_ns = 0
    for k in range(1, 10):
        last_ns = k * period_ns
        pf.update_step(Step(last_ns, 0.7, 1.8, 3.0), 0.0, 2.0)
    pf.update_gnss(walking_fix(0.0, speed_mps=0.0), last_ns + period_ns // 2)
    assert pf.pose(last_ns + int(1.5 * period_ns)).speed_mps > 0.8  # one step missed: still walking
    assert pf.pose(last_ns + int(2.2 * period_ns)).speed_mps == 0.0
