"""Object pose measurement and velocity estimation (SPEC section 6, paper Sec. V-B).

Sensing faults (lower rate, delay) are injected between the two by
:class:`~drake_push.systems.sensor_faults.PoseSensorFaults`."""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem


class ObjectPoseSensor(LeafSystem):
    """Reads the object's planar pose ``[x, y, yaw]`` (W) from its free body's state.

    .. pydrake_system::

        name: ObjectPoseSensor
        input_ports:
        - object_state
        output_ports:
        - pose
        - measured_pose

    ``object_state`` is the object model instance's state output of the plant, ``[q_w,
    q_x, q_y, q_z, x, y, z, omega (3), v (3)]`` (a quaternion-floating body); the yaw is
    ``atan2(2 (q_w q_z + q_x q_y), 1 - 2 (q_y^2 + q_z^2))``, RollPitchYaw's. (Reading the
    plant's ``body_poses`` instead converts every body's pose to Python each tick: 40 us
    of a ~1.3 ms tick.) ``pose`` is the ground truth; ``measured_pose`` equals it except
    during the optional ``dropout`` interval ``(t_start, t_end)``, when it is NaN, as a
    motion-capture system reports when it loses its markers.
    """

    def __init__(self, *, dropout: tuple[float, float] | None = None):
        super().__init__()
        self._dropout = dropout
        self._state_input = self.DeclareVectorInputPort("object_state", 13)
        self._pose_output = self.DeclareVectorOutputPort("pose", 3, self._calc_pose)
        self._measured_output = self.DeclareVectorOutputPort(
            "measured_pose", 3, self._calc_measured
        )

    def get_object_state_input_port(self):
        return self._state_input

    def get_pose_output_port(self):
        return self._pose_output

    def get_measured_pose_output_port(self):
        return self._measured_output

    def _calc_measured(self, context, output: BasicVector):
        t = context.get_time()
        if self._dropout is not None and self._dropout[0] <= t < self._dropout[1]:
            output.SetFromVector(np.full(3, np.nan))
        else:
            output.SetFromVector(self._pose_output.Eval(context))

    def _calc_pose(self, context, output: BasicVector):
        w, x, y, z, px, py = self._state_input.Eval(context)[:6]
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        output.SetFromVector([px, py, yaw])


class ObjectStateEstimator(LeafSystem):
    """Steady-state constant-velocity Kalman filter on the measured planar pose (the
    paper used an EKF on motion-capture poses).

    .. pydrake_system::

        name: ObjectStateEstimator
        input_ports:
        - measured_pose
        output_ports:
        - estimated_pose
        - estimated_velocity
        - rejected_measurements

    Per axis (x, y, theta, independently) the state is ``[position, velocity]`` with
    ``position' = velocity``, ``velocity'`` white noise of spectral density
    ``accel_noise^2`` and the measurement ``position + N(0, measurement_noise^2)``,
    sampled every ``measurement_every`` ticks of ``period`` seconds (default: every
    tick). The filter ticks every ``period`` (it predicts on every tick) and uses the
    steady-state gains of that model (the Riccati recursion over one measurement interval
    ``measurement_every x period`` iterated to convergence at construction), so a tick
    is a few multiplications: for a time-invariant model the time-varying filter
    converges to these gains within a fraction of a second anyway. The theta innovation
    is wrapped to (-pi, pi]. A measurement containing NaN or inf is rejected (the filter
    only predicts): it never reaches the controller. The filter starts at
    :meth:`set_initial_estimate`, or else at its first valid measurement with zero
    velocity. Outputs are in W.

    ``rejected_measurements`` counts the real dropouts only: the ticks ``k = round(t /
    period)`` on which a measurement was due but was NaN or inf. A measurement is due on
    tick ``k`` when ``k >= measurement_delay`` and ``(k - measurement_delay) %
    measurement_every == 0``, the schedule of
    :class:`~drake_push.systems.sensor_faults.PoseSensorFaults`: the NaN ticks between
    the sensor's samples and the first ``measurement_delay`` ticks (nothing has arrived
    yet) are not counted. With the defaults (every tick, no delay) every rejected
    measurement counts. The delay is used for this bookkeeping only: the filter treats a
    delayed measurement as current (it does not compensate the delay).
    """

    def __init__(
        self,
        period: float,
        *,
        measurement_noise: tuple[float, float] = (1e-3, 1e-3),
        accel_noise: tuple[float, float] = (0.05, 0.3),
        measurement_every: int = 1,
        measurement_delay: int = 0,
    ):
        super().__init__()
        if not (isinstance(measurement_every, int) and measurement_every >= 1):
            raise ValueError(f"measurement_every must be an integer >= 1, got {measurement_every}")
        if not (isinstance(measurement_delay, int) and measurement_delay >= 0):
            raise ValueError(f"measurement_delay must be an integer >= 0, got {measurement_delay}")
        self._period = period
        self._every, self._delay = measurement_every, measurement_delay
        h = measurement_every * period  # the measurement interval
        std_pos, std_rot = (max(s, 1e-4) for s in measurement_noise)
        R = np.array([std_pos, std_pos, std_rot]) ** 2
        qa = np.array([accel_noise[0], accel_noise[0], accel_noise[1]]) ** 2
        F = np.array([[1.0, h], [0.0, 1.0]])
        Qd = qa[:, None, None] * np.array([[h**3 / 3, h**2 / 2], [h**2 / 2, h]])
        P = np.tile(np.eye(2), (3, 1, 1))
        for _ in range(20000):  # Riccati recursion to its fixed point
            P_pred = F @ P @ F.T + Qd
            K = P_pred[:, :, 0] / (P_pred[:, 0, 0] + R)[:, None]
            P_new = P_pred - K[:, :, None] * P_pred[:, None, 0, :]
            if np.allclose(P_new, P, rtol=1e-12, atol=0):
                break
            P = P_new
        self.gains = K  # (3, 2): [position gain, velocity gain] per axis, per measurement
        self._measured_input = self.DeclareVectorInputPort("measured_pose", 3)
        self._pose_state = self.DeclareDiscreteState(3)
        self._velocity_state = self.DeclareDiscreteState(3)
        self._initialised_state = self.DeclareDiscreteState(1)  # 1 once initialised
        self._rejects_state = self.DeclareDiscreteState(1)  # rejected measurements
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._pose_output = self.DeclareStateOutputPort("estimated_pose", self._pose_state)
        self._velocity_output = self.DeclareStateOutputPort(
            "estimated_velocity", self._velocity_state
        )
        self._rejects_output = self.DeclareStateOutputPort(
            "rejected_measurements", self._rejects_state
        )

    def get_measured_pose_input_port(self):
        return self._measured_input

    def get_estimated_pose_output_port(self):
        return self._pose_output

    def get_estimated_velocity_output_port(self):
        return self._velocity_output

    def get_rejected_measurements_output_port(self):
        return self._rejects_output

    def set_initial_estimate(self, context, pose) -> None:
        """Starts the filter at a known pose with zero velocity."""
        context.get_mutable_discrete_state(self._pose_state).SetFromVector(pose)
        context.get_mutable_discrete_state(self._velocity_state).SetFromVector(np.zeros(3))
        context.get_mutable_discrete_state(self._initialised_state).SetFromVector([1.0])

    def _due(self, context) -> bool:
        """Whether a measurement was due on this tick (see the class docstring)."""
        if self._every == 1 and self._delay == 0:
            return True
        k = round(context.get_time() / self._period) - self._delay
        return k >= 0 and k % self._every == 0

    def _update(self, context, discrete_state):
        z = self._measured_input.Eval(context)
        valid = bool(np.isfinite(z).all())
        if context.get_discrete_state(self._initialised_state).get_value()[0] == 0.0:
            if valid:  # not initialised yet: start at the first valid measurement
                discrete_state.set_value(self._pose_state, z)
                discrete_state.set_value(self._initialised_state, [1.0])
            elif self._due(context):
                self._reject(context, discrete_state)
            return
        pose = context.get_discrete_state(self._pose_state).get_value().copy()
        velocity = context.get_discrete_state(self._velocity_state).get_value().copy()
        pose += self._period * velocity  # predict
        if valid:
            innovation = z - pose
            innovation[2] = (innovation[2] + np.pi) % (2 * np.pi) - np.pi
            pose += self.gains[:, 0] * innovation
            velocity += self.gains[:, 1] * innovation
        elif self._due(context):
            self._reject(context, discrete_state)
        pose[2] = (pose[2] + np.pi) % (2 * np.pi) - np.pi
        discrete_state.set_value(self._pose_state, pose)
        discrete_state.set_value(self._velocity_state, velocity)

    def _reject(self, context, discrete_state):
        count = context.get_discrete_state(self._rejects_state).get_value()
        discrete_state.set_value(self._rejects_state, count + 1)
