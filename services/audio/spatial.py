"""Seed 001's spatial sounds (§3.3): a pure tone whose pitch tells the elevation (250 Hz at the lowest to
1492 Hz at the highest), placed at its azimuth by head-related impulse responses, louder the nearer it is;
and the direction beacon, a 50 ms tone that carries only the azimuth to follow.

The HRIRs are the MIT KEMAR normal-pinna set (Gardner & Martin, MIT Media Lab 1994: "provided free with no
restrictions on use, provided the authors are cited"), read offline from the SOFA file Debian's libmysofa1
installs. Seed 001 used CIPIC, which no package ships. The set is loaded once, resampled to the output rate
if needed, and kept as rfft spectra per direction; a sound is convolved by overlap-add with the spectra of
the nearest measured direction, its level set per tone frequency so that the loudest direction plays at
the source level. Seed 001 gives only the two end frequencies: pitch here is log-spaced
(equal musical steps per degree) over a configurable elevation range. Loudness follows the inverse-distance
law of a point source, amplitude ref/d (-6 dB per doubling), 0 dB at or inside the reference distance and
never below a floor, so a far obstacle stays audible.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import gcd
from pathlib import Path

import h5py
import numpy as np
from scipy.signal import resample_poly

from services.audio.beeps import tone

MIT_KEMAR_SOFA = Path("/usr/share/libmysofa/MIT_KEMAR_normal_pinna.sofa")
TONE_LOW_HZ = 250.0
TONE_HIGH_HZ = 1492.0
BEACON_S = 0.05


class HrtfError(Exception):
    """The HRIR set cannot be used; the message is one line."""


@dataclass(frozen=True)
class HrirSet:
    sample_rate_hz: int
    directions_deg: np.ndarray  # (M, 2): azimuth positive right, elevation positive up
    unit_vectors: np.ndarray  # (M, 3): forward, right, up
    spectra: np.ndarray  # (M, 2, fft_len // 2 + 1) complex64, ears left then right
    loudest: np.ndarray  # (fft_len // 2 + 1,): the largest magnitude over directions and ears
    fft_len: int
    hrir_len: int

    @classmethod
    def load(cls, path: Path = MIT_KEMAR_SOFA, sample_rate_hz: int = 44100) -> HrirSet:
        """Read a SimpleFreeFieldHRIR SOFA file (the receivers must be left ear then right ear)."""
        try:
            with h5py.File(path, "r") as f:
                ir = np.asarray(f["Data.IR"], dtype=np.float64)
                source = np.asarray(f["SourcePosition"], dtype=np.float64)
                receivers = np.asarray(f["ReceiverPosition"], dtype=np.float64).reshape(-1, 3)
                rate = int(np.asarray(f["Data.SamplingRate"]).ravel()[0])
        except (OSError, KeyError) as exc:
            raise HrtfError(f"cannot read HRIRs from {path}: {exc} (install libmysofa1)") from None
        if ir.ndim != 3 or ir.shape[1] != 2 or receivers.shape[0] != 2 or receivers[0, 1] <= receivers[1, 1]:
            raise HrtfError(f"{path}: expected two receivers, left ear (+y) first, got {receivers.tolist()}")
        if rate != sample_rate_hz:
            g = gcd(sample_rate_hz, rate)
            ir = resample_poly(ir, sample_rate_hz // g, rate // g, axis=2)
        # SOFA azimuth is counter-clockwise (to the left); ours is positive to the right.
        azimuth = -((source[:, 0] + 180.0) % 360.0 - 180.0)
        elevation = source[:, 1]
        az, el = np.radians(azimuth), np.radians(elevation)
        units = np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        hrir_len = ir.shape[2]
        fft_len = 2 * int(2 ** np.ceil(np.log2(hrir_len)))
        spectra = np.fft.rfft(ir, n=fft_len, axis=2).astype(np.complex64)
        loudest = np.abs(spectra).max(axis=(0, 1))
        return cls(sample_rate_hz, np.column_stack([azimuth, elevation]), units, spectra, loudest, fft_len, hrir_len)

    def tone_gain(self, frequency_hz: float) -> float:
        """Gain that brings a pure tone from its loudest direction and ear back to the source level.

        KEMAR's response is far from flat (about 13 dB less at 250 Hz than at 1.5 kHz), so without this
        the pitch-coded elevation would also change the loudness.
        """
        bins = np.fft.rfftfreq(self.fft_len, 1.0 / self.sample_rate_hz)
        return float(1.0 / np.interp(frequency_hz, bins, self.loudest))

    def nearest(self, azimuth_deg: float, elevation_deg: float) -> int:
        """Index of the measured direction closest in angle."""
        az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
        target = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
        return int(np.argmax(self.unit_vectors @ target))

    def convolve(self, mono: np.ndarray, index: int) -> np.ndarray:
        """Overlap-add convolution of a mono sound with one direction's HRIR pair: (n + taps - 1, 2) float32."""
        hop = self.fft_len - self.hrir_len + 1
        blocks = -(-len(mono) // hop)
        padded = np.zeros(blocks * hop, dtype=np.float32)
        padded[: len(mono)] = mono
        spectra = np.fft.rfft(padded.reshape(blocks, hop), n=self.fft_len, axis=1)
        pieces = np.fft.irfft(spectra[:, None, :] * self.spectra[index][None], n=self.fft_len, axis=2)
        out = np.zeros((2, (blocks - 1) * hop + self.fft_len), dtype=np.float32)
        for b in range(blocks):
            out[:, b * hop : b * hop + self.fft_len] += pieces[b]
        return np.ascontiguousarray(out[:, : len(mono) + self.hrir_len - 1].T)


def tone_frequency_hz(elevation_deg: float, min_elevation_deg: float, max_elevation_deg: float) -> float:
    """250 Hz at or below the lowest elevation to 1492 Hz at or above the highest, log-spaced between."""
    span = max_elevation_deg - min_elevation_deg
    x = min(max((elevation_deg - min_elevation_deg) / span, 0.0), 1.0)
    return float(TONE_LOW_HZ * (TONE_HIGH_HZ / TONE_LOW_HZ) ** x)


def distance_gain(distance_m: float, reference_m: float, floor_db: float) -> float:
    """Inverse-distance amplitude: 1 at or inside `reference_m`, reference/d beyond, never below the floor.

    A distance of 0 or less means "not given" and plays at the reference level.
    """
    if distance_m <= reference_m:
        return 1.0
    return max(reference_m / distance_m, 10.0 ** (floor_db / 20.0))


@dataclass(frozen=True)
class SpatialRenderer:
    hrirs: HrirSet
    level: float = 0.5
    min_elevation_deg: float = -30.0
    max_elevation_deg: float = 30.0
    reference_distance_m: float = 1.0
    distance_floor_db: float = -30.0

    def _placed_tone(
        self, frequency_hz: float, duration_s: float, gain: float, azimuth_deg: float, elevation_deg: float
    ) -> np.ndarray:
        h = self.hrirs
        mono = tone(frequency_hz, duration_s, h.sample_rate_hz) * np.float32(gain * h.tone_gain(frequency_hz))
        return h.convolve(mono, h.nearest(azimuth_deg, elevation_deg))

    def tone(
        self, azimuth_deg: float, elevation_deg: float, distance_m: float, duration_s: float, frequency_hz: float = 0.0
    ) -> np.ndarray:
        """An obstacle's tone: pitch from elevation (unless `frequency_hz` > 0), gain from distance."""
        f = frequency_hz or tone_frequency_hz(elevation_deg, self.min_elevation_deg, self.max_elevation_deg)
        gain = self.level * distance_gain(distance_m, self.reference_distance_m, self.distance_floor_db)
        return self._placed_tone(f, duration_s, gain, azimuth_deg, elevation_deg)

    def beacon(
        self, azimuth_deg: float, duration_s: float = BEACON_S, frequency_hz: float = 0.0, diffuse: bool = False
    ) -> np.ndarray:
        """The direction beacon: azimuth only, at ear level, at the reference loudness. Diffuse (the position is
        too uncertain near a waypoint to point anywhere): the same tone in both ears, from no direction."""
        f = frequency_hz or tone_frequency_hz(0.0, self.min_elevation_deg, self.max_elevation_deg)
        if diffuse:
            mono = tone(f, duration_s, self.hrirs.sample_rate_hz) * np.float32(self.level)
            return np.column_stack([mono, mono])
        return self._placed_tone(f, duration_s, self.level, azimuth_deg, 0.0)
