"""The pose watchdog: a stale pose stream stops every robot."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

STATUS = ("tripped", "time", "stream", "age")  # the status output's entries


class PoseWatchdog(LeafSystem):
    """Trips, once and for good, when a pose stream's newest valid pose is older than
    ``max_age``.

    .. pydrake_system::

        name: PoseWatchdog
        input_ports:
        - pose_utimes
        output_ports:
        - stop
        - status

    ``pose_utimes`` (m) are the stamps [us] of each stream's newest valid pose (0:
    none yet, an infinite age). Every ``period`` the watchdog asks the ``clock``
    (:mod:`~drake_push.hardware.clock`) for each stamp's age, in seconds of the
    scenario's time; the first tick on which one is older than ``max_age`` [s] trips
    it. From then on ``stop`` (1) is 1 (0 before), and ``status`` (4) holds ``[tripped,
    time of the trip [s], the stream's index, its age [s]]`` (NaN before). It stays
    tripped even if the stream comes back: a robot that lost its pose and stopped waits
    for a person, not for the next frame.
    """

    def __init__(self, streams: int, *, clock, max_age: float, period: float):
        super().__init__()
        if not max_age > 0:
            raise ValueError(f"max_age must be > 0 s, got {max_age}")
        self._clock, self._max_age = clock, float(max_age)
        self._utimes = self.DeclareVectorInputPort("pose_utimes", streams)
        self._status = self.DeclareDiscreteState(np.array([0.0, np.nan, np.nan, np.nan]))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._stop = self.DeclareVectorOutputPort(
            "stop", 1, self._calc_stop, prerequisites_of_calc={self.xd_ticket()}
        )
        self._status_output = self.DeclareStateOutputPort("status", self._status)

    def get_pose_utimes_input_port(self):
        return self._utimes

    def get_stop_output_port(self):
        return self._stop

    def get_status_output_port(self):
        return self._status_output

    def ages(self, context) -> np.ndarray:
        """Each stream's pose age [s] (inf without one)."""
        utimes = self._utimes.Eval(context)
        return np.array([self._clock.age(context, u) if u > 0 else np.inf for u in utimes])

    def _calc_stop(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state(self._status).get_value()[0]])

    def _update(self, context, discrete_state):
        if context.get_discrete_state(self._status).get_value()[0] > 0:
            return  # tripped for good
        ages = self.ages(context)
        worst = int(np.argmax(ages))
        if ages[worst] > self._max_age:
            discrete_state.set_value(
                self._status, [1.0, context.get_time(), float(worst), float(ages[worst])]
            )
