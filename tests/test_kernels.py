"""The compiled per-tick kernels (drake_push.jit) against their numpy references, to 1e-12."""

import numpy as np
import pytest

from drake_push import jit
from drake_push.model.limit_surface import LimitSurface
from drake_push.systems import law_kernels as lk
from drake_push.systems.estimator import filter_step, filter_step_reference
from drake_push.systems.robot_controller import KEEP_MAX_SPEED, actuator_forces, keep_update
from drake_push.systems.wrench_controller import body_wrench, desired_body_wrench


def test_kernels_are_compiled_where_numba_is():
    if not jit.ENABLED:
        pytest.skip("numba missing or DRAKE_PUSH_JIT=0: the kernels run as plain Python")
    assert hasattr(filter_step, "signatures") and hasattr(body_wrench, "signatures")


@pytest.mark.parametrize("measured", ["finite", "nan"])
def test_filter_step_matches_numpy(rng, measured):
    for _ in range(500):
        pose = rng.normal(size=3) * [1, 1, 4]
        velocity = rng.normal(size=3) * 0.1
        z = pose + rng.normal(size=3) * [0.01, 0.01, 3.0]  # innovations past +-pi too
        if measured == "nan":
            z[rng.integers(3)] = np.nan
        gains = rng.uniform(0, 1, size=(3, 2))
        period = 1 / 128
        out, valid = filter_step(pose, velocity, z, gains, period)
        ref_pose, ref_velocity, ref_valid = filter_step_reference(pose, velocity, z, gains, period)
        assert valid == ref_valid == (measured == "finite")
        np.testing.assert_allclose(out[:3], ref_pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(out[3:], ref_velocity, rtol=0, atol=1e-12)
        # the plain-Python version of the kernel too (what runs without numba)
        out_py, _ = filter_step.py_func(pose, velocity, z, gains, period)
        np.testing.assert_allclose(out_py, out, rtol=0, atol=1e-12)


def test_body_wrench_matches_numpy(rng):
    ls = LimitSurface(0.3, 0.0072, 0.6)
    constants = (ls.max_friction_force, ls.gamma, ls.v_eps)
    for k in range(500):
        x_d, x_o = rng.normal(size=3) * [1, 1, 4], rng.normal(size=3) * [1, 1, 4]
        if k % 50 == 0:
            x_o[2] = x_d[2] - np.pi  # the wrap's edge: +pi, as wrap_angle gives
        v_d, v_o = rng.normal(size=3) * 0.1, rng.normal(size=3) * 0.1
        kp, kd = rng.normal(size=(3, 3)) * 10, rng.normal(size=(3, 3))
        got = body_wrench(x_d, v_d, x_o, v_o, kp, kd, *constants)
        want = desired_body_wrench(x_d, v_d, x_o, v_o, kp, kd, ls)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
        got_py = body_wrench.py_func(x_d, v_d, x_o, v_o, kp, kd, *constants)
        np.testing.assert_allclose(got_py, want, rtol=0, atol=1e-12)


def test_nnls_kernel_matches_scipy(rng):
    from scipy.optimize import nnls

    from drake_push.systems.allocator import nnls_kernel

    for k in range(300):
        m, n = (9, 6) if k % 2 else (5, 4)
        A = rng.normal(size=(m, n))
        b = rng.normal(size=m) * 3
        x, converged = nnls_kernel(A, b, 200)
        ref, _ = nnls(A, b)
        assert converged
        np.testing.assert_allclose(x, ref, rtol=0, atol=1e-12 * max(1.0, np.abs(ref).max()))
    _, converged = nnls_kernel(rng.normal(size=(9, 6)), np.ones(9), 0)
    assert not converged  # the iteration limit: a failed solve, not an exception


@pytest.mark.parametrize("lower_bound", [0.0, 0.1])
def test_compiled_allocation_matches_scipy_nnls(rng, lower_bound):
    from drake_push.model.friction_cone import friction_cone_matrix
    from drake_push.model.grasp import grasp_matrix
    from drake_push.model.shapes import Ellipse
    from drake_push.systems.allocator import AllocationQP

    for theta in ([5.2705, 4.359, 3.1849], [4.0, 1.2], [0.1, 1.6, 3.2, 4.7]):
        geo = Ellipse(0.5, 0.2).contact(np.array(theta), 0.05)
        A = grasp_matrix(geo) @ friction_cone_matrix(0.2, len(theta))
        qp = AllocationQP(A, 1e-6, "nnls", lower_bound=lower_bound)
        for F_od in rng.normal(size=(500, 3)) * [3.0, 3.0, 1.0]:
            lam, ok, _ = qp.solve(F_od)
            ref, ok_ref, _ = qp.solve_reference(F_od)
            assert ok and ok_ref
            np.testing.assert_allclose(lam, ref, rtol=0, atol=1e-12 * max(1.0, ref.max()))


def test_wheel_drive_step_matches_numpy(rng):
    from drake_push.sim.wheels import WheelDrive, drive_step, project_anchors

    drive = WheelDrive(3, time_step=1 / 128, wheel_radius=0.0205, axle_length=0.053)
    for k in range(300):
        wheels = rng.normal(size=6) * 5
        states = rng.normal(size=18)
        anchors = states.reshape(3, 6)[:, :2].ravel() + rng.normal(size=6) * 1e-3
        if k % 3 == 0:
            anchors[2 * (k % 9 // 3) : 2 * (k % 9 // 3) + 2] = np.nan  # none yet
        x = states.reshape(3, 6)
        ref_anchors = project_anchors(anchors, x[:, :2], x[:, 2])
        ref = drive.desired_states(wheels.reshape(3, 2), x, ref_anchors)
        desired, projected = drive_step(wheels, states, anchors, 1 / 128, 0.0205, 0.053)
        np.testing.assert_allclose(projected, ref_anchors.ravel(), rtol=0, atol=1e-12)
        np.testing.assert_allclose(desired, ref.ravel(), rtol=0, atol=1e-12)


def test_kernel_without_a_writable_cache_compiles_in_process(monkeypatch):
    if not jit.ENABLED:
        pytest.skip("numba missing or DRAKE_PUSH_JIT=0")
    njit = jit.numba.njit

    def no_cache_location(*args, cache=False, **kwargs):
        if cache:  # what numba raises where no cache directory is writable
            raise RuntimeError("cannot cache function: no locator available")
        return njit(*args, **kwargs)

    monkeypatch.setattr(jit.numba, "njit", no_cache_location)

    def twice(x):
        return 2.0 * x

    compiled = jit.kernel(twice)
    assert compiled(1.5) == 3.0 and compiled.py_func is twice


def test_task_player_table_gives_the_same_numbers(rng):
    from drake_push.systems.trajectory_source import TaskPlayer
    from drake_push.tasks import bspline_task

    task = bspline_task([[0, 0], [0, 0.3], [0.3, 0.6], [0.6, 0.6]], 4, 10.0)
    period = 1 / 128
    table, plain = TaskPlayer(task, period=period), TaskPlayer(task)
    contexts = table.CreateDefaultContext(), plain.CreateDefaultContext()
    for start in (np.inf, 2.0, 2.0 + 3 * period):
        for t in [*(k * period for k in range(0, 1800, 7)), 5.001, 30.0]:
            values = []
            for system, context in zip((table, plain), contexts, strict=True):
                system.get_task_start_time_input_port().FixValue(context, [start])
                context.SetTime(t)
                values.append(system.get_desired_state_output_port().Eval(context))
            np.testing.assert_array_equal(values[0], values[1])  # bit for bit


def _both(kernel_func, reference, *args):
    """The kernel, its plain-Python body and the numpy reference on the same arguments."""
    got = kernel_func(*args)
    return got, kernel_func.py_func(*args), reference(*args)


def _close(a, b):
    a, b = np.atleast_1d(a), np.atleast_1d(b)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(a[~np.isnan(a)], b[~np.isnan(b)], rtol=0, atol=1e-12)


def test_ellipse_frames_match_the_generic_contact_geometry(rng):
    from drake_push.model.shapes import ContactGeometry, Ellipse

    for _ in range(300):
        shape = Ellipse(*rng.uniform(0.05, 1.0, size=2))
        theta, radius = rng.uniform(-7.0, 7.0, size=rng.integers(1, 6)), rng.uniform(0, 0.1)
        got, want = shape.contact(theta, radius), ContactGeometry.of(shape, theta, radius)
        for field in ("p_BC", "dp_BC", "t", "z", "dt", "dz", "p_BR", "dp_BR"):
            _close(getattr(got, field), getattr(want, field))
    # any shape of angles, a scalar too
    assert shape.contact(0.3, 0.01).p_BC.shape == (2,)
    assert shape.contact(np.zeros((2, 3)), 0.01).dz.shape == (2, 3, 2)


def test_ellipse_nearest_places_match_the_generic_path(rng):
    from drake_push.model.shapes import Ellipse, nearest_places, nearest_places_reference

    for _ in range(300):
        shape = Ellipse(*rng.uniform(0.05, 1.0, size=2))
        k, radius = int(rng.integers(1, 6)), rng.uniform(0, 0.1)
        theta = rng.uniform(-7.0, 7.0, size=k)
        near = shape.contact(theta + rng.normal(0, 0.1, size=k), radius).p_BR
        q = near + rng.normal(0, 0.005, size=(k, 2))
        limit = rng.uniform(0.001, 0.1)
        got = nearest_places(shape, theta, q, radius, limit)
        _close(got, nearest_places_reference(shape, theta, q, radius, limit))
        assert np.all(
            np.abs(got - theta) <= limit / np.hypot(*shape.contact(theta, radius).dp_BR.T) + 1e-12
        )


def test_contact_geometry_is_remembered_read_only():
    from drake_push.model.polygon import rectangle
    from drake_push.model.shapes import CONTACT_MEMO, CONTACT_MEMO_ANGLES, Ellipse

    for shape in (Ellipse(0.5, 0.2), rectangle(0.6, 0.4)):
        theta = np.array([0.1, 2.0])
        first = shape.contact(theta, 0.05)
        theta[0] = 1.0  # the caller's array changes: the memo kept its own copy
        assert shape.contact([0.1, 2.0], 0.05) is first
        assert shape.contact([0.1, 2.0], 0.04) is not first  # another radius
        with pytest.raises(ValueError, match="read-only"):
            first.p_BR[0, 0] = 0.0
        for k in range(CONTACT_MEMO):  # the oldest answer is forgotten
            shape.contact([0.2 + k, 1.0], 0.05)
        again = shape.contact([0.1, 2.0], 0.05)
        assert again is not first
        np.testing.assert_array_equal(again.p_BR, first.p_BR)
        # many angles (an outline, a plan's knots) are computed afresh, read-only too
        many = np.linspace(0.0, 6.0, CONTACT_MEMO_ANGLES + 1)
        big = shape.contact(many, 0.05)
        assert shape.contact(many, 0.05) is not big and not big.t.flags.writeable


def test_grasp_columns_match_the_blocks(rng):
    from drake_push.model.grasp import grasp_blocks, grasp_matrix
    from drake_push.model.shapes import Ellipse

    for _ in range(200):
        geo = Ellipse(0.5, 0.2).contact(rng.uniform(0, 2 * np.pi, size=rng.integers(1, 6)), 0.05)
        _close(grasp_matrix(geo), np.concatenate(list(grasp_blocks(geo)), axis=1))
    with pytest.raises(ValueError, match="1-D"):
        grasp_matrix(Ellipse(0.5, 0.2).contact(0.3, 0.05))


def test_wheel_commands_match_the_numpy_wheels(rng):
    from drake_push.systems.differential_drive import (
        TURN_GAIN,
        FeedbackLinearization,
        wheel_commands,
    )

    fl = FeedbackLinearization(
        3, control_point=0.03, wheel_radius=0.0205, axle_length=0.053, max_wheel_speed=6.0
    )
    for k in range(300):
        u = rng.normal(size=6) * 0.1 * (10 if k % 4 == 0 else 1)  # some saturate
        phi = rng.uniform(-4, 4, size=3)
        phi_star = np.where(rng.uniform(size=3) < 0.5, np.nan, rng.uniform(-4, 4, size=3))
        if k == 0:
            phi_star = phi - np.pi  # the wrap's edge
        args = (u, phi, phi_star, 0.03, 0.0205, 0.053, 6.0, TURN_GAIN)
        want = fl.wheels(u.reshape(3, 2), phi, phi_star).ravel()
        _close(wheel_commands(*args), want)
        _close(wheel_commands.py_func(*args), want)


def test_law_kernels_match_numpy(rng):
    from drake_push.systems import law_kernels as lk

    for k in range(500):
        n = int(rng.integers(1, 5))
        h = rng.normal(size=(n, 2))
        h /= np.hypot(h[:, :1], h[:, 1:])
        v_c = rng.normal(size=(n, 2)) * (0.05 if k % 5 else 1e-3)
        if k % 7 == 0:
            v_c[0] = [h[0, 1], -h[0, 0]]  # straight across: forward = 0
        for got in _both(
            lk.heading_servo_kernel, lk.heading_servo_reference, h, v_c, 0.1, 0.03, 20, 0.01
        )[:2]:
            _close(got, lk.heading_servo_reference(h, v_c, 0.1, 0.03, 20, 0.01))

        velocity, task, pose = (
            rng.normal(size=3) * 0.05,
            rng.normal(size=3) * 0.02,
            rng.normal(size=3),
        )
        p_BR = rng.normal(size=(n, 2)) * 0.5
        ref = lk.place_motion_reference(velocity, task, pose, p_BR, 0.01)
        for got in _both(
            lk.place_motion_kernel, lk.place_motion_reference, velocity, task, pose, p_BR, 0.01
        )[:2]:
            _close(got[0], ref[0])
            _close(got[1], ref[1])

        angles, speed = rng.uniform(0, 6, size=n), rng.uniform(0.1, 0.6, size=n)
        previous = np.where(rng.uniform(size=n) < 0.2, np.nan, rng.uniform(-4, 4, size=n))
        directions = np.where(rng.uniform(size=n) < 0.2, np.nan, rng.uniform(-4, 4, size=n))
        max_turn = np.where(rng.uniform(size=n) < 0.5, np.inf, rng.uniform(0, 0.05, size=n))
        args = (angles, previous, directions, speed, 0.037, max_turn)
        ref = lk.roll_reference(*args)
        for got in _both(lk.roll_kernel, lk.roll_reference, *args)[:2]:
            _close(got[0], ref[0])
            _close(got[1], ref[1])

        p = rng.normal(size=(n, 2)) * 0.05  # close enough that some pairs overlap
        u = rng.normal(size=(n, 2)) * (0.3 if k % 3 == 0 else 0.05)
        for distance in (0.0, 0.08):
            ref = lk.separate_and_saturate_reference(p, u, distance, 10.0, 0.13)
            for got in _both(
                lk.separate_and_saturate_kernel,
                lk.separate_and_saturate_reference,
                p,
                u,
                distance,
                10.0,
                0.13,
            )[:2]:
                _close(got[0], ref[0])
                _close(got[1], ref[1])


def test_twist_contact_kernel_matches_numpy(rng):
    from drake_push.systems import law_kernels as lk

    constants = np.array([0.03, 0.5, 2.0, 0.1, np.tan(0.17), 20.0, 0.01, 0.002])
    for k in range(500):
        n = int(rng.integers(1, 5))
        h = rng.normal(size=(n, 2))
        h /= np.hypot(h[:, :1], h[:, 1:])
        normals = rng.normal(size=(n, 2))
        normals /= np.hypot(normals[:, :1], normals[:, 1:])
        tangents = normals @ np.array([[0.0, -1.0], [1.0, 0.0]])
        args = (
            rng.normal(size=(n, 2)) * 0.05,  # u
            rng.normal(size=(n, 2)) * 0.02,  # pressing
            rng.normal(size=(n, 2)) * (0.05 if k % 5 else 1e-3),  # v_B
            h,
            rng.normal(size=(n, 2)),  # target
            rng.normal(size=(n, 2)),  # p
            rng.normal(size=(n, 2)) * 0.01 * (k % 2),  # shared
            tangents,
            normals,
            rng.uniform(size=n) < 0.7,  # near
            rng.normal(size=(n, 2)),  # f
            rng.uniform(0, 0.05, size=n) * (k % 3 > 0),  # keep
            rng.normal(size=n) * 0.01,  # normal
            float(rng.normal() * 0.1),
            constants,
        )
        ref = lk.twist_contact_reference(*args)
        for got in _both(lk.twist_contact_kernel, lk.twist_contact_reference, *args)[:2]:
            _close(got[0], ref[0])
            _close(got[1], ref[1])


def test_loss_update_matches_numpy(rng):
    from drake_push.systems.robot_loss import loss_update, loss_update_reference

    for k in range(500):
        n = int(rng.integers(1, 5))
        expected = rng.normal(size=2 * n) * (0.02 if k % 2 else 0.005)
        velocities = rng.normal(size=2 * n) * (0.003 if k % 3 else 0.02)
        if k % 4 == 0:
            velocities[:2] = 0.6 * expected[:2]  # one robot follows
        working = rng.uniform(size=n) < 0.8
        suspect = rng.uniform(0, 0.5, size=n)
        kwargs = dict(dt=1 / 128, loss_time=0.5)
        timer, lost = loss_update(suspect, expected, velocities, working, **kwargs)
        ref_timer, ref_lost = loss_update_reference(
            suspect, expected, velocities, working, **kwargs
        )
        _close(timer, ref_timer)
        np.testing.assert_array_equal(lost, ref_lost)


def test_command_wheel_motion_matches_numpy(rng):
    from drake_push.systems.differential_drive import command_wheel_motion, linearise, wheel_motion

    for _ in range(300):
        u, phi = rng.normal(size=6) * 0.1, rng.uniform(-4, 4, size=3)
        v, omega = linearise(u, phi, 0.03)
        want = wheel_motion(v, omega, axle_length=0.053).ravel()
        _close(command_wheel_motion(u, phi, 0.03, 0.053), want)
        _close(command_wheel_motion.py_func(u, phi, 0.03, 0.053), want)


def test_shared_frames_kernel_matches_numpy(rng):
    from drake_push.model.shapes import Ellipse
    from drake_push.systems import law_kernels as lk

    shape = Ellipse(0.5, 0.2)
    for k in range(500):
        n = int(rng.integers(1, 5))
        geo = shape.contact(rng.uniform(0, 2 * np.pi, size=n), 0.05)
        pose = rng.normal(size=3)
        c, s = np.cos(pose[2]), np.sin(pose[2])
        targets = pose[:2] + geo.p_BR @ np.array([[c, -s], [s, c]]).T
        # robots near their places, some all slid the same way round (a shared slide)
        p = targets + rng.normal(size=(n, 2)) * 0.01 + (k % 2) * 0.02 * geo.t
        args = (p, pose, geo.p_BR, geo.n, geo.t, 0.03)
        ref = lk.shared_frames_reference(*args)
        for got in _both(lk.shared_frames_kernel, lk.shared_frames_reference, *args)[:2]:
            for a, b in zip(got, ref, strict=True):
                _close(a, b)
        # the slide is shared_slide's rule
        along = np.sum((p - targets) * (geo.t @ np.array([[c, -s], [s, c]]).T), axis=1)
        slide = lk.shared_slide(along, 0.03)
        _close(ref[4], slide * (geo.t @ np.array([[c, -s], [s, c]]).T))


@pytest.mark.parametrize("scale", [0.1, 10.0])  # the caps idle, then binding
def test_twist_feedforward_kernel_matches_numpy(rng, scale):
    from drake_push.systems import law_kernels as lk
    from drake_push.systems.robot_controller import (
        TWIST_CORRECTION_RATE,
        TWIST_CORRECTION_SPEED,
        twist_feedforward,
    )

    caps = (TWIST_CORRECTION_SPEED, TWIST_CORRECTION_RATE)

    def twist_feedforward_reference(*args):
        return lk.twist_feedforward_reference(*args, *caps)

    for n in (2, 3, 4):
        angle = rng.uniform(0, 2 * np.pi, n)
        n_W = np.stack([np.cos(angle), np.sin(angle)], 1)
        t_W = np.stack([-n_W[:, 1], n_W[:, 0]], 1)
        task = rng.normal(0, 0.05, 3)
        twist = task + scale * rng.normal(0, 0.01, 3)
        args = (task, twist, rng.normal(0, 0.3, (n, 2)), n_W, t_W, rng.normal(0.5, 0.5, n))
        np.testing.assert_allclose(
            twist_feedforward(*args), twist_feedforward_reference(*args), rtol=0, atol=1e-12
        )
    none = (task, twist, args[2], n_W, t_W, np.zeros(n))  # no force: the normal part only
    np.testing.assert_allclose(
        twist_feedforward(*none), twist_feedforward_reference(*none), rtol=0, atol=1e-12
    )


def test_commanded_twist_and_plan_frames_match_numpy(rng):
    for _ in range(50):
        velocity, desired, pose = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        desired[2] = pose[2] + rng.uniform(-9, 9)  # errors past +-pi wrap
        gains = rng.uniform(0, 2, size=3)
        args = (velocity, desired, pose, gains)
        ref = lk.commanded_twist_reference(*args)
        for got in _both(lk.commanded_twist_kernel, lk.commanded_twist_reference, *args)[:2]:
            _close(got, ref)
        n = int(rng.integers(1, 5))
        frames = (rng.normal(size=(n, 2)), pose, *rng.normal(size=(3, n, 2)))
        ref = lk.plan_frames_reference(*frames)
        for got in _both(lk.plan_frames_kernel, lk.plan_frames_reference, *frames)[:2]:
            for a, b in zip(got, ref, strict=True):
                _close(a, b)
    # the wrap: an error of exactly -pi is taken as +pi, as wrap_angle does
    got = lk.commanded_twist_kernel(np.zeros(3), np.array([0, 0, -np.pi]), np.zeros(3), np.ones(3))
    assert got[2] == np.pi


@pytest.mark.parametrize("follow", [False, True])
@pytest.mark.parametrize("feedforward", ["task", "twist"])
def test_the_compiled_centre_law_gives_the_numpy_commands(rng, feedforward, follow):
    """Law "centre" (holonomic robots) through its kernels against the class's own numpy
    path (``RobotController.numpy_reference``), on random robots near and off their
    places, with and without the keeper, before and during the push, with the plan's
    places and with places that follow slid robots; robots packed close enough to be
    pushed apart and commands fast enough to saturate."""
    from drake_push.model.shapes import Ellipse
    from drake_push.systems.robot_controller import PHASE_APPROACH, PHASE_PUSH, RobotController

    shape = Ellipse(0.5, 0.2)
    for trial in range(40):
        n = int(rng.integers(1, 5))
        theta = np.sort(rng.uniform(0, 2 * np.pi, n))
        contacts = shape.contact(theta, 0.05)
        kw = dict(
            period=1 / 128,
            kp=0.5,
            kv=0.02,
            max_speed=float(rng.choice([0.05, 10.0])),
            standoff=0.1,
            separation=0.01,
            keep_rate=float(rng.choice([0.0, 2.0])),
            keep_force=0.1,
            feedforward=feedforward,
            object_shape=shape if follow else None,
            follow=follow,
        )
        pose = rng.normal(size=3) * [0.2, 0.2, 1.0]
        target = (
            pose[:2]
            + contacts.p_BR
            @ np.array([[np.cos(pose[2]), -np.sin(pose[2])], [np.sin(pose[2]), np.cos(pose[2])]]).T
        )
        spread = rng.choice([0.003, 0.05])  # within the ray gate, or off it
        positions = (target + rng.normal(size=(n, 2)) * spread).ravel()
        task = rng.normal(size=3) * [0.05, 0.05, 0.1]
        twist = task + rng.normal(size=3) * 0.02
        forces = np.abs(rng.normal(size=2 * n))
        keep = np.abs(rng.normal(size=n)) * 0.01
        phase = PHASE_PUSH if trial % 4 else PHASE_APPROACH
        outputs = []
        for reference in (False, True):
            c = RobotController(contacts, **kw)
            c.numpy_reference = reference
            g = c._geometry(positions, pose, phase >= PHASE_PUSH)
            if follow and phase >= PHASE_PUSH:
                g = c._followed(g, pose)[0]
            ff = task if feedforward == "twist" else None
            outputs.append((g, c._commands_and_pressing(g, twist, forces, phase, keep, None, ff)))
        (g, (u, pressing)), (g_ref, (u_ref, pressing_ref)) = outputs
        for a, b in zip(g, g_ref, strict=True):
            _close(a, b)
        _close(u, u_ref)
        _close(pressing, pressing_ref)
        commands, velocities = rng.normal(size=2 * n) * 0.05, rng.normal(size=2 * n) * 0.05
        active = rng.random(n) < 0.7
        want = keep_update(
            keep,
            -np.sum(actuator_forces(commands, velocities, 50.0) * g.n_W, axis=1),
            0.1,
            rate=2.0,
            damping=50.0,
            dt=1 / 128,
            active=active,
        )
        constants = np.array([2.0, 50.0, 1 / 128, KEEP_MAX_SPEED])
        args = (keep, commands, velocities, g.n_W, active, 0.1, constants)
        for got in (lk.keep_kernel(*args), lk.keep_kernel.py_func(*args)):
            _close(got, want)


@pytest.mark.parametrize("places", ["shared", "rolling"])
def test_the_compiled_twist_law_gives_the_numpy_commands(rng, places):
    """Law "twist" (differential robots) through its kernel against the class's own numpy
    path (``RobotController.numpy_reference``): random robots at and off their (rolled)
    places with random headings, with and without the keeper and the lean, before and
    during the push,
    with a shared slide (robots all along the object the same way) and without."""
    from drake_push.systems.robot_controller import PHASE_APPROACH, PHASE_PUSH

    from .conftest import differential_controller

    for trial in range(40):
        n = int(rng.integers(2, 5))
        theta = np.sort(rng.uniform(0, 2 * np.pi, n))
        pose = rng.normal(size=3) * [0.2, 0.2, 1.0]
        rolled = theta + rng.normal(size=n) * 0.05 if places == "rolling" else None
        phase = PHASE_PUSH if trial % 4 else PHASE_APPROACH
        velocity = rng.normal(size=3) * [0.05, 0.05, 0.1]
        forces = np.abs(rng.normal(size=2 * n))
        keep = np.abs(rng.normal(size=n)) * 0.01 if trial % 3 else None
        headings = rng.uniform(-np.pi, np.pi, n)
        lean = rng.normal(size=(n, 2)) * 0.003 if trial % 2 else None  # systems/lean.py
        spread = rng.choice([0.002, 0.05])
        slide = rng.choice([0.0, 0.004])
        outputs = []
        for reference in (False, True):
            c, contacts = differential_controller("twist", theta, places=places)
            c._separation = 0.01
            c.numpy_reference = reference
            at = contacts.p_BR if rolled is None else c._object_shape.contact(rolled, 0.05).p_BR
            t_B = contacts.t if rolled is None else c._object_shape.contact(rolled, 0.05).t
            R = np.array([[np.cos(pose[2]), -np.sin(pose[2])], [np.sin(pose[2]), np.cos(pose[2])]])
            if outputs:
                positions = outputs[0][0]
            else:
                positions = (pose[:2] + (at + slide * t_B) @ R.T).ravel()
                positions = positions + rng.normal(size=2 * n) * spread
            g = c._geometry(positions, pose, phase >= PHASE_PUSH, velocity, rolled)
            got = c._commands_and_pressing(g, velocity, forces, phase, keep, headings, None, lean)
            outputs.append((positions, got))
        (_, (u, pressing)), (_, (u_ref, pressing_ref)) = outputs
        _close(u, u_ref)
        _close(pressing, pressing_ref)


def test_wheel_odometry_kernel_matches_numpy(rng):
    from drake_push.systems.differential_drive import WheelOdometry, odometry_kernel

    odometry = WheelOdometry(3, axle_length=0.053)
    for _ in range(20):
        states = rng.normal(size=18)
        want = odometry.odometry(states)
        for got in (odometry_kernel(states, 0.053), odometry_kernel.py_func(states, 0.053)):
            _close(got, want)
