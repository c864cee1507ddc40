"""Audio rendering costs: Cue proto to samples per kind (beep with a new and with a cached burst, spatial
tone, beacon, speech the first time a phrase is said and from the phrase cache), the mixer's cost per
output block with a busy mix, and start-up (HRIR load). Each is timed in wall and in thread CPU time: on
a shared machine the wall tail is other processes taking the core. Writes bench/results/audio_render.json.

    .venv/bin/python -m bench.audio_render [--n 300]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np

from bench.common import percentiles_ms, write_results
from services.audio.beeps import render_beeps
from services.audio.render import AudioSettings, Renderer, build_mixer
from services.audio.spatial import HrirSet
from services.guidance.beep_table import BEEP_TABLES
from wayfinder.msgs import audio_pb2 as A

# Seed 004 Table 2's sound patterns.
TABLE = BEEP_TABLES["seed002_6x2"]  # guidance decides the beep; this measures rendering it
PHRASES = [
    "urgent vehicle",
    "urgent bicycle",
    "normal vehicle",
    "urgent people",
    "urgent obstruction",
    "normal bicycle",
    "normal people",
    "normal obstruction",
]


WALL: dict[str, list[float]] = {}
CPU: dict[str, list[float]] = {}


def measure(key: str, fn: Callable[[], object]) -> None:
    c0, t0 = time.thread_time(), time.perf_counter()
    fn()
    WALL.setdefault(key, []).append((time.perf_counter() - t0) * 1e3)
    CPU.setdefault(key, []).append((time.thread_time() - c0) * 1e3)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=300, help="renders per kind")
    args = parser.parse_args()
    settings = AudioSettings()
    rng = np.random.default_rng(0)
    t0 = time.perf_counter()
    hrirs = HrirSet.load(settings.hrtf_sofa, settings.sample_rate_hz)
    load_ms = (time.perf_counter() - t0) * 1e3
    renderer = Renderer(settings, hrirs=hrirs)
    if renderer.speech is None:
        raise SystemExit(f"bench needs speech: {renderer.speech_error}")

    for _ in range(args.n):
        render_beeps.cache_clear()
        range_m = rng.uniform(0, 4)
        sector, band = TABLE.layout.bin_of(np.array([rng.uniform(-60, 60)]), np.array([range_m]))
        b = TABLE.beep(int(sector[0]), int(band[0]), range_m)
        beep = A.Cue(
            kind=A.CUE_KIND_BEEP,
            frequency_hz=b.frequency_hz,
            repetitions=b.repetitions,
            channel=b.channel,
            duration_s=b.length_s,
            interval_s=b.interval_s,
        )
        measure("beep_new_ms", lambda c=beep: renderer.render(c))
        measure("beep_cached_ms", lambda c=beep: renderer.render(c))
        tone = A.Cue(
            kind=A.CUE_KIND_TONE,
            azimuth_deg=rng.uniform(-60, 60),
            elevation_deg=rng.uniform(-30, 30),
            distance_m=rng.uniform(0.5, 6),
        )
        measure("tone_ms", lambda c=tone: renderer.render(c))
        beacon = A.Cue(kind=A.CUE_KIND_BEACON, azimuth_deg=rng.uniform(-180, 180))
        measure("beacon_ms", lambda c=beacon: renderer.render(c))
    for phrase in PHRASES:
        measure("speech_first_ms", lambda p=phrase: renderer.render(A.Cue(kind=A.CUE_KIND_SPEECH, text=p)))
    for i in range(args.n):
        speech = A.Cue(kind=A.CUE_KIND_SPEECH, text=PHRASES[i % len(PHRASES)], channel=A.AUDIO_CHANNEL_LEFT)
        measure("speech_cached_ms", lambda c=speech: renderer.render(c))

    mixer = build_mixer(settings)
    mixer.submit(renderer.render(A.Cue(kind=A.CUE_KIND_BEACON, azimuth_deg=-30)))
    for k in range(2000):
        if k % 40 == 0:
            mixer.submit(renderer.render(A.Cue(kind=A.CUE_KIND_TONE, azimuth_deg=20, elevation_deg=5)))
            mixer.submit(renderer.render(A.Cue(kind=A.CUE_KIND_SPEECH, text=PHRASES[k % 8], deadline_ms=60000)))
        measure("mixer_pull_ms", lambda: mixer.pull(settings.block_frames))

    results: dict = {key: percentiles_ms(values) for key, values in WALL.items()}
    results["cpu"] = {key: percentiles_ms(values) for key, values in CPU.items()}
    results["block_period_ms"] = round(settings.block_frames / settings.sample_rate_hz * 1e3, 3)
    results["hrir_load_ms"] = round(load_ms, 1)
    results["settings"] = {
        "sample_rate_hz": settings.sample_rate_hz,
        "block_frames": settings.block_frames,
        "speech_voice": settings.speech_voice,
        "hrirs": str(settings.hrtf_sofa),
    }
    print(f"{'what':<20}{'p50 ms':>10}{'p95 ms':>10}{'cpu p50':>10}{'cpu p95':>10}{'count':>8}")
    for key in WALL:
        r, c = results[key], results["cpu"][key]
        print(
            f"{key:<20}{r['p50_ms']:>10.3f}{r['p95_ms']:>10.3f}{c['p50_ms']:>10.3f}{c['p95_ms']:>10.3f}{r['count']:>8}"
        )
    print(f"HRIR load {load_ms:.1f} ms; block period {results['block_period_ms']} ms")
    print(f"wrote {write_results('audio_render', results)}")


if __name__ == "__main__":
    main()
