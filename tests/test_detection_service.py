"""The detection service as a process: a real street photo as a stereo pair in, the bus and its people out with
ranges; a frame of the wrong size counted, never a crash; a missing or corrupt model is exit 2 with one line."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import zenoh

from tests.helpers import (
    SHARED_DATA,
    LivelinessWatch,
    Watch,
    assert_bad_model_exits_2,
    bus_env,
    needs_shared,
    start,
    wait_until,
)
from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.domain.frames import stereo_pair
from wayfinder.msgs import image_pb2, perception_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process

DISPARITY_PX = 16  # the whole photo as a plane 0.12 m x fx / 16 px away
BUS = SHARED_DATA / "images" / "bus.jpg"


def photo_pair() -> image_pb2.StereoPair:
    left = cv2.resize(cv2.imread(str(BUS)), (320, 432))
    right = np.roll(left, -DISPARITY_PX, axis=1)  # right[x] = left[x + d]
    fx = 300.0
    k = image_pb2.CameraIntrinsics(
        width_px=320, height_px=432, fx_px=fx, fy_px=fx, cx_px=160, cy_px=216, baseline_m=0.12
    )
    return stereo_pair(left, right, k)


@needs_shared("images/bus.jpg")
def test_the_bus_and_its_people_are_found_ranged_and_a_bad_frame_is_counted(runtime: RuntimeSettings):
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        found = Watch(session, runtime.rig, "detection.obstacles", "detection")
        proc = start(["run", "detection"], bus_env(runtime))
        try:
            alive.wait_for("detection", "put", timeout_s=30)
            pub = session.declare_publisher(registry.topic("camera.stereo").key(runtime.rig))
            wait_until(lambda: pub.matching_status.matching, 5, "the detection service's subscriber")
            bad = photo_pair()
            bad.left.data = bad.left.data[:-10]
            pub.put(bad.SerializeToString())
            pair = photo_pair()

            def labels() -> list[str]:
                return [o.label for msg in found.snapshot()[-1:] for o in msg.obstacles]

            # SORT reports a track once it has 3 matches in a row: send until the list carries them.
            def sent_and_found() -> bool:
                pub.put(pair.SerializeToString())
                return "bus" in labels() and labels().count("person") >= 3

            wait_until(sent_and_found, 20, "the bus and at least 3 people")
            wait_until(
                lambda: found.health is not None and found.health.errors.get("bad_frame", 0) == 1,
                5,
                "the bad frame counted",
            )
            assert proc.poll() is None
            last = found.snapshot()[-1]
        finally:
            proc.terminate()
            out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    assert "bad frame" in out
    truth_m = 0.12 * 300.0 / DISPARITY_PX
    bus = next(o for o in last.obstacles if o.label == "bus")
    assert bus.obstacle_class == perception_pb2.OBSTACLE_CLASS_VEHICLE
    assert bus.hazard_level == perception_pb2.HAZARD_LEVEL_HIGH
    assert perception_pb2.SENSOR_KIND_DETECTOR in bus.seen_by
    people = [o for o in last.obstacles if o.label == "person"]
    ranged = [o for o in [*people, bus] if o.range_m > 0]
    assert len(ranged) >= 3
    for o in ranged:  # over the ground: at least the depth, more off the axis
        assert truth_m * 0.9 <= o.range_m <= truth_m * 1.5, (o.label, o.range_m)
    assert len({o.id for o in last.obstacles}) == len(last.obstacles)


@pytest.mark.parametrize("content", [None, b"not an onnx model at all"])
def test_a_missing_or_corrupt_model_exits_2_with_one_line_naming_the_file(tmp_path: Path, content: bytes | None):
    assert_bad_model_exits_2("detection", tmp_path / "nanodet_g.onnx", content)
