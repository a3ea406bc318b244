"""Object pose measurement and velocity estimation (SPEC section 6, paper Sec. V-B)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RollPitchYaw
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_push.model.dynamics import wrap_angle


class ObjectPoseSensor(LeafSystem):
    """Reads the object's planar pose ``[x, y, yaw]`` (W) from the plant's body poses.

    .. pydrake_system::

        name: ObjectPoseSensor
        input_ports:
        - body_poses
        output_ports:
        - pose
        - measured_pose

    ``pose`` is the ground truth; ``measured_pose`` equals it except during the optional
    ``dropout`` interval ``(t_start, t_end)``, when it is NaN, as a motion-capture system
    reports when it loses its markers.
    """

    def __init__(self, plant, body, *, dropout: tuple[float, float] | None = None):
        super().__init__()
        self._body_index = int(body.index())
        self._dropout = dropout
        self._poses_input = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._pose_output = self.DeclareVectorOutputPort("pose", 3, self._calc_pose)
        self._measured_output = self.DeclareVectorOutputPort(
            "measured_pose", 3, self._calc_measured
        )

    def get_body_poses_input_port(self):
        return self._poses_input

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
        X_WB = self._poses_input.Eval(context)[self._body_index]
        p = X_WB.translation()
        yaw = RollPitchYaw(X_WB.rotation()).yaw_angle()
        output.SetFromVector([p[0], p[1], yaw])


class ObjectStateEstimator(LeafSystem):
    """Constant-velocity Kalman filter on the measured planar pose (the paper used an EKF).

    .. pydrake_system::

        name: ObjectStateEstimator
        input_ports:
        - measured_pose
        output_ports:
        - estimated_pose
        - estimated_velocity
        - rejected_measurements

    Per axis (x, y, theta, independently) the state is ``[position, velocity]`` with
    the model ``position' = velocity``, ``velocity'`` white noise of spectral density
    ``accel_noise^2``, and the measurement ``position + N(0, measurement_noise^2)``;
    the filter runs every ``period`` seconds. The theta innovation is wrapped to
    (-pi, pi]. A measurement containing NaN or inf is rejected (the filter only
    predicts) and counted in ``rejected_measurements``: it never reaches the controller.
    The filter initialises on its first valid measurement. Outputs are in W.
    """

    def __init__(
        self,
        period: float,
        *,
        measurement_noise: tuple[float, float] = (1e-3, 1e-3),
        accel_noise: tuple[float, float] = (0.05, 0.3),
    ):
        super().__init__()
        self._period = period
        std_pos, std_rot = (max(s, 1e-4) for s in measurement_noise)
        self._R = np.array([std_pos, std_pos, std_rot]) ** 2
        qa = np.array([accel_noise[0], accel_noise[0], accel_noise[1]]) ** 2
        h = period
        self._F = np.array([[1.0, h], [0.0, 1.0]])
        self._Qd = qa[:, None, None] * np.array([[h**3 / 3, h**2 / 2], [h**2 / 2, h]])
        self._measured_input = self.DeclareVectorInputPort("measured_pose", 3)
        # state: mean [pose(3), velocity(3)], covariance 3 x (2x2), initialised flag, rejects
        self._state = self.DeclareDiscreteState(6 + 12 + 2)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._pose_output = self.DeclareVectorOutputPort(
            "estimated_pose", 3, self._calc_pose, prerequisites_of_calc={self.xd_ticket()}
        )
        self._velocity_output = self.DeclareVectorOutputPort(
            "estimated_velocity", 3, self._calc_velocity, prerequisites_of_calc={self.xd_ticket()}
        )
        self._rejects_output = self.DeclareVectorOutputPort(
            "rejected_measurements", 1, self._calc_rejects, prerequisites_of_calc={self.xd_ticket()}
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
        x = np.zeros(20)
        x[:3] = pose
        x[6:18] = np.tile([1e-6, 0, 0, 1e-4], 3)
        x[18] = 1.0
        context.get_mutable_discrete_state(self._state).SetFromVector(x)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state(self._state).get_value().copy()
        z = self._measured_input.Eval(context)
        valid = bool(np.all(np.isfinite(z)))
        mean = np.stack([x[0:3], x[3:6]], axis=1)  # (3, 2): per axis [pos, vel]
        P = x[6:18].reshape(3, 2, 2)
        if x[18] == 0.0:
            if valid:
                x[:3] = z
                x[3:6] = 0.0
                x[6:18] = np.tile([self._R[0], 0, 0, 1e-2], 3)
                x[18] = 1.0
            else:
                x[19] += 1
            discrete_state.set_value(self._state, x)
            return
        mean = mean @ self._F.T
        P = self._F @ P @ self._F.T + self._Qd
        if valid:
            innovation = z - mean[:, 0]
            innovation[2] = wrap_angle(innovation[2])
            S = P[:, 0, 0] + self._R
            K = P[:, :, 0] / S[:, None]  # (3, 2)
            mean = mean + K * innovation[:, None]
            P = P - K[:, :, None] * P[:, None, 0, :]
        else:
            x[19] += 1
        x[0:3], x[3:6] = mean[:, 0], mean[:, 1]
        x[2] = wrap_angle(x[2])
        x[6:18] = P.ravel()
        discrete_state.set_value(self._state, x)

    def _calc_pose(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[0:3])

    def _calc_velocity(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[3:6])

    def _calc_rejects(self, context, output):
        output.SetFromVector(context.get_discrete_state(self._state).get_value()[19:20])
