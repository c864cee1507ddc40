"""Seed 004's object recognition (§3.2): what an image patch shows, as vehicle, bicycle, pedestrian, static
obstacle, or unknown.

As the seed: a patch is scaled to about MAX_PIXELS pixels (12k, aspect kept; small patches are scaled up, so
that every object is seen at one scale), FAST keypoints are found on its grey image and described by binary
descriptors (opencv-python-headless has no BRIEF: ORB's descriptor computed on the FAST points with their angle
set to 0 is BRIEF with ORB's learned test pattern, 256 bits, unrotated), aggregated into a VLAD vector on a
k-means vocabulary of the unpacked bits (signed power, per-word and global L2 normalisation), and scored by one
linear SVM per category, one versus all; the greatest f(V) wins.
Beyond the seed (models/recognition/README.md has the measurements): a VLAD for each of `stripes` horizontal
bands beside the whole patch's (where things are: wheels low, a head high), and the patch's HSV histogram,
weighted, in the same vector. An outlier rejection: a patch with fewer than min_keypoints keypoints, or whose
best f(V) is below score_threshold, is "unknown" (the seed's Outlier class, whose rule f(V) < 0 the threshold
replaces: SVMs trained with crops of nothing known as negatives put it lower).

Everything the runtime needs is plain arrays in one .npz (models/recognition/): no scikit-learn here.
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from services.detection.detector import ModelError

CATEGORIES = ("vehicle", "bicycle", "pedestrian", "static")
UNKNOWN = "unknown"
MAX_PIXELS = 12_000
DESCRIPTOR_BITS = 256
FORMAT_VERSION = 1
# ORB drops keypoints within its patch radius of the border: the grey image is padded by reflection so that
# every FAST point of the patch keeps its descriptor.
_PAD_PX = 32


@dataclass(frozen=True)
class Recognition:
    label: str  # one of CATEGORIES or UNKNOWN
    score: float  # the best category's SVM decision value f(V); compare with Recogniser.score_threshold


@dataclass(frozen=True)
class FeatureConfig:
    fast_threshold: int = 5
    max_keypoints: int = 400  # strongest FAST responses kept
    alpha: float = 0.5  # signed power normalisation |v|^alpha
    stripes: int = 3  # horizontal bands with a VLAD each, beside the whole patch's
    hsv_bins: tuple[int, int, int] = (16, 8, 8)
    colour_weight: float = 0.5  # of the unit-length colour histogram against the unit-length VLAD

    def length(self, words: int) -> int:
        """The length of a patch's vector on a vocabulary of `words` words."""
        return (1 + self.stripes) * words * DESCRIPTOR_BITS + int(np.prod(self.hsv_bins))


def scaled_to_max_pixels(patch: np.ndarray, max_pixels: int = MAX_PIXELS) -> np.ndarray:
    """The patch scaled (up or down) to about max_pixels pixels, aspect kept: one scale for every object."""
    h, w = patch.shape[:2]
    scale = np.sqrt(max_pixels / (h * w))
    size = (max(1, int(w * scale)), max(1, int(h * scale)))
    interpolation = cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR
    return cv2.resize(patch, size, interpolation=interpolation)


@dataclass(frozen=True)
class PatchFeatures:
    """What a patch gives before the vocabulary: its binary descriptors, where they are, its colour."""

    descriptors: np.ndarray  # (N, 32) uint8, ORB's BRIEF at angle 0 on FAST points
    rows: np.ndarray  # (N,) float32, each keypoint's height in the patch, 0 (top) to 1 (bottom)
    colour: np.ndarray  # (prod(hsv_bins),) float32, square root of the HSV histogram's shares: unit length


def patch_features(bgr_patch: np.ndarray, config: FeatureConfig) -> PatchFeatures:
    """FAST keypoints (the strongest max_keypoints) of the patch scaled to MAX_PIXELS, described by ORB at angle
    0, and its colour histogram; an empty patch has no descriptors and a zero histogram. ValueError unless the
    patch is uint8 HxWx3."""
    if bgr_patch.dtype != np.uint8 or bgr_patch.ndim != 3 or bgr_patch.shape[2] != 3:
        raise ValueError(f"a patch is uint8 HxWx3 (BGR), not {bgr_patch.dtype} {bgr_patch.shape}")
    bins = int(np.prod(config.hsv_bins))
    if bgr_patch.size == 0:
        return PatchFeatures(
            np.zeros((0, DESCRIPTOR_BITS // 8), np.uint8), np.zeros(0, np.float32), np.zeros(bins, np.float32)
        )
    scaled = scaled_to_max_pixels(bgr_patch)
    hsv = cv2.cvtColor(scaled, cv2.COLOR_BGR2HSV)
    counts = cv2.calcHist([hsv], [0, 1, 2], None, list(config.hsv_bins), [0, 180, 0, 256, 0, 256]).reshape(-1)
    colour = np.sqrt(counts / counts.sum()).astype(np.float32)
    grey = cv2.cvtColor(scaled, cv2.COLOR_BGR2GRAY)
    fast = cv2.FastFeatureDetector.create(threshold=config.fast_threshold, nonmaxSuppression=True)
    keypoints = sorted(fast.detect(grey), key=lambda k: -k.response)[: config.max_keypoints]
    padded = cv2.copyMakeBorder(grey, _PAD_PX, _PAD_PX, _PAD_PX, _PAD_PX, cv2.BORDER_REFLECT_101)
    shifted = [cv2.KeyPoint(k.pt[0] + _PAD_PX, k.pt[1] + _PAD_PX, 31.0, 0.0, k.response) for k in keypoints]
    kept, descriptors = cv2.ORB.create(edgeThreshold=_PAD_PX - 1).compute(padded, shifted)
    if descriptors is None:
        return PatchFeatures(np.zeros((0, DESCRIPTOR_BITS // 8), np.uint8), np.zeros(0, np.float32), colour)
    rows = np.array([(k.pt[1] - _PAD_PX) / grey.shape[0] for k in kept], np.float32)
    return PatchFeatures(descriptors, rows, colour)


def unpacked(descriptors: np.ndarray) -> np.ndarray:
    """(N, 32) uint8 binary descriptors as (N, 256) float32 bits in {0, 1}."""
    return np.unpackbits(descriptors, axis=1).astype(np.float32)


def nearest_words(bits: np.ndarray, vocabulary: np.ndarray) -> np.ndarray:
    """Index of each (N, d) descriptor's nearest (K, d) word, by Euclidean distance."""
    if not len(bits):
        return np.zeros(0, int)
    return np.argmin((vocabulary**2).sum(axis=1)[None, :] - 2.0 * bits @ vocabulary.T, axis=1)


def vlad(bits: np.ndarray, vocabulary: np.ndarray, alpha: float, nearest: np.ndarray | None = None) -> np.ndarray:
    """VLAD (seed 004 eqs. 7-8) of (N, d) descriptors on a (K, d) vocabulary: residuals to the nearest word summed
    per word, signed power |v|^alpha, each word's block L2 normalised (intra-normalisation), then the whole
    vector: (K*d,) float32 of unit length, zero when N = 0. `nearest` saves finding the words again."""
    k, d = vocabulary.shape
    if not len(bits):
        return np.zeros(k * d, np.float32)
    nearest = nearest_words(bits, vocabulary) if nearest is None else nearest
    assign = np.zeros((len(bits), k), np.float32)
    assign[np.arange(len(bits)), nearest] = 1.0
    residuals = assign.T @ bits - assign.sum(axis=0)[:, None] * vocabulary
    powered = np.sign(residuals) * np.abs(residuals) ** alpha
    norms = np.linalg.norm(powered, axis=1, keepdims=True)
    flat = np.divide(powered, norms, out=np.zeros_like(powered), where=norms > 0).reshape(-1)
    norm = float(np.linalg.norm(flat))
    return flat / norm if norm > 0 else flat


def encode(features: PatchFeatures, vocabulary: np.ndarray, config: FeatureConfig) -> np.ndarray:
    """A patch's vector: the VLAD of all its descriptors and of those in each horizontal stripe (top to bottom),
    together of unit length, then the colour histogram times colour_weight."""
    bits = unpacked(features.descriptors)
    nearest = nearest_words(bits, vocabulary)
    stripe = np.minimum((features.rows * config.stripes).astype(int), config.stripes - 1)
    blocks = [vlad(bits, vocabulary, config.alpha, nearest)]
    for s in range(config.stripes):
        blocks.append(vlad(bits[stripe == s], vocabulary, config.alpha, nearest[stripe == s]))
    layout = np.concatenate(blocks) / np.sqrt(len(blocks))
    return np.concatenate([layout, config.colour_weight * features.colour]).astype(np.float32)


@dataclass(frozen=True)
class Recogniser:
    vocabulary: np.ndarray  # (K, 256) float32 k-means centres of unpacked bits
    weights: np.ndarray  # (len(CATEGORIES), config.length(K)) float32, one linear SVM per category
    biases: np.ndarray  # (len(CATEGORIES),) float32
    score_threshold: float  # the best f(V) below this: unknown
    min_keypoints: int  # fewer described keypoints than this: unknown
    config: FeatureConfig

    def scores(self, features: PatchFeatures) -> np.ndarray:
        """Every category's SVM decision value f(V), in CATEGORIES order."""
        return self.weights @ encode(features, self.vocabulary, self.config) + self.biases

    def decide(self, scores: np.ndarray, keypoints: int) -> Recognition:
        """The category with the greatest f(V), or unknown below the threshold or with too few keypoints."""
        best = int(np.argmax(scores))
        score = float(scores[best])
        if keypoints < self.min_keypoints or score < self.score_threshold:
            return Recognition(UNKNOWN, score)
        return Recognition(CATEGORIES[best], score)

    def classify(self, bgr_patch: np.ndarray) -> Recognition:
        """What a uint8 BGR patch (HxWx3) shows; a tiny, flat or empty patch is "unknown"."""
        features = patch_features(bgr_patch, self.config)
        return self.decide(self.scores(features), len(features.descriptors))

    def save(self, path: Path) -> None:
        with path.open("wb") as f:
            np.savez(
                f,
                format_version=np.int64(FORMAT_VERSION),
                categories=np.array(CATEGORIES),
                vocabulary=self.vocabulary.astype(np.float32),
                weights=self.weights.astype(np.float32),
                biases=self.biases.astype(np.float32),
                score_threshold=np.float64(self.score_threshold),
                min_keypoints=np.int64(self.min_keypoints),
                fast_threshold=np.int64(self.config.fast_threshold),
                max_keypoints=np.int64(self.config.max_keypoints),
                alpha=np.float64(self.config.alpha),
                stripes=np.int64(self.config.stripes),
                hsv_bins=np.array(self.config.hsv_bins, np.int64),
                colour_weight=np.float64(self.config.colour_weight),
            )


def load_recogniser(path: Path) -> Recogniser:
    """The recogniser saved at path; ModelError (one line naming the file) when it is missing or corrupt."""
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {name: z[name] for name in z.files}
    except FileNotFoundError:
        raise ModelError(f"{path}: recognition model missing") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise ModelError(f"{path}: recognition model unreadable ({type(exc).__name__})") from None
    try:
        if int(arrays["format_version"]) != FORMAT_VERSION:
            raise ValueError(f"format {int(arrays['format_version'])}, expected {FORMAT_VERSION}")
        if tuple(str(c) for c in arrays["categories"]) != CATEGORIES:
            raise ValueError(f"categories {[str(c) for c in arrays['categories']]}, expected {list(CATEGORIES)}")
        hsv_bins = tuple(int(b) for b in arrays["hsv_bins"])
        if len(hsv_bins) != 3 or min(hsv_bins) < 1:
            raise ValueError(f"hsv_bins {hsv_bins}")
        config = FeatureConfig(
            fast_threshold=int(arrays["fast_threshold"]),
            max_keypoints=int(arrays["max_keypoints"]),
            alpha=float(arrays["alpha"]),
            stripes=int(arrays["stripes"]),
            hsv_bins=(hsv_bins[0], hsv_bins[1], hsv_bins[2]),
            colour_weight=float(arrays["colour_weight"]),
        )
        vocabulary, weights, biases = arrays["vocabulary"], arrays["weights"], arrays["biases"]
        words = vocabulary.shape[0] if vocabulary.ndim == 2 else 0
        if vocabulary.shape != (words, DESCRIPTOR_BITS) or words == 0 or config.stripes < 1:
            raise ValueError(f"vocabulary {vocabulary.shape}, stripes {config.stripes}")
        if weights.shape != (len(CATEGORIES), config.length(words)) or biases.shape != (len(CATEGORIES),):
            raise ValueError(f"weights {weights.shape} and biases {biases.shape} do not fit the vocabulary")
        if not all(np.isfinite(a).all() for a in (vocabulary, weights, biases)):
            raise ValueError("non-finite parameters")
        return Recogniser(
            vocabulary.astype(np.float32),
            weights.astype(np.float32),
            biases.astype(np.float32),
            float(arrays["score_threshold"]),
            int(arrays["min_keypoints"]),
            config,
        )
    except (KeyError, ValueError, TypeError, IndexError) as exc:
        msg = str(exc).replace("\n", " ")
        raise ModelError(f"{path}: recognition model corrupt ({type(exc).__name__}: {msg})") from None
