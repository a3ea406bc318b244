"""The robots' velocities from their pose frames and the frames' own time stamps."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_push.hardware.messages import pose2d_t


def stamped_slope(stamps, positions) -> np.ndarray:
    """The least-squares velocity (2,) of ``positions`` (k, 2) [m] at ``stamps`` (k,)
    [s]; zero with fewer than two frames (or no spread in time)."""
    s = np.asarray(stamps, dtype=float)
    p = np.asarray(positions, dtype=float)
    if len(s) < 2:
        return np.zeros(2)
    ds = s - s.mean()
    spread = float(ds @ ds)
    if spread <= 0:
        return np.zeros(2)
    return ds @ (p - p.mean(axis=0)) / spread


class StampedVelocityEstimator(LeafSystem):
    """Each robot's planar velocity (W) from its last ``window`` valid pose frames.

    .. pydrake_system::

        name: StampedVelocityEstimator
        input_ports:
        - robot_0_message
        - ...
        output_ports:
        - velocities

    Every ``period`` the estimator keeps each robot's newest valid ``pose2d_t`` (a new
    ``utime``) in a window of ``window`` frames (discrete state); ``velocities`` (2n)
    [m/s] is the least-squares slope of the frames' positions over their stamps
    (:func:`stamped_slope`), the stamps turned into the scenario's seconds by the
    ``clock``'s rate. A tracker's stamps say when each frame was taken, so the estimate
    does not see when the frames happened to arrive: on a wall clock they arrive with
    milliseconds of jitter against the control ticks, which a filter that takes each
    frame as of its tick (:class:`~drake_push.systems.estimator.ObjectStateEstimator`)
    turns into velocity noise, and the robot law's contact keeper reads the robots'
    velocities (the actuator force ``k_d (u - v)``: 1 cm/s is 0.5 N at ``k_d`` = 50
    N s/m).
    """

    def __init__(self, count: int, *, period: float, rate: float = 1.0, window: int = 4):
        super().__init__()
        if not (isinstance(window, int) and window >= 2):
            raise ValueError(f"window must be an integer >= 2, got {window}")
        self._n, self._window, self._rate = count, window, float(rate)
        default = AbstractValue.Make(pose2d_t())
        self._messages = [
            self.DeclareAbstractInputPort(f"robot_{i}_message", default) for i in range(count)
        ]
        # per robot and frame: [utime, x, y], oldest first; utime 0 = empty
        self._frames = self.DeclareDiscreteState(np.zeros(3 * window * count))
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._velocities = self.DeclareVectorOutputPort(
            "velocities", 2 * count, self._calc, prerequisites_of_calc={self.xd_ticket()}
        )

    def get_message_input_port(self, i: int):
        return self._messages[i]

    def get_velocities_output_port(self):
        return self._velocities

    def _windows(self, context) -> np.ndarray:
        frames = context.get_discrete_state(self._frames).get_value()
        return np.reshape(frames, (self._n, self._window, 3)).copy()

    def _update(self, context, discrete_state):
        windows = self._windows(context)
        for i, port in enumerate(self._messages):
            msg = port.Eval(context)
            if msg.valid and msg.utime > windows[i, -1, 0]:
                windows[i] = np.vstack([windows[i, 1:], [msg.utime, msg.x, msg.y]])
        discrete_state.set_value(self._frames, windows.ravel())

    def _calc(self, context, output: BasicVector):
        velocities = []
        for frames in self._windows(context):
            full = frames[frames[:, 0] > 0]
            stamps = (full[:, 0] - (full[-1, 0] if len(full) else 0.0)) * 1e-6 * self._rate
            velocities.append(stamped_slope(stamps, full[:, 1:]))
        output.SetFromVector(np.ravel(velocities))
