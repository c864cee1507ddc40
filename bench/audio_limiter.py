"""The audio limiter's cost and effect: `Limiter.process` per block of the service's size (5.8 ms) and of 20 ms,
turning every frame down and with nothing to do; `Mixer.pull` per block through the loudest overlap the service
makes (a phrase, a beep over it at the nearest range, four close tones, the diffuse beacon), with the limiter at
its ceiling and idle (a ceiling 40 dB up), pulled in turn so both see the same machine; and that overlap's peak,
summed and limited. Wall and thread CPU time as in bench.audio_render. Writes bench/results/audio_limiter.json.

    .venv/bin/python -m bench.audio_limiter [--n 2000]
"""

from __future__ import annotations

import argparse

import numpy as np

from bench.audio_render import CPU, WALL, measure
from bench.common import percentiles_ms, write_results
from services.audio.limiter import Limiter
from services.audio.mixer import Mixer, MixerConfig, RenderedCue
from services.audio.render import AudioSettings, Renderer
from wayfinder.msgs import audio_pb2 as A

OVERLAP_BLOCKS = 200


def loudest_overlap(renderer: Renderer, priority: int) -> tuple[list[RenderedCue], list[RenderedCue]]:
    """What starts at once, and what comes 4 blocks later (the beep over the phrase, the tones)."""
    first = [
        renderer.render(A.Cue(kind=A.CUE_KIND_BEACON, channel=A.AUDIO_CHANNEL_BOTH)),
        renderer.render(A.Cue(kind=A.CUE_KIND_SPEECH, text="urgent vehicle ahead, stop", priority=priority)),
    ]
    beep = A.Cue(
        kind=A.CUE_KIND_BEEP,
        priority=priority,
        frequency_hz=2637,
        repetitions=4,
        duration_s=0.05,
        interval_s=0.1,
        channel=A.AUDIO_CHANNEL_BOTH,
    )
    later = [renderer.render(beep)] + [
        renderer.render(A.Cue(kind=A.CUE_KIND_TONE, azimuth_deg=a, distance_m=0.2, priority=priority))
        for a in (-60, -20, 20, 60)
    ]
    return first, later


def play(mixers: dict[str, Mixer], cues: tuple[list[RenderedCue], list[RenderedCue]], frames: int) -> dict:
    """The overlap through each mixer, block by block in turn, timing every pull; the sound each made."""
    out: dict[str, list[np.ndarray]] = {name: [] for name in mixers}
    for k in range(OVERLAP_BLOCKS):
        for name, mixer in mixers.items():
            for cue in cues[0] if k == 0 else cues[1] if k == 4 else []:
                mixer.submit(cue)
            measure(f"mixer_pull_{name}_ms", lambda m=mixer, o=out[name]: o.append(m.pull(frames)))
    return {name: np.concatenate(blocks) for name, blocks in out.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=2000, help="blocks per measurement")
    args = parser.parse_args()
    settings = AudioSettings()
    rate = settings.sample_rate_hz
    rng = np.random.default_rng(0)
    for frames in (settings.block_frames, round(0.020 * rate)):
        for name, level in (("loud", 3.0), ("quiet", 0.5)):  # every frame over the ceiling, or none
            limiter = Limiter(rate, settings.ceiling_db)
            block = rng.uniform(-level, level, (frames, 2)).astype(np.float32)
            for _ in range(args.n):
                measure(f"limiter_{name}_{frames}_ms", lambda lim=limiter, b=block: lim.process(b))

    renderer = Renderer(settings)
    if renderer.speech is None:
        raise SystemExit(f"bench needs speech: {renderer.speech_error}")
    peaks = {}
    for priority in (A.CUE_PRIORITY_WARNING, A.CUE_PRIORITY_URGENT):
        cues = loudest_overlap(renderer, priority)
        for _ in range(max(1, args.n // OVERLAP_BLOCKS)):
            mixers = {
                "limiting": Mixer(MixerConfig(rate, ceiling_db=settings.ceiling_db)),
                "idle": Mixer(MixerConfig(rate, ceiling_db=40.0)),
            }
            sound = play(mixers, cues, settings.block_frames)
        summed, limited = np.abs(sound["idle"]).max(), np.abs(sound["limiting"]).max()
        peaks[A.CuePriority.Name(priority)] = {
            "summed_peak": round(float(summed), 4),
            "summed_peak_dbfs": round(float(20 * np.log10(summed)), 2),
            "samples_over_full_scale": int((np.abs(sound["idle"]) >= 1.0).sum()),
            "limited_peak": round(float(limited), 4),
            "limited_peak_dbfs": round(float(20 * np.log10(limited)), 2),
        }

    results: dict = {key: percentiles_ms(values) for key, values in WALL.items()}
    results["cpu"] = {key: percentiles_ms(values) for key, values in CPU.items()}
    results["loudest_overlap"] = peaks
    results["block_period_ms"] = round(settings.block_frames / rate * 1e3, 3)
    results["settings"] = {
        "sample_rate_hz": rate,
        "block_frames": settings.block_frames,
        "ceiling_db": settings.ceiling_db,
    }
    print(f"{'what':<26}{'p50 ms':>10}{'p95 ms':>10}{'cpu p50':>10}{'cpu p95':>10}{'count':>8}")
    for key in WALL:
        r, c = results[key], results["cpu"][key]
        print(
            f"{key:<26}{r['p50_ms']:>10.3f}{r['p95_ms']:>10.3f}{c['p50_ms']:>10.3f}{c['p95_ms']:>10.3f}{r['count']:>8}"
        )
    for name, p in peaks.items():
        print(f"{name}: summed {p['summed_peak_dbfs']:+.1f} dBFS, limited {p['limited_peak_dbfs']:+.1f} dBFS")
    print(f"wrote {write_results('audio_limiter', results)}")


if __name__ == "__main__":
    main()
