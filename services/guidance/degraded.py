"""Input health, and the messages that tell the user what still works.

An input is down when no message came within its timeout or its service's liveliness token went away; it is
up again after it has been fresh for `BACK_AFTER_S` (so a flickering link is not announced every second).
Required inputs (depth, sonar) never seen are down once `STARTUP_GRACE_S` has passed since time began (the
service's start, or a simulation's first step: a world still being built is no lost sensor); optional ones
(detection, position) are only missed after they have been seen, and position stops being expected on arrival.
Each change is said once, depth as "camera" (what the user knows is on the helmet): "camera lost, sonar only",
"sonar lost, camera only", "all obstacle sensors lost, stop and use your cane" (urgent), "camera back", ...;
a position worse than the profile's `position_warn_m` is said once too, and when it is good again. These messages
pass verbosity and pause; what is left keeps warning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from services.guidance.fusion import NS
from wayfinder.msgs import audio_pb2

STARTUP_GRACE_S = 5.0
BACK_AFTER_S = 1.0
POSITION_GOOD_FRACTION = 0.8  # hysteresis: good again below this share of the warning threshold
OBSTACLE_SENSORS = ("depth", "sonar")
SPOKEN = {"depth": "camera", "sonar": "sonar"}


@dataclass(frozen=True)
class InputSpec:
    name: str
    timeout_s: float
    required: bool  # expected from start-up; an optional input is missed only once it has been seen


# Nominal rates: depth 15 Hz (about 10 frames: its ground plane fails in bursts), sonar 10 Hz, detection 10 Hz,
# routing's guidance state 5 Hz, segmentation 10 Hz.
DEFAULT_INPUTS = (
    InputSpec("depth", 0.7, True),
    InputSpec("sonar", 0.5, True),
    InputSpec("detection", 1.0, False),
    InputSpec("position", 2.0, False),
    InputSpec("segmentation", 1.0, False),
)


@dataclass(frozen=True)
class Notice:
    text: str
    priority: int  # audio_pb2.CuePriority
    reason: str


@dataclass
class _Input:
    spec: InputSpec
    last_ns: int | None = None
    lost: bool = False  # liveliness gone
    expected: bool = True
    ok_since_ns: int | None = None
    reported: bool | None = None  # None: not known yet, nothing said


_SINGLE = {
    "detection": ("object recognition lost, obstacles still warned", "object recognition back"),
    "position": ("position lost, no directions", "position back"),
    "segmentation": ("road check lost, kerbs still warned", "road check back"),
}


class InputHealth:
    def __init__(self, specs: Sequence[InputSpec], start_ns: int | None) -> None:
        self._inputs = {s.name: _Input(s, expected=s.required) for s in specs}
        self._start_ns = start_ns  # None: time has not begun, the startup grace does not run
        self._position_poor = False

    def time_began(self, start_ns: int | None) -> None:
        self._start_ns = start_ns

    def _get(self, name: str) -> _Input:
        if name not in self._inputs:
            raise ValueError(f"unknown guidance input {name!r} (known: {', '.join(self._inputs)})")
        return self._inputs[name]

    def message(self, name: str, now_ns: int) -> None:
        i = self._get(name)
        i.last_ns, i.lost, i.expected = now_ns, False, True

    def lost(self, name: str) -> None:
        self._get(name).lost = True

    def back(self, name: str) -> None:
        self._get(name).lost = False

    def expect(self, name: str, expected: bool) -> None:
        """Stop (or start) expecting an optional input: a finished route sends no position."""
        i = self._get(name)
        i.expected = expected or i.spec.required
        if not i.expected:
            i.reported = None

    def fresh(self, name: str, now_ns: int) -> bool:
        i = self._get(name)
        return not i.lost and i.last_ns is not None and now_ns - i.last_ns <= i.spec.timeout_s * NS

    def update(self, now_ns: int) -> list[Notice]:
        """The messages for what changed since the last call."""
        before = {n: i.reported for n, i in self._inputs.items()}
        for name, i in self._inputs.items():
            if not i.expected:
                continue
            if not self.fresh(name, now_ns):
                i.ok_since_ns = None
                if i.reported or (i.reported is None and i.spec.required and self._grace_over(now_ns)):
                    i.reported = False
                elif i.reported is None and i.last_ns is not None:
                    i.reported = False  # an optional input that was seen, then went
                continue
            i.ok_since_ns = now_ns if i.ok_since_ns is None else i.ok_since_ns
            if i.reported is None or (
                now_ns - i.ok_since_ns >= BACK_AFTER_S * NS and not self._partner_returning(name, now_ns)
            ):
                i.reported = True
        after = {n: i.reported for n, i in self._inputs.items()}
        notices = _obstacle_sensor_notices(before, after)
        for name, (lost_text, back_text) in _SINGLE.items():
            if name in after and before[name] is not None and after[name] != before[name]:
                notices.append(
                    Notice(back_text, audio_pb2.CUE_PRIORITY_INFO, f"{name} input back")
                    if after[name]
                    else Notice(lost_text, audio_pb2.CUE_PRIORITY_WARNING, f"{name} input lost")
                )
        return notices

    def _grace_over(self, now_ns: int) -> bool:
        return self._start_ns is not None and now_ns - self._start_ns >= STARTUP_GRACE_S * NS

    def _partner_returning(self, name: str, now_ns: int) -> bool:
        """Another obstacle sensor coming back within the next moment: say both in one message (for at most
        one more BACK_AFTER_S)."""
        i = self._inputs[name]
        if name not in OBSTACLE_SENSORS or i.ok_since_ns is None or now_ns - i.ok_since_ns >= 2 * BACK_AFTER_S * NS:
            return False
        return any(
            o.reported is False and o.ok_since_ns is not None and now_ns - o.ok_since_ns < BACK_AFTER_S * NS
            for n, o in self._inputs.items()
            if n != name and n in OBSTACLE_SENSORS
        )

    def position_accuracy(self, h_accuracy_m: float, warn_m: float) -> Notice | None:
        """Users want to be told when the position is worse than about 10 m, and when it is good again."""
        if not self._position_poor and h_accuracy_m > warn_m:
            self._position_poor = True
            return Notice(
                f"position uncertain, about {h_accuracy_m:.0f} metres",
                audio_pb2.CUE_PRIORITY_WARNING,
                f"horizontal accuracy {h_accuracy_m:.1f} m > {warn_m:.0f} m",
            )
        if self._position_poor and h_accuracy_m < POSITION_GOOD_FRACTION * warn_m:
            self._position_poor = False
            return Notice(
                "position accurate again", audio_pb2.CUE_PRIORITY_INFO, f"horizontal accuracy {h_accuracy_m:.1f} m"
            )
        return None


def _obstacle_sensor_notices(before: dict[str, bool | None], after: dict[str, bool | None]) -> list[Notice]:
    # Not known yet counts as working: nothing is said before an input is known to be missing.
    was = tuple(before.get(n) is not False for n in OBSTACLE_SENSORS)
    now = tuple(after.get(n) is not False for n in OBSTACLE_SENSORS)
    if was == now:
        return []
    depth, sonar = now
    reason = f"depth {'up' if depth else 'down'}, sonar {'up' if sonar else 'down'}"
    if not depth and not sonar:
        return [Notice("all obstacle sensors lost, stop and use your cane", audio_pb2.CUE_PRIORITY_URGENT, reason)]
    back = [SPOKEN[n] for n, w, a in zip(OBSTACLE_SENSORS, was, now, strict=True) if a and not w]
    if depth and sonar:
        return [Notice(f"{' and '.join(back)} back", audio_pb2.CUE_PRIORITY_INFO, reason)]
    alone, missing = ("sonar", SPOKEN["depth"]) if sonar else (SPOKEN["depth"], "sonar")
    if back:  # from nothing to one of them
        return [Notice(f"{alone} back, {missing} still lost", audio_pb2.CUE_PRIORITY_WARNING, reason)]
    # Urgent: it must not wait behind (or be dropped under) hazard speech; it is said once.
    return [Notice(f"{missing} lost, {alone} only", audio_pb2.CUE_PRIORITY_URGENT, reason)]
