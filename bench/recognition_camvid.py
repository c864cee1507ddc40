"""Seed 004's recogniser (models/recognition/recogniser.npz) on CamVid val crops: precision, recall and F per
category, with and without its outlier rejection, what the rejection does to crops of nothing known (sky,
building, road, pavement), ms per patch; against a plain colour-histogram SVM trained on the same train crops.
Writes bench/results/recognition.json and prints a table.

    PYTHONPATH=. nice -n 19 .venv/bin/python -m bench.recognition_camvid [--model PATH --name NAME]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from sklearn.svm import LinearSVC
from threadpoolctl import threadpool_limits

from bench.common import percentiles_ms, write_results
from services.detection.camvid_crops import BACKGROUND, frame_folds, split_crops
from services.detection.recognition import CATEGORIES, UNKNOWN, FeatureConfig, load_recogniser, patch_features

CAMVID = Path("../shared/data/camvid")
MODEL = Path("models/recognition/recogniser.npz")
BASELINE_C = (0.1, 1.0, 10.0)  # the baseline's C, chosen by cross-validation on the train split
FOLDS = 3
LABELS = (*CATEGORIES, UNKNOWN)


def scores_table(truth: list[str], predicted: list[str]) -> dict[str, dict[str, float]]:
    """Precision, recall, F per category over known crops; "unknown" is a miss and no category's false alarm."""
    t, p = np.array(truth), np.array(predicted)
    out = {}
    for c in CATEGORIES:
        tp = int(np.sum((p == c) & (t == c)))
        precision = tp / max(1, int(np.sum(p == c)))
        recall = tp / max(1, int(np.sum(t == c)))
        f = 2 * precision * recall / (precision + recall) if tp else 0.0
        out[c] = {
            "n": int(np.sum(t == c)),
            "precision": round(precision, 3),
            "recall": round(recall, 3),
            "f": round(f, 3),
        }
    out["macro"] = {"f": round(float(np.mean([out[c]["f"] for c in CATEGORIES])), 3)}
    return out


def colour_baseline(
    train: tuple, val: tuple, config: FeatureConfig
) -> tuple[dict[float, list[str]], dict[float, float]]:
    """Val predictions of a LinearSVC on the square-rooted HSV histogram (the recogniser's colour part alone) and
    its macro F cross-validated on the train split, for each C in BASELINE_C."""

    def histograms(crops: list, images: dict) -> np.ndarray:
        return np.array([patch_features(c.cut(images[c.frame]), config).colour for c in crops])

    (tr_crops, tr_images), (va_crops, va_images) = train, val
    tr_crops = [c for c in tr_crops if c.category != BACKGROUND]
    x, y = histograms(tr_crops, tr_images), np.array([c.category for c in tr_crops])
    fold = frame_folds(tr_crops, FOLDS)
    cv_f = {}
    for c in BASELINE_C:
        predicted = np.empty(len(y), dtype=object)
        for k in range(FOLDS):
            svm = LinearSVC(C=c, class_weight="balanced", random_state=0, max_iter=20000).fit(
                x[fold != k], y[fold != k]
            )
            predicted[fold == k] = svm.predict(x[fold == k])
        cv_f[c] = scores_table(list(y), list(predicted))["macro"]["f"]
    xv = histograms(va_crops, va_images)
    predictions = {}
    for c in BASELINE_C:
        svm = LinearSVC(C=c, class_weight="balanced", random_state=0, max_iter=20000).fit(x, y)
        predictions[c] = list(svm.predict(xv))
    return predictions, cv_f


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", type=Path, default=MODEL)
    parser.add_argument("--name", default="recognition", help="results file bench/results/NAME.json")
    args = parser.parse_args()
    model = load_recogniser(args.model)
    val_crops, val_images = split_crops(CAMVID, "val")
    known = [c for c in val_crops if c.category != BACKGROUND]
    background = [c for c in val_crops if c.category == BACKGROUND]

    def classify_all(crops: list) -> tuple[list[str], list[str], list[float], list[float]]:
        rejecting, argmax, best, times_ms = [], [], [], []
        for crop in crops:
            patch = crop.cut(val_images[crop.frame])
            with threadpool_limits(1):  # as a service beside depth runs it (see models/recognition/README.md)
                t0 = time.perf_counter()
                result = model.classify(patch)
                times_ms.append((time.perf_counter() - t0) * 1e3)
            scores = model.scores(patch_features(patch, model.config))
            rejecting.append(result.label)
            argmax.append(CATEGORIES[int(np.argmax(scores))])
            best.append(float(np.max(scores)))
        return rejecting, argmax, best, times_ms

    truth = [c.category for c in known]
    with_rejection, without_rejection, best, times_ms = classify_all(known)
    bg_labels, _, bg_best, bg_times_ms = classify_all(background)
    seed_rule = [a if s >= 0 else UNKNOWN for a, s in zip(without_rejection, best, strict=True)]
    bg_seed_rule = float(np.mean(np.array(bg_best) < 0))

    train = split_crops(CAMVID, "train", seed=4)
    baselines, baseline_cv_f = colour_baseline(train, (known, val_images), model.config)
    baseline_c = max(BASELINE_C, key=lambda c: baseline_cv_f[c])
    rows = {
        "recogniser": scores_table(truth, with_rejection),
        "recogniser_without_rejection": scores_table(truth, without_rejection),
        "recogniser_seed_rule_f_above_0": scores_table(truth, seed_rule),
        "colour_histogram_svm": scores_table(truth, baselines[baseline_c]),
    }
    for c, predicted in baselines.items():
        rows[f"colour_histogram_svm_c{c:g}"] = scores_table(truth, predicted)

    print(f"CamVid val: {len(known)} known crops, {len(background)} background crops")
    print(f"{'':34}" + "".join(f"{c:>20}" for c in CATEGORIES) + f"{'macro F':>9}")
    for name, table in rows.items():
        cells = "".join(
            f"  P{table[c]['precision']:.2f} R{table[c]['recall']:.2f} F{table[c]['f']:.2f}" for c in CATEGORIES
        )
        print(f"{name:34}{cells}{table['macro']['f']:9.3f}")
    rejection = {
        "score_threshold": model.score_threshold,
        "known_rejected": round(float(np.mean(np.array(with_rejection) == UNKNOWN)), 3),
        "background_rejected": round(float(np.mean(np.array(bg_labels) == UNKNOWN)), 3),
        "background_labels": {label: int(np.sum(np.array(bg_labels) == label)) for label in LABELS},
        "seed_rule_known_rejected": round(float(np.mean(np.array(seed_rule) == UNKNOWN)), 3),
        "seed_rule_background_rejected": round(bg_seed_rule, 3),
    }
    print(
        f"outlier rejection (best f(V) < {model.score_threshold:.3f}): known crops rejected "
        f"{rejection['known_rejected']:.3f}, background crops rejected {rejection['background_rejected']:.3f}; "
        f"the seed's f(V) > 0 rule: {rejection['seed_rule_known_rejected']:.3f} and {bg_seed_rule:.3f}"
    )
    beats = {c: rows["recogniser"][c]["f"] > rows["colour_histogram_svm"][c]["f"] for c in CATEGORIES}
    # The baseline's C that is best on val for each category: a bar the cross-validated choice may not set.
    best_baseline = {c: max(rows[f"colour_histogram_svm_c{k:g}"][c]["f"] for k in BASELINE_C) for c in CATEGORIES}
    beats_best = {c: rows["recogniser"][c]["f"] > best_baseline[c] for c in CATEGORIES}
    timing = percentiles_ms(times_ms + bg_times_ms)
    print(f"beats the colour baseline (C {baseline_c:g}, cross-validated) per category: {beats}")
    print(f"beats the colour baseline at its best C on val per category: {beats_best}")
    print(f"classify {timing['p50_ms']:.2f} ms median per patch, p95 {timing['p95_ms']:.2f} ms (1 BLAS thread)")
    write_results(
        args.name,
        {
            "model": str(args.model),
            "val_crops": {c: truth.count(c) for c in CATEGORIES} | {BACKGROUND: len(background)},
            "scores": rows,
            "colour_baseline_c": baseline_c,
            "colour_baseline_cross_validated_macro_f": {f"{c:g}": f for c, f in baseline_cv_f.items()},
            "outlier_rejection": rejection,
            "beats_colour_baseline": beats,
            "beats_colour_baseline_at_its_best_c_on_val": beats_best,
            "classify_ms": timing,
        },
    )


if __name__ == "__main__":
    main()
