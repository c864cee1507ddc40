"""The BNO055 driver over its UART protocol on a pty, replaying a real walking log."""

from __future__ import annotations

import itertools
import math
import time

import pytest
import zenoh

from services.imu import bno055
from tests.bno055_emulator import Bno055Emulator, xsens_samples
from tests.helpers import PtyDevice, Watch, bound_s, bus_env, needs_shared, start, wait_until
from wayfinder.msgs import health_pb2
from wayfinder.settings import REPO_ROOT, RuntimeSettings

XSENS = REPO_ROOT.parent / "shared" / "data" / "logs" / "walking_xsens_lowerLeg.txt"


@pytest.mark.unit
def test_register_burst_roundtrip():
    s = bno055.Sample(
        (0.12, -9.81, 1.5), (20.0, -3.5, 41.0), (12.5, -0.75, 300.0), (0.7071, 0.0, 0.7071, 0.0), -5, (3, 2, 1, 0)
    )
    back = bno055.decode(bno055.encode(s))
    assert back.accel_mps2 == pytest.approx(s.accel_mps2, abs=0.005)
    assert back.gyro_dps == pytest.approx(s.gyro_dps, abs=1 / 32)
    assert back.quaternion == pytest.approx(s.quaternion, abs=1e-4)
    assert (back.temperature_c, back.calib) == (-5, (3, 2, 1, 0))
    with pytest.raises(bno055.ProtocolError):
        bno055.decode(b"\x00" * 10)


@pytest.mark.realtime
@needs_shared("logs/walking_xsens_lowerLeg.txt")
def test_walking_log_through_the_uart_driver(runtime: RuntimeSettings, session: zenoh.Session, tmp_path):
    rate, samples = xsens_samples(XSENS, limit=1200)
    device = PtyDevice(tmp_path / "imu")
    emulator = Bno055Emulator(device.fd, samples, rate)
    watch = Watch(session, runtime.rig, "imu.sample", "imu")
    got = watch.items
    proc = start(["run", "imu", "--set", f"port={device.path}"], bus_env(runtime))
    try:
        wait_until(lambda: watch.count() >= 150, 15, "150 IMU samples")
        emulator.garble.set()  # five replies of line noise, then sane again
        wait_until(lambda: not emulator.garble.is_set(), 5, "the garbled replies")
        count = watch.count()
        wait_until(lambda: watch.count() > count + 20, 3, "samples after the noise")
        emulator.silent.set()  # a stalled chip: requests time out
        wait_until(lambda: watch.health and watch.health.errors.get("timeout", 0) >= 3, 5, "timeouts in health")
        emulator.stop()
        device.unplug()
        wait_until(lambda: watch.health.state == health_pb2.SERVICE_STATE_DEGRADED, 5, "the lost IMU in health")
        count = watch.count()
        device.plug()
        emulator = Bno055Emulator(device.fd, samples, rate)
        back = time.monotonic()
        wait_until(lambda: watch.count() > count, bound_s(5), "samples after the IMU came back")
        resumed_s = time.monotonic() - back
    finally:
        proc.terminate()
        proc.wait(5)
        emulator.stop()
        device.close()
        watch.close()
    assert resumed_s < bound_s(2.0)
    errors = watch.health.errors
    assert errors.get("bad_response", 0) + errors.get("timeout", 0) >= 5 and errors["device_lost"] >= 1
    first = got[:100]
    rates = [(b.header.stamp_ns - a.header.stamp_ns) / 1e9 for a, b in itertools.pairwise(first)]
    assert 1 / sorted(rates)[len(rates) // 2] == pytest.approx(100, rel=0.15)
    # Every published sample is one of the log's rows, to the chip's resolution.
    rows = {(round(s.accel_mps2[0], 2), round(s.accel_mps2[1], 2), round(s.accel_mps2[2], 2)) for s in samples}
    for msg in first:
        assert (round(msg.accel_mps2.x, 2), round(msg.accel_mps2.y, 2), round(msg.accel_mps2.z, 2)) in rows
        assert msg.has_orientation and msg.calib_mag == 3
    gravity = sum(math.sqrt(m.accel_mps2.x**2 + m.accel_mps2.y**2 + m.accel_mps2.z**2) for m in first) / 100
    assert gravity == pytest.approx(9.8, abs=1.0)
