"""SIGINT, SIGTERM and SIGHUP stop a batch the same way: as Ctrl-C does.

The first of them raises ``KeyboardInterrupt`` in the main thread (after the chunk being
written, if one is); every later one is ignored, so a second Ctrl-C cannot cut short the
clean-up (stopping workers, consolidating) that makes the folder resumable.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType, TracebackType
from typing import Any

SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class Interrupts:
    """Install the handlers for a ``with`` block (main thread only; elsewhere a no-op)."""

    def __init__(self) -> None:
        self.received: int | None = None
        self._raised = False
        self._deferring = 0
        self._previous: dict[int, Any] = {}

    def __enter__(self) -> Interrupts:
        if threading.current_thread() is threading.main_thread():
            for signum in SIGNALS:
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _handle(self, signum: int, frame: FrameType | None) -> None:
        if self.received is None:
            self.received = signum
        if self._raised or self._deferring:
            return
        self._raised = True
        raise KeyboardInterrupt

    def stop_now(self) -> None:
        """From now on every signal is ignored (the batch is already stopping)."""
        self._raised = True

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """Hold a signal that arrives inside the block until the block ends."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1
        if self.received is not None and not self._raised and not self._deferring:
            self._raised = True
            raise KeyboardInterrupt
