"""Whether a cue's stamp lets it play: a cue with no stamp or one from the future is refused before it is rendered,
so a forged cue (stamp 0, or far ahead so that it never goes stale) cannot make the rig speak that way. A cue past
its deadline is the mixer's to drop (mixer.py), on arrival or when it would start."""

from __future__ import annotations

NS_PER_MS = 1_000_000


def stamp_problem(stamp_ns: int, now_ns: int, max_future_ms: int) -> str | None:
    """None when the stamp may play, else why not: "no_stamp" or "future_stamp"."""
    if stamp_ns <= 0:
        return "no_stamp"
    if stamp_ns > now_ns + max_future_ms * NS_PER_MS:
        return "future_stamp"
    return None
