"""Which cue stamps the audio service refuses before rendering (issue 17: forged cues stamped 0 were played)."""

from __future__ import annotations

import pytest

from services.audio.stamps import stamp_problem

pytestmark = pytest.mark.unit
NOW_NS = 5_000_000_000


@pytest.mark.parametrize(
    ("stamp_ns", "problem"),
    [
        (0, "no_stamp"),
        (-1, "no_stamp"),
        (NOW_NS + 251_000_000, "future_stamp"),
        (NOW_NS + 3_600 * 10**9, "future_stamp"),
        (NOW_NS + 250_000_000, None),  # a producer a clock step ahead
        (NOW_NS, None),
        (NOW_NS - 10**9, None),  # old: the mixer drops it by its deadline
    ],
)
def test_stamp_problem(stamp_ns: int, problem: str | None):
    assert stamp_problem(stamp_ns, NOW_NS, max_future_ms=250) == problem
