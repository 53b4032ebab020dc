"""How a sweep stops on SIGINT or SIGTERM: the same way for both, and never halfway through
recording a result (its journal line, its count and its row must agree)."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
# Set from the moment a stop signal comes until the StopOnSignals that took it is left, for what
# must quiet down at once, before the stop has unwound to it (the Dask loggers of a cluster
# being stopped: controller.sweep.cluster).
signalled = threading.Event()
_last_signal = [signal.SIGINT]  # the signal that set it


class SweepStopped(KeyboardInterrupt):
    """A sweep stopped by a signal (``signum``); a KeyboardInterrupt, so that Ctrl-C in a
    notebook and a signal to the command end the same way."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class StopOnSignals:
    """While inside (in the main thread, the only one where handlers can be set), SIGINT and
    SIGTERM raise :class:`SweepStopped`, except within :meth:`deferred`, at whose end they do.

    Set whatever the inherited disposition: a script's shell starts a command run with ``&``
    with SIGINT ignored, and Python then leaves it ignored."""

    def __init__(self):
        self._old = {}
        self._deferring = 0  # depth of deferred() blocks
        self._pending: int | None = None

    def _handler(self, signum, frame):
        _last_signal[0] = signum
        signalled.set()
        if self._deferring:
            self._pending = self._pending or signum
            return
        raise SweepStopped(signum)

    @contextmanager
    def deferred(self) -> Iterator[None]:
        """A signal that comes inside takes effect when it ends."""
        self._deferring += 1
        try:
            yield
        finally:
            self._deferring -= 1
            if not self._deferring and self._pending is not None:
                pending, self._pending = self._pending, None
                raise SweepStopped(pending)

    def __enter__(self) -> "StopOnSignals":
        if threading.current_thread() is threading.main_thread():
            self._old = {s: signal.signal(s, self._handler) for s in STOP_SIGNALS}
        return self

    def __exit__(self, *exc) -> None:
        for s, disposition in self._old.items():
            signal.signal(s, disposition)
        signalled.clear()


def stop_if_signalled() -> None:
    """Raise SweepStopped for a stop signal that came inside a StopOnSignals but did not stop
    the command: the KeyboardInterrupt its handler raised was caught and dropped by the code it
    interrupted (a library's import). Called before anything is written."""
    if signalled.is_set():
        raise SweepStopped(_last_signal[0])
