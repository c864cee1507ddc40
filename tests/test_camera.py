"""The camera: stereo calibration on real chessboard pairs, and the service on real video and images."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import zenoh

from services.camera.calibration import Rectifier, calibrate, find_corners, rectified_row_error
from tests.helpers import Watch, bound_s, bus_env, needs_shared, start, wait_until
from wayfinder.msgs import health_pb2, image_pb2
from wayfinder.settings import REPO_ROOT, RuntimeSettings

SHARED = REPO_ROOT.parent / "shared" / "data"
CALIB = SHARED / "stereo_calib"
BOARD = (9, 6)


@pytest.fixture(scope="module")
def pairs() -> tuple[list[Path], list[Path]]:
    return sorted(CALIB.glob("left[0-9]*.jpg")), sorted(CALIB.glob("right[0-9]*.jpg"))


@pytest.fixture(scope="module")
def calibration(pairs, tmp_path_factory):
    calib = calibrate(*pairs, BOARD, 0.025)
    path = tmp_path_factory.mktemp("calib") / "stereo.json"
    calib.save(path)
    return calib, path


@pytest.mark.unit
@needs_shared("stereo_calib")
def test_stereo_calibration_on_the_shared_chessboards(pairs, calibration):
    calib, _ = calibration
    assert calib.rms_px < 1.0 and calib.pairs_used >= 10
    assert rectified_row_error(Rectifier.from_calibration(calib), *pairs, BOARD) < 1.0


@pytest.mark.process
@needs_shared("video/vtest.avi")
def test_video_file_source_publishes_frames_and_previews(runtime: RuntimeSettings, session: zenoh.Session):
    got = Watch(session, runtime.rig, "camera.color", "camera")
    previews = Watch(session, runtime.rig, "camera.preview", "camera")
    proc = start(
        [
            "run",
            "camera",
            "--set",
            "source=file",
            "--set",
            f"uri={SHARED / 'video' / 'vtest.avi'}",
            "--set",
            "rate_hz=20",
        ],
        bus_env(runtime),
    )
    try:
        wait_until(lambda: got.count() >= 30 and previews.count() >= 2, 15, "30 frames and 2 previews")
    finally:
        proc.terminate()
        proc.wait(5)
    frame = got.items[0]
    assert (frame.width_px, frame.height_px, frame.format) == (768, 576, image_pb2.PIXEL_FORMAT_BGR8)
    assert len(frame.data) == 768 * 576 * 3
    preview = cv2.imdecode(np.frombuffer(previews.items[0].data, np.uint8), cv2.IMREAD_COLOR)
    assert preview.shape == (240, 320, 3)


@pytest.mark.realtime
@needs_shared("stereo_calib")
def test_side_by_side_stereo_is_rectified_and_survives_a_vanishing_source(
    runtime: RuntimeSettings, session: zenoh.Session, pairs, calibration, tmp_path
):
    calib, calib_path = calibration
    folder = tmp_path / "sbs"
    folder.mkdir()
    for i, (lp, rp) in enumerate(zip(*pairs, strict=True)):
        cv2.imwrite(str(folder / f"{i:03d}.png"), np.hstack([cv2.imread(str(lp)), cv2.imread(str(rp))]))
    (folder / "005b.png").write_bytes(b"\x89PNG\r\n\x1a\n not really a png")
    got = Watch(session, runtime.rig, "camera.stereo", "camera")
    proc = start(
        [
            "run",
            "camera",
            "--set",
            "source=folder",
            "--set",
            f"uri={folder}",
            "--set",
            "layout=side_by_side",
            "--set",
            f"calibration={calib_path}",
            "--set",
            "rate_hz=20",
        ],
        bus_env(runtime),
    )
    try:
        wait_until(lambda: got.count() >= 15, 15, "15 stereo pairs")
        folder.rename(tmp_path / "gone")
        wait_until(
            lambda: got.health is not None and got.health.state == health_pb2.SERVICE_STATE_DEGRADED,
            5,
            "the lost source in health",
        )
        (tmp_path / "gone").rename(folder)
        count, back = got.count(), time.monotonic()
        wait_until(lambda: got.count() > count, bound_s(3), "frames after the source came back")
        resumed_s = time.monotonic() - back
        wait_until(lambda: got.health.errors.get("bad_frame", 0) >= 1, 3, "the corrupt image counted")
        errors = dict(got.health.errors)
    finally:
        proc.terminate()
        proc.wait(5)
    assert resumed_s < bound_s(2.0) and errors["source_lost"] >= 1
    pair = got.items[0]
    k = pair.intrinsics
    assert k.baseline_m == pytest.approx(calib.baseline_m, rel=0.02) and k.fx_px > 400
    dys = []
    for pair in got.items[:13]:
        left, right = (
            np.frombuffer(im.data, np.uint8).reshape(im.height_px, im.width_px, 3) for im in (pair.left, pair.right)
        )
        a, b = find_corners(left, BOARD), find_corners(right, BOARD)
        if a is not None and b is not None:
            dys.append(np.abs(a.reshape(-1, 2)[:, 1] - b.reshape(-1, 2)[:, 1]).mean())
    assert len(dys) >= 8 and np.mean(dys) < 1.0
