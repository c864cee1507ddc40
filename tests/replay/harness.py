"""Replays recorded inputs through the pure logic of a service and compares what comes out with a committed
reference, field by field (whole protobuf messages through json_format: a new or removed field is a difference
like any other). See README.md next to this file."""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from dataclasses import dataclass
from difflib import SequenceMatcher
from pathlib import Path
from typing import Any

from google.protobuf import json_format
from google.protobuf.message import Message

from services.depth import service as depth_service
from services.depth.pipeline import Pipeline
from services.guidance import service as guidance_service
from services.guidance.commands import load_profile
from services.guidance.decide import Guidance
from wayfinder.mcap_log import Recorded, read

DATA = Path(__file__).parent / "data"
GUIDANCE_INPUTS = DATA / "guidance_inputs.mcap"
GUIDANCE_CUES = DATA / "guidance_cues.jsonl"
DEPTH_FRAMES = DATA / "depth_frames.mcap"
DEPTH_OUTPUTS = DATA / "depth_outputs.jsonl"
UPDATE_COMMAND = "python -m tests.replay.update"
TICK_HZ = guidance_service.Settings().tick_hz
GUIDANCE_DIGITS = 6  # floats are compared rounded to this many decimals (guidance: metres, degrees, seconds)
DEPTH_DIGITS = 4  # depth: 0.1 mm, 1e-4 of a unit normal
SHORT = 400  # characters of a record shown whole in a failure


def as_dict(msg: Message, digits: int) -> dict[str, Any]:
    """Every set field of the message (json_format's names and enum names), floats rounded."""
    return _rounded(json_format.MessageToDict(msg, preserving_proto_field_name=True), digits)


def _rounded(value: Any, digits: int) -> Any:
    if isinstance(value, float):
        return value if not math.isfinite(value) else round(value, digits) + 0.0  # no -0.0
    if isinstance(value, dict):
        return {k: _rounded(v, digits) for k, v in value.items()}
    if isinstance(value, list):
        return [_rounded(v, digits) for v in value]
    return value


def _decoded(path: Path) -> Iterator[tuple[Recorded, Message]]:
    for rec in read(path):
        yield rec, rec.topic.msg.FromString(rec.payload)


# -- guidance -------------------------------------------------------------------------------------------------
def monotonic_offset_ns(messages: list[tuple[Recorded, Message]]) -> int:
    """MCAP log time (the recorder's wall clock at arrival) minus the producers' monotonic clock (header.stamp_ns,
    which guidance compares with its own clock): the smallest log-minus-stamp over the messages, i.e. the
    offset plus the quickest delivery (well under a millisecond). Every message then arrives at or after its
    stamp on the replayed clock."""
    return min(rec.log_time_ns - msg.header.stamp_ns for rec, msg in messages if msg.header.stamp_ns)


def guidance_cues(path: Path = GUIDANCE_INPUTS, profile: str = "default") -> list[dict[str, Any]]:
    """The cues Guidance gives for the recorded inputs, as services/guidance/service.py feeds them: each message
    at its arrival time (log time on the producers' monotonic clock), a tick at once after obstacles and sonar,
    and a tick every 1/TICK_HZ between messages."""
    messages = list(_decoded(path))
    offset = monotonic_offset_ns(messages)
    start = messages[0][0].log_time_ns - offset
    g = Guidance(load_profile(profile), start_ns=start)
    handlers = {**g.inputs(), "user.command": (g.on_command, False)}
    period = round(1e9 / TICK_HZ)
    out: list[dict[str, Any]] = []

    def tick(now: int) -> None:
        for cue in g.tick(now):
            out.append({"t_s": round((now - start) / 1e9, 3), **as_dict(cue, GUIDANCE_DIGITS)})

    next_tick = start + period
    for rec, msg in messages:
        now = rec.log_time_ns - offset
        while next_tick <= now:
            tick(next_tick)
            next_tick += period
        handler, warn_now = handlers[rec.topic.name]
        error = handler(msg, now)
        if error:
            out.append({"t_s": round((now - start) / 1e9, 3), "command_error": error})
        if warn_now:
            tick(now)
    return out


# -- depth ----------------------------------------------------------------------------------------------------
def depth_outputs(path: Path = DEPTH_FRAMES) -> list[dict[str, Any]]:
    """The depth pipeline's outputs for each recorded stereo frame, with the IMU samples fed in between as the
    service does (in arrival order), built from the service's default settings."""
    pipeline = Pipeline(depth_service.pipeline_config(depth_service.Settings()))
    out: list[dict[str, Any]] = []
    for rec, msg in _decoded(path):
        if rec.topic.name == "imu.sample":
            pipeline.imu(msg)
            continue
        o = pipeline.stereo(msg)
        out.append(
            {
                "frame": len(out),
                "stamp_ns": msg.header.stamp_ns,
                "grid": as_dict(o.grid, DEPTH_DIGITS),
                "obstacles": as_dict(o.obstacles, DEPTH_DIGITS),
                "free_direction": as_dict(o.free, DEPTH_DIGITS),
            }
        )
    return out


# -- references -----------------------------------------------------------------------------------------------
def save(path: Path, records: list[dict[str, Any]]) -> None:
    path.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in records))


def load(path: Path) -> list[dict[str, Any]]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


@dataclass(frozen=True)
class Slack:
    """How far a number may be from the reference and still be the same behaviour. Depth runs OpenCV's and numba's
    vector code, which differ in the last bits from one CPU to another (the reference passed on earlier machines; an
    AMD EPYC without AVX-512 gave 2-4 more points in a bin, a plane 0.01 deg steeper); guidance is plain Python and
    exact."""

    absolute: float = 0.0
    relative: float = 0.0
    count: int = 0  # of a whole number (points in a bin, inliers)

    def same(self, expected: Any, got: Any) -> bool:
        numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in (expected, got))
        if not numbers:
            return expected == got
        whole = isinstance(expected, int) and isinstance(got, int)
        return abs(expected - got) <= max(self.count if whole else self.absolute, self.relative * abs(expected))


EXACT = Slack()
DEPTH_SLACK = Slack(absolute=0.02, relative=0.005, count=4)  # 2 cm, 0.02 deg, 0.02 of a confidence; 0.5 %


def differences(expected: Any, got: Any, where: str = "", slack: Slack = EXACT) -> Iterator[tuple[str, Any, Any]]:
    """(field path, expected, got) for each leaf that differs beyond `slack`; `<absent>` for a missing key or list
    item."""
    if isinstance(expected, dict) and isinstance(got, dict):
        for k in sorted(expected.keys() | got.keys()):
            yield from differences(expected.get(k, ABSENT), got.get(k, ABSENT), f"{where}.{k}" if where else k, slack)
    elif isinstance(expected, list) and isinstance(got, list):
        for i in range(max(len(expected), len(got))):
            yield from differences(
                expected[i] if i < len(expected) else ABSENT,
                got[i] if i < len(got) else ABSENT,
                f"{where}[{i}]",
                slack,
            )
    elif not slack.same(expected, got):
        yield where, expected, got


class _Absent:
    def __repr__(self) -> str:
        return "<absent>"


ABSENT = _Absent()


def first_difference(
    what: str,
    reference: Path,
    expected: list[dict],
    got: list[dict],
    label: str,
    fields: int = 6,
    slack: Slack = EXACT,
) -> str | None:
    """None when equal (within `slack`); else a few lines: the first record that differs (its differing fields, or
    that it is missing or extra, the rest shifted), and how many records changed, went missing or came extra."""
    if next(differences(expected, got, slack=slack), None) is None:
        return None
    exp, out = ([json.dumps(r, sort_keys=True) for r in rs] for rs in (expected, got))
    # A record the same as its counterpart within the slack lines up with it as equal.
    out = [
        exp[i] if i < len(exp) and next(differences(expected[i], got[i], slack=slack), None) is None else o
        for i, o in enumerate(out)
    ]
    ops = [op for op in SequenceMatcher(None, exp, out, autojunk=False).get_opcodes() if op[0] != "equal"]
    changed = sum(min(i2 - i1, j2 - j1) for tag, i1, i2, j1, j2 in ops if tag == "replace")
    missing = sum(max(0, (i2 - i1) - (j2 - j1)) for _, i1, i2, j1, j2 in ops)
    extra = sum(max(0, (j2 - j1) - (i2 - i1)) for _, i1, i2, j1, j2 in ops)
    tag, i, _, j, _ = ops[0]
    lines = [
        f"{what} differ from {reference.name} ({len(expected)} expected, {len(got)} got: {changed} changed, "
        f"{missing} missing, {extra} extra); first difference at {label} {i} of the reference"
    ]
    if tag == "replace":
        diffs = list(differences(expected[i], got[j], slack=slack))
        lines += [f"  {path}: expected {e!r}, got {g!r}" for path, e, g in diffs[:fields]]
        if len(diffs) > fields:
            lines.append(f"  ... and {len(diffs) - fields} more fields")
        if len(exp[i]) <= SHORT and len(out[j]) <= SHORT:  # a whole frame is too much to read
            lines.append(f"  expected {label} {i}: {exp[i]}")
            lines.append(f"  got      {label} {j}: {out[j]}")
    elif tag == "delete":
        lines.append(f"  missing: expected {label} {i}: {_short(expected[i])}")
    else:
        lines.append(f"  extra: got {label} {j}: {_short(got[j])}")
    lines.append(f"A deliberate change of behaviour: `{UPDATE_COMMAND}`, and say why in the commit message.")
    return "\n".join(lines)


def _short(record: dict) -> str:
    text = json.dumps(record, sort_keys=True)
    return text if len(text) <= SHORT else text[:SHORT] + " ..."


def check(what: str, reference: Path, got: list[dict], label: str, slack: Slack = EXACT) -> str | None:
    """Compare with the reference; the failure message or None. Only `UPDATE_COMMAND` rewrites a reference, never
    a test run, so no setting can make these tests pass without comparing."""
    if not reference.is_file():
        return f"no reference {reference}: make it with `{UPDATE_COMMAND}`"
    return first_difference(what, reference, load(reference), got, label, slack=slack)
