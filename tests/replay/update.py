"""Regenerates the replay tests' references from the committed recordings: `python -m tests.replay.update`.
Only for a deliberate change of behaviour; say why in the commit message (README.md)."""

from __future__ import annotations

import sys

from tests.replay import harness


def main() -> int:
    for reference, records in (
        (harness.GUIDANCE_CUES, harness.guidance_cues()),
        (harness.DEPTH_OUTPUTS, harness.depth_outputs()),
    ):
        old = harness.load(reference) if reference.is_file() else []
        harness.save(reference, records)
        change = harness.first_difference(reference.stem, reference, old, records, "record")
        print(
            f"{reference}: {len(records)} records"
            + (", unchanged" if change is None else f" (was {len(old)}; {change.splitlines()[0]})")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
