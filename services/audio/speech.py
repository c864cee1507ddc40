"""Offline speech for voice warnings (seed 004 §3.3: short phrases such as "urgent vehicle", stereo-encoded
to the side of the obstacle): an engine turns text into samples, and `Speech` resamples them to the output
rate, normalises the peak and caches each phrase in memory (and, if given a folder, on disk), so only the
first utterance of a phrase pays for synthesis. `EspeakNg` runs Debian's espeak-ng (`--stdout`, WAV on
stdout); any other engine fits behind the `SpeechEngine` protocol.
"""

from __future__ import annotations

import hashlib
import io
import shutil
import subprocess
import wave
from collections import OrderedDict
from math import gcd
from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.signal import resample_poly

MAX_TEXT_CHARS = 500


class SpeechError(Exception):
    """Speech cannot be produced; the message is one line."""


class SpeechEngine(Protocol):
    @property
    def cache_key(self) -> str:
        """Names the engine and every setting that changes its output (voice, rate...)."""
        ...

    def synthesise(self, text: str) -> tuple[np.ndarray, int]:
        """Mono float32 samples in [-1, 1] and their sample rate; raises SpeechError."""
        ...


class EspeakNg:
    def __init__(
        self,
        voice: str = "en-us",
        words_per_minute: int = 175,
        pitch: int = 50,
        executable: str = "espeak-ng",
        timeout_s: float = 10.0,
    ) -> None:
        path = shutil.which(executable)
        if path is None:
            raise SpeechError(f"{executable} not found on PATH (apt-get install espeak-ng)")
        self.path = path
        self.voice = voice
        self.words_per_minute = words_per_minute
        self.pitch = pitch
        self.timeout_s = timeout_s

    @property
    def cache_key(self) -> str:
        return f"espeak-ng:{self.voice}:{self.words_per_minute}:{self.pitch}"

    def synthesise(self, text: str) -> tuple[np.ndarray, int]:
        # Text goes in on stdin, so a phrase starting with "-" is never taken for an option.
        cmd = [
            self.path,
            "--stdout",
            "--stdin",
            "-v",
            self.voice,
            "-s",
            str(self.words_per_minute),
            "-p",
            str(self.pitch),
        ]
        try:
            done = subprocess.run(cmd, input=text.encode(), capture_output=True, timeout=self.timeout_s, check=False)
        except subprocess.TimeoutExpired:
            raise SpeechError(f"espeak-ng took over {self.timeout_s} s for {text[:40]!r}") from None
        if done.returncode != 0 or not done.stdout:
            detail = done.stderr.decode(errors="replace").strip().splitlines()[:1] or ["no audio"]
            raise SpeechError(f"espeak-ng failed (voice {self.voice!r}): {detail[0]}")
        return read_wav_mono(done.stdout)


def read_wav_mono(data: bytes) -> tuple[np.ndarray, int]:
    """16-bit PCM WAV bytes to mono float32. espeak-ng streams with a bogus length; the data present is read."""
    with wave.open(io.BytesIO(data)) as w:
        if w.getsampwidth() != 2:
            raise SpeechError(f"expected 16-bit WAV, got {8 * w.getsampwidth()}-bit")
        channels, rate = w.getnchannels(), w.getframerate()
        pcm = w.readframes(w.getnframes())
    samples = np.frombuffer(pcm[: len(pcm) - len(pcm) % (2 * channels)], dtype="<i2").reshape(-1, channels)
    return (samples.mean(axis=1) / 32768.0).astype(np.float32), rate


class Speech:
    def __init__(
        self,
        engine: SpeechEngine,
        sample_rate_hz: int,
        level: float = 0.7,
        cache_dir: Path | None = None,
        max_phrases: int = 256,
    ) -> None:
        self.engine = engine
        self.sample_rate_hz = sample_rate_hz
        self.level = level
        self.cache_dir = cache_dir
        self.max_phrases = max_phrases
        self._phrases: OrderedDict[str, np.ndarray] = OrderedDict()
        self.synthesised = 0  # phrases the engine had to speak (neither cache had them)

    def _key(self, text: str) -> str:
        key = f"{self.engine.cache_key}|{self.sample_rate_hz}|{self.level}|{text}"
        return hashlib.sha1(key.encode()).hexdigest()

    def render(self, text: str) -> np.ndarray:
        """Mono float32 at the output rate, peak at `level`; read-only (shared with the cache)."""
        text = " ".join(text.split())
        if not text:
            raise SpeechError("speech cue with no text")
        if len(text) > MAX_TEXT_CHARS:
            raise SpeechError(f"speech text of {len(text)} characters (at most {MAX_TEXT_CHARS})")
        key = self._key(text)
        samples = self._phrases.get(key)
        if samples is not None:
            self._phrases.move_to_end(key)
            return samples
        path = self.cache_dir / f"{key}.npy" if self.cache_dir else None
        if path is not None and path.exists():
            samples = np.load(path)
        else:
            samples = self._synthesise(text)
            if path is not None:
                path.parent.mkdir(parents=True, exist_ok=True)
                tmp = path.with_suffix(".tmp.npy")
                np.save(tmp, samples)
                tmp.replace(path)
        samples.flags.writeable = False
        self._phrases[key] = samples
        if len(self._phrases) > self.max_phrases:
            self._phrases.popitem(last=False)
        return samples

    def _synthesise(self, text: str) -> np.ndarray:
        raw, rate = self.engine.synthesise(text)
        self.synthesised += 1
        if rate != self.sample_rate_hz:
            g = gcd(rate, self.sample_rate_hz)
            raw = resample_poly(raw, self.sample_rate_hz // g, rate // g)
        peak = float(np.abs(raw).max()) if len(raw) else 0.0
        if peak == 0.0:
            raise SpeechError(f"the engine produced silence for {text[:40]!r}")
        return (raw.astype(np.float64) * (self.level / peak)).astype(np.float32)  # in float32 it could round over
