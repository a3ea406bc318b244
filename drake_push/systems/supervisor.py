"""The task's phases and clock: approach, push, and re-positioning after a robot loss
(SPEC sections 5.4 and 12)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem

from drake_push.errors import SimulationError
from drake_push.model.dynamics import rotation, wrap_angle
from drake_push.model.shapes import Shape
from drake_push.planning.replan import Replanner
from drake_push.planning.repositioning import present_angles
from drake_push.systems.differential_drive import command_wheel_motion
from drake_push.systems.robot_controller import (
    HEADING_TOLERANCE,
    PHASE_APPROACH,
    PHASE_PUSH,
    PHASE_REPOSITION,
    contact_targets,
    start_headings,
)
from drake_push.systems.robot_loss import loss_update

REPOSITION_TIMEOUT = 120.0  # a re-positioning that lasts longer is an error [s]


@dataclass(frozen=True)
class LossHandling:
    """What the supervisor needs to detect a lost robot and re-plan without it."""

    replanner: Replanner
    loss_time: float  # a robot suspect this long is lost [s] (systems/robot_loss.py)
    # the task's duration [s]: from its end on the robots are asked to stop, and the
    # detection (which takes a robot that stands still while asked to move for lost)
    # is off
    task_duration: float = np.inf


class PhaseSupervisor(LeafSystem):
    """Ends the approach, starts (and pauses) the task clock, and re-plans when a robot
    is lost.

    .. pydrake_system::

        name: PhaseSupervisor
        input_ports:
        - robot_positions
        - estimated_pose
        - robot_headings
        - expected_velocities
        - robot_velocities
        output_ports:
        - phase
        - task_start_time
        - contact_angles
        - working_robots
        - contact_events

    Checked every ``period`` seconds:

    - *approach* (phase 0): once every robot is within ``tolerance`` [m] of its place
      ``p*_i`` (and differential robots turned to :func:`start_headings` within
      ``heading_tolerance``) the phase switches to push (1) and ``task_start_time`` [s]
      (``inf`` before) is set to that time;
    - *push* (1), with ``loss`` given and the task time within ``loss.task_duration``:
      :func:`~drake_push.systems.robot_loss.loss_update`
      on the robots' ``expected_velocities`` (the robot controller's) and
      ``robot_velocities``. A robot found lost
      stops the task clock at its task time ``tau``, the
      :class:`~drake_push.planning.replan.Replanner` re-plans the contacts of the
      working robots from the estimated pose (differential robots from the angles they
      are at, :func:`~drake_push.planning.repositioning.present_angles`), and the phase
      switches to re-position (2);
    - *push* (1), with a contact ``schedule`` ``(switch_times (K - 1), Theta (K - 1, n))``
      (segments 1..K-1 of the plan; segment 0's are ``theta``): when the task time
      reaches the next switch time, the clock stops and the phase switches to
      re-position (2) with that segment's contacts (a lost robot ends the schedule: the
      re-plan is for the rest of the task);
    - *re-position* (2): the clock stands still (``task_start_time`` follows ``t -
      tau``) until every working robot is within ``tolerance`` of its new place (and
      differential robots turned to :func:`start_headings` there for the task's
      velocity at ``tau``, as at the start); then push again, the clock going on from
      ``tau``. A robot found lost on its way (the
      detection runs here too) makes the others re-plan from where they are; a
      re-positioning that lasts ``REPOSITION_TIMEOUT`` raises ``SimulationError``.
      The robots' suspect times start again at every switch and every resume.

    The supervisor is thus the source of the contact set in use: ``contact_angles``
    (n) [rad] (NaN for a lost robot), ``working_robots`` (n) 1 or 0, and
    ``contact_events`` ``[t_lost (n), replan wall time, pause time, switches]``: each
    robot's detection time (NaN while working) [s], the wall time of all re-plans [s],
    the total time the clock stood still [s] and the segments switched to.

    The re-plan runs inside the discrete update, so the simulated robots wait for it
    (its wall time is reported, not simulated).
    """

    def __init__(
        self,
        theta,
        p_BR: np.ndarray,
        *,
        period: float,
        tolerance: float,
        n_B=None,
        start_velocity=None,
        task_velocity: Callable[[float], np.ndarray] | None = None,
        wheels: tuple[float, float] | None = None,
        heading_tolerance: float = HEADING_TOLERANCE,
        twist_headings: bool = False,
        loss: LossHandling | None = None,
        schedule: tuple[np.ndarray, np.ndarray] | None = None,
        shape: Shape | None = None,
        radius: float = 0.05,
    ):
        """``theta`` (n) [rad] and ``p_BR`` (n, 2) [m] are the first plan's contact
        angles and places (B). Differential robots (``n_B``, the outward normals at the
        places (B), and ``start_velocity``, the task's at 0 (W), given) must also be
        turned to :func:`start_headings` (from the estimated pose, as the robot
        controller aims; ``twist_headings``: law "twist"'s) within ``heading_tolerance``
        [rad], read from
        ``robot_headings`` (unused, and may stay unconnected, otherwise); after a
        re-positioning too, to the headings for the task's velocity when the clock resumes,
        ``task_velocity(tau)`` (W) [m/s, rad/s] (default: ``start_velocity``), and, with
        ``wheels`` = ``(control_point, axle_length)`` [m], their loss detection compares
        wheel motion: ``robot_velocities`` is then
        :class:`~drake_push.systems.differential_drive.WheelOdometry`'s, and the
        ``expected_velocities`` (of the linearised points) are turned into theirs. ``loss``
        enables the loss detection (``expected_velocities`` and ``robot_velocities`` are
        read only then); ``schedule`` the contact schedule. Both need ``shape`` (the
        object's) and ``radius`` (the robots') [m] for the new places."""
        super().__init__()
        if (loss is not None or schedule is not None) and shape is None:
            raise ValueError("loss handling and contact schedules need the object's shape")
        self._shape, self._radius = shape, radius
        self._schedule = schedule
        self._p_BR = np.asarray(p_BR)
        self._tolerance, self._period = tolerance, period
        n = len(self._p_BR)
        self._n, self._loss = n, loss
        self._positions = self.DeclareVectorInputPort("robot_positions", 2 * n)
        self._pose = self.DeclareVectorInputPort("estimated_pose", 3)
        self._robot_headings = self.DeclareVectorInputPort("robot_headings", n)
        self._expected = self.DeclareVectorInputPort("expected_velocities", 2 * n)
        self._velocities = self.DeclareVectorInputPort("robot_velocities", 2 * n)
        self._n_B, self._start_velocity = n_B, start_velocity
        self._task_velocity = task_velocity or (lambda tau: start_velocity)
        self._wheels = wheels
        self._heading_tolerance, self._twist_headings = heading_tolerance, twist_headings
        self._phase_state = self.DeclareDiscreteState(np.array([PHASE_APPROACH]))
        self._start_state = self.DeclareDiscreteState(np.array([np.inf]))
        self._angles_state = self.DeclareDiscreteState(np.asarray(theta, dtype=float))
        self._working_state = self.DeclareDiscreteState(np.ones(n))
        self._suspect_state = self.DeclareDiscreteState(n)  # seconds suspect, per robot
        self._paused_state = self.DeclareDiscreteState(np.array([np.nan, np.nan]))  # tau, t0
        self._events_state = self.DeclareDiscreteState(
            np.concatenate([np.full(n, np.nan), [0.0, 0.0, 0.0]])
        )
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)  # a tick on demand (tests)
        self._phase_output = self.DeclareStateOutputPort("phase", self._phase_state)
        self._start_output = self.DeclareStateOutputPort("task_start_time", self._start_state)
        self._angles_output = self.DeclareStateOutputPort("contact_angles", self._angles_state)
        self._working_output = self.DeclareStateOutputPort("working_robots", self._working_state)
        self._events_output = self.DeclareStateOutputPort("contact_events", self._events_state)
        self.last_replan = None  # the last ReplanResult (for reports and tests)

    def get_robot_positions_input_port(self):
        return self._positions

    def get_estimated_pose_input_port(self):
        return self._pose

    def get_robot_headings_input_port(self):
        return self._robot_headings

    def get_expected_velocities_input_port(self):
        return self._expected

    def get_robot_velocities_input_port(self):
        return self._velocities

    def get_phase_output_port(self):
        return self._phase_output

    def get_task_start_time_output_port(self):
        return self._start_output

    def get_contact_angles_output_port(self):
        return self._angles_output

    def get_working_robots_output_port(self):
        return self._working_output

    def get_contact_events_output_port(self):
        return self._events_output

    def _state(self, context, index) -> np.ndarray:
        return context.get_discrete_state(index).get_value()

    def _places(self, context) -> np.ndarray:
        """The robots' places (B) [m], (n, 2), for the contacts in use (the first
        plan's until a re-plan; NaN for lost robots)."""
        if self._shape is None:
            return self._p_BR
        angles = self._state(context, self._angles_state)
        places = np.full((self._n, 2), np.nan)
        ok = np.isfinite(angles)
        places[ok] = self._shape.contact(angles[ok], self._radius).p_BR
        return places

    def _distances(self, context, places) -> np.ndarray:
        """Each robot's distance from its place ``places`` (B) on the object [m], (n,)."""
        p = self._positions.Eval(context).reshape(-1, 2)
        return np.linalg.norm(contact_targets(self._pose.Eval(context), places) - p, axis=1)

    def _turned(self, context, places, normals, velocity) -> np.ndarray:
        """Differential robots: which are turned to within ``heading_tolerance`` of
        :func:`start_headings` at ``places`` (B), outward ``normals`` (B), for the object
        moving at ``velocity`` (W), (n,) bool."""
        pose = self._pose.Eval(context)
        want = start_headings(pose, places, normals, velocity, self._twist_headings)
        phi = self._robot_headings.Eval(context)
        return np.abs(wrap_angle(want - phi)) < self._heading_tolerance

    def _update(self, context, discrete_state):
        phase = self._state(context, self._phase_state)[0]
        if phase == PHASE_APPROACH:
            placed = np.all(self._distances(context, self._p_BR) < self._tolerance)
            if placed and self._n_B is not None:
                turned = self._turned(context, self._p_BR, self._n_B, self._start_velocity)
                placed = np.all(turned)
            if placed:
                discrete_state.set_value(self._phase_state, [PHASE_PUSH])
                discrete_state.set_value(self._start_state, [context.get_time()])
            return
        # pushing or re-positioning (a robot can fail on its way too: re-plan from there,
        # the clock stays paused)
        if self._detecting(context) and self._detect(context, discrete_state):
            return
        if phase == PHASE_PUSH:
            if self._schedule is not None:
                self._follow_schedule(context, discrete_state)
        elif phase == PHASE_REPOSITION:
            self._reposition(context, discrete_state)

    def _detecting(self, context) -> bool:
        """Whether the loss detection runs: with ``loss`` given, until the task's end
        (after it the robots stop with the object; the task's pose error alone, made
        good at the end, would have them suspect)."""
        if self._loss is None:
            return False
        tau = context.get_time() - self._state(context, self._start_state)[0]
        return tau < self._loss.task_duration - 1e-9

    def _detect(self, context, discrete_state):
        working = self._state(context, self._working_state) > 0.5
        expected = self._expected.Eval(context)
        if self._wheels is not None:  # the commands' wheel motion (differential robots)
            d, axle = self._wheels
            headings = self._robot_headings.Eval(context)
            expected = command_wheel_motion(expected, headings, float(d), float(axle))
        timer, lost = loss_update(
            self._state(context, self._suspect_state),
            expected,
            self._velocities.Eval(context),
            working,
            dt=self._period,
            loss_time=self._loss.loss_time,
        )
        discrete_state.set_value(self._suspect_state, timer)
        if not lost.any():
            return False
        t = context.get_time()
        tau = t - self._state(context, self._start_state)[0]
        working = working & ~lost
        pose, positions = self._pose.Eval(context), self._positions.Eval(context)
        angles = self._state(context, self._angles_state)
        if self._n_B is not None:  # differential: from where they are (places slide)
            p_B = (np.reshape(positions, (-1, 2)) - pose[:2]) @ rotation(pose[2])
            angles = present_angles(self._shape, self._radius, angles, p_B)
        result = self._loss.replanner.replan(tau, pose, angles, working, positions)
        self.last_replan = result
        report = self._state(context, self._events_state).copy()
        report[: self._n][lost] = t
        report[self._n] += result.solve_time_s
        discrete_state.set_value(self._events_state, report)
        discrete_state.set_value(self._working_state, working.astype(float))
        self._switch(context, discrete_state, result.theta, tau)
        return True

    def _switch(self, context, discrete_state, angles, tau) -> None:
        """Stops the clock at task time ``tau`` (it may stand still already) and
        re-positions to ``angles``; the robots' suspect times start again."""
        paused_at = self._state(context, self._paused_state)[1]
        if not np.isfinite(paused_at):
            paused_at = context.get_time()
        discrete_state.set_value(self._angles_state, angles)
        discrete_state.set_value(self._paused_state, [tau, paused_at])
        discrete_state.set_value(self._phase_state, [PHASE_REPOSITION])
        discrete_state.set_value(self._suspect_state, np.zeros(self._n))

    def _follow_schedule(self, context, discrete_state) -> None:
        times, rows = self._schedule
        report = self._state(context, self._events_state)
        done = int(report[self._n + 2])
        working = self._state(context, self._working_state) > 0.5
        tau = context.get_time() - self._state(context, self._start_state)[0]
        if done < len(times) and tau >= times[done] - 1e-9 and working.all():
            report = report.copy()
            report[self._n + 2] = done + 1
            discrete_state.set_value(self._events_state, report)
            self._switch(context, discrete_state, rows[done], tau)

    def _reposition(self, context, discrete_state):
        t = context.get_time()
        tau, paused_at = self._state(context, self._paused_state)
        discrete_state.set_value(self._start_state, [t - tau])  # the clock stands still
        places = self._places(context)
        distances = self._distances(context, places)
        working = self._state(context, self._working_state) > 0.5
        placed = distances < self._tolerance
        if self._n_B is not None and np.all(placed[working]):  # and turned to push
            angles = self._state(context, self._angles_state)
            normals = self._shape.contact(np.where(working, angles, 0.0), self._radius).n
            placed &= self._turned(context, places, normals, self._task_velocity(tau))
        if np.all(placed[working]):
            report = self._state(context, self._events_state).copy()
            report[self._n + 1] += t - paused_at
            discrete_state.set_value(self._events_state, report)
            discrete_state.set_value(self._paused_state, [np.nan, np.nan])
            discrete_state.set_value(self._phase_state, [PHASE_PUSH])
            discrete_state.set_value(self._suspect_state, np.zeros(self._n))
        elif t - paused_at > REPOSITION_TIMEOUT:
            late = np.flatnonzero(working & ~placed)
            raise SimulationError(
                f"re-positioning did not end within {REPOSITION_TIMEOUT:g} s: robot(s) "
                f"{late.tolist()} not at their new places (or not turned to push there)"
            )
