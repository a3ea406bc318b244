"""The scale-free controller (issue 8): team damping, derived gains, the orientation weight,
the footprint gamma, and the robot law's contact-holding and separation terms."""

import numpy as np
import pytest

from drake_push.model.limit_surface import GRAVITY, LimitSurface, footprint_radius
from drake_push.model.shapes import Ellipse
from drake_push.planning.problem import nominal_limit_surface, orientation_weight
from drake_push.scenario import load_scenario, replace
from drake_push.systems.gains import derive_gains, team_damping, velocity_gain
from drake_push.systems.robot_controller import (
    KEEP_MAX_SPEED,
    PHASE_PUSH,
    RobotController,
    actuator_forces,
    contact_targets,
    keep_update,
)
from drake_push.systems.wrench_controller import desired_body_wrench


def test_team_damping_of_one_contact_is_the_closed_form():
    x, y, kv = 0.3, -0.1, 0.02
    expected = np.array([[1, 0, -y], [0, 1, x], [-y, x, x**2 + y**2]]) / kv
    np.testing.assert_allclose(team_damping([[x, y]], kv), expected)


def test_wrench_correction_through_velocity_servos_moves_the_object_at_v_d_plus_omega_e(rng):
    """The derivation of K_P = D Omega: robots in sticking contact with u_i = J_i V_d +
    K_VR f_i and servo force k_d (u_i - J_i V), with forces f that realise the wrench
    D Omega e + w, leave the object (quasi-static: robot forces balance w) at
    V = V_d + Omega e."""
    kd = 50.0
    kv = 1 / kd
    p = rng.uniform(-0.3, 0.3, (3, 2))
    J = [np.array([[1.0, 0.0, -py], [0.0, 1.0, px]]) for px, py in p]
    D = team_damping(p, kv)
    omega = np.diag([0.8, 0.8, 1.3])
    V_d, e, w = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
    Jt = np.hstack([Ji.T for Ji in J])  # 3 x 6: contact forces -> body wrench
    f = np.linalg.pinv(Jt) @ (D @ omega @ e + w)
    u = [Ji @ V_d + kv * f[2 * i : 2 * i + 2] for i, Ji in enumerate(J)]
    # sum_i J_i^T k_d (u_i - J_i V) = w, solved for V
    M = sum(Ji.T @ Ji for Ji in J)
    rhs = sum(Ji.T @ ui for Ji, ui in zip(J, u, strict=True)) - w / kd
    V = np.linalg.solve(M, rhs)
    np.testing.assert_allclose(V, V_d + omega @ e, atol=1e-10)


def test_derived_gains_scale_with_the_team_and_the_friction_load():
    s = load_scenario("paper_bspline_3")
    contacts = Ellipse(0.5, 0.2).contact(np.array([5.05, 4.556, 3.169]), 0.05)
    g = derive_gains(s, contacts)
    assert velocity_gain(s) == pytest.approx(1 / s.plant.robot_damping)
    np.testing.assert_allclose(g.kp[0, 0], 3 / g.kv)  # omega_p n / K_VR on translation
    np.testing.assert_allclose(g.kp[2, 2], np.sum(contacts.p_BC**2) / g.kv)  # sum |p|^2 / K_VR
    tuned = derive_gains(
        replace(
            s,
            controller={
                "position_bandwidth": 0.8,
                "orientation_bandwidth": 1.3,
                "velocity_feedback": 0.2,
            },
        ),
        contacts,
    )
    np.testing.assert_allclose(tuned.kp[:, 2], 1.3 * g.kp[:, 2])  # the theta column
    np.testing.assert_allclose(tuned.kp[:, :2], 0.8 * g.kp[:, :2])
    np.testing.assert_allclose(tuned.kd, 0.2 * g.damping)
    load = s.friction.object_floor * s.object.mass * GRAVITY
    assert g.min_normal_force == pytest.approx(max(0.1 * load / 3, 0.1))
    heavy = replace(s, object={"mass": 3.0})
    gh = derive_gains(heavy, contacts)
    np.testing.assert_allclose(gh.kp, g.kp)  # the team's damping does not depend on mass
    assert gh.min_normal_force == pytest.approx(0.1 * load * 10 / 3)  # the preload does
    contacts2 = Ellipse(1.0, 0.4).contact(np.array([5.05, 4.556, 3.169]), 0.1)
    g2 = derive_gains(replace(s, robots={"radius": 0.1}), contacts2)
    assert g2.kp[2, 2] == pytest.approx(4 * g.kp[2, 2], rel=1e-9)  # D_theta ~ size^2
    faster = derive_gains(replace(s, controller={"position_bandwidth": 2.0}), contacts)
    np.testing.assert_allclose(faster.kp[:, :2], 2 * g.kp[:, :2])


def test_orientation_weight_is_the_far_end_displacement_by_default():
    s = load_scenario("paper_bspline_3")
    assert orientation_weight(s) == pytest.approx(s.optimizer.q_position * 0.5**2)
    assert orientation_weight(replace(s, optimizer={"q_orientation": 7.0})) == 7.0
    differential = replace(s, robots={"drive": "differential"})
    assert orientation_weight(differential) == pytest.approx(1.0)  # the paper's weight
    assert orientation_weight(replace(differential, optimizer={"q_position": 2e4})) == 2.0


def test_footprint_radius_against_closed_forms_and_sampling(rng):
    assert footprint_radius(0.3, 0.3) == pytest.approx(0.2, rel=1e-9)  # circle: 2 R / 3
    a, b = 0.5, 0.2
    # independent: mean distance of points sampled uniformly in the ellipse
    pts = rng.uniform(-1, 1, (400000, 2))
    pts = pts[np.sum(pts**2, axis=1) <= 1] * [a, b]
    assert footprint_radius(a, b) == pytest.approx(np.mean(np.hypot(*pts.T)), rel=2e-3)
    s = replace(load_scenario("paper_bspline_3"), friction={"gamma": "footprint"})
    assert nominal_limit_surface(s).gamma == pytest.approx(footprint_radius(a, b))
    assert nominal_limit_surface(load_scenario("paper_bspline_3")).gamma == pytest.approx(
        np.sqrt(0.0072 / 0.3)
    )
    with pytest.raises(ValueError, match="gamma"):
        LimitSurface(0.3, 0.0072, 0.6, gamma_override=-1.0)


def test_body_frame_gain_matrix_equals_the_world_diagonal_when_isotropic():
    ls = LimitSurface(0.3, 0.0072, 0.6)
    args = ([0.1, 0.2, 0.3], [0.01, 0.02, 0.0], [0.05, 0.1, 0.7], [0.0, 0.01, 0.02])
    kp, kd = np.array([40.0, 40.0, 2.0]), np.array([20.0, 20.0, 0.5])
    world = desired_body_wrench(*args, kp, kd, ls)
    body = desired_body_wrench(*args, np.diag(kp), np.diag(kd), ls)
    np.testing.assert_allclose(body, world, atol=1e-12)


def _controller(ellipse, **kwargs):
    theta = np.array([5.27, 4.36, 3.18])
    contacts = ellipse.contact(theta, 0.05)
    args = {"period": 1 / 128, "kp": 2.0, "kv": 0.02, "max_speed": 0.13, "standoff": 0.15}
    return contacts, RobotController(contacts, **(args | kwargs))


def test_robots_closer_than_the_separation_are_pushed_apart(ellipse):
    # (a top speed that never saturates, so that the two commands differ by the term alone)
    contacts, rc = _controller(ellipse, separation=0.003, radius=0.05, max_speed=10.0)
    _, free = _controller(ellipse, separation=0.0, radius=0.05, max_speed=10.0)
    pose = np.zeros(3)
    positions = contact_targets(pose, contacts.p_BR)
    positions[1] = positions[0] + [0.101, 0.0]  # 1 mm apart, inside 2 r + 3 mm
    args = (positions.ravel(), pose, np.zeros(3), np.zeros(6), PHASE_PUSH)
    du = rc.commands(*args) - free.commands(*args)
    np.testing.assert_allclose(du[0], [-10 * 0.002, 0.0], atol=1e-12)
    np.testing.assert_allclose(du[1], [10 * 0.002, 0.0], atol=1e-12)
    np.testing.assert_allclose(du[2], 0.0, atol=1e-12)


def test_actuator_force_is_the_velocity_servo_law(rng):
    u, v = rng.normal(size=(3, 2)), rng.normal(size=(3, 2))
    np.testing.assert_allclose(actuator_forces(u.ravel(), v.ravel(), 50.0), 50.0 * (u - v))


def test_contact_keeper_integrates_the_force_deficit_one_sided():
    kw = {"rate": 50.0, "damping": 50.0, "dt": 1 / 128}
    active = np.array([True, True, True, False])
    target = np.full(4, 0.1)
    w = keep_update(np.zeros(4), np.array([0.0, 0.05, 0.3, 0.0]), target, active=active, **kw)
    # deficit 0.1 N and 0.05 N integrate at rate / k_d; a robot pressing harder stays at 0,
    # an inactive one (off its ray, or approaching) is reset
    np.testing.assert_allclose(w, [0.1 / 128, 0.05 / 128, 0.0, 0.0], rtol=1e-12)
    w = np.full(4, 0.01)
    w = keep_update(w, np.array([0.6, 0.0, 0.0, 0.0]), target, active=active, **kw)
    np.testing.assert_allclose(w[0], 0.01 - 0.5 / 128)  # winds down when pressing too hard
    for _ in range(2000):
        w = keep_update(w, np.zeros(4), target, active=active, **kw)
    np.testing.assert_allclose(w[:3], KEEP_MAX_SPEED)  # bounded: no wind-up


def test_contact_keeper_restores_the_preload_on_an_object_outrunning_its_plan(ellipse):
    # Robots in sticking contact move with the object. The object runs off its plan by
    # (1, -1) cm/s: away from robot 2 (normal ~ +x), into robots 0 and 1 (normals ~ +y).
    # Asked 0.3 N each, without the keeper robot 2 presses k_d (0.01, -0.01) . z_2 ~ 0.37 N
    # less, i.e. not at all; with it, the deficit to the 0.1 N preload decays as
    # (1 - rate dt)^k.
    kd, preload = 50.0, 0.1
    theta = np.array([5.27, 4.36, 3.18])
    contacts = ellipse.contact(theta, 0.05)
    args = {"period": 1 / 128, "kp": 0.5, "kv": 1 / kd, "max_speed": 0.5, "standoff": 0.15}
    pose, v_d = np.zeros(3), np.array([0.0, 0.02, 0.0])
    z_W = -contacts.n  # inward normals (W = B at pose 0)
    forces = np.tile([0.0, 0.3], 3)
    v_object = v_d[:2] + np.array([0.01, -0.01])  # all contact points (no spin)
    pressing = {}
    for rate in (0.0, 50.0):
        rc = RobotController(contacts, keep_rate=rate, keep_force=preload, **args)
        ctx = rc.CreateDefaultContext()
        rc.get_robot_positions_input_port().FixValue(ctx, contacts.p_BR.ravel())
        rc.get_robot_velocities_input_port().FixValue(ctx, np.tile(v_object, 3))
        rc.get_estimated_pose_input_port().FixValue(ctx, pose)
        rc.get_desired_velocity_input_port().FixValue(ctx, v_d)
        rc.get_contact_forces_input_port().FixValue(ctx, forces)
        rc.get_phase_input_port().FixValue(ctx, [PHASE_PUSH])
        for _ in range(40):
            state = ctx.get_mutable_discrete_state()
            rc.CalcForcedDiscreteVariableUpdate(ctx, state)
        u = rc.get_velocity_commands_output_port().Eval(ctx).reshape(3, 2)
        pressing[rate] = np.sum(actuator_forces(u, np.tile(v_object, 3), kd) * z_W, axis=1)
    drop = kd * np.array([0.01, -0.01]) @ z_W[2]
    assert pressing[0.0][2] == pytest.approx(0.3 - drop, abs=1e-9) and drop > 0.3  # off
    # 40 ticks at rate dt = 0.39: (1 - 0.39)^39 of the deficit is left
    assert pressing[50.0][2] == pytest.approx(preload, abs=1e-6)
    # the robots the object runs into keep their (larger) force, untouched by the keeper
    np.testing.assert_allclose(pressing[50.0][:2], pressing[0.0][:2], atol=1e-12)
    assert np.all(pressing[0.0][:2] > 0.3)


def test_allocation_weight_is_the_turn_a_torque_residual_leaves_at_the_far_end(rng):
    """w_theta = reach D_xx / D_theta with D_theta the Schur complement of D's
    translational block (the team's rotational damping with the object free to
    translate): against an independent computation, and on its meaning, the damper
    model V = D^-1 w (the turn rate a pure torque leaves is tau / D_theta)."""
    from drake_push.systems.gains import allocation_weight

    p = rng.uniform(-0.3, 0.3, (3, 2))
    D = team_damping(p, 0.02)
    Dff, Dft, Dtt = D[:2, :2], D[:2, 2], D[2, 2]
    schur = Dtt - Dft @ np.linalg.solve(Dff, Dft)
    W = allocation_weight(D, 0.5)
    np.testing.assert_allclose(W, np.diag([1.0, 1.0, 0.5 * D[0, 0] / schur]), rtol=1e-12)
    np.testing.assert_allclose(D[0, 0], 3 / 0.02)  # n / K_VR for any contacts
    tau = 0.3
    np.testing.assert_allclose(np.linalg.solve(D, [0.0, 0.0, tau])[2], tau / schur, rtol=1e-12)
    # a symmetric grasp (contacts at +-p): D is block diagonal, D_theta = sum |p|^2 / K_VR
    q = np.array([[0.2, 0.1], [-0.2, -0.1]])
    Ds = team_damping(q, 0.02)
    np.testing.assert_allclose(
        allocation_weight(Ds, 0.25)[2, 2], 0.25 * 2 / np.sum(q**2), rtol=1e-12
    )
