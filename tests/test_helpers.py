"""The realtime tests' bound scale: WF_REALTIME_SCALE, a positive number."""

from __future__ import annotations

import pytest

from tests.helpers import bound_ms, bound_s, realtime_scale

pytestmark = pytest.mark.unit


def test_bounds_scale_by_wf_realtime_scale(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.delenv("WF_REALTIME_SCALE", raising=False)
    assert (realtime_scale(), bound_s(2.0), bound_ms(50)) == (1.0, 2.0, 50)
    monkeypatch.setenv("WF_REALTIME_SCALE", "2.5")
    assert (bound_s(2.0), bound_ms(50)) == (5.0, 125)


@pytest.mark.parametrize("raw", ["", "fast", "0", "-1", "nan", "inf"])
def test_a_bad_scale_is_a_clear_error(monkeypatch: pytest.MonkeyPatch, raw: str):
    monkeypatch.setenv("WF_REALTIME_SCALE", raw)
    with pytest.raises(ValueError, match=r"WF_REALTIME_SCALE=.*positive number"):
        realtime_scale()
