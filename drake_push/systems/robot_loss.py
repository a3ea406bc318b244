"""Losing a robot: the injected actuator failure and the rule that detects it (SPEC 12).

The failure (``simulate --drop-robot I:T``) is a plant-side fault: from task time ``T``
on, robot ``I``'s actuators get a zero command, so its velocity servo brakes it to a
stop and holds it there.

Detection (:func:`loss_update`, run by
:class:`~drake_push.systems.supervisor.PhaseSupervisor` on every tick while pushing)
reads only what a robot's controller asks of it and what the robot measures of itself:
its *expected velocity* ``e_i``, the command less the part that presses
(``u_i - K_VR R_o R_ci f_ci + w_i n_i``: a robot pressing as commanded in sticking
contact moves at ``e_i``, about its contact point's velocity), and its velocity ``v_i``
(wheel odometry). Its *progress* is ``p_i = v_i . e_i / |e_i|^2``. A robot is *suspect*
on a tick when it is expected to move, ``|e_i| >= LOSS_MIN_COMMAND``, but hardly moves,
``|v_i| <= LOSS_MAX_SPEED``, and makes at most ``LOSS_PROGRESS`` progress, while another
working robot does follow (expected to move, progress at least ``FOLLOW_PROGRESS``); it
is declared *lost* after ``loss_time`` seconds of consecutive suspect ticks. A braked
robot stands still. When the object is stuck every pushing robot stalls: then none
follows and none is suspect; a robot that moves with an object that is off its
reference (``e_i`` is computed from the desired motion) is not suspect either.

Differential robots are compared in their wheels' motion, ``[v, a omega / 2]`` (the mean
and half the difference of the rim speeds: what the encoders see): the supervisor turns
their expected velocities (the linearised point's) into it, and the odometry is
:class:`~drake_push.systems.differential_drive.WheelOdometry`'s. In the linearised
point's terms a robot turning on the spot moves at only ``d omega`` (10 mm times
omega): pressed against the object at a corner of paper_diagonal_2's path, a working
robot that turned at 0.36 rad/s (3.6 mm/s) was found lost; its wheels moved at 9.5 mm/s.

Measured while building it: progress against the raw command ``u_i`` declared a working
robot pressing with 1.9 N lost on figure_eight_3 (its command is then mostly the force
term), and the speed ratio ``|v_i| / |u_i|`` without the second condition declared one
lost on paper_polynomial_3 (pressing with 5 N against a slow object), and without the
speed bound a robot moving at 2 cm/s with an object that had left its path was found
lost there.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_push.jit import kernel

LOSS_MIN_COMMAND = 0.01  # a robot expected to move slower than this is never suspect [m/s]
LOSS_PROGRESS = 0.25  # ... nor one achieving more than this share of its expected velocity [-]
FOLLOW_PROGRESS = 0.5  # a robot achieving this share of its expected velocity follows [-]
LOSS_MAX_SPEED = 0.005  # a robot moving faster than this is never suspect [m/s]


def loss_update(suspect_time, expected, velocities, working, *, dt: float, loss_time: float):
    """One tick of the detector: ``(suspect_time', lost)``, both (n,).

    ``suspect_time`` [s] is each robot's time of consecutive suspect ticks (see the
    module docstring), ``expected`` and ``velocities`` (2n,) [m/s] are the robots'
    ``e_i`` and ``v_i``, ``working`` (n,) bool the robots not yet lost. ``lost`` marks
    the working robots whose suspect time reaches ``loss_time`` [s] on this tick
    (:func:`loss_kernel`, compiled; :func:`loss_update_reference` in numpy)."""
    constants = (LOSS_MIN_COMMAND, LOSS_PROGRESS, FOLLOW_PROGRESS, LOSS_MAX_SPEED)
    return loss_kernel(
        np.asarray(suspect_time, dtype=float),
        np.asarray(expected, dtype=float),
        np.asarray(velocities, dtype=float),
        np.asarray(working, dtype=bool),
        float(dt),
        float(loss_time),
        *constants,
    )


@kernel
def loss_kernel(suspect_time, expected, velocities, working, dt, loss_time, *constants):
    """:func:`loss_update` in one compiled pass (:mod:`drake_push.jit`); ``constants``
    are ``LOSS_MIN_COMMAND, LOSS_PROGRESS, FOLLOW_PROGRESS, LOSS_MAX_SPEED``."""
    min_command, loss_progress, follow_progress, max_speed = constants
    n = working.shape[0]
    progress, asked = np.empty(n), np.empty(n, dtype=np.bool_)
    follows = 0
    for i in range(n):
        ux, uy = expected[2 * i], expected[2 * i + 1]
        vx, vy = velocities[2 * i], velocities[2 * i + 1]
        speed_u2 = ux**2 + uy**2
        asked[i] = speed_u2 >= min_command**2 and working[i]
        progress[i] = (vx * ux + vy * uy) / max(speed_u2, 1e-12)
        follows += asked[i] and progress[i] >= follow_progress
    timer, lost = np.empty(n), np.empty(n, dtype=np.bool_)
    for i in range(n):
        vx, vy = velocities[2 * i], velocities[2 * i + 1]
        others = follows - (asked[i] and progress[i] >= follow_progress) > 0
        still = vx**2 + vy**2 <= max_speed**2
        suspect = asked[i] and still and progress[i] <= loss_progress and others
        timer[i] = suspect_time[i] + dt if suspect else 0.0
        lost[i] = suspect and timer[i] >= loss_time - 1e-9
    return timer, lost


def loss_update_reference(suspect_time, expected, velocities, working, *, dt, loss_time):
    """:func:`loss_update` in numpy."""
    u = np.reshape(expected, (-1, 2))
    v = np.reshape(velocities, (-1, 2))
    speed_u2 = u[:, 0] ** 2 + u[:, 1] ** 2
    asked = (speed_u2 >= LOSS_MIN_COMMAND**2) & working
    progress = (v[:, 0] * u[:, 0] + v[:, 1] * u[:, 1]) / np.maximum(speed_u2, 1e-12)
    follows = asked & (progress >= FOLLOW_PROGRESS)
    others_follow = follows.sum() - follows > 0  # some robot other than i follows
    still = v[:, 0] ** 2 + v[:, 1] ** 2 <= LOSS_MAX_SPEED**2
    suspect = asked & still & (progress <= LOSS_PROGRESS) & others_follow
    timer = np.where(suspect, np.asarray(suspect_time) + dt, 0.0)
    return timer, suspect & (timer >= loss_time - 1e-9)


class ActuatorFailure(LeafSystem):
    """Passes the robots' commands to their actuators, except that from task time
    ``task_time`` on robot ``robot``'s are zero (its actuators have died: the velocity
    servo brakes it and holds it still).

    .. pydrake_system::

        name: ActuatorFailure
        input_ports:
        - commands
        - task_start_time
        output_ports:
        - delivered_commands

    ``commands`` are 2 per robot (velocity commands [m/s] or wheel speeds [rad/s]).
    The task time is ``t - task_start_time``; the failure is permanent once it starts
    (a later pause of the task clock does not revive the robot): the simulated time it
    started (NaN before) is kept in the state (:meth:`failure_time`).
    """

    def __init__(self, num_robots: int, *, robot: int, task_time: float, period: float):
        super().__init__()
        if not 0 <= robot < num_robots:
            raise ValueError(f"robot must be in [0, {num_robots - 1}], got {robot}")
        self._robot, self._task_time = robot, task_time
        self._commands = self.DeclareVectorInputPort("commands", 2 * num_robots)
        self._start = self.DeclareVectorInputPort("task_start_time", 1)
        self._failed_state = self.DeclareDiscreteState([np.nan])  # when they died [s]
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._output = self.DeclareVectorOutputPort(
            "delivered_commands", 2 * num_robots, self._calc
        )

    def get_commands_input_port(self):
        return self._commands

    def get_task_start_time_input_port(self):
        return self._start

    def get_delivered_commands_output_port(self):
        return self._output

    def failure_time(self, context) -> float:
        """The simulated time the actuators died [s] (NaN while they work)."""
        return float(context.get_discrete_state(self._failed_state).get_value()[0])

    def failed(self, context) -> bool:
        return np.isfinite(self.failure_time(context))

    def _update(self, context, discrete_state):
        start = self._start.Eval(context)[0]
        if self.failed(context) or not np.isfinite(start):
            return
        if context.get_time() - start >= self._task_time - 1e-9:
            discrete_state.set_value(self._failed_state, [context.get_time()])

    def _calc(self, context, output: BasicVector):
        u = self._commands.Eval(context).copy()
        if self.failed(context):
            u[2 * self._robot : 2 * self._robot + 2] = 0.0
        output.SetFromVector(u)
