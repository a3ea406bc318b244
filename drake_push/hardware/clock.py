"""The time stamps on the wire, and the age of a stamp.

A pose's ``utime`` is when it was measured, a command's when it was sent, both in
microseconds. Two clocks:

- :class:`WallClock` (``run --hardware`` and ``fake-hardware``): the Unix wall clock
  (``time.time``), what a motion-capture bridge stamps with, shared by processes on one
  machine (across machines: synchronise them, e.g. with PTP or chrony). With a ``rate``
  below 1 both processes run the scenario slower than real time, so a wall-clock
  interval ``dt`` is ``rate dt`` of the scenario's time: ages are returned in the
  scenario's seconds;
- :class:`ContextClock` (tests, one process): the simulator's time, so a closed loop
  over ``memq://`` is exactly repeatable.
"""

from __future__ import annotations

import time


class WallClock:
    """Stamps from ``source()`` (seconds, default ``time.time``; a fake clock in
    tests), ages scaled to the scenario's time by ``rate`` (in (0, 1])."""

    def __init__(self, rate: float = 1.0, source=time.time):
        if not (0 < rate <= 1):
            raise ValueError(f"rate must be in (0, 1], got {rate}")
        self.rate, self._source = float(rate), source

    def now_utime(self, context=None) -> int:
        """Now [us]; ``context`` is ignored."""
        return round(self._source() * 1e6)

    def stamp(self, context=None, *, ago: float = 0.0) -> int:
        """The stamp [us] of an event ``ago`` seconds of the scenario's time before now."""
        return self.now_utime() - round(ago / self.rate * 1e6)

    def age(self, context, utime: int) -> float:
        """Seconds of the scenario's time since ``utime`` [us]."""
        return (self._source() - utime * 1e-6) * self.rate

    def wall_seconds(self, scenario_seconds: float) -> float:
        """The wall-clock duration of ``scenario_seconds``."""
        return scenario_seconds / self.rate


class ContextClock:
    """Stamps from the context's time: ``utime = offset + 1e6 t`` (``offset`` [us] keeps
    every real stamp positive; 0 means "none yet" on the wire)."""

    rate = 1.0

    def __init__(self, offset: int = 1_000_000):
        self._offset = int(offset)

    def now_utime(self, context) -> int:
        return self._offset + round(context.get_time() * 1e6)

    def stamp(self, context, *, ago: float = 0.0) -> int:
        return self.now_utime(context) - round(ago * 1e6)

    def age(self, context, utime: int) -> float:
        return (self.now_utime(context) - utime) * 1e-6

    def wall_seconds(self, scenario_seconds: float) -> float:
        return scenario_seconds
