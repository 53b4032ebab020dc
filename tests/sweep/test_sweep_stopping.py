"""SIGINT and SIGTERM stop a sweep alike, and never halfway through recording a result."""

from __future__ import annotations

import os
import signal
import threading

import pytest

from controller.sweep.stopping import StopOnSignals, SweepStopped

pytestmark = pytest.mark.skipif(threading.current_thread() is not threading.main_thread(),
                                reason="signal handlers are set in the main thread only")


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_inside_a_deferred_block_takes_effect_at_its_end(signum):
    done, before = [], signal.getsignal(signum)
    with StopOnSignals() as stop:
        with pytest.raises(SweepStopped) as stopped:
            with stop.deferred():
                os.kill(os.getpid(), signum)
                signal.getsignal(signum)  # bytecodes after the signal: its handler has run by now
                done.append("the whole block")
        assert stopped.value.signum == signum and done == ["the whole block"]
        with pytest.raises(SweepStopped):  # outside a deferred block: at once
            os.kill(os.getpid(), signum)
            for _ in range(1000):
                done.append("after the signal")
        assert len(done) < 1000
    assert signal.getsignal(signum) is before  # restored on the way out


def test_sigint_is_handled_even_when_inherited_as_ignored():
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        with StopOnSignals(), pytest.raises(SweepStopped) as stopped:
            os.kill(os.getpid(), signal.SIGINT)
            for _ in range(1000):
                pass
        assert stopped.value.signum == signal.SIGINT
        assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, old)
