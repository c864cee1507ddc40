"""The segmentation service as a process: a real CamVid street frame as a stereo pair in, the walkable area out
with its polar ranges; a corrupt frame and a frame of the wrong shape counted, never a crash; a missing or corrupt
model is exit 2 with one line naming the file."""

from __future__ import annotations

from pathlib import Path

import cv2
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
from wayfinder.msgs import image_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process

FRAME = SHARED_DATA / "camvid" / "val" / "0016E5_07959.png"


def camvid_pair(width_px: int = 480, height_px: int = 360) -> image_pb2.StereoPair:
    left = cv2.resize(cv2.imread(str(FRAME)), (width_px, height_px))
    f = 0.9 * width_px
    k = image_pb2.CameraIntrinsics(
        width_px=width_px,
        height_px=height_px,
        fx_px=f,
        fy_px=f,
        cx_px=width_px / 2,
        cy_px=height_px / 2,
        baseline_m=0.12,
    )
    return stereo_pair(left, left, k, stamp_ns=1)


@needs_shared("camvid/val/0016E5_07959.png")
def test_a_street_frame_gives_the_walkable_area_and_bad_frames_are_counted(runtime: RuntimeSettings):
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        found = Watch(session, runtime.rig, "segmentation.walkable", "segmentation")
        proc = start(["run", "segmentation"], bus_env(runtime))
        try:
            alive.wait_for("segmentation", "put", timeout_s=30)
            pub = session.declare_publisher(registry.topic("camera.stereo").key(runtime.rig))
            wait_until(lambda: pub.matching_status.matching, 5, "the segmentation service's subscriber")
            bad = camvid_pair()
            bad.left.data = bad.left.data[:-10]
            pub.put(bad.SerializeToString())
            wait_until(
                lambda: found.health is not None and found.health.errors.get("bad_frame", 0) == 1, 10, "a bad frame"
            )
            pub.put(camvid_pair(320, 320).SerializeToString())
            wait_until(
                lambda: found.health is not None and found.health.errors.get("frame_size", 0) == 1, 10, "a square one"
            )
            pub.put(camvid_pair().SerializeToString())
            wait_until(lambda: found.count() >= 1, 20, "the walkable area")
            assert proc.poll() is None
            msg = found.snapshot()[-1]
        finally:
            proc.terminate()
            out, _ = proc.communicate(timeout=15)
    assert proc.returncode == 0, out
    assert "bad frame" in out and "wrong size" in out
    assert msg.header.stamp_ns == 1
    bearings = [r.bearing_deg for r in msg.rays]
    assert len(bearings) >= 9 and bearings == sorted(bearings) and min(bearings) < 0 < max(bearings)
    # Driving on the road: not on a pedestrian surface, the road straight ahead, nothing reachable to walk on.
    assert not msg.on_pedestrian_surface
    assert 0 < msg.road_ahead_range_m < 5
    assert all(r.walkable_range_m == 0 for r in msg.rays)
    assert not msg.plane_from_depth


@pytest.mark.parametrize("content", [None, b"not an onnx model at all"])
def test_a_missing_or_corrupt_model_exits_2_with_one_line_naming_the_file(tmp_path: Path, content: bytes | None):
    assert_bad_model_exits_2("segmentation", tmp_path / "segmentation.onnx", content)
