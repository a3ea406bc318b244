"""Plans for no-slip teams (planning/no_slip.py): the holding check's parts against
closed forms, and the choice between holding and turning the object's orientation."""

import numpy as np
import pytest

from drake_push.planning.contact_optimizer import optimize_contacts
from drake_push.planning.no_slip import (
    FORCE_MARK,
    STEEP_TOLERANCE,
    TURN_RATE,
    chooses_orientation,
    holdable_angle,
    holding_check,
    path_turning,
    place_speeds,
    planned_scenario,
    steep_turning_share,
)
from drake_push.planning.problem import (
    PushingProblem,
    holding_orientation_weight,
    orientation_weight,
)
from drake_push.scenario import load_scenario, replace
from drake_push.sim.contact_bench import FORCE_TOLERANCE, force_mark_attainable
from drake_push.simulate import reference_task

R = 0.2  # the circle's radius [m]


def _circle_problem(knots=20):
    s = replace(
        load_scenario("paper_diagonal_2"),
        object={"semi_axis_a": R, "semi_axis_b": R},
        optimizer={"knots": knots},
    )
    return PushingProblem.from_scenario(s)


def _translation(problem, speed, still=0):
    """Poses (N+1) x 3 moving along +x at ``speed`` [m/s], the first ``still`` steps at rest."""
    N = problem.num_knots
    steps = np.r_[np.zeros(still), np.full(N - still, speed * problem.dt)]
    X = np.zeros((N + 1, 3))
    X[1:, 0] = np.cumsum(steps)
    return X


def test_place_speeds_are_the_material_points_speeds():
    """Pure translation: every place moves at the object's speed; pure rotation about the
    centre: at ``|omega| |p_BR|`` (closed forms)."""
    p = _circle_problem()
    theta = np.array([0.3, 2.0, 4.1])
    X = _translation(p, 0.04)
    np.testing.assert_allclose(place_speeds(p, theta, X), 0.04, rtol=1e-12)
    omega = 0.3
    X = np.zeros((p.num_knots + 1, 3))
    X[:, 2] = 0.7 + omega * p.dt * np.arange(p.num_knots + 1)
    radius = np.linalg.norm(p.shape.contact(theta, p.robot_radius).p_BR, axis=1)
    np.testing.assert_allclose(
        place_speeds(p, theta, X), np.broadcast_to(omega * radius, (p.num_knots, 3)), rtol=1e-12
    )


def _arc(problem, radius, speed):
    """Desired poses (N+1) x 3 along a circle of ``radius`` [m] at ``speed`` [m/s],
    orientation held at 0, starting along +x."""
    t = problem.dt * np.arange(problem.num_knots + 1)
    phi = speed * t / radius
    X = np.zeros((len(t), 3))
    X[:, 0], X[:, 1] = radius * np.sin(phi), radius * (1 - np.cos(phi))
    return X


def test_the_holdable_angle_is_the_force_marks_bound():
    """Just inside the holdable angle the bench's force band allows the 30 % mark,
    just outside it does not (sim/contact_bench.force_band)."""
    assert FORCE_MARK == FORCE_TOLERANCE
    for mu in (0.1, 0.2, 0.5):
        g = holdable_angle(mu)
        assert force_mark_attainable(g - 1e-6, mu) and not force_mark_attainable(g + 1e-6, mu)
    assert np.degrees(holdable_angle(0.2)) == pytest.approx(56.31, abs=0.01)


def _arc_velocities(problem, radius, speed):
    """The velocities (N x 3) at the steps' middles of :func:`_arc`'s motion."""
    phi = speed * problem.dt * (np.arange(problem.num_knots) + 0.5) / radius
    return np.stack([speed * np.cos(phi), speed * np.sin(phi), 0 * phi], axis=1)


def test_a_path_turns_where_its_direction_changes_on_consecutive_steps():
    p = _circle_problem()
    N = p.num_knots
    straight = np.tile([0.05, 0.0, 0.0], (N, 1))
    assert not np.any(path_turning(straight, p.dt))
    corner = straight.copy()  # along +x, then along +y from the middle
    corner[N // 2 :] = [0.0, 0.05, 0.0]
    assert not np.any(path_turning(corner, p.dt))
    assert np.all(path_turning(_arc_velocities(p, 0.5, 0.05), p.dt))  # 0.1 rad/s
    slow = _arc_velocities(p, 0.05 / (0.5 * TURN_RATE), 0.05)  # half the turn rate
    assert not np.any(path_turning(slow, p.dt))
    assert not np.any(path_turning(np.zeros_like(straight), p.dt))  # standing still


def test_the_steep_turning_share_counts_robots_past_the_angle_on_a_turning_path():
    """A circle's robots while its centre follows an arc (orientation held): a robot at
    polar angle theta has its inward normal along theta + pi, and the object's motion
    on step k is along the chord, at the arc angle of the step's middle; the share is
    the knots at which that is past the holdable angle. On a straight path, none."""
    p = _circle_problem(knots=40)
    X = _arc(p, 0.4, 0.04)
    turning = path_turning(_arc_velocities(p, 0.4, 0.04), p.dt)
    assert np.all(turning)
    theta = np.array([np.pi, 2.0, 4.0, 0.5])
    t_mid = p.dt * (np.arange(p.num_knots) + 0.5)
    phi = 0.04 * t_mid / 0.4  # the chord's direction
    gamma = np.angle(np.exp(1j * (phi[:, None] - theta[None] - np.pi)))
    expected = np.mean(np.abs(gamma) > holdable_angle(p.mu), axis=0)
    np.testing.assert_allclose(
        steep_turning_share(p, theta, X, p.mu, turning), expected, atol=1e-12
    )
    assert 0 < expected.max() and expected.min() < 1  # the cases differ
    assert np.all(steep_turning_share(p, theta, X, p.mu, ~turning) == 0.0)  # a straight path


def test_only_no_slip_teams_with_the_default_weight_choose():
    diagonal = load_scenario("paper_diagonal_2")
    differential = replace(diagonal, robots={"drive": "differential"})
    assert chooses_orientation(differential)
    assert not chooses_orientation(diagonal)
    assert not chooses_orientation(replace(differential, optimizer={"q_orientation": 3.0}))
    assert not chooses_orientation(replace(differential, optimizer={"segments": 2}))
    theta = np.array([4.9, 3.2])
    assert planned_scenario(diagonal, theta) is diagonal
    explicit = replace(differential, optimizer={"q_orientation": 3.0})
    assert planned_scenario(explicit, theta) is explicit


@pytest.fixture(scope="module")
def no_slip_plans():
    """paper_diagonal_2 and paper_bspline_3 with differential robots, on 25 knots."""
    plans = {}
    for name in ("paper_diagonal_2", "paper_bspline_3"):
        s = replace(load_scenario(name), robots={"drive": "differential"}, optimizer={"knots": 25})
        plans[name] = (s, optimize_contacts(s, with_baseline=False))
    return plans


def test_a_no_slip_team_holds_the_orientation_where_no_contact_is_steep_on_a_turn(
    no_slip_plans,
):
    """paper_diagonal_2: its holding plan has robot 1 past the holdable angle on the
    straight segments only, so it is the plan; the loop's reference holds the
    orientation with it."""
    s, plan = no_slip_plans["paper_diagonal_2"]
    assert plan.orientation == "holding"
    assert plan.orientation_weight == holding_orientation_weight(s)
    assert max(plan.steep_turning_share) <= STEEP_TOLERANCE
    assert holding_check(s, plan.theta)[0]
    assert np.ptp(plan.poses[:, 2]) < 0.1  # [rad]
    held = replace(s, optimizer={"q_orientation": holding_orientation_weight(s)})
    assert planned_scenario(s, plan.theta) == held
    task = reference_task(s, plan.theta)
    times = np.linspace(0.0, task.duration, len(plan.poses))
    np.testing.assert_allclose(task.sample(times)[0][:, 2], plan.poses[:, 2], atol=1e-9)


def test_a_no_slip_team_turns_the_object_where_a_held_plan_is_steep_on_a_turn(no_slip_plans):
    """paper_bspline_3: the plan that holds the orientation moves the robot at the
    object's tip past the holdable angle while the path turns, so the plan is the
    paper-weight one that turns the object, the same as asking for that weight."""
    s, plan = no_slip_plans["paper_bspline_3"]
    assert plan.orientation == "turning"
    assert plan.orientation_weight == orientation_weight(s)
    assert max(plan.steep_turning_share) > STEEP_TOLERANCE
    assert not holding_check(s, plan.theta)[0]
    asked = optimize_contacts(
        replace(s, optimizer={"q_orientation": orientation_weight(s)}), with_baseline=False
    )
    np.testing.assert_array_equal(plan.theta, asked.theta)
    assert np.ptp(plan.poses[:, 2]) > 0.5  # the object turns with its path [rad]


def test_holonomic_plans_do_not_choose():
    s = replace(load_scenario("paper_diagonal_2"), optimizer={"knots": 25})
    plan = optimize_contacts(s, with_baseline=False)
    assert plan.orientation == "" and plan.orientation_weight is None


def test_a_robot_loss_re_plans_with_the_plans_orientation_weight(no_slip_plans):
    """The re-plan after a robot loss weighs the orientation as the first plan did."""
    from drake_push.planning.replan import Replanner

    for name, weight in (
        ("paper_diagonal_2", holding_orientation_weight),
        ("paper_bspline_3", orientation_weight),
    ):
        s, plan = no_slip_plans[name]
        task = reference_task(s, plan.theta)
        replanner = Replanner(s, task, knots=10, tolerance=1e-4, theta=plan.theta)
        assert replanner.base.q[2] == weight(s)
