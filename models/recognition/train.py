"""Trains seed 004's recogniser (services/detection/recognition.py) on crops of CamVid's train split and writes
its parameters as plain arrays (recogniser.npz) and what training measured (training.json) beside this file.

    PYTHONPATH=. nice -n 19 .venv/bin/python models/recognition/train.py [--camvid ../shared/data/camvid]

Seeded: the same data gives the same file. Steps: crops and their mirror images; FAST + ORB-BRIEF on each;
a k-means vocabulary on a sample of the descriptors' unpacked bits; VLAD + colour vectors; one linear SVM per
category (LinearSVC, one versus the rest, classes balanced), trained with background crops (sky, building,
road, pavement) as negatives of every category; the outlier threshold from cross-validated scores within the
train split (consecutive frames kept in one fold), so that KNOWN_REJECTED of the known crops fall below it.
The val split is not read.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
from sklearn.cluster import MiniBatchKMeans
from sklearn.svm import LinearSVC
from threadpoolctl import threadpool_limits

from services.detection.camvid_crops import BACKGROUND, Crop, frame_folds, split_crops
from services.detection.recognition import (
    CATEGORIES,
    FeatureConfig,
    PatchFeatures,
    Recogniser,
    encode,
    patch_features,
    unpacked,
)

HERE = Path(__file__).parent
SEED = 4
WORDS = 32
VOCABULARY_SAMPLE = 60_000  # descriptors the k-means sees
C = 0.1
FOLDS = 3
KNOWN_REJECTED = 0.05  # share of known crops (cross-validated) that the outlier threshold turns to unknown
MIN_KEYPOINTS = 5


def log(t0: float, msg: str) -> None:
    print(f"[{time.perf_counter() - t0:6.1f} s] {msg}", flush=True)


def crop_features(crops: list[Crop], images: dict[str, np.ndarray], config: FeatureConfig) -> list[PatchFeatures]:
    """Each crop's features, then each crop's mirror image's (2 per crop, in that order)."""
    out = []
    for crop in crops:
        patch = crop.cut(images[crop.frame])
        out.append(patch_features(patch, config))
        out.append(patch_features(np.ascontiguousarray(patch[:, ::-1]), config))
    return out


def learn_vocabulary(features: list[PatchFeatures], words: int, rng: np.random.Generator) -> np.ndarray:
    bits = np.concatenate([unpacked(f.descriptors) for f in features])
    sample = bits[rng.choice(len(bits), min(VOCABULARY_SAMPLE, len(bits)), replace=False)]
    kmeans = MiniBatchKMeans(words, random_state=SEED, batch_size=4096, n_init=3).fit(sample)
    return kmeans.cluster_centers_.astype(np.float32)


def fit_svm(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Weights and biases of the known categories' one-versus-rest SVMs; label len(CATEGORIES) is background,
    a negative for every category and no SVM of its own."""
    svm = LinearSVC(C=C, class_weight="balanced", random_state=SEED, max_iter=5000).fit(x, y)
    return svm.coef_[: len(CATEGORIES)].astype(np.float32), svm.intercept_[: len(CATEGORIES)].astype(np.float32)


def macro_f(truth: np.ndarray, predicted: np.ndarray) -> tuple[list[float], float]:
    """F per category of predictions on known crops (len(CATEGORIES) = unknown, a miss), and their mean."""
    known = truth < len(CATEGORIES)
    truth, predicted = truth[known], predicted[known]
    f = []
    for k in range(len(CATEGORIES)):
        tp = np.sum((predicted == k) & (truth == k))
        precision = tp / max(1, np.sum(predicted == k))
        recall = tp / max(1, np.sum(truth == k))
        f.append(float(2 * precision * recall / (precision + recall)) if tp else 0.0)
    return f, float(np.mean(f))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--camvid", type=Path, default=Path("../shared/data/camvid"))
    parser.add_argument("--out", type=Path, default=HERE / "recogniser.npz", help="training.json goes beside it")
    parser.add_argument("--colour-weight", type=float, default=FeatureConfig().colour_weight)
    args = parser.parse_args()
    t0 = time.perf_counter()
    rng = np.random.default_rng(SEED)
    config = FeatureConfig(colour_weight=args.colour_weight)

    crops, images = split_crops(args.camvid, "train", seed=SEED)
    labels = np.array([CATEGORIES.index(c.category) if c.category != BACKGROUND else len(CATEGORIES) for c in crops])
    counts = {name: int(np.sum(labels == k)) for k, name in enumerate((*CATEGORIES, BACKGROUND))}
    log(t0, f"{len(crops)} crops from {len(images)} train frames: {counts}")
    features = crop_features(crops, images, config)
    log(t0, f"features of {len(features)} crops and mirror images")
    known = labels < len(CATEGORIES)
    vocabulary = learn_vocabulary([f for f, k in zip(features[::2], known, strict=True) if k], WORDS, rng)
    log(t0, f"vocabulary of {WORDS} words")
    x = np.empty((len(features), config.length(WORDS)), np.float32)
    with threadpool_limits(1):  # many tiny products: BLAS threads only contend
        for i, f in enumerate(features):
            x[i] = encode(f, vocabulary, config)
    y = np.repeat(labels, 2)
    fold = np.repeat(frame_folds(crops, FOLDS), 2)
    log(t0, f"vectors {x.shape}")

    held_out = np.zeros((len(x), len(CATEGORIES)), np.float32)
    for k in range(FOLDS):
        weights, biases = fit_svm(x[fold != k], y[fold != k])
        held_out[fold == k] = x[fold == k] @ weights.T + biases
        log(t0, f"fold {k + 1}/{FOLDS}")
    held_out, truth = held_out[::2], labels  # scores of the crops as cut, not their mirror images
    best = held_out.max(axis=1)
    threshold = float(np.quantile(best[truth < len(CATEGORIES)], KNOWN_REJECTED))
    argmax = held_out.argmax(axis=1)
    rejecting = np.where(best < threshold, len(CATEGORIES), argmax)
    f_all, macro_all = macro_f(truth, argmax)
    f_rej, macro_rej = macro_f(truth, rejecting)
    background_rejected = float(np.mean(best[truth == len(CATEGORIES)] < threshold))
    log(t0, f"cross-validated F {np.round(f_all, 3).tolist()} macro {macro_all:.3f} without rejection")
    log(t0, f"threshold {threshold:.3f}: F {np.round(f_rej, 3).tolist()} macro {macro_rej:.3f}")
    log(t0, f"background crops rejected {background_rejected:.3f}")

    weights, biases = fit_svm(x, y)
    recogniser = Recogniser(vocabulary, weights, biases, threshold, MIN_KEYPOINTS, config)
    recogniser.save(args.out)
    digest = hashlib.sha256(args.out.read_bytes()).hexdigest()
    log(t0, f"wrote {args.out} sha256 {digest}")
    summary = {
        "seed": SEED,
        "words": WORDS,
        "C": C,
        "known_rejected_target": KNOWN_REJECTED,
        "min_keypoints": MIN_KEYPOINTS,
        "config": asdict(config),
        "train_crops": counts,
        "train_frames": len(images),
        "vector_length": int(x.shape[1]),
        "cross_validated": {
            "folds": FOLDS,
            "f_without_rejection": dict(zip(CATEGORIES, np.round(f_all, 3).tolist(), strict=True)),
            "macro_f_without_rejection": round(macro_all, 3),
            "f_with_rejection": dict(zip(CATEGORIES, np.round(f_rej, 3).tolist(), strict=True)),
            "macro_f_with_rejection": round(macro_rej, 3),
            "background_rejected": round(background_rejected, 3),
        },
        "score_threshold": round(threshold, 4),
        "model": args.out.name,
        "sha256": digest,
        "seconds": round(time.perf_counter() - t0, 1),
    }
    (args.out.parent / "training.json").write_text(json.dumps(summary, indent=2) + "\n")


if __name__ == "__main__":
    main()
