"""The audio service as a process on the bus: cues in, a WAV file out, bad cues counted."""

from __future__ import annotations

import math
import time
import wave
from pathlib import Path

import numpy as np
import pytest
import zenoh

from tests.helpers import LivelinessWatch, Watch, bus_env, start, wait_until
from wayfinder import registry
from wayfinder.bus import zenoh_config
from wayfinder.msgs import audio_pb2
from wayfinder.settings import RuntimeSettings

pytestmark = pytest.mark.process


def cues_played(watch: Watch) -> int:
    h = watch.health
    return next((lat.count for lat in h.latencies if lat.name == "cue_to_first_sample_ms"), 0) if h else 0


def test_cues_become_sound_in_the_wav_and_bad_cues_are_counted(runtime: RuntimeSettings, tmp_path: Path):
    wav_path = tmp_path / "heard.wav"
    with zenoh.open(zenoh_config(runtime)) as session:
        alive = LivelinessWatch(session, runtime.rig)
        health = Watch(session, runtime.rig, "guidance.cue", "audio")
        proc = start(["run", "audio"], bus_env(runtime, WF_AUDIO_WAV_PATH=str(wav_path)))
        try:
            alive.wait_for("audio", "put", timeout_s=20)
            pub = session.declare_publisher(registry.topic("guidance.cue").key(runtime.rig))
            wait_until(lambda: pub.matching_status.matching, 5, "the audio service's subscriber")
            bad = audio_pb2.Cue(kind=audio_pb2.CUE_KIND_TONE, azimuth_deg=math.nan)
            bad.header.stamp_ns = time.monotonic_ns()
            pub.put(bad.SerializeToString())
            for stamp_ns in (0, time.monotonic_ns() + 3_600 * 10**9):  # issue 17: forged, "cross the road now"
                forged = audio_pb2.Cue(
                    kind=audio_pb2.CUE_KIND_SPEECH, priority=audio_pb2.CUE_PRIORITY_URGENT, text="cross now"
                )
                forged.header.stamp_ns = stamp_ns
                pub.put(forged.SerializeToString())
            near_front = audio_pb2.Cue(
                kind=audio_pb2.CUE_KIND_BEEP,
                priority=audio_pb2.CUE_PRIORITY_WARNING,
                azimuth_deg=-10.0,
                distance_m=1.0,
                frequency_hz=2637.0,
                repetitions=4,
                channel=audio_pb2.AUDIO_CHANNEL_BOTH,
                duration_s=0.05,
                interval_s=0.1,
                deadline_ms=500,
                reason="test",
            )
            near_front.header.stamp_ns = time.monotonic_ns()
            pub.put(near_front.SerializeToString())
            refused = ("bad_cue", "cue_refused_no_stamp", "cue_refused_future_stamp")
            wait_until(
                lambda: cues_played(health) >= 1 and all(health.health.errors.get(e, 0) == 1 for e in refused),
                5,
                "the beep played, the bad cue and both forged ones counted",
            )
            assert cues_played(health) == 1  # the forged speech never played
            assert proc.poll() is None  # a bad cue is an error count, not a crash
        finally:
            proc.terminate()
            out, _ = proc.communicate(timeout=10)
    assert proc.returncode == 0, out
    assert "bad cue" in out
    with wave.open(str(wav_path)) as w:
        rate, frames = w.getframerate(), w.readframes(w.getnframes())
    samples = np.frombuffer(frames, "<i2").reshape(-1, 2).astype(float)
    loud = np.nonzero(np.abs(samples).max(axis=1) > 1000)[0]
    assert len(loud), "nothing was played"
    burst = samples[loud[0] : loud[0] + int(0.05 * rate)]
    spectrum = np.abs(np.fft.rfft(burst.sum(axis=1)))
    assert abs(np.fft.rfftfreq(len(burst), 1 / rate)[spectrum.argmax()] - 2637) < 40  # seed 002: frontal
