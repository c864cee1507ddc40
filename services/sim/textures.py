"""Procedural surface textures, so stereo matching has structure to lock on to (seeded, cached)."""

from __future__ import annotations

import tempfile
import zlib
from pathlib import Path

import cv2
import numpy as np

SIZE = 256
# A facade is seen from across the street. Its texture repeats every WALL_TILE_M, not 2 m: a 2 m period at 10 m
# is 42 px at 320x240, inside the disparity search, and SGBM locks on to the wrong copy (a wall "at 0.6 m").
WALL_TILE_M, WALL_SIZE = 8.0, 1024
_CACHE = Path(tempfile.gettempdir()) / "wayfinder-sim-textures-v3"


def _noise(
    rng: np.random.Generator, base: tuple[int, int, int], spread: float, blur: float, size: int = SIZE
) -> np.ndarray:
    """Coloured noise: blurred blobs for structure plus fine grain."""
    blobs = rng.normal(0, spread, (size, size, 3))
    if blur:
        blobs = cv2.GaussianBlur(blobs, (0, 0), blur) * 2
    grain = rng.normal(0, spread / 2, (size, size, 3))
    return np.clip(np.array(base, dtype=float) + blobs + grain, 0, 255).astype(np.uint8)


def _tiles(img: np.ndarray, step: int, shade: int) -> np.ndarray:
    img = img.copy()
    img[::step, :] = shade
    img[:, ::step] = shade
    return img


def _stripes(img: np.ndarray) -> np.ndarray:
    img = img.copy()
    for x0 in range(0, SIZE, 64):
        img[:, x0 : x0 + 32] = np.clip(img[:, x0 : x0 + 32].astype(int) + 150, 0, 255)
    return img


def _bricks(img: np.ndarray) -> np.ndarray:
    img = img.copy()
    size = img.shape[0]
    for row, y in enumerate(range(0, size, 16)):
        img[y, :] = 90
        for x in range((row % 2) * 16, size, 32):
            img[y : y + 16, x] = 90
    return img


def build() -> dict[str, Path]:
    """Texture files by surface name, generated once per machine."""
    _CACHE.mkdir(exist_ok=True)
    recipes = {
        "asphalt": lambda rng: _noise(rng, (70, 70, 72), 25, 0),
        "pavement": lambda rng: _tiles(_noise(rng, (160, 150, 140), 30, 1), 32, 90),
        "crossing": lambda rng: _stripes(_noise(rng, (70, 70, 72), 20, 0)),
        "wall": lambda rng: _bricks(_noise(rng, (170, 120, 90), 35, 1, WALL_SIZE)),
        "metal": lambda rng: _noise(rng, (120, 125, 130), 30, 1),
        "bark": lambda rng: _noise(rng, (90, 65, 40), 40, 1),
        "leaves": lambda rng: _noise(rng, (50, 110, 45), 45, 1),
        "wood": lambda rng: _noise(rng, (140, 100, 60), 35, 1),
        "paint": lambda rng: _noise(rng, (40, 60, 160), 30, 1),
        "cloth": lambda rng: _noise(rng, (120, 60, 80), 45, 1),
        "sign": lambda rng: _noise(rng, (220, 200, 40), 30, 1),
    }
    paths = {}
    for name, make in recipes.items():
        path = _CACHE / f"{name}.png"
        if not path.is_file():
            rgb = make(np.random.default_rng(zlib.crc32(name.encode())))
            cv2.imwrite(str(path), rgb[..., ::-1])  # recipes are RGB, OpenCV writes BGR
        paths[name] = path
    return paths
