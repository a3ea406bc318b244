"""Each LeafSystem alone: fixed inputs, evaluated outputs against the model functions."""

import numpy as np
import pytest
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RollPitchYaw
from scipy.optimize import nnls

from drake_push.model.dynamics import rotation, world_to_body
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import grasp_matrix
from drake_push.model.limit_surface import LimitSurface
from drake_push.scenario import load_scenario, replace
from drake_push.systems.allocator import AllocationQP, ContactForceAllocator
from drake_push.systems.estimator import ObjectPoseSensor, ObjectStateEstimator
from drake_push.systems.robot_controller import (
    PHASE_APPROACH,
    PHASE_PUSH,
    RobotController,
    contact_targets,
)
from drake_push.systems.supervisor import PhaseSupervisor
from drake_push.systems.trajectory_source import TaskTrajectorySource
from drake_push.systems.wrench_controller import WrenchController
from drake_push.tasks import bspline_task

THETA = np.array([5.27, 4.36, 3.18])


def _discrete_step(system, context):
    """Runs the system's periodic discrete update once."""
    state = context.get_discrete_state().Clone()
    system.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)


def test_trajectory_source_clock():
    task = bspline_task([[0, 0], [0, 0.3], [0.3, 0.6], [0.6, 0.6]], 4, 10.0)
    source = TaskTrajectorySource(task)
    ctx = source.CreateDefaultContext()
    source.get_task_start_time_input_port().FixValue(ctx, [np.inf])
    ctx.SetTime(3.0)
    np.testing.assert_allclose(source.get_desired_pose_output_port().Eval(ctx), [0, 0, 0])
    np.testing.assert_allclose(source.get_desired_velocity_output_port().Eval(ctx), 0)
    source.get_task_start_time_input_port().FixValue(ctx, [2.0])
    ctx.SetTime(5.0)
    np.testing.assert_allclose(
        source.get_desired_pose_output_port().Eval(ctx), task.pose.value(3.0).ravel()
    )
    np.testing.assert_allclose(
        source.get_desired_velocity_output_port().Eval(ctx), task.velocity.value(3.0).ravel()
    )
    ctx.SetTime(20.0)
    np.testing.assert_allclose(source.get_desired_pose_output_port().Eval(ctx), [0.6, 0.6, 0])
    np.testing.assert_allclose(source.get_desired_velocity_output_port().Eval(ctx), 0)


def test_wrench_controller_against_hand_computation():
    ls = LimitSurface(0.3, 0.0072, 0.6)
    system = WrenchController(ls, kp=[40, 40, 2], kd=[20, 20, 0.5])
    ctx = system.CreateDefaultContext()
    x_o = np.array([0.0, 0.0, np.pi / 2])
    v_d = np.array([0.0, 0.04, 0.0])
    system.get_desired_pose_input_port().FixValue(ctx, [0.1, 0.0, np.pi / 2 + 0.1])
    system.get_desired_velocity_input_port().FixValue(ctx, v_d)
    system.get_estimated_pose_input_port().FixValue(ctx, x_o)
    system.get_estimated_velocity_input_port().FixValue(ctx, [0.0, 0.03, 0.0])
    out = system.get_desired_body_wrench_output_port().Eval(ctx)
    # world PD: [4, 0.2, 0.2]; in B (heading pi/2): [0.2, -4, 0.2]; feed-forward: v_d is
    # body +x at 0.04 m/s -> mu m g * 0.04 / sqrt(0.04^2 + 1e-6) along body x
    ff = 0.6 * 0.3 * 9.81 * 0.04 / np.sqrt(0.04**2 + 1e-6)
    np.testing.assert_allclose(out, [0.2 + ff, -4.0, 0.2], atol=1e-12)


def test_wrench_controller_wraps_the_angle_error():
    ls = LimitSurface(0.3, 0.0072, 0.6)
    system = WrenchController(ls, kp=[0, 0, 1], kd=[0, 0, 0])
    ctx = system.CreateDefaultContext()
    system.get_desired_pose_input_port().FixValue(ctx, [0, 0, np.pi - 0.1])
    system.get_desired_velocity_input_port().FixValue(ctx, np.zeros(3))
    system.get_estimated_pose_input_port().FixValue(ctx, [0, 0, -np.pi + 0.1])
    system.get_estimated_velocity_input_port().FixValue(ctx, np.zeros(3))
    np.testing.assert_allclose(system.get_desired_body_wrench_output_port().Eval(ctx)[2], -0.2)


@pytest.fixture
def allocation(ellipse):
    G = grasp_matrix(ellipse.contact(THETA, 0.05))
    Fhat = friction_cone_matrix(0.2, 3)
    return G, Fhat


@pytest.mark.parametrize("solver", ["clarabel", "osqp", "nnls"])
def test_allocation_qp_matches_nnls(allocation, rng, solver):
    G, Fhat = allocation
    A = G @ Fhat
    rho = 1e-6
    qp = AllocationQP(A, rho, solver)
    stacked = np.vstack([A, np.sqrt(rho) * np.eye(6)])
    worst = 0.0
    for _ in range(50):
        F_od = rng.normal(size=3) * [1.0, 1.0, 0.2]
        lam, ok, status = qp.solve(F_od)
        assert ok, status
        ref, _ = nnls(stacked, np.concatenate([F_od, np.zeros(6)]))
        r_qp = np.linalg.norm(F_od - A @ lam)
        r_ref = np.linalg.norm(F_od - A @ ref)
        worst = max(worst, abs(r_qp - r_ref))

        # Lambda itself is determined only to ~rho accuracy along A's null space, so the
        # comparison is on the objective and on the residual (the quantity that matters)
        def objective(x, F=F_od):
            return 0.5 * np.sum((F - A @ x) ** 2) + 0.5 * rho * np.sum(x**2)

        assert objective(lam) <= objective(ref) + 1e-8
    assert worst < 1e-6


def test_allocation_nnls_path_is_the_qp_optimum_with_a_preload(allocation, rng):
    # the reformulation mu = Lambda - lb against the MathematicalProgram with the bound
    G, Fhat = allocation
    A, rho = G @ Fhat, 1e-6
    fast, qp = (
        AllocationQP(A, rho, "nnls", lower_bound=0.05),
        AllocationQP(A, rho, "clarabel", lower_bound=0.05),
    )
    statuses = _same_optimum(
        fast, qp, A, rho, 0.05, rng, 50, objective_tol=1e-10, atol=1e-6, bound_tol=0.0
    )
    assert statuses == {"nnls"}


def _same_optimum(
    qp, reference, A, rho, lower, rng, trials, *, objective_tol, atol, bound_tol=1e-9
):
    """Solves ``qp`` and ``reference`` for random wrenches: both succeed, ``qp`` keeps its
    bound, is at least as good on the objective (which determines the optimum; Lambda
    only to ~rho) and gives the same ``A Lambda``. Returns ``qp``'s statuses."""

    def objective(x, F):
        return 0.5 * np.sum((F - A @ x) ** 2) + 0.5 * rho * np.sum(x**2)

    statuses = set()
    for _ in range(trials):
        F_od = rng.normal(size=3) * [1.0, 1.0, 0.2]
        lam, ok, status = qp.solve(F_od)
        ref, ok_ref, _ = reference.solve(F_od)
        assert ok and ok_ref, status
        assert np.all(lam >= lower - bound_tol)
        assert objective(lam, F_od) <= objective(ref, F_od) + objective_tol
        np.testing.assert_allclose(A @ lam, A @ ref, atol=atol)
        statuses.add(status)
    return statuses


def test_allocation_lower_bound_is_a_preload(allocation):
    G, Fhat = allocation
    qp = AllocationQP(G @ Fhat, 1e-6, lower_bound=0.05)
    lam, ok, _ = qp.solve(np.zeros(3))
    assert ok and np.all(lam >= 0.05 - 1e-9)


def test_allocator_system_updates_and_counts_failures(allocation):
    G, Fhat = allocation
    system = ContactForceAllocator(G, Fhat, period=1 / 128, rho=1e-6)
    ctx = system.CreateDefaultContext()
    F_od = np.array([0.2, 1.5, 0.05])
    system.get_desired_body_wrench_input_port().FixValue(ctx, F_od)
    _discrete_step(system, ctx)
    lam = system.get_cone_coefficients_output_port().Eval(ctx)
    np.testing.assert_allclose(system.get_contact_forces_output_port().Eval(ctx), Fhat @ lam)
    np.testing.assert_allclose(
        system.get_wrench_residual_output_port().Eval(ctx), F_od - G @ Fhat @ lam, atol=1e-12
    )
    assert system.get_allocator_failures_output_port().Eval(ctx)[0] == 0
    system.get_desired_body_wrench_input_port().FixValue(ctx, [np.nan, 0, 0])
    _discrete_step(system, ctx)
    np.testing.assert_allclose(system.get_cone_coefficients_output_port().Eval(ctx), lam)
    assert system.get_allocator_failures_output_port().Eval(ctx)[0] == 1


@pytest.mark.parametrize("solver", ["clarabel", "osqp", "nnls"])
def test_allocation_qp_with_a_replaced_matrix_is_the_new_programs_optimum(
    allocation, ellipse, rng, solver
):
    """update_matrix then solve: the optimum of a program built afresh with the new A
    (compared on the objective, which determines it; Lambda only to ~rho)."""
    G, Fhat = allocation
    rho, lb = 1e-6, 0.02
    qp = AllocationQP(G @ Fhat, rho, solver, lower_bound=lb)
    A = grasp_matrix(ellipse.contact(THETA + np.array([0.15, -0.1, 0.2]), 0.05)) @ Fhat
    qp.update_matrix(A)
    fresh = AllocationQP(A, rho, "clarabel", lower_bound=lb)
    _same_optimum(qp, fresh, A, rho, lb, rng, 20, objective_tol=1e-8, atol=1e-5)
    with pytest.raises(ValueError, match="A must be"):
        qp.update_matrix(A[:, :4])


def test_allocator_follows_its_contact_angles_input(ellipse):
    """With a contacts model the allocator's grasp map is that of its contact_angles
    input, tick by tick (working_robots unconnected: a NaN angle is a lost robot)."""
    G, Fhat = grasp_matrix(ellipse.contact(THETA, 0.05)), friction_cone_matrix(0.2, 3)
    system = ContactForceAllocator(
        G, Fhat, period=1 / 128, rho=1e-6, contacts_model=(ellipse, 0.05, 0.2), theta=THETA
    )
    ctx = system.CreateDefaultContext()
    F_od = np.array([0.2, 1.5, 0.05])
    system.get_desired_body_wrench_input_port().FixValue(ctx, F_od)
    for angles in (THETA + np.array([0.1, -0.05, 0.08]), THETA + np.array([0.2, 0.0, -0.1])):
        system.get_contact_angles_input_port().FixValue(ctx, angles)
        _discrete_step(system, ctx)
        forces = system.get_contact_forces_output_port().Eval(ctx)
        G_in = grasp_matrix(ellipse.contact(angles, 0.05))
        residual = system.get_wrench_residual_output_port().Eval(ctx)
        np.testing.assert_allclose(residual, F_od - G_in @ forces, atol=1e-12)
        ref, _ = nnls(
            np.vstack([G_in @ Fhat, 1e-3 * np.eye(6)]), np.concatenate([F_od, np.zeros(6)])
        )
        np.testing.assert_allclose(G_in @ forces, G_in @ Fhat @ ref, atol=1e-6)
    lost = THETA + np.array([0.2, np.nan, -0.1])
    system.get_contact_angles_input_port().FixValue(ctx, lost)
    _discrete_step(system, ctx)
    forces = system.get_contact_forces_output_port().Eval(ctx)
    assert np.all(forces[2:4] == 0.0)
    G_two = grasp_matrix(ellipse.contact(lost[[0, 2]], 0.05))
    np.testing.assert_allclose(
        system.get_wrench_residual_output_port().Eval(ctx),
        F_od - G_two @ forces[[0, 1, 4, 5]],
        atol=1e-12,
    )


def test_pose_sensor_yaw_is_roll_pitch_yaw_of_the_state_quaternion(rng):
    sensor = ObjectPoseSensor(dropout=(1.0, 2.0))
    ctx = sensor.CreateDefaultContext()
    for _ in range(50):
        rpy = RollPitchYaw(*rng.normal(size=2) * 0.05, rng.uniform(-np.pi, np.pi))
        q = rpy.ToQuaternion()
        p = rng.normal(size=3)
        state = np.concatenate([[q.w(), q.x(), q.y(), q.z()], p, rng.normal(size=6)])
        sensor.get_object_state_input_port().FixValue(ctx, state)
        pose = sensor.get_pose_output_port().Eval(ctx)
        expected = RollPitchYaw(Quaternion(q.wxyz())).yaw_angle()
        np.testing.assert_allclose(pose, [p[0], p[1], expected], atol=1e-12)
    ctx.SetTime(1.5)  # inside the dropout: the measurement is NaN, the truth is not
    assert np.all(np.isnan(sensor.get_measured_pose_output_port().Eval(ctx)))
    assert np.all(np.isfinite(sensor.get_pose_output_port().Eval(ctx)))


@pytest.mark.parametrize("every", [1, 4])
def test_estimator_compensates_a_known_delay_at_constant_velocity(every):
    """Measurements 3 ticks late (every ``every``-th tick): with compensate_delay the
    estimate converges to the pose now, x0 + v t; without, it lags by v x delay."""
    h, delay = 1 / 128, 3
    v = np.array([0.04, -0.02, 0.1])
    x0 = np.array([0.1, 0.2, 0.3])
    for compensate, lag in ((True, 0.0), (False, delay * h)):
        system = ObjectStateEstimator(
            h,
            measurement_noise=(1e-4, 1e-4),
            measurement_every=every,
            measurement_delay=delay,
            compensate_delay=compensate,
        )
        ctx = system.CreateDefaultContext()
        system.set_initial_estimate(ctx, x0)
        for k in range(600):
            ctx.SetTime(k * h)
            due = k >= delay and (k - delay) % every == 0
            z = x0 + v * (k - delay) * h if due else np.full(3, np.nan)
            system.get_measured_pose_input_port().FixValue(ctx, z)
            _discrete_step(system, ctx)
        pose = system.get_estimated_pose_output_port().Eval(ctx)
        np.testing.assert_allclose(pose, x0 + v * (599 * h - lag), atol=1e-6)
        np.testing.assert_allclose(
            system.get_estimated_velocity_output_port().Eval(ctx), v, atol=1e-5
        )


def test_estimator_tracks_constant_velocity_and_rejects_nan():
    h = 1 / 128
    system = ObjectStateEstimator(h, measurement_noise=(1e-4, 1e-4))
    ctx = system.CreateDefaultContext()
    v = np.array([0.04, -0.02, 0.1])
    x0 = np.array([0.1, 0.2, 0.3])
    for k in range(400):
        ctx.SetTime(k * h)
        system.get_measured_pose_input_port().FixValue(ctx, x0 + v * k * h)
        _discrete_step(system, ctx)
    np.testing.assert_allclose(system.get_estimated_velocity_output_port().Eval(ctx), v, atol=1e-4)
    np.testing.assert_allclose(
        system.get_estimated_pose_output_port().Eval(ctx), x0 + v * 399 * h, atol=1e-5
    )
    system.get_measured_pose_input_port().FixValue(ctx, [np.nan, 0.0, 0.0])
    for _ in range(10):
        _discrete_step(system, ctx)
    pose = system.get_estimated_pose_output_port().Eval(ctx)
    assert np.all(np.isfinite(pose))
    np.testing.assert_allclose(pose, x0 + v * 409 * h, atol=1e-4)  # predicted through
    assert system.get_rejected_measurements_output_port().Eval(ctx)[0] == 10


def _robot_controller(ellipse, **kwargs):
    contacts = ellipse.contact(THETA, 0.05)
    args = {"period": 1 / 128, "kp": 2.0, "kv": 0.02, "max_speed": 0.13, "standoff": 0.15}
    return contacts, RobotController(contacts, **(args | kwargs))


def test_robot_controller_eq15_in_contact(ellipse):
    contacts, rc = _robot_controller(ellipse)
    pose = np.array([0.3, -0.2, 0.4])
    positions = contact_targets(pose, contacts.p_BR)  # exactly at their places
    v_d = np.array([0.01, 0.03, 0.05])
    forces = np.array([0.05, 0.6, -0.02, 0.4, 0.0, 0.9])
    u = rc.commands(positions.ravel(), pose, v_d, forces, PHASE_PUSH)
    R = rotation(pose[2])
    r_W = contacts.p_BR @ R.T
    v_c = v_d[:2] + v_d[2] * np.stack([-r_W[:, 1], r_W[:, 0]], 1)
    f_W = np.array([R @ contacts.R_BC[i] @ forces[2 * i : 2 * i + 2] for i in range(3)])
    np.testing.assert_allclose(u, v_c + 0.02 * f_W, atol=1e-12)


@pytest.mark.parametrize(
    "feedforward, error",
    [
        ("task", [0.02, -0.01, 0.05]),
        ("twist", [0.006, -0.003, 0.03]),
        ("twist", [0.05, -0.02, 0.2]),
    ],
)
def test_robot_controller_feeds_forward_the_commanded_twist_in_contact(ellipse, feedforward, error):
    """Holonomic robots at their places, the object off its desired pose: with
    ``feedforward="twist"`` eq. 15's contact velocities are v_d's plus the
    correction ``dV`` of ``V = v_d + diag(w_p, w_p, w_theta) (x_d - x_o)``, along each
    normal in full and along each tangent in the share f_n / max f_n of the allocated
    normal forces (closed form), dV's linear part capped at 1 cm/s and its rate at 0.05
    rad/s (the last case); with "task" they are v_d's."""
    contacts, rc = _robot_controller(
        ellipse, twist_gains=(0.7, 1.3), feedforward=feedforward, keep_rate=0.0
    )
    pose = np.array([0.3, -0.2, 0.4])
    desired = pose + np.array(error)
    v_d = np.array([0.01, 0.03, 0.05])
    forces = np.array([0.05, 0.6, -0.02, 0.4, 0.0, 0.9])
    ctx = rc.CreateDefaultContext()
    positions = contact_targets(pose, contacts.p_BR)
    rc.get_robot_positions_input_port().FixValue(ctx, positions.ravel())
    rc.get_estimated_pose_input_port().FixValue(ctx, pose)
    rc.get_desired_pose_input_port().FixValue(ctx, desired)
    rc.get_desired_velocity_input_port().FixValue(ctx, v_d)
    rc.get_robot_velocities_input_port().FixValue(ctx, np.zeros(6))
    rc.get_contact_forces_input_port().FixValue(ctx, forces)
    rc.get_phase_input_port().FixValue(ctx, [PHASE_PUSH])
    _discrete_step(rc, ctx)
    u = rc.get_velocity_commands_output_port().Eval(ctx).reshape(3, 2)
    R = rotation(pose[2])
    r_W = contacts.p_BR @ R.T
    v_c = v_d[:2] + v_d[2] * np.stack([-r_W[:, 1], r_W[:, 0]], 1)
    if feedforward == "twist":
        dV = np.array([0.7, 0.7, 1.3]) * (desired - pose)
        dV[:2] *= min(1.0, 0.01 / np.hypot(*dV[:2]))  # the caps
        dV[2] = np.clip(dV[2], -0.05, 0.05)
        share = np.array([0.6, 0.4, 0.9]) / 0.9  # the normal forces' share of the largest
        for i in range(3):
            dv = dV[:2] + dV[2] * np.array([-r_W[i, 1], r_W[i, 0]])
            n, t = R @ contacts.n[i], R @ contacts.t[i]
            v_c[i] += (dv @ n) * n + share[i] * (dv @ t) * t
    f_W = np.array([R @ contacts.R_BC[i] @ forces[2 * i : 2 * i + 2] for i in range(3)])
    np.testing.assert_allclose(u, v_c + 0.02 * f_W, atol=1e-12)


def test_robot_controller_refuses_an_unknown_feedforward(ellipse):
    with pytest.raises(ValueError, match="feedforward must be one of"):
        _robot_controller(ellipse, feedforward="model")


def test_robot_controller_saturates_and_approaches_along_the_normal(ellipse):
    contacts, rc = _robot_controller(ellipse)
    pose = np.zeros(3)
    start = contacts.p_BR + 0.15 * contacts.n
    u = rc.commands(start.ravel(), pose, np.zeros(3), np.zeros(6), PHASE_APPROACH)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 0.13)  # 2/s * 0.15 m saturates
    np.testing.assert_allclose(u / 0.13, -contacts.n, atol=1e-12)  # straight in


def test_robot_controller_system_holds_commands_between_ticks(ellipse):
    contacts, rc = _robot_controller(ellipse)
    ctx = rc.CreateDefaultContext()
    rc.get_robot_positions_input_port().FixValue(ctx, (contacts.p_BR + 0.01 * contacts.n).ravel())
    rc.get_estimated_pose_input_port().FixValue(ctx, np.zeros(3))
    rc.get_desired_velocity_input_port().FixValue(ctx, np.zeros(3))
    rc.get_robot_velocities_input_port().FixValue(ctx, np.zeros(6))
    rc.get_contact_forces_input_port().FixValue(ctx, np.zeros(6))
    rc.get_phase_input_port().FixValue(ctx, [PHASE_APPROACH])
    np.testing.assert_allclose(rc.get_velocity_commands_output_port().Eval(ctx), 0)
    _discrete_step(rc, ctx)
    u = rc.get_velocity_commands_output_port().Eval(ctx).reshape(3, 2)
    np.testing.assert_allclose(u, -2.0 * 0.01 * contacts.n, atol=1e-12)


def test_gate_distances_is_a_first_order_low_pass():
    """From NaN it starts at the input; a step from 0 to x reaches x (1 - (1 - a)^k)
    after k ticks, a = dt / tau (closed form); a = 1 past dt >= tau."""
    from drake_push.systems.robot_controller import gate_distances

    np.testing.assert_allclose(
        gate_distances(np.full(2, np.nan), [0.3, 0.4], 0.01, 0.2), [0.3, 0.4]
    )
    f, a = np.zeros(1), 0.01 / 0.2
    for _ in range(25):
        f = gate_distances(f, [0.02], 0.01, 0.2)
    np.testing.assert_allclose(f, 0.02 * (1 - (1 - a) ** 25), rtol=1e-12)
    np.testing.assert_allclose(gate_distances(np.zeros(1), [0.02], 0.5, 0.2), [0.02])


def test_with_noisy_poses_one_tick_off_the_ray_keeps_a_robot_at_its_contact(ellipse):
    """A pushing robot 2 mm inside its place, the estimate putting it 15 mm along the
    object for one tick: without the gate's filter the position term backs it out on that
    tick; with it (gate_filter 0.2 s) the outward part stays dropped; held 15 mm off, it
    leaves the gate once the low-pass passes 1 cm (k > ln 3 / -ln(1 - a) ticks)."""
    from drake_push.systems.robot_controller import PHASE_PUSH as PUSH

    contacts = ellipse.contact(THETA, 0.05)
    pose = np.zeros(3)
    inside = contacts.p_BR - 0.002 * contacts.n

    def run(gate_filter, offsets):
        _, rc = _robot_controller(ellipse, gate_filter=gate_filter)
        ctx = rc.CreateDefaultContext()
        rc.get_estimated_pose_input_port().FixValue(ctx, pose)
        rc.get_desired_velocity_input_port().FixValue(ctx, np.zeros(3))
        rc.get_robot_velocities_input_port().FixValue(ctx, np.zeros(6))
        rc.get_contact_forces_input_port().FixValue(ctx, np.zeros(6))
        rc.get_phase_input_port().FixValue(ctx, [PUSH])
        outward = []
        for offset in offsets:
            p = inside.copy()
            p[0] += offset * contacts.t[0]
            rc.get_robot_positions_input_port().FixValue(ctx, p.ravel())
            _discrete_step(rc, ctx)
            u = rc.get_velocity_commands_output_port().Eval(ctx).reshape(3, 2)
            outward.append(u[0] @ contacts.n[0])
        return np.array(outward)

    blip = [0.0] * 10 + [0.015] + [0.0] * 5
    assert run(0.0, blip)[10] > 1e-3  # backed out on the noisy tick
    assert np.all(run(0.2, blip) <= 1e-12)
    # at its contact, it leaves the gate only once the low-pass passes RAY_GATE_EXIT (2 cm)
    assert np.all(run(0.2, [0.0] * 10 + [0.015] * 60) <= 1e-12)
    held = run(0.2, [0.0] * 10 + [0.025] * 60)
    a = (1 / 128) / 0.2
    k = int(np.ceil(np.log(5.0) / -np.log(1 - a)))  # 25 (1 - (1 - a)^k) > 20 mm
    assert np.all(held[: 10 + k - 1] <= 1e-12) and np.all(held[10 + k + 1 :] > 1e-3)


def test_with_noisy_poses_a_robot_reaches_its_contact_inside_the_entry_gate(ellipse):
    """The gate's hysteresis (gate_contacts): a robot that starts its push 15 mm off its
    ray (between RAY_GATE and RAY_GATE_EXIT) is not at its contact, and the position term
    keeps its outward part (the funnel's standoff); once it has been within 1 cm, 15 mm
    keeps it at its contact."""
    from drake_push.systems.robot_controller import gate_contacts

    np.testing.assert_array_equal(
        gate_contacts([False, False, True, True], [0.009, 0.015, 0.015, 0.021]),
        [True, False, True, False],
    )
    from drake_push.systems.robot_controller import PHASE_PUSH as PUSH

    contacts = ellipse.contact(THETA, 0.05)
    _, rc = _robot_controller(ellipse, gate_filter=0.2)
    ctx = rc.CreateDefaultContext()
    rc.get_estimated_pose_input_port().FixValue(ctx, np.zeros(3))
    rc.get_desired_velocity_input_port().FixValue(ctx, np.zeros(3))
    rc.get_robot_velocities_input_port().FixValue(ctx, np.zeros(6))
    rc.get_contact_forces_input_port().FixValue(ctx, np.zeros(6))
    rc.get_phase_input_port().FixValue(ctx, [PUSH])

    def outward(offset):
        p = contacts.p_BR - 0.002 * contacts.n
        p[0] += offset * contacts.t[0]
        rc.get_robot_positions_input_port().FixValue(ctx, p.ravel())
        _discrete_step(rc, ctx)
        return rc.get_velocity_commands_output_port().Eval(ctx).reshape(3, 2)[0] @ contacts.n[0]

    assert outward(0.015) > 1e-3  # not yet at its contact: backed out along its ray
    for _ in range(200):  # the low-pass settles at 5 mm: at its contact
        outward(0.005)
    assert outward(0.005) <= 1e-12
    assert all(outward(0.015) <= 1e-12 for _ in range(60))


def test_phase_supervisor_starts_the_task_once_all_robots_are_in_place(ellipse):
    contacts = ellipse.contact(THETA, 0.05)
    sup = PhaseSupervisor(contacts.theta, contacts.p_BR, period=1 / 128, tolerance=0.005)
    ctx = sup.CreateDefaultContext()
    sup.get_estimated_pose_input_port().FixValue(ctx, np.zeros(3))
    far = contacts.p_BR.copy()
    far[0] += 0.01
    sup.get_robot_positions_input_port().FixValue(ctx, far.ravel())
    ctx.SetTime(1.0)
    _discrete_step(sup, ctx)
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_APPROACH
    assert np.isinf(sup.get_task_start_time_output_port().Eval(ctx)[0])
    sup.get_robot_positions_input_port().FixValue(ctx, contacts.p_BR.ravel())
    ctx.SetTime(2.0)
    _discrete_step(sup, ctx)
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_PUSH
    assert sup.get_task_start_time_output_port().Eval(ctx)[0] == 2.0
    # stays pushing even if a robot is knocked away later
    sup.get_robot_positions_input_port().FixValue(ctx, far.ravel())
    ctx.SetTime(3.0)
    _discrete_step(sup, ctx)
    assert sup.get_task_start_time_output_port().Eval(ctx)[0] == 2.0


def test_world_to_body_is_used_consistently():
    np.testing.assert_allclose(world_to_body(np.pi / 2, [1.0, 0, 0]), [0, -1, 0], atol=1e-15)


def test_a_run_ends_its_settle_time_after_the_task_and_gives_up_on_a_long_approach():
    import numpy as np

    from drake_push.errors import SimulationError
    from drake_push.simulate import run_end

    assert run_end(np.inf, 5.0, 40.0, 30.0, 1.0) == np.inf  # still approaching
    assert run_end(12.5, 20.0, 40.0, 30.0, 1.0) == 53.5
    with pytest.raises(SimulationError, match="within 30"):
        run_end(np.inf, 30.5, 40.0, 30.0, 1.0)


def test_weighted_allocator_is_the_weighted_least_squares_optimum(allocation, rng):
    """With a residual weight W the allocator's Lambda minimises |W (F_od - G Fhat
    Lambda)|^2 + rho |Lambda|^2 over Lambda >= 0 (against scipy's nnls on the weighted
    stacked system); its wrench_residual is the unweighted F_od - G F_c; without a
    weight it is the paper's QP."""
    G, Fhat = allocation
    rho, m = 1e-6, Fhat.shape[1]
    W = np.diag([1.0, 1.0, 12.0])
    weighted = ContactForceAllocator(G, Fhat, period=1 / 128, rho=rho, solver="nnls", weight=W)
    plain = ContactForceAllocator(G, Fhat, period=1 / 128, rho=rho, solver="nnls")
    stacked = np.vstack([W @ G @ Fhat, np.sqrt(rho) * np.eye(m)])
    moved = 0.0
    for _ in range(20):
        F_od = rng.normal(size=3) * [1.0, 1.0, 0.2]
        lams = []
        for system in (weighted, plain):
            ctx = system.CreateDefaultContext()
            system.get_desired_body_wrench_input_port().FixValue(ctx, F_od)
            _discrete_step(system, ctx)
            lam = system.get_cone_coefficients_output_port().Eval(ctx)
            np.testing.assert_allclose(
                system.get_wrench_residual_output_port().Eval(ctx),
                F_od - G @ Fhat @ lam,
                atol=1e-12,
            )
            lams.append(lam)
        ref, _ = nnls(stacked, np.concatenate([W @ F_od, np.zeros(m)]))
        np.testing.assert_allclose(W @ G @ Fhat @ lams[0], W @ G @ Fhat @ ref, atol=1e-8)
        plain_ref, _ = nnls(
            np.vstack([G @ Fhat, np.sqrt(rho) * np.eye(m)]), np.concatenate([F_od, np.zeros(m)])
        )
        np.testing.assert_allclose(G @ Fhat @ lams[1], G @ Fhat @ plain_ref, atol=1e-8)
        # the weight trades force residual for torque residual: never a worse torque
        r_w, r_p = F_od - G @ Fhat @ lams[0], F_od - G @ Fhat @ lams[1]
        assert abs(r_w[2]) <= abs(r_p[2]) + 1e-9
        moved = max(moved, abs(abs(r_p[2]) - abs(r_w[2])))
    assert moved > 1e-3  # the weight acts on these wrenches
    with pytest.raises(ValueError, match="weight must be 3 x 3"):
        ContactForceAllocator(G, Fhat, period=1 / 128, rho=rho, weight=np.eye(2))


@pytest.mark.parametrize("solver", ["nnls", "clarabel"])
def test_a_filtered_weight_weighs_the_slow_torque_demand_alone(allocation, rng, solver):
    """With ``weight_filter`` tau_f the allocator's Lambda minimises

        |f_od - G_f F|^2 + |tau_od - G_tau F|^2 + (w^2 - 1) |tau_slow - G_tau F|^2
        + rho |Lambda|^2,   Lambda >= 0,

    ``tau_slow`` the torque demand low-passed over tau_f (first order, started at the
    first demand): checked tick by tick against scipy's nnls on that four-row stacked
    system, with the low-pass recomputed here. A constant demand is the unfiltered
    weight's optimum, bit for bit; a noisy one moves the robots' forces less than the
    unfiltered weight does."""
    G, Fhat = allocation
    rho, m, w, period, tau_f = 1e-6, Fhat.shape[1], 12.0, 1 / 128, 0.5
    W = np.diag([1.0, 1.0, w])
    A = G @ Fhat
    stacked = np.vstack([A, np.sqrt(w**2 - 1) * A[2:3], np.sqrt(rho) * np.eye(m)])

    def allocator(**kwargs):
        system = ContactForceAllocator(G, Fhat, period=period, rho=rho, solver=solver, **kwargs)
        return system, system.CreateDefaultContext()

    filtered, ctx = allocator(weight=W, weight_filter=tau_f)
    raw, raw_ctx = allocator(weight=W)
    share, slow = period / tau_f, None
    base = np.array([0.2, 1.5, 0.05])
    spread = {"filtered": [], "raw": []}
    for k in range(60):
        F_od = base + rng.normal(size=3) * [0.02, 0.02, 0.05]  # a noisy torque demand
        slow = F_od[2] if slow is None else slow + share * (F_od[2] - slow)
        lams = []
        for system, context in ((filtered, ctx), (raw, raw_ctx)):
            system.get_desired_body_wrench_input_port().FixValue(context, F_od)
            _discrete_step(system, context)
            lams.append(system.get_cone_coefficients_output_port().Eval(context).copy())
        rhs = np.concatenate([F_od, [np.sqrt(w**2 - 1) * slow], np.zeros(m)])
        ref, _ = nnls(stacked, rhs)
        np.testing.assert_allclose(A @ lams[0], A @ ref, atol=1e-8)
        np.testing.assert_allclose(
            filtered.get_wrench_residual_output_port().Eval(ctx), F_od - A @ lams[0], atol=1e-12
        )
        if k >= 20:
            spread["filtered"].append(A[2] @ lams[0])
            spread["raw"].append(A[2] @ lams[1])
    # the raw demand's noise reaches the allocated torque in full, the filtered one's less
    assert np.std(spread["filtered"]) < 0.5 * np.std(spread["raw"])

    constant, ctx = allocator(weight=W, weight_filter=tau_f)
    unfiltered, raw_ctx = allocator(weight=W)
    for _ in range(3):
        for system, context in ((constant, ctx), (unfiltered, raw_ctx)):
            system.get_desired_body_wrench_input_port().FixValue(context, base)
            _discrete_step(system, context)
        np.testing.assert_array_equal(
            constant.get_cone_coefficients_output_port().Eval(ctx),
            unfiltered.get_cone_coefficients_output_port().Eval(raw_ctx),
        )
    with pytest.raises(ValueError, match="weight_filter"):
        allocator(weight=W, weight_filter=-1.0)


def test_the_motion_weight_is_on_where_the_plan_holds_the_orientation():
    """``allocator_weight: auto``: the motion weight for holonomic robots whose grasp
    makes its torque from friction and whose plan holds the orientation (the default
    weight, or a larger one), the paper's QP for a plan that turns the object (the paper's
    weight 1), for a grasp whose normal forces have the lever, and for differential
    robots; the explicit choices stand."""
    from drake_push.diagram import weighs_motion
    from drake_push.planning.contact_optimizer import TRACKABLE_PLAN_RMS, evaluate_plan
    from drake_push.planning.problem import holding_orientation_weight

    held = replace(load_scenario("paper_bspline_2"), optimizer={"knots": 40})
    theta = np.array([4.742, 3.144])  # the default plan's optimum
    assert held.controller.allocator_weight == "auto" and weighs_motion(held, theta)
    holding = holding_orientation_weight(held)
    assert weighs_motion(replace(held, optimizer={"q_orientation": 2 * holding}), theta)
    assert not weighs_motion(replace(held, optimizer={"q_orientation": 0.5 * holding}), theta)
    assert not weighs_motion(replace(held, optimizer={"q_orientation": 1.0}), theta)
    # the baseline's contacts cannot hold the orientation: their plan is not trackable
    baseline = np.asarray(held.baseline_theta)
    assert evaluate_plan(held, baseline).rms_position_error() > TRACKABLE_PLAN_RMS
    assert not weighs_motion(held, baseline)
    # a caller's own evaluation of the plan (simulate's reference_plan) is used as given
    from drake_push.simulate import plan_error, reference_plan

    _, plan = reference_plan(held, baseline)
    assert plan_error(plan) == evaluate_plan(held, baseline).rms_position_error()
    assert weighs_motion(held, theta, plan_rms=0.0)
    assert not weighs_motion(held, baseline, plan_rms=0.0)  # its normals have the lever
    assert not weighs_motion(held, theta, plan_rms=2 * TRACKABLE_PLAN_RMS)
    differential = load_scenario("paper_bspline_3_differential")
    assert not weighs_motion(differential, np.asarray(differential.baseline_theta))
    assert not weighs_motion(replace(held, controller={"allocator_weight": "wrench"}), theta)
    turning = replace(
        held, optimizer={"q_orientation": 1.0}, controller={"allocator_weight": "motion"}
    )
    assert weighs_motion(turning, baseline)
    # a grasp whose normal forces have the longer lever keeps the paper's QP: robots 0 and
    # 1 of paper_bspline_3's plan (normal levers 0.19 of the reach against mu x 0.08), and
    # a schedule with one such segment; a schedule of friction-turned pairs is weighed
    rich = load_scenario("paper_bspline_3")
    rich_theta = np.array([5.238, 4.175, 3.141])
    assert not weighs_motion(rich, rich_theta, plan_rms=0.0)
    assert not weighs_motion(held, np.array([[4.742, 3.144], [5.3, 4.2]]), plan_rms=0.0)
    assert weighs_motion(held, np.array([[4.742, 3.144], [4.74, 3.15]]), plan_rms=0.0)
    # a sharp box's contacts are placed with the robots' radius (its robot centres' angles):
    # box_bspline_3's plan pushes the long side 0.27 m either side of its middle (lever
    # 0.27 m against mu x 0.2 m), a torque-rich grasp
    box = load_scenario("box_bspline_3")
    assert not weighs_motion(box, np.array([5.536, 3.895, 3.133]), plan_rms=0.0)
    assert weighs_motion(box, np.array([1.5 * np.pi, np.pi, 0.5 * np.pi]), plan_rms=0.0)  # middles


def test_the_active_set_method_from_any_start_is_the_optimum(rng):
    # nnls_from, the refinement's engine: from any x0 >= 0 (its positive entries the
    # first passive set) the same optimum as scipy's, which starts from zero
    from drake_push.systems.allocator import nnls_from

    for k in range(200):
        m, n = (9, 6) if k % 2 else (5, 4)
        A, b = rng.normal(size=(m, n)), rng.normal(size=m) * 3
        x0 = np.maximum(rng.normal(size=n), 0.0) * rng.uniform(0, 5)
        x, converged, solves = nnls_from(A, b, 200, x0)
        ref, _ = nnls(A, b)
        assert converged and solves >= 1
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * max(1.0, np.abs(ref).max()))


@pytest.mark.parametrize("solver", ["clarabel", "osqp"])
@pytest.mark.parametrize("lower", [0.0, 0.05])
def test_the_refined_program_gives_the_exact_paths_lambda(allocation, rng, solver, lower):
    # Lambda itself, not only the objective: the program's solution refined from the
    # solver's active set is the exact optimum the nnls path finds (the same
    # least-squares solve on the same set), whatever the solver's own accuracy
    G, Fhat = allocation
    A, rho = G @ Fhat, 1e-6
    qp = AllocationQP(A, rho, solver, lower_bound=lower)
    exact = AllocationQP(A, rho, "nnls", lower_bound=lower)
    for _ in range(100):
        F_od = rng.normal(size=3) * [1.0, 1.0, 0.2]
        lam, ok, status = qp.solve(F_od)
        ref, ok_ref, _ = exact.solve(F_od)
        assert ok and ok_ref and "not refined" not in status, status
        np.testing.assert_allclose(lam, ref, rtol=0, atol=1e-12)
    assert sum(qp.refinements) == 100  # every solve refined


def test_the_refinement_mends_a_wrong_active_set(allocation, rng):
    from drake_push.systems.allocator import refine_to_optimum

    G, Fhat = allocation
    A, rho = G @ Fhat, 1e-6
    stacked = np.vstack([A, np.sqrt(rho) * np.eye(6)])
    mended = 0
    for _ in range(50):
        F_od = rng.normal(size=3) * [1.0, 1.0, 0.2]
        rhs = np.concatenate([F_od, np.zeros(6)])
        ref, _ = nnls(stacked, rhs)
        wrong = np.where(ref > 0, 0.0, 0.3)  # every entry on the wrong side of its bound
        x, converged, solves = refine_to_optimum(stacked, rhs, wrong, 200)
        assert converged
        np.testing.assert_allclose(A @ x, A @ ref, atol=1e-9)
        mended += solves > 1
    assert mended == 50  # each took more than the one solve of a right active set
