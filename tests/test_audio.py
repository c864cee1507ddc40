"""The audio service's rendering, judged by analysing the sound it makes: spectra, channel energies, burst
counts, interaural level and time differences, levels under ducking, and the timing of a written WAV file.
Real parts throughout: the MIT KEMAR HRIRs from libmysofa1, espeak-ng, the stdlib WAV writer."""

from __future__ import annotations

import itertools
import json
import shutil
import threading
import time
import wave

import numpy as np
import pytest

from services.audio.limiter import Limiter, ceiling_gain
from services.audio.mixer import Mixer, MixerConfig
from services.audio.render import AudioSettings, CueError, Renderer, build_mixer
from services.audio.sinks import AudioDeviceError, NullSink, SoundDeviceSink, WavSink, run_output_loop
from services.audio.spatial import HrirSet
from services.audio.speech import EspeakNg, Speech, SpeechError
from services.guidance.beep_table import BEEP_TABLES, BeepTable
from tests.helpers import bound_ms, bound_s
from wayfinder.msgs import audio_pb2 as A
from wayfinder.msgs import header_pb2

RATE = 44100
BLOCK = 256
DELAY = Mixer(MixerConfig(sample_rate_hz=RATE)).latency_frames  # the limiter's look-ahead
needs_espeak = pytest.mark.skipif(shutil.which("espeak-ng") is None, reason="espeak-ng not installed")


@pytest.fixture(scope="module")
def hrirs() -> HrirSet:
    return HrirSet.load(sample_rate_hz=RATE)


@pytest.fixture(scope="module")
def renderer(hrirs: HrirSet) -> Renderer:
    return Renderer(AudioSettings(), hrirs=hrirs)


def cue(kind: int, **fields: object) -> A.Cue:
    stamp_ns = fields.pop("stamp_ns", 0)
    return A.Cue(kind=kind, header=header_pb2.Header(stamp_ns=stamp_ns), **fields)


TABLE_5 = BEEP_TABLES["seed002_6x2"]


def guidance_beep(
    azimuth_deg: float, distance_m: float, table: BeepTable = TABLE_5, smooth_rate: bool = False, **fields: object
) -> A.Cue:
    """The BEEP cue guidance sends for a hazard held in the bin at this azimuth and range."""
    sector, band = (int(i[0]) for i in table.layout.bin_of(np.array([azimuth_deg]), np.array([distance_m])))
    b = table.beep(sector, band, distance_m, smooth_rate)
    return cue(
        A.CUE_KIND_BEEP,
        azimuth_deg=azimuth_deg,
        distance_m=distance_m,
        frequency_hz=b.frequency_hz,
        repetitions=b.repetitions,
        channel=b.channel,
        duration_s=b.length_s,
        interval_s=b.interval_s,
        **fields,
    )


def peak_hz(x: np.ndarray) -> float:
    spectrum = np.abs(np.fft.rfft(x * np.hanning(len(x)), n=1 << 18))
    return float(np.fft.rfftfreq(1 << 18, 1 / RATE)[np.argmax(spectrum)])


def bursts(x: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) frames of the sounding stretches of a signal, gaps under 10 ms bridged."""
    env = np.abs(x) > 0.02 * np.abs(x).max()
    loud = np.flatnonzero(env)
    if len(loud) == 0:
        return []
    splits = np.flatnonzero(np.diff(loud) > 0.010 * RATE)
    starts = np.concatenate([[loud[0]], loud[splits + 1]])
    ends = np.concatenate([loud[splits], [loud[-1]]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def rms_db(x: np.ndarray) -> float:
    return 10 * np.log10(np.mean(np.square(x, dtype=np.float64)) + 1e-30)


def right_ear_delay_ms(stereo: np.ndarray) -> float:
    """Lag of the right ear behind the left, by cross-correlation over +-1 ms."""
    left, right = stereo[:, 0].astype(np.float64), stereo[:, 1].astype(np.float64)
    max_lag = int(0.001 * RATE)
    n = len(left) - 2 * max_lag
    lags = np.arange(-max_lag, max_lag + 1)
    scores = [np.dot(left[max_lag : max_lag + n], right[max_lag + d : max_lag + d + n]) for d in lags]
    return float(lags[int(np.argmax(scores))] / RATE * 1000)


# -- beeps: seed 002 Tables 1 and 5, transcribed in the seed's own orientation (negative angles on the right)
SEED_TABLE_1 = {  # seed sector -> [(band far..near) (frequency, repetitions, channel)]
    (-60, -30): [(261, 1, "right"), (261, 2, "right"), (261, 6, "right")],
    (-30, 0): [(2637, 1, "right"), (2637, 2, "both"), (2637, 6, "both")],
    (0, 30): [(2637, 1, "left"), (2637, 2, "both"), (2637, 6, "both")],
    (30, 60): [(261, 1, "left"), (261, 2, "left"), (261, 6, "left")],
}
SEED_TABLE_1_RANGES_M = [3.75, 2.25, 0.75]  # middles of 4.5-3, 3-1.5, 1.5-0 m
SEED_TABLE_5 = {
    (-60, -20): [(261, 1, "right"), (261, 1, "right")],
    (-20, 0): [(2637, 1, "right"), (2637, 4, "both")],
    (0, 20): [(2637, 1, "left"), (2637, 4, "both")],
    (20, 60): [(261, 1, "left"), (261, 1, "left")],
}
SEED_TABLE_5_RANGES_M = [3.0, 1.0]


def beep_cases(table: dict, ranges_m: list[float]) -> list[tuple[float, float, int, int, str]]:
    cases = []
    for (lo, hi), row in table.items():
        for range_m, (f, reps, channel) in zip(ranges_m, row, strict=True):
            cases.append((-(lo + hi) / 2, range_m, f, reps, channel))  # ours: positive azimuth to the right
    return cases


def heard_channel(stereo: np.ndarray) -> str:
    energy = np.square(stereo, dtype=np.float64).sum(axis=0)
    if energy[0] > 0 and energy[1] > 0:
        assert energy[0] == pytest.approx(energy[1], rel=1e-6)
        return "both"
    assert energy.max() > 0
    return "left" if energy[0] > 0 else "right"


@pytest.mark.parametrize(
    ("grid", "cases"),
    [
        ("seed002_4x3", beep_cases(SEED_TABLE_1, SEED_TABLE_1_RANGES_M)),
        ("seed002_6x2", beep_cases(SEED_TABLE_5, SEED_TABLE_5_RANGES_M)),
    ],
)
@pytest.mark.unit
def test_beep_tables_frequency_repetitions_channel(renderer: Renderer, grid: str, cases: list) -> None:
    """Guidance's decision (its table for the grid) as the audio service renders it, against the seed's tables."""
    for azimuth_deg, range_m, f, reps, channel in cases:
        stereo = renderer.render(guidance_beep(azimuth_deg, range_m, BEEP_TABLES[grid])).samples
        where = f"{grid} azimuth {azimuth_deg} range {range_m}"
        assert heard_channel(stereo) == channel, where
        mono = stereo.sum(axis=1)
        found = bursts(mono)
        assert len(found) == reps, where
        for start, end in found:
            assert (end - start + 1) / RATE == pytest.approx(0.050, abs=0.002), where
            assert peak_hz(mono[start : end + 1]) == pytest.approx(f, abs=2.0), where


@pytest.mark.unit
def test_beeps_have_raised_cosine_ramps(renderer: Renderer) -> None:
    mono = renderer.render(guidance_beep(10, 3.0)).samples.max(axis=1)
    ramp = int(0.005 * RATE)
    assert abs(mono[0]) < 1e-3 and abs(mono[len(mono) - 1]) < 1e-2
    envelope_early = np.abs(mono[: ramp // 4]).max()
    assert envelope_early < 0.2 * np.abs(mono).max()  # still rising after 1.25 ms: no click


@pytest.mark.unit
def test_smooth_rate_rises_with_nearness(renderer: Renderer) -> None:
    intervals, counts = [], []
    for range_m in np.linspace(4.4, 0.05, 12):
        beep = guidance_beep(-10, range_m, BEEP_TABLES["seed002_4x3"], smooth_rate=True)
        mono = renderer.render(beep).samples.sum(axis=1)
        starts = [s for s, _ in bursts(mono)]
        counts.append(len(starts))
        if len(starts) > 1:
            intervals.append(np.diff(starts).mean() / RATE)
    assert counts[0] == 1 and counts[-1] == 6  # Table 1's far and near ends
    assert all(a <= b for a, b in itertools.pairwise(counts))
    assert all(a > b for a, b in itertools.pairwise(intervals))  # onsets ever closer
    assert len(set(np.round(intervals, 4))) == len(intervals)  # no steps: every distance its own rate


@pytest.mark.unit
def test_table_5_lateral_repetitions_stay_constant_with_smooth_rate(renderer: Renderer) -> None:
    for range_m in (3.9, 2.0, 0.3):
        mono = renderer.render(guidance_beep(45, range_m, smooth_rate=True)).samples.sum(axis=1)
        assert len(bursts(mono)) == 1


@pytest.mark.unit
def test_a_beep_sounds_as_its_cue_says_wherever_it_is(renderer: Renderer) -> None:
    stereo = renderer.render(
        cue(
            A.CUE_KIND_BEEP,
            azimuth_deg=-90,
            frequency_hz=1000,
            repetitions=3,
            duration_s=0.05,
            channel=A.AUDIO_CHANNEL_RIGHT,
        )
    ).samples
    assert heard_channel(stereo) == "right" and len(bursts(stereo[:, 1])) == 3
    assert peak_hz(stereo[:, 1]) == pytest.approx(1000, abs=3)


@pytest.mark.parametrize(
    "bad",
    [
        cue(A.CUE_KIND_BEEP, azimuth_deg=0, distance_m=1.0),  # no sound decided: audio never guesses one
        cue(A.CUE_KIND_BEEP, frequency_hz=2637, repetitions=4, duration_s=0.05, channel=A.AUDIO_CHANNEL_SPATIAL),
        cue(A.CUE_KIND_TONE, azimuth_deg=float("nan")),
        cue(A.CUE_KIND_SPEECH, text="   "),
        cue(A.CUE_KIND_UNSPECIFIED),
        cue(A.CUE_KIND_BEEP, frequency_hz=500, repetitions=500, duration_s=0.05, channel=A.AUDIO_CHANNEL_LEFT),
        cue(A.CUE_KIND_TONE, duration_s=3600),
        cue(A.CUE_KIND_BEACON, frequency_hz=30000),
    ],
)
@pytest.mark.unit
def test_bad_cues_raise_one_line_cue_error(renderer: Renderer, bad: A.Cue) -> None:
    with pytest.raises(CueError) as err:
        renderer.render(bad)
    assert "\n" not in str(err.value) and str(err.value)


# -- spatial tones and beacon -------------------------------------------------------------------------
@pytest.mark.parametrize("kind", [A.CUE_KIND_TONE, A.CUE_KIND_BEACON])
@pytest.mark.unit
def test_left_sounds_are_louder_and_earlier_in_the_left_ear(renderer: Renderer, kind: int) -> None:
    for azimuth_deg, side in ((-60, 1), (-90, 1), (60, -1), (90, -1)):
        stereo = renderer.render(cue(kind, azimuth_deg=azimuth_deg, elevation_deg=-30, distance_m=1)).samples
        ild_db = rms_db(stereo[:, 0]) - rms_db(stereo[:, 1])
        assert side * ild_db > 1.0, (azimuth_deg, ild_db)
        delay_ms = right_ear_delay_ms(stereo)
        assert 0.2 < side * delay_ms < 1.0, (azimuth_deg, delay_ms)
    ahead = renderer.render(cue(kind, azimuth_deg=0, elevation_deg=-30, distance_m=1)).samples
    assert abs(rms_db(ahead[:, 0]) - rms_db(ahead[:, 1])) < 0.5
    assert abs(right_ear_delay_ms(ahead)) < 0.05


@pytest.mark.unit
def test_tone_pitch_follows_elevation(renderer: Renderer) -> None:
    expected = {-40: 250.0, -30: 250.0, 0: (250 * 1492) ** 0.5, 30: 1492.0, 45: 1492.0}
    found = {}
    for elevation_deg, f in expected.items():
        stereo = renderer.render(cue(A.CUE_KIND_TONE, azimuth_deg=20, elevation_deg=elevation_deg)).samples
        found[elevation_deg] = peak_hz(stereo[:, 0])
        assert found[elevation_deg] == pytest.approx(f, rel=0.005), elevation_deg
    ladder = [
        peak_hz(renderer.render(cue(A.CUE_KIND_TONE, elevation_deg=e)).samples[:, 0]) for e in (-30, -15, 0, 15, 30)
    ]
    assert all(a < b for a, b in itertools.pairwise(ladder))


@pytest.mark.unit
def test_tone_loudness_falls_6_db_per_doubling_of_distance(renderer: Renderer) -> None:
    def level(distance_m: float) -> float:
        return rms_db(renderer.render(cue(A.CUE_KIND_TONE, azimuth_deg=-20, distance_m=distance_m)).samples)

    assert level(0.5) == pytest.approx(level(1.0), abs=0.01)
    assert level(1.0) - level(2.0) == pytest.approx(6.02, abs=0.05)
    assert level(2.0) - level(4.0) == pytest.approx(6.02, abs=0.05)
    assert level(1.0) - level(500.0) == pytest.approx(30.0, abs=0.05)  # the floor


@pytest.mark.unit
def test_beacon_is_50_ms_and_ignores_distance_and_elevation(renderer: Renderer) -> None:
    plain = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=30)).samples
    other = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=30, distance_m=8, elevation_deg=40)).samples
    np.testing.assert_array_equal(plain, other)
    ((start, end),) = bursts(plain[:, 1])
    assert 0.050 <= (end - start) / RATE <= 0.050 + 512 / RATE


@pytest.mark.unit
def test_a_diffuse_beacon_points_nowhere(renderer: Renderer) -> None:
    pointed = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=-60)).samples
    assert rms_db(pointed[:, 0]) - rms_db(pointed[:, 1]) > 3
    diffuse = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=-60, channel=A.AUDIO_CHANNEL_BOTH)).samples
    np.testing.assert_array_equal(diffuse[:, 0], diffuse[:, 1])
    assert rms_db(diffuse[:, 0]) > -40


@pytest.mark.unit
def test_48k_output_resamples_the_hrirs() -> None:
    r = Renderer(AudioSettings(sample_rate_hz=48000))
    stereo = r.render(cue(A.CUE_KIND_TONE, azimuth_deg=-60, elevation_deg=30)).samples
    spectrum = np.abs(np.fft.rfft(stereo[:, 0], n=1 << 18))
    assert np.fft.rfftfreq(1 << 18, 1 / 48000)[np.argmax(spectrum)] == pytest.approx(1492, abs=2)
    assert rms_db(stereo[:, 0]) > rms_db(stereo[:, 1])


# -- speech -----------------------------------------------------------------------------------------
@needs_espeak
@pytest.mark.realtime
def test_speech_is_synthesised_once_then_cached(tmp_path) -> None:
    speech = Speech(EspeakNg(), RATE, cache_dir=tmp_path)
    t0 = time.perf_counter()
    first = speech.render("urgent vehicle")
    first_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    again = speech.render("urgent  vehicle ")
    again_s = time.perf_counter() - t0
    assert again is first and speech.synthesised == 1
    assert again_s < bound_s(first_s / 10)
    assert 0.4 < len(first) / RATE < 3.0
    assert np.abs(first).max() == pytest.approx(0.7, abs=1e-3)
    voiced = np.mean([np.abs(w).max() > 0.05 for w in np.array_split(first, len(first) // 441)])
    assert voiced > 0.4  # mostly sound, not silence
    fresh = Speech(EspeakNg(), RATE, cache_dir=tmp_path)  # a restarted service: read from disk
    np.testing.assert_array_equal(fresh.render("urgent vehicle"), first)
    assert fresh.synthesised == 0


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_speech_settings_change_the_voice() -> None:
    slow = Speech(EspeakNg(words_per_minute=100), RATE).render("normal obstruction")
    fast = Speech(EspeakNg(words_per_minute=300), RATE).render("normal obstruction")
    assert len(fast) < 0.6 * len(slow)


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_speech_routes_by_channel_and_side(renderer: Renderer) -> None:
    def heard(**fields: object) -> str:
        return heard_channel(renderer.render(cue(A.CUE_KIND_SPEECH, text="urgent people", **fields)).samples)

    assert heard(channel=A.AUDIO_CHANNEL_LEFT) == "left"
    assert heard() == "both"
    assert heard(channel=A.AUDIO_CHANNEL_SPATIAL, azimuth_deg=50) == "right"
    assert heard(channel=A.AUDIO_CHANNEL_SPATIAL, azimuth_deg=-50) == "left"
    assert heard(channel=A.AUDIO_CHANNEL_SPATIAL, azimuth_deg=10) == "both"


@pytest.mark.unit
def test_missing_espeak_is_a_clear_error(hrirs: HrirSet, monkeypatch: pytest.MonkeyPatch) -> None:
    with pytest.raises(SpeechError, match="apt-get install espeak-ng"):
        EspeakNg(executable="no-such-espeak-ng")
    monkeypatch.setenv("PATH", "")
    r = Renderer(AudioSettings(), hrirs=hrirs)  # beeps still work without speech
    assert r.render(guidance_beep(-30, 1)).samples.any()
    with pytest.raises(CueError, match="speech unavailable: espeak-ng not found"):
        r.render(cue(A.CUE_KIND_SPEECH, text="urgent vehicle"))


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_unknown_voice_is_a_clear_error() -> None:
    with pytest.raises(SpeechError, match="voice 'xx-none'"):
        EspeakNg(voice="xx-none").synthesise("hello")


# -- mixer ------------------------------------------------------------------------------------------
class FakeClock:
    def __init__(self) -> None:
        self.ns = 1_000_000_000_000

    def __call__(self) -> int:
        return self.ns


def pull(mixer: Mixer, clock: FakeClock, blocks: int) -> np.ndarray:
    out = []
    for _ in range(blocks):
        out.append(mixer.pull(BLOCK))
        clock.ns += BLOCK * 1_000_000_000 // RATE
    return np.concatenate(out)


def mixer_with_clock(**config: object) -> tuple[Mixer, FakeClock]:
    clock = FakeClock()
    return Mixer(MixerConfig(sample_rate_hz=RATE, **config), clock_ns=clock), clock


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_urgent_cue_preempts_lower_priority_speech(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    speech = renderer.render(
        cue(A.CUE_KIND_SPEECH, text="in twenty metres turn left onto the high street", priority=A.CUE_PRIORITY_INFO)
    )
    mixer.submit(speech)
    before = pull(mixer, clock, 20)
    assert np.abs(before).max() > 0.1
    urgent = renderer.render(guidance_beep(5, 1.0, priority=A.CUE_PRIORITY_URGENT))
    mixer.submit(urgent)
    after = pull(mixer, clock, 200)[DELAY:]  # from the first frame mixed after the submit
    events = mixer.drain_events()
    assert [e.what for e in events] == ["started", "preempted", "started"]
    assert events[2].frame == 20 * BLOCK + DELAY  # the urgent beep starts in the very next block
    fade = int(0.005 * RATE) + 1
    gap = after[2205 + 10 : 4410 - 10]  # between the urgent burst's first and second beep
    assert np.abs(gap).max() < 1e-6  # the phrase is gone, not just quieter
    assert np.abs(after[fade:2205]).max() == pytest.approx(0.5, abs=0.01)  # only the beep, at its level
    assert np.abs(after[len(urgent.samples) + 1 :]).max() == 0.0  # the phrase does not resume
    assert peak_hz(after[:2205, 0]) == pytest.approx(2637, abs=3)


@pytest.mark.unit
def test_newer_urgent_speech_cuts_older_urgent_speech(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    mixer.submit(renderer.render(cue(A.CUE_KIND_SPEECH, text="urgent obstacle ahead", priority=A.CUE_PRIORITY_URGENT)))
    pull(mixer, clock, 20)
    mixer.submit(
        renderer.render(cue(A.CUE_KIND_SPEECH, text="camera lost, sonar only", priority=A.CUE_PRIORITY_URGENT))
    )
    pull(mixer, clock, 2)
    events = mixer.drain_events()
    assert [e.what for e in events] == ["started", "preempted", "started"]
    assert events[2].frame == 20 * BLOCK + DELAY


@pytest.mark.unit
def test_a_newer_beep_cuts_the_burst_playing(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    mixer.submit(renderer.render(guidance_beep(-40, 0.5)))  # a long near burst
    pull(mixer, clock, 4)
    mixer.submit(renderer.render(guidance_beep(5, 1.0)))
    pull(mixer, clock, 2)
    events = mixer.drain_events()
    assert [e.what for e in events] == ["started", "superseded", "started"]
    assert events[2].frame == 4 * BLOCK + DELAY  # no wait for the old burst's remaining beeps


@pytest.mark.unit
def test_a_beep_sounds_over_a_phrase_without_waiting_and_beeps_never_overlap(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    mixer.submit(
        renderer.render(
            cue(
                A.CUE_KIND_SPEECH,
                text="in twenty metres turn left onto the high street",
                priority=A.CUE_PRIORITY_NAVIGATION,
            )
        )
    )
    pull(mixer, clock, 10)
    mixer.submit(renderer.render(guidance_beep(-40, 0.5)))
    pull(mixer, clock, 3)
    mixer.submit(renderer.render(guidance_beep(5, 1.0)))
    pull(mixer, clock, 3)
    events = mixer.drain_events()
    assert [(e.what, e.kind) for e in events] == [
        ("started", A.CUE_KIND_SPEECH),
        ("started", A.CUE_KIND_BEEP),
        ("superseded", A.CUE_KIND_BEEP),
        ("started", A.CUE_KIND_BEEP),
    ]
    assert [events[1].frame, events[3].frame] == [10 * BLOCK + DELAY, 13 * BLOCK + DELAY]  # each in the next block


@pytest.mark.unit
def test_stale_cue_is_dropped_at_submit_and_counted(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    old = guidance_beep(-45, 1, stamp_ns=clock.ns - 2_000_000_000, deadline_ms=500)
    assert mixer.submit(renderer.render(old)) is False
    assert np.abs(pull(mixer, clock, 40)).max() == 0.0
    assert mixer.stats.dropped_stale == 1 and mixer.stats.started == 0


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_queued_cue_whose_deadline_passes_is_dropped_not_played_late(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    mixer.submit(
        renderer.render(
            cue(A.CUE_KIND_SPEECH, text="normal vehicle", priority=A.CUE_PRIORITY_WARNING, stamp_ns=clock.ns)
        )
    )
    mixer.submit(
        renderer.render(guidance_beep(-45, 1, stamp_ns=clock.ns, priority=A.CUE_PRIORITY_INFO, deadline_ms=100))
    )
    out = pull(mixer, clock, 400)
    events = mixer.drain_events()
    assert [(e.what, e.kind) for e in events] == [("started", A.CUE_KIND_SPEECH), ("dropped_stale", A.CUE_KIND_BEEP)]
    speech_frames = len(renderer.speech.render("normal vehicle"))
    assert np.abs(out[speech_frames:]).max() == 0.0
    assert mixer.stats.dropped_stale == 1


@pytest.mark.unit
def test_two_beeps_play_one_after_the_other_and_a_newer_beep_replaces_a_queued_one(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock()
    left = renderer.render(guidance_beep(-45, 3))
    right = renderer.render(guidance_beep(45, 3))
    for c in (left, right, right):
        mixer.submit(c)
    out = pull(mixer, clock, 60)
    ((_, l1),) = bursts(out[:, 0])
    ((r0, _),) = bursts(out[:, 1])
    assert r0 > l1  # seed 002: the two lateral beeps do not overlap
    assert mixer.stats.superseded == 1


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_nothing_piles_up_while_nobody_pulls(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock(max_queue=4)
    for i in range(30):
        mixer.submit(renderer.render(cue(A.CUE_KIND_TONE, azimuth_deg=i, elevation_deg=0)))
    for phrase in (
        "urgent vehicle",
        "urgent bicycle",
        "normal vehicle",
        "urgent people",
        "urgent obstruction",
        "normal bicycle",
    ):
        mixer.submit(renderer.render(cue(A.CUE_KIND_SPEECH, text=phrase, deadline_ms=60_000)))
    sink = NullSink(RATE)
    for _ in range(int(10 * RATE / BLOCK)):
        sink.write(mixer.pull(BLOCK), mixer.drain_events())
        clock.ns += BLOCK * 1_000_000_000 // RATE
    kinds = [s.kind for s in sink.cue_starts]
    assert kinds.count("CUE_KIND_TONE") == 4 and kinds.count("CUE_KIND_SPEECH") == 4
    assert mixer.stats.overflowed == 26 + 2
    assert sink.frames_written == int(10 * RATE / BLOCK) * BLOCK


@pytest.mark.unit
def test_beacon_repeats_every_500_ms_and_expires(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock(beacon_timeout_s=2.2)
    mixer.submit(renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=-30, stamp_ns=clock.ns)))
    out = pull(mixer, clock, int(3.0 * RATE / BLOCK))
    starts = [s for s, _ in bursts(out[:, 0])]
    assert len(starts) == 5  # at 0, 0.5, 1.0, 1.5, 2.0 s; none after it expires at 2.2 s
    assert np.diff(starts) == pytest.approx([0.5 * RATE] * 4, abs=1)


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
def test_speech_ducks_the_beacon_by_12_db(renderer: Renderer) -> None:
    beacon = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=-30))
    phrase = renderer.render(cue(A.CUE_KIND_SPEECH, text="crossing ahead, the signal sounds", channel=1))
    outputs = []
    for with_beacon in (True, False):
        mixer, clock = mixer_with_clock(beacon_timeout_s=10.0)
        if with_beacon:
            mixer.submit(beacon)
        first = pull(mixer, clock, int(0.6 * RATE / BLOCK))
        mixer.submit(phrase)
        outputs.append(np.concatenate([first, pull(mixer, clock, int(3.0 * RATE / BLOCK))]))
    beacon_only = (outputs[0] - outputs[1])[:, 1]  # the mix is additive: what the beacon added
    period, length = int(0.5 * RATE), len(beacon.samples)
    speech_start = int(0.6 * RATE / BLOCK) * BLOCK
    speech_end = speech_start + len(phrase.samples)
    starts = range(0, len(beacon_only) - length, period)
    levels = {s: rms_db(beacon_only[s : s + length]) for s in starts}
    free = [db for s, db in levels.items() if s + length < speech_start]
    ducked = [db for s, db in levels.items() if s > speech_start and s + length < speech_end]
    after = [db for s, db in levels.items() if s > speech_end + BLOCK]
    assert free and ducked and after
    assert np.mean(free) - np.mean(ducked) == pytest.approx(12.0, abs=0.05)
    assert np.mean(after) == pytest.approx(np.mean(free), abs=0.01)


@pytest.mark.unit
def test_silence_stops_its_channel_only(renderer: Renderer) -> None:
    beacon = renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=20))
    long_left = renderer.render(
        cue(A.CUE_KIND_BEEP, frequency_hz=261, repetitions=8, duration_s=0.05, channel=A.AUDIO_CHANNEL_LEFT)
    )
    runs = []
    for with_beep in (True, False):
        mixer, clock = mixer_with_clock()
        mixer.submit(beacon)
        if with_beep:
            mixer.submit(long_left)
        pull(mixer, clock, 10)
        mixer.submit(renderer.render(cue(A.CUE_KIND_SILENCE, channel=A.AUDIO_CHANNEL_LEFT)))
        runs.append((mixer, clock, pull(mixer, clock, int(1.2 * RATE / BLOCK))))
    fade = int(0.005 * RATE) + 1
    (mixer, clock, silenced), (_, _, beacon_only) = runs
    np.testing.assert_array_equal(silenced[fade:], beacon_only[fade:])  # the beep gone, the beacon untouched
    assert len(bursts(silenced[:, 1])) >= 2
    mixer.submit(renderer.render(cue(A.CUE_KIND_SILENCE, channel=A.AUDIO_CHANNEL_SPATIAL)))
    assert np.abs(pull(mixer, clock, 200)[fade:]).max() == 0.0
    assert mixer.stats.silenced >= 2


@pytest.mark.unit
def test_muted_beacon_is_silent_until_unmuted(renderer: Renderer) -> None:
    mixer, clock = mixer_with_clock(beacon_timeout_s=10.0)
    mixer.submit(renderer.render(cue(A.CUE_KIND_BEACON, azimuth_deg=20)))
    mixer.set_beacon_muted(True)
    assert np.abs(pull(mixer, clock, 200)).max() == 0.0
    mixer.set_beacon_muted(False)
    assert len(bursts(pull(mixer, clock, 200)[:, 1])) >= 1


# -- the limiter ------------------------------------------------------------------------------------
LOUDEST_LEVELS = {"beep_level": 1.0, "tone_level": 1.0, "speech_level": 1.0}  # the most the settings allow
PHRASE = "urgent vehicle ahead, stop"


def flat_tops(x: np.ndarray, loud: float) -> int:
    """Neighbouring samples equal and loud: the plateaus hard clipping cuts into a waveform."""
    return int(((x[1:] == x[:-1]) & (np.abs(x[1:]) >= loud)).sum())


def everything_at_once(renderer: Renderer, priority: int, ceiling_db: float) -> tuple[np.ndarray, Mixer]:
    """The diffuse beacon (muted if the rest is urgent), a phrase, a beep over it at the nearest range and four
    tones close by, all at once: the loudest the service can sound."""
    mixer, clock = mixer_with_clock(ceiling_db=ceiling_db)
    mixer.submit(renderer.render(cue(A.CUE_KIND_BEACON, channel=A.AUDIO_CHANNEL_BOTH)))
    mixer.submit(renderer.render(cue(A.CUE_KIND_SPEECH, text=PHRASE, priority=priority)))
    start = pull(mixer, clock, 4)
    mixer.submit(renderer.render(guidance_beep(5, 0.1, priority=priority)))
    for azimuth_deg in (-60, -20, 20, 60):
        mixer.submit(renderer.render(cue(A.CUE_KIND_TONE, azimuth_deg=azimuth_deg, distance_m=0.2, priority=priority)))
    return np.concatenate([start, pull(mixer, clock, 200)]), mixer


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
@pytest.mark.parametrize("levels", [{}, LOUDEST_LEVELS], ids=["default-levels", "loudest-levels"])
@pytest.mark.parametrize("priority", [A.CUE_PRIORITY_WARNING, A.CUE_PRIORITY_URGENT])
def test_no_mix_of_the_loudest_cues_clips(hrirs: HrirSet, levels: dict, priority: int, tmp_path) -> None:
    renderer = Renderer(AudioSettings(**levels), hrirs=hrirs)
    ceiling = ceiling_gain(renderer.settings.ceiling_db)
    unlimited, _ = everything_at_once(renderer, priority, ceiling_db=40.0)
    out, mixer = everything_at_once(renderer, priority, renderer.settings.ceiling_db)
    with WavSink(tmp_path / "loud.wav", RATE) as sink:
        sink.write(out)
    with wave.open(str(tmp_path / "loud.wav")) as w:
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").reshape(-1, 2)
    assert np.abs(pcm.astype(int)).max() < 32767
    for ear in (0, 1):
        assert flat_tops(out[:, ear], 0.5) == 0
    assert ceiling * 0.99 < np.abs(out).max() <= ceiling < 1.0  # turned down to the ceiling, not below it
    assert np.abs(unlimited).max() > 1.5 and mixer.stats.limited_blocks > 0  # summed as they are, they would clip
    # Not distorted: the mix is the same sound under one smooth gain, both ears alike (the image stays put).
    loud = (np.abs(unlimited) > 0.05).all(axis=1)
    gain = out[loud] / unlimited[loud]
    np.testing.assert_allclose(gain[:, 0], gain[:, 1], atol=1e-5)
    assert gain.max() <= 1.0 + 1e-5
    steps = np.abs(np.diff(gain[:, 0]))[np.diff(np.flatnonzero(loud)) == 1]
    assert steps.max() < 1.0 / DELAY  # no step: at most the attack's ramp across the look-ahead


@needs_espeak
@pytest.mark.process  # espeak-ng runs as a subprocess
@pytest.mark.parametrize("levels", [{}, LOUDEST_LEVELS], ids=["default-levels", "loudest-levels"])
def test_a_cue_alone_stays_under_the_ceiling_and_passes_the_limiter_unchanged(hrirs: HrirSet, levels: dict) -> None:
    renderer = Renderer(AudioSettings(**levels), hrirs=hrirs)
    ceiling = ceiling_gain(renderer.settings.ceiling_db)
    loudest = [
        guidance_beep(5, 0.1, priority=A.CUE_PRIORITY_URGENT),
        cue(A.CUE_KIND_TONE, azimuth_deg=-80, elevation_deg=-5, distance_m=0.2),  # KEMAR's loudest in the range
        cue(A.CUE_KIND_TONE, azimuth_deg=-90, frequency_hz=60, distance_m=0.2),  # below it: a third over the level
        cue(A.CUE_KIND_BEACON, azimuth_deg=-80),
        cue(A.CUE_KIND_BEACON, channel=A.AUDIO_CHANNEL_BOTH),
        cue(A.CUE_KIND_SPEECH, text=PHRASE, priority=A.CUE_PRIORITY_URGENT),
    ]
    peaks = []
    for c in loudest:
        rendered = renderer.render(c)
        n = len(rendered.samples)
        mixer, clock = mixer_with_clock(ceiling_db=renderer.settings.ceiling_db)
        mixer.submit(rendered)
        out = pull(mixer, clock, n // BLOCK + 2)
        np.testing.assert_array_equal(out[DELAY : DELAY + n], rendered.samples)  # only delayed, bit for bit
        assert mixer.stats.limited_blocks == 0
        peaks.append(float(np.abs(rendered.samples).max()))
    assert max(peaks) <= ceiling
    if not levels:  # the loudest alone is a phrase at the speech level, 2.1 dB under the ceiling
        assert max(peaks) == pytest.approx(0.7, abs=1e-6)


@pytest.mark.unit
def test_the_limiter_turns_a_peak_down_just_in_time_and_recovers_smoothly() -> None:
    limiter = Limiter(RATE)  # -1 dBFS, 2 ms ahead, 60 ms release
    steady = np.full((2 * RATE, 2), 0.3, dtype=np.float32)  # a constant input: the gain is output over input
    start, end = RATE // 2, RATE // 2 + 441
    steady[start:end] = 2.0  # 10 ms over full scale
    out = np.concatenate([limiter.process(b) for b in np.array_split(steady, len(steady) // BLOCK)])
    gain = (out[DELAY:] / steady[:-DELAY])[:, 0]
    target = limiter.ceiling / 2.0
    assert np.abs(out).max() <= limiter.ceiling
    np.testing.assert_array_equal(gain[: start - DELAY], 1.0)  # untouched until the look-ahead sees the peak
    np.testing.assert_allclose(gain[start:end], target, rtol=1e-6)  # down by the time it comes
    ramp = np.diff(gain[start - DELAY - 1 : start + 1])
    np.testing.assert_allclose(ramp, -(1.0 - target) / (DELAY + 1), rtol=1e-4)  # a straight ramp, no step
    release_s = 0.06
    after = end + DELAY + round(release_s * RATE)  # one release time after the peak left the look-ahead
    assert 1.0 - gain[after] == pytest.approx((1.0 - target) / np.e, rel=0.03)
    assert np.all(np.diff(gain[end:]) >= 0)  # back up without a dip
    assert 20 * np.log10(gain[end + RATE // 2]) > -0.01  # half a second on, inaudibly close to unity


@pytest.mark.unit
def test_the_limiter_sounds_the_same_whatever_the_blocks() -> None:
    rng = np.random.default_rng(7)
    t = np.arange(7 * RATE) / RATE  # longer than the limiter takes in one piece
    envelope = np.repeat(rng.uniform(0.0, 3.0, 7 * 20), RATE // 20)
    sound = (envelope * np.sin(2 * np.pi * 440 * t))[:, None] * np.array([[1.0, 0.6]])
    sound = sound.astype(np.float32)
    whole = Limiter(RATE).process(sound)
    assert np.abs(whole).max() <= ceiling_gain(-1.0)
    for size in (32, 100, 256, 4096):
        limiter = Limiter(RATE)
        blocks = np.concatenate([limiter.process(sound[i : i + size]) for i in range(0, len(sound), size)])
        np.testing.assert_allclose(blocks, whole, atol=1e-6)


@pytest.mark.unit
def test_a_start_is_timed_on_the_wall_clock_from_the_sending_whatever_the_stamps_clock(renderer: Renderer) -> None:
    """With a simulator's clock (here frozen: the walk renders slower than real time) the stamps say nothing of
    how long a cue waited; its sending time on the wall clock does."""
    mixer, clock = mixer_with_clock()
    beep = guidance_beep(-45, 1.0)
    beep.header.stamp_ns = clock.ns
    beep.header.wall_ns = time.time_ns() - 20_000_000  # sent 20 ms ago
    mixer.submit(renderer.render(beep))
    mixer.pull(BLOCK)
    (start,) = [e for e in mixer.drain_events() if e.what == "started"]
    lookahead_ms = DELAY * 1e3 / RATE
    assert start.latency_ms == pytest.approx(lookahead_ms, abs=0.01)  # the frozen clock: no time passed
    assert start.since_sent_ms is not None
    assert 20 + lookahead_ms <= start.since_sent_ms < 20 + lookahead_ms + bound_ms(50)


# -- sinks ------------------------------------------------------------------------------------------
@pytest.mark.unit
def test_wav_sink_round_trips_samples_and_cue_timing(renderer: Renderer, tmp_path) -> None:
    mixer, clock = mixer_with_clock()
    path = tmp_path / "out.wav"
    block_ns = BLOCK * 1_000_000_000 // RATE
    beep = guidance_beep(-45, 1.0, reason="wall left")
    written = []
    with WavSink(path, RATE) as sink:
        for k in range(60):
            if k == 20:
                beep.header.stamp_ns = clock.ns - block_ns // 2  # captured half a block ago
                mixer.submit(renderer.render(beep))
            block = mixer.pull(BLOCK)
            written.append(block)
            sink.write(block, mixer.drain_events())
            clock.ns += block_ns
    with wave.open(str(path)) as w:
        assert (w.getnchannels(), w.getsampwidth(), w.getframerate(), w.getnframes()) == (2, 2, RATE, 60 * BLOCK)
        pcm = np.frombuffer(w.readframes(w.getnframes()), dtype="<i2").reshape(-1, 2) / 32767.0
    np.testing.assert_allclose(pcm, np.concatenate(written), atol=1 / 32767)
    start = int(np.flatnonzero(pcm[:, 0])[0])
    first = 20 * BLOCK + DELAY  # the limiter's look-ahead delays everything
    assert first <= start <= first + int(0.0005 * RATE)  # the ramp's first samples round to 0
    doc = json.loads(path.with_suffix(".cues.json").read_text())
    (entry,) = doc["cue_starts"]
    assert entry["frame"] == first and entry["reason"] == "wall left" and entry["kind"] == "CUE_KIND_BEEP"
    assert entry["latency_ms"] == pytest.approx((block_ns / 2 + DELAY * 1e9 / RATE) / 1e6, abs=0.01)


@pytest.mark.realtime
def test_output_loop_runs_in_real_time(renderer: Renderer, tmp_path) -> None:
    settings = AudioSettings()
    mixer = build_mixer(settings)
    mixer.submit(renderer.render(guidance_beep(10, 3, stamp_ns=time.monotonic_ns())))
    blocks = 35  # ~0.2 s
    t0 = time.monotonic()
    with WavSink(tmp_path / "rt.wav", RATE) as sink:
        assert run_output_loop(mixer, sink, BLOCK, threading.Event(), max_blocks=blocks) == blocks
    elapsed_s = time.monotonic() - t0
    assert (blocks - 1) * BLOCK / RATE - 0.001 <= elapsed_s < bound_s(blocks * BLOCK / RATE + 0.5)
    assert sink.frames_written == blocks * BLOCK
    (start,) = sink.cue_starts
    assert start.frame == DELAY and 0 <= start.latency_ms < bound_ms(50)


@pytest.mark.unit
def test_sounddevice_sink_without_a_device_is_one_clear_line() -> None:
    try:
        sink = SoundDeviceSink(build_mixer(AudioSettings()), RATE, BLOCK)
    except AudioDeviceError as exc:
        assert "\n" not in str(exc) and ("audio output" in str(exc) or "PortAudio" in str(exc))
    else:  # a machine with a sound card: it opens and closes
        sink.close()
