"""Progress of long work (a map build, an evaluation, a replay) on stderr: a one-line bar redrawn in place on a
terminal, plain lines now and then when the output is a log or a pipe."""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import TextIO

REDRAW_S = 0.25  # on a terminal: at most 4 redraws a second
LINE_EVERY_S = 10.0  # not a terminal: a line this often,
LINE_STEP = 0.1  # or sooner, when another tenth of the total is done,
LINE_GAP_S = 1.0  # but never more than one a second
BAR_WIDTH = 24
ERASE = "\r\x1b[K"  # back to the line's start, and clear it


class Progress:
    """How far one task has come: `update` as it goes, `close` when done (a `with` block does both ends).

    On a terminal the bar is redrawn in place and left as the last state when done; elsewhere a plain line is
    printed every LINE_EVERY_S (or LINE_STEP of the total) and one when done. A task that fails (an exception out
    of the `with` block) erases its bar and adds no line, so the error stays the last word."""

    def __init__(
        self,
        label: str,
        total: float | None = None,
        unit: str = "",
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label = label
        self.total = total
        self.unit = unit
        self._stream = stream or sys.stderr
        self._tty = self._stream.isatty()
        self._clock = clock
        self._started = clock()
        self._shown_at = -float("inf") if self._tty else self._started
        self._shown_done = 0.0
        self._drawn = False  # the bar is on the terminal's current line
        self._done = 0.0
        self._note = ""
        self._lock = threading.Lock()

    def update(self, done: float, note: str = "") -> None:
        """`done` of the total so far (in `unit`), and a few words on how it goes."""
        with self._lock:
            self._done, self._note = done, note
            now = self._clock()
            if self._due(now):
                self._show(now)

    def close(self) -> None:
        """The final state: the bar left on its line, or a last plain line."""
        with self._lock:
            self._show(self._clock())
            if self._tty:
                self._stream.write("\n")
                self._stream.flush()
                self._drawn = False

    def wrap(self, emit: Callable[[str], None]) -> Callable[[str], None]:
        """`emit` for other output on the same terminal: the bar is erased before each line and drawn after it."""

        def above(line: str) -> None:
            with self._lock:
                drawn = self._drawn
                self._erase()
                emit(line)
                if drawn:
                    self._show(self._clock())

        return above

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        if kind is None:
            self.close()
            return
        with self._lock:
            self._erase()

    def _due(self, now: float) -> bool:
        since = now - self._shown_at
        if self._tty:
            return since >= REDRAW_S
        stepped = bool(self.total) and self._done - self._shown_done >= LINE_STEP * (self.total or 0)
        return since >= LINE_EVERY_S or (stepped and since >= LINE_GAP_S)

    def _show(self, now: float) -> None:
        text = self._text(now)
        self._stream.write(f"{ERASE}{text}" if self._tty else f"{text}\n")
        self._stream.flush()
        self._drawn = self._tty
        self._shown_at, self._shown_done = now, self._done

    def _erase(self) -> None:
        if self._drawn:
            self._stream.write(ERASE)
            self._stream.flush()
            self._drawn = False

    def _text(self, now: float) -> str:
        amount = f"{self._done:,.0f}"
        if self.total:
            share = min(max(self._done / self.total, 0.0), 1.0)
            amount = f"{share:.0%} {amount} of {self.total:,.0f}"
            if self._tty:
                filled = round(share * BAR_WIDTH)
                amount = f"[{'#' * filled}{'.' * (BAR_WIDTH - filled)}] {amount}"
        parts = [f"{amount} {self.unit}".rstrip(), self._note, f"{now - self._started:.0f} s elapsed"]
        return f"{self.label}: " + ", ".join(p for p in parts if p)
