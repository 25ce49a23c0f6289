"""Stopping a run on the arm safely: Ctrl-C (``CTRL_C``, a flag the status reader checks
every period), the streams' staleness test (``StreamWatch``: a status or F/T stream with no
new message for longer than ``robot.stream_timeout_s``, by the wall clock) and the error a
stopped stream ends the run with (``StreamStopped``).
"""

from __future__ import annotations

import signal
import threading
import time

import numpy as np


class CtrlC:
    """Ctrl-C during a run on the arm.  The handler only sets a flag: a KeyboardInterrupt
    raised inside a callback from C++ (an LCM handler, a LeafSystem's update) can be lost
    there, and the arm would keep moving.  The status reader ends the simulation at its next
    period instead, and ``ClampStationInterface.finish`` commands zero velocity and raises
    KeyboardInterrupt (exit 130)."""

    def __init__(self):
        self.pressed = threading.Event()
        self._previous = None

    def install(self) -> None:
        self.pressed.clear()
        if threading.current_thread() is threading.main_thread():  # signals reach only it
            self._previous = signal.signal(signal.SIGINT, lambda signum, frame: self.pressed.set())

    def restore(self) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None


CTRL_C = CtrlC()


class StreamStopped(RuntimeError):
    """A status or F/T stream stopped (or never started): the run ended there (exit 1)."""


class StreamWatch:
    """The staleness test both readers share: the watch state [last stamp, wall time it was
    first seen (0 before the first update), stopped, the gap that stopped it (s), the run's
    time then (s)]."""

    def __init__(self, what: str, timeout_s: float, connect_timeout_s: float):
        self.what, self.timeout, self.connect_timeout = what, float(timeout_s), float(connect_timeout_s)

    def fresh(self, watch: np.ndarray, stamp: int, has_data: bool, t: float = 0.0):
        """(new data this period, the stop message or None); updates ``watch`` in place."""
        now = time.monotonic()
        if watch[1] == 0.0:
            watch[1] = now
            watch[0] = -1.0
        if has_data and stamp != watch[0]:
            watch[0], watch[1] = stamp, now
            return True, None
        limit = self.timeout if watch[0] >= 0 else self.connect_timeout
        if now - watch[1] > limit:
            watch[2], watch[3], watch[4] = 1.0, now - watch[1], t
            return False, self.stopped(watch)
        return False, None

    def stopped(self, watch) -> str | None:
        """What stopped, in words, or None."""
        if not watch[2]:
            return None
        if watch[0] < 0:
            return f"the {self.what} sent nothing for {watch[3]:.1f} s"
        return (f"the {self.what} stopped: no new message for {1e3 * watch[3]:.0f} ms (more "
                f"than {1e3 * self.timeout:.0f} ms, robot.stream_timeout_s) at t = "
                f"{watch[4]:.2f} s")
