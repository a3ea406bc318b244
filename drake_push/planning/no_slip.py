"""Plans for no-slip (differential-drive) teams: the object's orientation held or turned.

A no-slip robot keeps its place only while it heads along ``V(p)``, the object's
velocity at its centre (SPEC 11.1), and presses only along that heading. The one-robot
bench (``benchmarks/bench_contact_law.py``, docs/differential_drive.md) shows where that
holds: without force sensing its normal force can be kept within SPEC 11.2's 30 % only
while ``V(p)`` is within the *holdable angle* ``atan(0.3 / mu)`` of the inward normal
(56.3 deg at mu = 0.2); past it the robot still keeps its place while the object
translates steadily (the jammed ``translate 80 deg`` case), but not while the direction
of ``V(p)`` sweeps (the bench's sweeps lose the place and the force). With the lean
(``controller.differential_lean``, which senses the force from the drive) the steady
translations meet the force mark past the angle too, up to 100 deg; the sweeps still
lose the place, and the rule below, chosen before the lean, is unchanged.

Plans that hold the object's orientation (the holonomic default weight ``q_position
a^2``) track better (random_tasks_differential: median RMS 0.13 -> 0.06 cm on the tasks
whose holding plans keep every contact inside the angle), but where the path turns they
move some contacts past it; plans with the paper's weight (``q_position x 1e-4 m^2``)
turn the object with its path and keep the contacts near their normals. So a no-slip
team plans to hold the orientation unless that plan has a robot past the holdable angle
*while the task's path turns* for more than :data:`STEEP_TOLERANCE` of the knots at
which its place moves (SPEC 9's 95 % contact criterion), or unless it is not trackable;
then it plans with the paper's weight.
"""

from __future__ import annotations

import numpy as np

from drake_push.planning.contact_optimizer import (
    TRACKABLE_PLAN_RMS,
    ContactPlacementResult,
    evaluate_plan,
)
from drake_push.planning.problem import (
    PushingProblem,
    contact_motion,
    holding_orientation_weight,
    orientation_weight,
)
from drake_push.scenario import Scenario, replace
from drake_push.tasks import make_task

FORCE_MARK = 0.3  # SPEC 11.2: f_n within 30 % of f_d (sim/contact_bench.FORCE_TOLERANCE) [-]
STEEP_TOLERANCE = 0.05  # a robot may be steep on a turning path this share of its moving knots
MOVING_SPEED = 0.01  # a place moving slower than this sets no heading [m/s] (law "twist")
TURN_RATE = 0.01  # a path whose direction turns slower than this is straight [rad/s]


def holdable_angle(mu: float) -> float:
    """``atan(FORCE_MARK / mu)`` [rad]: the largest angle of ``V(p)`` from the inward
    normal at which a no-slip robot's normal force can be held within the force mark
    (``mu tan g <= FORCE_MARK``, ``sim/contact_bench.force_band``)."""
    return float(np.arctan(FORCE_MARK / mu))


def place_speeds(problem: PushingProblem, theta, poses) -> np.ndarray:
    """``|V(p_i)|`` (N, n) [m/s]: the speed of the object's material point at each
    robot's centre on each step of ``poses`` ((N+1) x 3, W) at the plan's ``theta``
    (:func:`~drake_push.planning.problem.contact_motion`)."""
    return contact_motion(problem.shape, theta, problem.robot_radius, poses, problem.dt)[1]


def path_turning(velocities, dt: float) -> np.ndarray:
    """(N,) bools: on which steps the task's path turns, from its velocities at the
    steps' midpoints (N x 2 or more, W) ``dt`` [s] apart: its direction changes faster
    than :data:`TURN_RATE` both from the step before and to the step after. A corner
    (one change between straight segments) is not a turn: the robots' headings before
    and after it are each steady."""
    v = np.asarray(velocities, dtype=float)[:, :2]
    moving = np.hypot(v[:, 0], v[:, 1]) >= MOVING_SPEED
    heading = np.arctan2(v[:, 1], v[:, 0])
    change = np.abs(np.angle(np.exp(1j * np.diff(heading)))) / dt  # between steps k, k+1
    change = np.where(moving[1:] & moving[:-1], change, 0.0)
    into = np.r_[change[:1], change]  # step k's change from the step before
    out = np.r_[change, change[-1:]]  # ... and to the step after
    return (into > TURN_RATE) & (out > TURN_RATE)


def task_turning(scenario: Scenario, problem: PushingProblem) -> np.ndarray:
    """:func:`path_turning` of the scenario's task on the problem's N steps."""
    task = make_task(scenario.task)
    middles = problem.dt * (np.arange(problem.num_knots) + 0.5)
    return path_turning(task.sample(middles)[1], problem.dt)


def steep_turning_share(problem: PushingProblem, theta, poses, mu: float, turning) -> np.ndarray:
    """Each robot's share (n,) of the knots at which its place moves (at least
    :data:`MOVING_SPEED`) where the object moves it past :func:`holdable_angle` on a
    step where the path turns (``turning``, (N,) bools: :func:`task_turning`), on the
    plan's ``poses`` at ``theta``."""
    gamma, speed = contact_motion(problem.shape, theta, problem.robot_radius, poses, problem.dt)
    moving = speed >= MOVING_SPEED
    steep = (np.abs(gamma) > holdable_angle(mu)) & moving & np.asarray(turning)[:, None]
    count = moving.sum(axis=0)
    return np.where(count > 0, steep.sum(axis=0) / np.maximum(count, 1), 0.0)


def chooses_orientation(scenario: Scenario) -> bool:
    """No-slip robots on fixed contacts with the default orientation weight: the plan
    and the loop's reference hold the orientation or turn it (module docstring)."""
    opt = scenario.optimizer
    return scenario.robots.drive == "differential" and opt.q_orientation == 0 and opt.segments == 1


def holding_check(scenario: Scenario, theta) -> tuple[bool, list[float], ContactPlacementResult]:
    """Whether the plan that holds the orientation at these contacts ``theta`` (n,)
    [rad] suits a no-slip team (module docstring): ``(holds, steep_turning_share per
    robot, that plan)``; it must also be trackable (``TRACKABLE_PLAN_RMS``, SPEC 9)."""
    holding = replace(scenario, optimizer={"q_orientation": holding_orientation_weight(scenario)})
    plan = evaluate_plan(holding, theta)
    problem = PushingProblem.from_scenario(holding)
    turning = task_turning(scenario, problem)
    share = steep_turning_share(problem, theta, plan.poses, scenario.friction.robot_object, turning)
    holds = (
        bool(np.all(share <= STEEP_TOLERANCE)) and plan.rms_position_error() <= TRACKABLE_PLAN_RMS
    )
    return holds, share.tolist(), plan


def orientation_choice(
    scenario: Scenario, theta
) -> tuple[bool, list[float], float, ContactPlacementResult]:
    """The rule of :func:`plan_choice` at contacts ``theta`` (n,) for a no-slip team with
    the default weight: ``(holds, steep_turning_share per robot, the orientation weight
    chosen, the holding plan)`` (:func:`holding_check`; the holding weight if it holds,
    else the paper's)."""
    holds, share, plan = holding_check(scenario, theta)
    weight = holding_orientation_weight(scenario) if holds else orientation_weight(scenario)
    return holds, share, weight, plan


def plan_choice(scenario: Scenario, theta) -> tuple[Scenario, ContactPlacementResult | None]:
    """``scenario`` with the orientation weight its plan at ``theta`` uses, and that plan
    where it is the holding one (None otherwise: the caller evaluates the scenario's).
    For a no-slip team with the default weight (:func:`chooses_orientation`) the holding
    weight if :func:`holding_check` passes, else the paper's; any other scenario as it
    is. The optimiser, the loop's reference (``controller.orientation_reference: plan``)
    and the re-plan after a robot loss all read it, so the loop follows the plan the
    optimiser chose."""
    if not chooses_orientation(scenario) or np.ndim(theta) != 1:
        return scenario, None
    holds, _, weight, plan = orientation_choice(scenario, theta)
    return replace(scenario, optimizer={"q_orientation": weight}), plan if holds else None


def planned_scenario(scenario: Scenario, theta) -> Scenario:
    """:func:`plan_choice`'s scenario."""
    return plan_choice(scenario, theta)[0]
