"""Seed 004's recogniser: VLAD, the model file, patches it cannot read, crops cut from CamVid, and the shipped
model's scores on real CamVid val crops."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from services.detection.camvid_crops import BACKGROUND, background_crops, object_crops, split_crops
from services.detection.recognition import (
    CATEGORIES,
    DESCRIPTOR_BITS,
    UNKNOWN,
    FeatureConfig,
    ModelError,
    encode,
    load_recogniser,
    patch_features,
    vlad,
)
from tests.helpers import SHARED_DATA, needs_shared
from wayfinder.settings import REPO_ROOT

pytestmark = pytest.mark.unit

MODEL = REPO_ROOT / "models" / "recognition" / "recogniser.npz"
# Macro F on every fourth val frame's crops (the whole val split: see models/recognition/README.md).
VAL_SUBSET_MACRO_F_FLOOR = 0.75


def random_bits(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.integers(0, 2, (n, DESCRIPTOR_BITS)).astype(np.float32)


def test_vlad_is_k_times_d_long_unit_length_with_every_used_word_weighing_the_same():
    rng = np.random.default_rng(1)
    vocabulary = rng.random((8, DESCRIPTOR_BITS)).astype(np.float32)
    v = vlad(random_bits(rng, 50), vocabulary, alpha=0.5)
    assert v.shape == (8 * DESCRIPTOR_BITS,)
    assert np.linalg.norm(v) == pytest.approx(1.0, abs=1e-5)
    block_norms = np.linalg.norm(v.reshape(8, DESCRIPTOR_BITS), axis=1)
    used = block_norms > 0
    assert used.sum() >= 2
    assert np.allclose(block_norms[used], 1 / np.sqrt(used.sum()), atol=1e-5)  # intra-normalised


def test_vlad_sums_residuals_to_the_nearest_word_with_signed_power():
    vocabulary = np.zeros((2, DESCRIPTOR_BITS), np.float32)
    vocabulary[1] = 1.0
    bits = np.zeros((2, DESCRIPTOR_BITS), np.float32)
    bits[:, :4] = 1.0  # nearer word 0: residual (1, 1, 1, 1, 0, ...) twice
    v = vlad(bits, vocabulary, alpha=0.5).reshape(2, DESCRIPTOR_BITS)
    assert np.allclose(v[1], 0.0)
    assert np.allclose(v[0, :4], 0.5) and np.allclose(v[0, 4:], 0.0)
    assert np.allclose(vlad(bits[:0], vocabulary, alpha=0.5), 0.0)
    assert np.array_equal(vlad(vocabulary[1:], vocabulary, alpha=0.5), np.zeros(2 * DESCRIPTOR_BITS))  # no residual


def test_a_patch_vector_has_the_configured_length():
    config = FeatureConfig()
    rng = np.random.default_rng(2)
    patch = rng.integers(0, 256, (60, 30, 3), dtype=np.uint8)
    features = patch_features(patch, config)
    assert len(features.descriptors) == len(features.rows) > 0
    assert np.all((features.rows >= 0) & (features.rows <= 1))
    assert np.linalg.norm(features.colour) == pytest.approx(1.0, abs=1e-5)
    vocabulary = rng.random((4, DESCRIPTOR_BITS)).astype(np.float32)
    assert encode(features, vocabulary, config).shape == (config.length(4),)


def test_a_missing_model_file_raises_model_error_naming_it(tmp_path: Path):
    path = tmp_path / "absent.npz"
    with pytest.raises(ModelError, match=r"absent\.npz") as err:
        load_recogniser(path)
    assert "\n" not in str(err.value)


def test_a_corrupt_or_truncated_model_file_raises_model_error_naming_it(tmp_path: Path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a zip archive at all")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(MODEL.read_bytes()[: MODEL.stat().st_size // 2])
    for path in (garbage, truncated):
        with pytest.raises(ModelError, match=re.escape(path.name)) as err:
            load_recogniser(path)
        assert "\n" not in str(err.value)


def test_a_model_with_misfitting_or_missing_arrays_raises_model_error(tmp_path: Path):
    with np.load(MODEL, allow_pickle=False) as z:
        arrays = {name: z[name] for name in z.files}
    misfit = tmp_path / "misfit.npz"
    np.savez(misfit, **(arrays | {"weights": arrays["weights"][:, :-1]}))
    incomplete = tmp_path / "incomplete.npz"
    np.savez(incomplete, **{k: v for k, v in arrays.items() if k != "vocabulary"})
    for path in (misfit, incomplete):
        with pytest.raises(ModelError, match=re.escape(path.name)):
            load_recogniser(path)


def test_the_shipped_model_survives_a_save_and_load(tmp_path: Path):
    model = load_recogniser(MODEL)
    model.save(tmp_path / "copy.npz")
    copy = load_recogniser(tmp_path / "copy.npz")
    patch = np.random.default_rng(3).integers(0, 256, (80, 40, 3), dtype=np.uint8)
    assert copy.classify(patch) == model.classify(patch)


def test_empty_tiny_and_flat_patches_are_unknown():
    model = load_recogniser(MODEL)
    for patch in (
        np.zeros((0, 0, 3), np.uint8),
        np.zeros((0, 40, 3), np.uint8),
        np.full((3, 2, 3), 200, np.uint8),
        np.full((120, 60, 3), 90, np.uint8),
    ):
        assert model.classify(patch).label == UNKNOWN


def test_a_patch_that_is_not_uint8_bgr_is_refused():
    model = load_recogniser(MODEL)
    for patch in (np.zeros((40, 40), np.uint8), np.zeros((40, 40, 3), np.float32), np.zeros((40, 40, 4), np.uint8)):
        with pytest.raises(ValueError):
            model.classify(patch)


def test_object_crops_keep_objects_whole_widen_poles_window_regions_and_drop_specks():
    labels = np.full((360, 480), 3, np.uint8)  # road
    labels[100:160, 200:230] = 9  # a pedestrian, 30 x 60
    labels[50:200, 60:66] = 2  # a pole, 6 x 150
    labels[0:300, 300:480] = 5  # a tree region, 180 x 300
    labels[300:310, 100:110] = 8  # a car of 100 px: too small
    crops = object_crops("f.png", labels)
    by_id = {i: [c for c in crops if c.camvid_id == i] for i in (2, 5, 8, 9)}
    (pedestrian,) = by_id[9]
    x0, y0, x1, y1 = pedestrian.box
    assert (x0, y0, x1, y1) == (197, 94, 233, 166)  # 10 % margin on each side
    (pole,) = by_id[2]
    assert pole.box[2] - pole.box[0] >= 150 / 3 and pole.category == "static"
    assert 1 <= len(by_id[5]) <= 4
    for window in by_id[5]:
        wx0, wy0, wx1, wy1 = window.box
        assert wx1 - wx0 == wy1 - wy0 <= 112 and np.mean(labels[wy0:wy1, wx0:wx1] == 5) >= 0.5
    assert by_id[8] == []


def test_background_crops_are_almost_all_sky_building_road_or_pavement():
    labels = np.full((360, 480), 1, np.uint8)  # building
    labels[200:, :] = 8  # cars below
    crops = background_crops("f.png", labels, np.random.default_rng(0))
    assert crops and all(c.category == BACKGROUND for c in crops)
    for c in crops:
        x0, y0, x1, y1 = c.box
        assert np.mean(labels[y0:y1, x0:x1] == 1) >= 0.95


@needs_shared("camvid/val.txt")
def test_the_shipped_model_recognises_camvid_val_crops():
    model = load_recogniser(MODEL)
    crops, images = split_crops(SHARED_DATA / "camvid", "val")
    frames = sorted({c.frame for c in crops})[::4]
    subset = [c for c in crops if c.frame in frames and c.category != BACKGROUND]
    predicted = np.array([model.classify(c.cut(images[c.frame])).label for c in subset])
    truth = np.array([c.category for c in subset])
    f = []
    for category in CATEGORIES:
        tp = np.sum((predicted == category) & (truth == category))
        f.append(2 * tp / (np.sum(predicted == category) + np.sum(truth == category)))
    assert min(np.sum(truth == c) for c in CATEGORIES) >= 10
    assert np.mean(f) >= VAL_SUBSET_MACRO_F_FLOOR, dict(zip(CATEGORIES, np.round(f, 3), strict=True))
