"""Work on the newest item only: a thread that takes what was offered last; an item not yet started when a newer
one comes is dropped (and counted), never queued, so a slow stage never lags behind the stream."""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class LatestWorker(Generic[T]):
    def __init__(self, name: str, work: Callable[[T], None]) -> None:
        self._work = work
        self._item: T | None = None
        self._ready = threading.Condition()
        self._closed = False
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def offer(self, item: T) -> None:
        with self._ready:
            if self._item is not None:
                self.dropped += 1
            self._item = item
            self._ready.notify()

    def close(self) -> None:
        with self._ready:
            self._closed = True
            self._ready.notify()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        while True:
            with self._ready:
                while self._item is None and not self._closed:
                    self._ready.wait()
                if self._closed:
                    return
                item, self._item = self._item, None
            assert item is not None  # woken with an item, not closed
            self._work(item)
