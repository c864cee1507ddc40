"""Guidance on a recorded walk: every cue, field by field, as the committed reference has it (README.md)."""

from __future__ import annotations

import pytest

from tests.replay import harness

pytestmark = pytest.mark.unit


def test_guidance_cues_match_the_reference() -> None:
    cues = harness.guidance_cues()
    assert len(cues) > 50, "the recorded stretch should give beeps, speech and the beacon"
    failure = harness.check("guidance cues", harness.GUIDANCE_CUES, cues, "cue")
    if failure:
        pytest.fail(failure, pytrace=False)
