"""Stopping a run on the arm safely: Ctrl-C (``CTRL_C``, a flag the status reader checks
every period), the streams' watchdog (``StreamWatch``) and the error a lost stream ends the
run with (``StreamStopped``).

The watchdog tells jitter from loss, by the wall clock, per stream (status, F/T):

* a message that comes more than ``robot.late_message_s`` after the one before it is
  *late*: counted (``late_messages``), and the run rides through it.  While it waits the
  interface holds the last command (it goes on streaming the position interface's
  generator, whose velocities depend on the set-point, not on the late message) and the
  controllers read the last message received;
* no new message for more than ``robot.stream_timeout_s``: the stream is *lost*; the run
  stops there and commands zero velocity (``stopped_on_stream_loss``).

Both bounds, and why, are in ``RobotConfig``'s docstring; docs/hardware.md has the
measured distribution they come from.
"""

from __future__ import annotations

import signal
import threading
import time

import numpy as np

# The watch state (a discrete state of the reader that owns it), by index.
STAMP, SEEN, STOPPED, STOP_GAP, STOP_TIME, LATE, LONGEST = range(7)
WATCH_SIZE = 7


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
    """A status or F/T stream was lost (or never started): the run ended there (exit 1).
    ``summary``: what the run's JSON says then (``stopped_on_stream_loss`` true,
    ``late_messages``, ``longest_gap_s``, ...), or None before the run started."""

    summary: dict | None = None


class StreamWatch:
    """The watchdog of one stream (see the module's docstring), on a watch state of
    ``WATCH_SIZE`` (``new_watch()``): [last stamp (-1: none yet), wall time (s, ``clock``)
    it was first seen (0 before the first check), stopped (0/1), the gap that stopped it
    (s), the run's time then (s), late messages, longest gap between messages (s)].
    ``late_s``, ``loss_s``: the two bounds (s); ``connect_s``: how long the first message
    may take; ``clock``: the wall clock (s, ``time.monotonic``; a test passes its own)."""

    def __init__(self, what: str, late_s: float, loss_s: float, connect_s: float,
                 clock=time.monotonic):
        self.what = what
        self.late, self.loss, self.connect = float(late_s), float(loss_s), float(connect_s)
        self.clock = clock

    @staticmethod
    def new_watch() -> np.ndarray:
        return np.zeros(WATCH_SIZE)

    def fresh(self, watch: np.ndarray, stamp: int, has_data: bool, t: float = 0.0):
        """One check: (a new message this period, the stop message or None); updates
        ``watch`` in place."""
        now = self.clock()
        if watch[SEEN] == 0.0:
            watch[SEEN], watch[STAMP] = now, -1.0
        gap = now - watch[SEEN]
        if has_data and stamp != watch[STAMP]:
            if watch[STAMP] >= 0:  # the gap from the message before
                watch[LATE] += gap > self.late
                watch[LONGEST] = max(watch[LONGEST], gap)
            watch[STAMP], watch[SEEN] = stamp, now
            return True, None
        if gap > (self.loss if watch[STAMP] >= 0 else self.connect):
            watch[STOPPED], watch[STOP_GAP], watch[STOP_TIME] = 1.0, gap, t
            if watch[STAMP] >= 0:
                watch[LONGEST] = max(watch[LONGEST], gap)
            return False, self.stopped(watch)
        return False, None

    def stopped(self, watch) -> str | None:
        """What stopped, in words, or None."""
        if not watch[STOPPED]:
            return None
        if watch[STAMP] < 0:
            return f"the {self.what} sent nothing for {watch[STOP_GAP]:.1f} s"
        return (f"the {self.what} was lost: no new message for {1e3 * watch[STOP_GAP]:.0f} ms "
                f"(more than {1e3 * self.loss:.0f} ms, robot.stream_timeout_s) at t = "
                f"{watch[STOP_TIME]:.2f} s")
