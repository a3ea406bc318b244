"""Holonomic places that follow a slid robot (``controller.holonomic_places``;
``RobotController._followed``; docs/closed_loop.md)."""

import numpy as np
import pytest

from drake_push.diagram import build_diagram, follows_robots
from drake_push.model.grasp import grasp_matrix
from drake_push.model.shapes import Ellipse
from drake_push.planning.contact_optimizer import TRACKABLE_PLAN_RMS
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation
from drake_push.systems.robot_controller import (
    FOLLOW_CHECK,
    FOLLOW_SLIDE_MAX,
    PHASE_PUSH,
    PHASE_REPOSITION,
    RAY_GATE,
    RobotController,
    rotation,
)

THETA = np.array([5.0, 4.2, 3.3])
SHAPE = Ellipse(0.5, 0.2)
R = 0.05  # the robots' radius [m]
KP, KV = 0.5, 0.02


def _controller(follow: bool, **kwargs) -> RobotController:
    args = dict(period=1 / 128, kp=KP, kv=KV, max_speed=10.0, standoff=0.1)
    if follow:
        args |= dict(object_shape=SHAPE, follow=True)
    return RobotController(SHAPE.contact(THETA, R), **(args | kwargs))


def _speeds():
    """|dp_BR / dtheta| at the plan's places [m/rad]: the arc measure of nearest_places."""
    return np.linalg.norm(SHAPE.contact(THETA, R).dp_BR, axis=1)


def _slid(arc, pose):
    """The robots on the robot centres' curve, each ``arc`` [m] along it from its place
    (in W, the object at ``pose``), and their angles [rad]."""
    angles = THETA + np.asarray(arc, dtype=float) / _speeds()
    p_B = SHAPE.contact(angles, R).p_BR
    return pose[:2] + p_B @ rotation(pose[2]).T, angles


def _eq15(angles, positions, pose, velocity, forces):
    """Eq. 15 (the task's feed-forward) at the places ``angles``, written out: in contact
    the position term's outward part dropped."""
    g = SHAPE.contact(angles, R)
    Ro = rotation(pose[2])
    r_W, n_W = g.p_BR @ Ro.T, g.n @ Ro.T
    u = KP * (pose[:2] + r_W - positions)
    u = u - np.maximum(np.sum(u * n_W, axis=1), 0.0)[:, None] * n_W
    v_c = velocity[:2] + velocity[2] * np.stack([-r_W[:, 1], r_W[:, 0]], axis=1)
    f = np.reshape(forces, (-1, 2))
    f_W = np.array([Ro @ g.R_BC[i] @ f[i] for i in range(len(angles))])
    return u + v_c + KV * f_W


POSE = np.array([0.3, -0.2, 0.4])
VELOCITY = np.array([0.01, 0.03, 0.05])
FORCES = np.array([0.05, 0.6, -0.02, 0.4, 0.0, 0.9])


@pytest.mark.parametrize(
    "arc",
    [
        [0.008, -0.0085, 0.0],  # within 9 mm of their places: the cheap check
        [0.0095, -0.0098, 0.004],  # past it but within the 1 cm of arc: searched, not moved
    ],
)
def test_robots_within_the_gate_are_commanded_as_at_the_plans_places_bit_for_bit(arc):
    positions, _ = _slid(arc, POSE)
    plan, follow = _controller(False), _controller(True)
    args = (positions.ravel(), POSE, VELOCITY, FORCES, PHASE_PUSH)
    np.testing.assert_array_equal(follow.commands(*args), plan.commands(*args))
    far = np.hypot(*(positions - _slid([0, 0, 0], POSE)[0]).T) >= FOLLOW_CHECK * RAY_GATE
    assert far.any() == (max(np.abs(arc)) > 0.009)


def test_a_slid_robot_is_commanded_at_its_followed_place_less_the_gate():
    """Robot 0 slid 4 cm along the object, robot 1 -2.5 cm: each is at its contact, its
    place 1 cm (RAY_GATE) of arc behind it, and eq. 15 holds there (its normal, its lever,
    the allocated force in its frame); robot 2 at its place is as before. The plan's
    places would have taken robots 0 and 1 out through the funnel."""
    arc = np.array([0.04, -0.025, 0.0])
    positions, _ = _slid(arc, POSE)
    want = THETA + (arc - np.sign(arc) * RAY_GATE) / _speeds()
    u = _controller(True).commands(positions.ravel(), POSE, VELOCITY, FORCES, PHASE_PUSH)
    np.testing.assert_allclose(u, _eq15(want, positions, POSE, VELOCITY, FORCES), atol=1e-6)
    funnel = _controller(False).commands(positions.ravel(), POSE, VELOCITY, FORCES, PHASE_PUSH)
    n_W = SHAPE.contact(THETA, R).n @ rotation(POSE[2]).T
    assert np.all(np.sum((funnel - u)[:2] * n_W[:2], axis=1) > 0.01)  # backs out


def test_a_robot_slid_past_the_limit_is_off_its_contact():
    positions, _ = _slid([FOLLOW_SLIDE_MAX + 0.02, 0.0, 0.0], POSE)
    args = (positions.ravel(), POSE, VELOCITY, FORCES, PHASE_PUSH)
    np.testing.assert_array_equal(
        _controller(True).commands(*args), _controller(False).commands(*args)
    )


def _context(controller, positions, pose):
    """A context with every input the push reads fixed; returns it and the phase's value."""
    ctx = controller.CreateDefaultContext()
    n = len(THETA)
    controller.get_robot_positions_input_port().FixValue(ctx, positions.ravel())
    controller.get_robot_velocities_input_port().FixValue(ctx, np.zeros(2 * n))
    controller.get_estimated_pose_input_port().FixValue(ctx, pose)
    controller.get_desired_velocity_input_port().FixValue(ctx, VELOCITY)
    controller.get_desired_pose_input_port().FixValue(ctx, pose)
    controller.get_contact_forces_input_port().FixValue(ctx, FORCES)
    phase = controller.get_phase_input_port().FixValue(ctx, [PHASE_PUSH])
    return ctx, phase


def _tick(controller, ctx) -> None:
    state = ctx.get_discrete_state().Clone()
    controller.CalcForcedDiscreteVariableUpdate(ctx, state)
    ctx.SetDiscreteState(state)


def _ticked(controller, positions, pose):
    ctx, _ = _context(controller, positions, pose)
    _tick(controller, ctx)
    return controller.get_places_in_use_output_port().Eval(ctx)


@pytest.mark.parametrize("arc", [[0.04, -0.025, 0.0], [0.005, 0.0, -0.06]])
def test_the_places_in_use_are_the_followed_ones(arc):
    """What the allocator's grasp map reads (``places_in_use``): the followed places, and
    the plan's where a robot is within the gate."""
    arc = np.asarray(arc)
    positions, _ = _slid(arc, POSE)
    got = _ticked(_controller(True), positions, POSE)
    slid = np.abs(arc) > RAY_GATE
    want = np.where(slid, THETA + (arc - np.sign(arc) * RAY_GATE) / _speeds(), THETA)
    np.testing.assert_allclose(got, want, atol=1e-6)
    np.testing.assert_array_equal(got[~slid], THETA[~slid])
    np.testing.assert_array_equal(_ticked(_controller(False), positions, POSE), THETA)
    # the grasp map at them differs from the plan's in the slid robots' columns only
    G, G0 = grasp_matrix(SHAPE.contact(got, R)), grasp_matrix(SHAPE.contact(THETA, R))
    columns = np.repeat(slid, 2)
    assert np.all(np.abs(G - G0)[:, columns].max(axis=0) > 1e-3)
    np.testing.assert_array_equal(G[:, ~columns], G0[:, ~columns])


def test_the_rule_follows_robots_where_the_plan_is_trackable():
    held = load_scenario("paper_bspline_3")
    theta, baseline = np.array([5.238, 4.175, 3.141]), np.asarray(held.baseline_theta)
    assert held.controller.holonomic_places == "auto"
    assert follows_robots(held, theta, plan_rms=TRACKABLE_PLAN_RMS)
    assert not follows_robots(held, theta, plan_rms=1.01 * TRACKABLE_PLAN_RMS)
    assert not follows_robots(held, baseline)  # evaluated: the baseline cannot track
    assert follows_robots(replace(held, controller={"holonomic_places": "follow"}), baseline)
    assert not follows_robots(replace(held, controller={"holonomic_places": "plan"}), theta)
    assert not follows_robots(replace(held, robots={"drive": "differential"}), theta, 0.0)


def test_the_allocator_reads_the_robot_laws_places_where_they_follow():
    scenario = load_scenario("paper_bspline_3")
    theta = np.array([5.238, 4.175, 3.141])
    for places, follows in (("auto", True), ("plan", False)):
        s = replace(scenario, controller={"holonomic_places": places})
        built = build_diagram(s, theta, plan_rms=0.001)
        robots = built.systems["robot_controller"]
        allocator = built.systems["contact_force_allocator"]
        port = allocator.get_contact_angles_input_port().get_index()
        source = built.diagram.connection_map()[(allocator, port)]  # loss handling: wired
        places_port = robots.get_places_in_use_output_port().get_index()
        assert (source == (robots, places_port)) is follows


def test_a_turning_plans_robot_keeps_its_contact_through_the_first_corner():
    """paper_diagonal_2 planned with the paper's orientation weight (its plan's contacts,
    [5.671, 3.660] rad), the first 13 s of the task (the path's first corner at 8.3 s,
    where robot 0 slides 1-2 cm along the object): with its place following it, robot 0
    is out of contact 10.6 % of that time, as measured on this project's machine; brought
    back to the plan's place through the funnel, 24.2 % (docs/closed_loop.md)."""
    out = {}
    for places in ("follow", "plan"):
        scenario = replace(
            load_scenario("paper_diagonal_2"),
            optimizer={"q_orientation": 1.0},
            controller={"holonomic_places": places},
        )
        sim = PushingSimulation(scenario, np.array([5.671, 3.660]))
        while not np.isfinite(sim.task_start_time()):
            sim.advance_to(sim.time + 0.25)
            assert sim.time < 20, "approach did not finish"
        sim.advance_to(sim.task_start_time() + 13.0)
        out[places] = sim.result().metrics["out_of_contact_fraction"][0]
    assert out["follow"] < 0.15 and out["follow"] < 0.6 * out["plan"]


def test_a_move_starts_from_where_a_slid_robot_is():
    """A contact switch (a schedule's, or a re-plan's after a robot loss) starts the
    re-positioning moves from the places the robots are at: robot 0, slid 4 cm along the
    object, moves from there, not from the plan's place (which would have dragged it back
    along the object first)."""
    c = _controller(True, max_speed=0.13, radius=R, shape=SHAPE)
    arc = np.array([0.04, 0.0, 0.0])
    positions, at = _slid(arc, POSE)
    ctx, phase = _context(c, positions, POSE)
    n = len(THETA)
    c.get_working_robots_input_port().FixValue(ctx, np.ones(n))
    c.get_contact_angles_input_port().FixValue(ctx, THETA)
    for _ in range(2):
        _tick(c, ctx)
    c.get_contact_angles_input_port().FixValue(ctx, THETA + np.array([0.3, 0.0, 0.0]))
    phase.GetMutableData().set_value([PHASE_REPOSITION])
    _tick(c, ctx)
    move = ctx.get_discrete_state(c._move_state).get_value()
    np.testing.assert_allclose(move[1 : 1 + n], at, atol=1e-3)  # from where they are


@pytest.mark.parametrize("name", ["paper_bspline_3", "box_bspline_3"])
def test_the_cheap_check_is_the_full_search_on_the_shipped_shapes(monkeypatch, name):
    """Robots within 9 mm of their places (random, on and off the object): the commands
    with the cheap check are bit for bit the full search's (``FOLLOW_CHECK`` 0)."""
    import drake_push.systems.robot_controller as rc
    from drake_push.model.shape_factory import make_shape

    shape = make_shape(load_scenario(name).object)
    rng = np.random.default_rng(7)
    for _ in range(30):
        theta = np.sort(rng.uniform(0.0, 2 * np.pi, 3))
        contacts = shape.contact(theta, R)
        c = RobotController(
            contacts, period=1 / 128, kp=KP, kv=KV, max_speed=10.0, standoff=0.1,
            object_shape=shape, follow=True,
        )  # fmt: skip
        step = rng.normal(size=(3, 2))
        step *= rng.uniform(0.0, 0.0089, (3, 1)) / np.linalg.norm(step, axis=1, keepdims=True)
        positions = (POSE[:2] + (contacts.p_BR + step) @ rotation(POSE[2]).T).ravel()
        args = (positions, POSE, VELOCITY, FORCES, PHASE_PUSH)
        cheap = c.commands(*args)
        monkeypatch.setattr(rc, "FOLLOW_CHECK", 0.0)
        full = c.commands(*args)
        monkeypatch.setattr(rc, "FOLLOW_CHECK", 0.9)
        np.testing.assert_array_equal(cheap, full)
