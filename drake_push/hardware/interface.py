"""The systems between LCM messages and the controller's vectors.

Controller side (``run --hardware``): :class:`PoseReceiver` turns the pose streams'
newest messages (each an ``LcmSubscriberSystem``'s output) into the controller's
inputs; :class:`CommandSender` turns the robots' commands into one message per robot
(each into an ``LcmPublisherSystem``). Fake-hardware side: :class:`PoseSender` and
:class:`CommandReceiver`, the reverse.

Timing, in control ticks ``k`` of ``period``: the estimator and the robot law are
discrete systems updated on every tick, and an ``LcmPublisherSystem`` publishes at the
end of the step that reaches its time, before that time's updates. So the command
published on tick ``k`` is the robot law's of tick ``k - 1``, which read the estimate of
tick ``k - 2``, which took in the pose frame that was fresh on tick ``k - 2``: the
sender's ``pose_utime`` is that frame's stamp (it keeps the receiver's stamp of the
previous tick in its state), and a command's ``utime - pose_utime`` is the latency from
the measurement to the command it caused. The simulated loop has the same two-tick
pipeline.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_push.hardware.messages import (
    command_message,
    command_type,
    command_values,
    pose2d_t,
    pose_message,
    pose_values,
)

_FIELDS = 5  # per stream in PoseReceiver's state: x, y, theta, valid utime, consumed utime


class PoseReceiver(LeafSystem):
    """The newest pose messages of the object and of ``count`` robots as vectors (W).

    .. pydrake_system::

        name: PoseReceiver
        input_ports:
        - object_message
        - robot_0_message
        - ...
        output_ports:
        - measured_object_pose
        - object_pose
        - measured_robot_0_pose
        - ...
        - robot_positions
        - robot_headings
        - pose_utimes
        - object_pose_utime

    Each ``*_message`` input is a ``pose2d_t`` (an ``LcmSubscriberSystem``'s output,
    the default message, ``utime`` 0, until one arrives). Each tick of ``period`` the
    receiver takes in every stream's newest message (discrete state: the last consumed
    stamp, and the newest valid pose with its stamp), so:

    - ``measured_object_pose`` and ``measured_robot_<i>_pose`` (3) are a pose frame on
      the first tick it is there and valid, NaN otherwise: the estimator takes in each
      frame once, and predicts on the ticks without one (a frame that a newer one
      replaced before a tick is never used; :mod:`~drake_push.hardware.wire` counts them);
    - ``object_pose`` (3), ``robot_positions`` (2n) and ``robot_headings`` (n) hold the
      newest valid pose (NaN before the first);
    - ``pose_utimes`` (1 + n) the stamps [us] of the object's and robots' newest valid
      poses (0: none yet), the watchdog's input;
    - ``object_pose_utime`` (1) the stamp of the object frame taken in on the last tick.
    """

    def __init__(self, count: int, *, period: float):
        super().__init__()
        self._n = count
        default = AbstractValue.Make(pose2d_t())
        self._messages = [self.DeclareAbstractInputPort("object_message", default)] + [
            self.DeclareAbstractInputPort(f"robot_{i}_message", default) for i in range(count)
        ]
        initial = np.tile([np.nan, np.nan, np.nan, 0.0, 0.0], count + 1)
        self._state = self.DeclareDiscreteState(initial)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._measured_object = self.DeclareVectorOutputPort(
            "measured_object_pose", 3, lambda c, o: o.SetFromVector(self._fresh(c, 0))
        )
        self._object = self.DeclareVectorOutputPort(
            "object_pose", 3, lambda c, o: o.SetFromVector(self._newest(c)[0, :3])
        )
        self._measured_robots = [
            self.DeclareVectorOutputPort(
                f"measured_robot_{i}_pose",
                3,
                lambda c, o, k=i + 1: o.SetFromVector(self._fresh(c, k)),
            )
            for i in range(count)
        ]
        self._positions = self.DeclareVectorOutputPort(
            "robot_positions",
            2 * count,
            lambda c, o: o.SetFromVector(self._newest(c)[1:, :2].ravel()),
        )
        self._headings = self.DeclareVectorOutputPort(
            "robot_headings", count, lambda c, o: o.SetFromVector(self._newest(c)[1:, 2])
        )
        self._utimes = self.DeclareVectorOutputPort(
            "pose_utimes", count + 1, lambda c, o: o.SetFromVector(self._newest(c)[:, 3])
        )
        self._object_utime = self.DeclareVectorOutputPort(
            "object_pose_utime",
            1,
            self._calc_object_utime,
            prerequisites_of_calc={self.xd_ticket()},
        )

    def get_message_input_port(self, stream: int):
        """Stream 0 is the object's, stream ``i + 1`` robot i's."""
        return self._messages[stream]

    def get_measured_object_pose_output_port(self):
        return self._measured_object

    def get_object_pose_output_port(self):
        return self._object

    def get_measured_robot_pose_output_port(self, i: int):
        return self._measured_robots[i]

    def get_robot_positions_output_port(self):
        return self._positions

    def get_robot_headings_output_port(self):
        return self._headings

    def get_pose_utimes_output_port(self):
        return self._utimes

    def get_object_pose_utime_output_port(self):
        return self._object_utime

    def _streams(self, context) -> np.ndarray:
        return np.reshape(context.get_discrete_state(self._state).get_value(), (-1, _FIELDS))

    def _fresh(self, context, k: int) -> np.ndarray:
        msg = self._messages[k].Eval(context)
        if msg.utime == self._streams(context)[k, 4]:
            return np.full(3, np.nan)
        return pose_values(msg)

    def _newest(self, context) -> np.ndarray:
        """Per stream ``[x, y, theta, utime]`` of the newest valid pose, (1 + n, 4)."""
        rows = self._streams(context)[:, :4].copy()
        for k, port in enumerate(self._messages):
            msg = port.Eval(context)
            if msg.valid and msg.utime > rows[k, 3]:
                rows[k] = [*pose_values(msg), msg.utime]
        return rows

    def _calc_object_utime(self, context, output: BasicVector):
        output.SetFromVector([self._streams(context)[0, 3]])

    def _update(self, context, discrete_state):
        rows = self._streams(context).copy()
        rows[:, :4] = self._newest(context)
        for k, port in enumerate(self._messages):
            rows[k, 4] = port.Eval(context).utime
        discrete_state.set_value(self._state, rows.ravel())


class CommandSender(LeafSystem):
    """The robots' commands as one message per robot, zero while ``stop`` is set.

    .. pydrake_system::

        name: CommandSender
        input_ports:
        - commands
        - stop
        - object_pose_utime
        output_ports:
        - robot_0_command
        - ...
        - sent_commands
        - command_stamps

    ``commands`` (2n) are wheel speeds ``[left, right]`` per robot [rad/s]
    (``drive = "differential"``) or velocities ``[vx, vy]`` (W) [m/s] (holonomic);
    ``stop`` (1) > 0 zeroes all of them (the watchdog), and so does a non-finite
    command. ``robot_<i>_command`` is robot i's ``wheel_command_t`` or
    ``velocity_command_t``, stamped with the ``clock``
    (:mod:`~drake_push.hardware.clock`) when it is computed, its ``seq`` the tick number
    ``round(t / period)`` and its ``pose_utime`` the receiver's ``object_pose_utime``
    of the previous tick (the module docstring: the pose the command came from; 0 =
    none). ``sent_commands`` (2n) are the values sent; ``command_stamps`` (2) ``[utime,
    pose_utime]`` [us] of this tick's messages.
    """

    def __init__(self, drive: str, count: int, *, clock, period: float):
        super().__init__()
        command_type(drive)  # checks drive
        self._drive, self._n, self._clock, self._period = drive, count, clock, period
        self._commands = self.DeclareVectorInputPort("commands", 2 * count)
        self._stop = self.DeclareVectorInputPort("stop", 1)
        self._pose_utime_input = self.DeclareVectorInputPort("object_pose_utime", 1)
        self._pose_utime = self.DeclareDiscreteState(1)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        default = AbstractValue.Make(command_type(drive)())
        self._messages = [
            self.DeclareAbstractOutputPort(
                f"robot_{i}_command",
                lambda default=default: default.Clone(),
                lambda c, o, i=i: o.set_value(self._message(c, i)),
            )
            for i in range(count)
        ]
        self._sent = self.DeclareVectorOutputPort(
            "sent_commands", 2 * count, lambda c, o: o.SetFromVector(self.sent(c).ravel())
        )
        self._stamps = self.DeclareVectorOutputPort("command_stamps", 2, self._calc_stamps)

    def get_commands_input_port(self):
        return self._commands

    def get_stop_input_port(self):
        return self._stop

    def get_object_pose_utime_input_port(self):
        return self._pose_utime_input

    def get_command_output_port(self, i: int):
        return self._messages[i]

    def get_sent_commands_output_port(self):
        return self._sent

    def get_command_stamps_output_port(self):
        return self._stamps

    def sent(self, context) -> np.ndarray:
        """The commands that go out (n, 2): zero while stopped, and where not finite."""
        u = np.reshape(self._commands.Eval(context), (self._n, 2))
        if self._stop.Eval(context)[0] > 0:
            return np.zeros_like(u)
        return np.where(np.all(np.isfinite(u), axis=1, keepdims=True), u, 0.0)

    def _pose_stamp(self, context) -> int:
        return int(context.get_discrete_state(self._pose_utime).get_value()[0])

    def _message(self, context, i: int):
        return command_message(
            self._drive,
            self.sent(context)[i],
            utime=self._clock.stamp(context),
            seq=round(context.get_time() / self._period),
            pose_utime=self._pose_stamp(context),
        )

    def _calc_stamps(self, context, output: BasicVector):
        output.SetFromVector([self._clock.stamp(context), self._pose_stamp(context)])

    def _update(self, context, discrete_state):
        discrete_state.set_value(self._pose_utime, self._pose_utime_input.Eval(context))


class PoseSender(LeafSystem):
    """Fake hardware: ``count`` bodies' poses as ``pose2d_t`` messages, as a
    motion-capture system stamps them.

    .. pydrake_system::

        name: PoseSender
        input_ports:
        - poses
        output_ports:
        - body_0_message
        - ...

    ``poses`` (3 count) ``[x, y, theta]`` per body (W), NaN = lost (``valid`` false).
    A message published at time ``t`` (every ``period``, from ``offset``) is stamped
    ``delay`` seconds of the scenario's time before now (the pose was measured then: the
    caller delays the poses by as much) with ``seq = round((t - offset) / period)``.
    """

    def __init__(self, count: int, *, clock, period: float, offset: float = 0.0, delay=0.0):
        super().__init__()
        self._clock, self._period, self._offset, self._delay = clock, period, offset, delay
        self._poses = self.DeclareVectorInputPort("poses", 3 * count)
        default = AbstractValue.Make(pose2d_t())
        self._messages = [
            self.DeclareAbstractOutputPort(
                f"body_{i}_message",
                lambda default=default: default.Clone(),
                lambda c, o, i=i: o.set_value(self._message(c, i)),
            )
            for i in range(count)
        ]

    def get_poses_input_port(self):
        return self._poses

    def get_message_output_port(self, i: int):
        return self._messages[i]

    def _message(self, context, i: int) -> pose2d_t:
        pose = np.asarray(self._poses.Eval(context)[3 * i : 3 * i + 3])
        return pose_message(
            pose,
            utime=self._clock.stamp(context, ago=self._delay),
            seq=round((context.get_time() - self._offset) / self._period),
        )


class CommandReceiver(LeafSystem):
    """Fake hardware (and what a robot driver does): each robot's newest command as a
    vector, zero once it is older than ``timeout``.

    .. pydrake_system::

        name: CommandReceiver
        input_ports:
        - robot_0_command
        - ...
        output_ports:
        - commands
        - command_ages

    ``commands`` (2n): wheel speeds or velocities per robot (:class:`CommandSender`),
    zero for a robot whose newest message is older than ``timeout`` seconds of the
    scenario's time by the ``clock``, or that has none (``utime`` 0): a robot whose
    controller goes silent stops. ``command_ages`` (n) [s] (inf: none yet).
    """

    def __init__(self, drive: str, count: int, *, clock, timeout: float):
        super().__init__()
        self._n, self._clock, self._timeout = count, clock, timeout
        default = AbstractValue.Make(command_type(drive)())
        self._messages = [
            self.DeclareAbstractInputPort(f"robot_{i}_command", default) for i in range(count)
        ]
        self._commands = self.DeclareVectorOutputPort("commands", 2 * count, self._calc)
        self._ages = self.DeclareVectorOutputPort(
            "command_ages", count, lambda c, o: o.SetFromVector(self._ages_of(c))
        )

    def get_command_input_port(self, i: int):
        return self._messages[i]

    def get_commands_output_port(self):
        return self._commands

    def get_command_ages_output_port(self):
        return self._ages

    def _ages_of(self, context) -> np.ndarray:
        ages = np.full(self._n, np.inf)
        for i, port in enumerate(self._messages):
            msg = port.Eval(context)
            if msg.utime > 0:
                ages[i] = self._clock.age(context, msg.utime)
        return ages

    def _calc(self, context, output: BasicVector):
        fresh = self._ages_of(context) <= self._timeout
        values = np.array([command_values(port.Eval(context)) for port in self._messages])
        output.SetFromVector(np.where(fresh[:, None], values, 0.0).ravel())
