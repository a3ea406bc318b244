"""Object pose measurement and velocity estimation (SPEC section 6, paper Sec. V-B).

Sensing faults (lower rate, delay) are injected between the two by
:class:`~drake_push.systems.sensor_faults.PoseSensorFaults`."""

from __future__ import annotations

import numpy as np
from pydrake.symbolic import MakeVectorVariable, atan2
from pydrake.systems.framework import BasicVector, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import SymbolicVectorSystem

from drake_push.jit import kernel


class ObjectPoseSensor(Diagram):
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
    ``atan2(2 (q_w q_z + q_x q_y), 1 - 2 (q_y^2 + q_z^2))``, RollPitchYaw's. ``pose`` is
    the ground truth; ``measured_pose`` equals it except during the optional ``dropout``
    interval ``(t_start, t_end)``, when it is NaN, as a motion-capture system reports
    when it loses its markers.

    A diagram of C++ systems: a ``SymbolicVectorSystem`` evaluates the pose (so the
    sensor costs the loop no call into Python; reading the plant's ``body_poses``
    instead converts every body's pose to Python each tick), and only with a ``dropout``
    a :class:`PoseDropout` gates the measurement.
    """

    def __init__(self, *, dropout: tuple[float, float] | None = None):
        super().__init__()
        builder = DiagramBuilder()
        x = MakeVectorVariable(13, "object_state")
        w, q_x, q_y, q_z, p_x, p_y = x[:6]
        yaw = atan2(2.0 * (w * q_z + q_x * q_y), 1.0 - 2.0 * (q_y * q_y + q_z * q_z))
        pose = builder.AddNamedSystem(
            "planar_pose", SymbolicVectorSystem(input=x, output=[p_x, p_y, yaw])
        )
        builder.ExportInput(pose.get_input_port(), "object_state")
        builder.ExportOutput(pose.get_output_port(), "pose")
        measured = pose.get_output_port()
        if dropout is not None:
            gate = builder.AddNamedSystem("pose_dropout", PoseDropout(dropout))
            builder.Connect(measured, gate.get_pose_input_port())
            measured = gate.get_measured_pose_output_port()
        builder.ExportOutput(measured, "measured_pose")
        builder.BuildInto(self)

    def get_object_state_input_port(self):
        return self.GetInputPort("object_state")

    def get_pose_output_port(self):
        return self.GetOutputPort("pose")

    def get_measured_pose_output_port(self):
        return self.GetOutputPort("measured_pose")


class PoseDropout(LeafSystem):
    """NaN in place of the pose ``[x, y, yaw]`` during ``dropout = (t_start, t_end)`` [s].

    .. pydrake_system::

        name: PoseDropout
        input_ports:
        - pose
        output_ports:
        - measured_pose
    """

    def __init__(self, dropout: tuple[float, float]):
        super().__init__()
        self._dropout = dropout
        self._input = self.DeclareVectorInputPort("pose", 3)
        self._output = self.DeclareVectorOutputPort(
            "measured_pose",
            3,
            self._calc,
            prerequisites_of_calc={self.time_ticket(), self._input.ticket()},
        )

    def get_pose_input_port(self):
        return self._input

    def get_measured_pose_output_port(self):
        return self._output

    def _calc(self, context, output: BasicVector):
        t = context.get_time()
        if self._dropout[0] <= t < self._dropout[1]:
            output.SetFromVector(np.full(3, np.nan))
        else:
            output.SetFromVector(self._input.Eval(context))


def filter_step_reference(pose, velocity, z, gains, period: float):
    """One tick of :class:`ObjectStateEstimator`'s filter in numpy (the reference of
    :func:`filter_step`): ``(pose', velocity', valid)``. Predict ``pose + period
    velocity``; with a finite measurement ``z`` correct by the steady-state ``gains``
    (3, 2) times the innovation (its angle wrapped); wrap the pose's angle."""
    pose = np.asarray(pose, dtype=float) + period * np.asarray(velocity, dtype=float)
    velocity = np.array(velocity, dtype=float)
    valid = bool(np.isfinite(z).all())
    if valid:
        innovation = z - pose
        innovation[2] = (innovation[2] + np.pi) % (2 * np.pi) - np.pi
        pose += gains[:, 0] * innovation
        velocity += gains[:, 1] * innovation
    pose[2] = (pose[2] + np.pi) % (2 * np.pi) - np.pi
    return pose, velocity, valid


@kernel
def filter_step(pose, velocity, z, gains, period):
    """:func:`filter_step_reference` compiled (:mod:`drake_push.jit`): ``(out, valid)``
    with ``out = [pose' (3), velocity' (3)]``."""
    valid = np.isfinite(z[0]) and np.isfinite(z[1]) and np.isfinite(z[2])
    out = np.empty(6)
    for k in range(3):
        p = pose[k] + period * velocity[k]
        v = velocity[k]
        if valid:
            e = z[k] - p
            if k == 2:
                e = (e + np.pi) % (2 * np.pi) - np.pi
            p += gains[k, 0] * e
            v += gains[k, 1] * e
        out[k] = p
        out[3 + k] = v
    out[2] = (out[2] + np.pi) % (2 * np.pi) - np.pi
    return out, valid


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
    measurement counts. The filter itself runs on the measurements as they arrive, so
    its pose is of ``measurement_delay`` ticks ago. With ``compensate_delay`` the
    ``estimated_pose`` is that pose predicted to now by the model, ``pose + D velocity``
    (``D = measurement_delay x period``): a known latency then costs no lag at constant
    velocity. Without it the filter's pose is the output (it treats a delayed
    measurement as current).
    """

    def __init__(
        self,
        period: float,
        *,
        measurement_noise: tuple[float, float] = (1e-3, 1e-3),
        accel_noise: tuple[float, float] = (0.05, 0.3),
        measurement_every: int = 1,
        measurement_delay: int = 0,
        compensate_delay: bool = False,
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
        # the filter's own pose, of measurement_delay ticks ago (W): a state of its own
        # only when the output is predicted ahead of it (compensate_delay)
        self._lead = measurement_delay * period if compensate_delay else 0.0
        self._filtered_state = self.DeclareDiscreteState(3) if self._lead > 0 else self._pose_state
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
        context.get_mutable_discrete_state(self._filtered_state).SetFromVector(pose)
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
        state = context.get_discrete_state()
        if state.get_value(self._initialised_state)[0] == 0.0:
            if bool(np.isfinite(z).all()):  # not initialised yet: the first valid measurement
                discrete_state.set_value(self._pose_state, z)
                discrete_state.set_value(self._filtered_state, z)
                discrete_state.set_value(self._initialised_state, [1.0])
            elif self._due(context):
                self._reject(context, discrete_state)
            return
        lead = self._lead
        out, valid = filter_step(
            state.get_value(self._filtered_state),
            state.get_value(self._velocity_state),
            z,
            self.gains,
            self._period,
        )
        if not valid and self._due(context):
            self._reject(context, discrete_state)
        pose = out[:3]
        if lead > 0:  # the filter's pose is of the measurements' time: predict it to now
            discrete_state.set_value(self._filtered_state, pose)
            pose = pose + lead * out[3:]
            pose[2] = (pose[2] + np.pi) % (2 * np.pi) - np.pi
        discrete_state.set_value(self._pose_state, pose)
        discrete_state.set_value(self._velocity_state, out[3:])

    def _reject(self, context, discrete_state):
        count = context.get_discrete_state(self._rejects_state).get_value()
        discrete_state.set_value(self._rejects_state, count + 1)
