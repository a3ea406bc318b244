"""Differential robots re-positioning (SPEC 11-12): the turn-move-turn plan against
the path it follows, the unicycle tracking law, the linearised point's odometry, where
the robots are along the object, the supervisor's resume, and the closed loop losing a
differential robot."""

import numpy as np
import pytest

from drake_push.model.dynamics import wrap_angle
from drake_push.model.shapes import Ellipse
from drake_push.planning.replan import free_arcs
from drake_push.planning.repositioning import RepositioningPath, present_angles
from drake_push.planning.unicycle import UnicycleRepositioning, within_speed
from drake_push.systems.differential_drive import (
    TRACK_ALIGN,
    TRACK_GAIN,
    TRACK_LATERAL_GAIN,
    WheelOdometry,
    linearise,
    park_unicycle,
    point_velocity,
    track_unicycle,
    wheel_motion,
    wheel_speeds,
)
from drake_push.systems.robot_controller import (
    PHASE_PUSH,
    PHASE_REPOSITION,
    start_headings,
)
from drake_push.systems.supervisor import PhaseSupervisor

SHAPE = Ellipse(0.5, 0.2)
R = 0.05
RATE = 2.0  # turn rate [rad/s]


def _heading(v):
    return np.arctan2(v[..., 1], v[..., 0])


def _plan(start, end, offsets, speed=0.08):
    start, end = np.asarray(start), np.asarray(end)
    path = RepositioningPath(SHAPE, R, start, end, standoff=0.03, speed=speed)
    inward = _heading(-SHAPE.contact(start, R).n)
    return path, UnicycleRepositioning(path, inward + np.asarray(offsets), RATE)


def _sample(plan, dt=2e-3):
    times = np.arange(0.0, plan.duration + 0.5, dt)
    refs = [plan.reference(t) for t in times]
    return times, refs


# -- the plan ----------------------------------------------------------------------------
@pytest.mark.parametrize(
    "start, end, offsets",
    [
        ([5.2, 4.2, 3.1], [5.0, 4.5, 3.2], [0.3, -0.4, 0.2]),  # together
        pytest.param(  # one after the other (13 s of plan)
            [5.837, 5.601], [3.538, 3.248], [0.3, -2.0], marks=pytest.mark.slow
        ),
    ],
)
def test_the_unicycle_plan_turns_on_the_spot_and_moves_along_its_heading(start, end, offsets):
    path, plan = _plan(start, end, offsets)
    n = len(start)
    # the turns at the corners: to the normal (the shorter way: backing off, or forwards
    # for the robot turned 2 rad away), then quarter turns onto and off the offset curve
    inward = _heading(-SHAPE.contact(np.asarray(start), R).n)
    phi0 = inward + np.asarray(offsets)
    want0 = np.where(
        np.abs(offsets) <= np.pi / 2, -np.asarray(offsets), np.pi - np.asarray(offsets)
    )
    np.testing.assert_allclose(plan.turns[:, 0], wrap_angle(want0), atol=1e-9)
    np.testing.assert_allclose(np.abs(plan.turns[:, 1:]), np.pi / 2, atol=1e-9)
    # the path's clock stands still for the longest turn at every corner
    assert plan.turn_time == pytest.approx(
        (np.abs(plan.turns).max(axis=0).sum() if not path.sequential else np.abs(plan.turns).sum())
        / RATE
    )
    assert plan.duration == pytest.approx(path.duration + plan.turn_time)
    times, refs = _sample(plan)
    p = np.array([r.p for r in refs])
    phi = np.array([r.phi for r in refs])
    v = np.array([r.v for r in refs])
    omega = np.array([r.omega for r in refs])
    # ends: from the start places at the given headings, to the new places facing them
    np.testing.assert_allclose(p[0], SHAPE.contact(np.asarray(start), R).p_BR, atol=1e-12)
    np.testing.assert_allclose(wrap_angle(phi[0] - phi0), 0.0, atol=1e-12)
    np.testing.assert_allclose(p[-1], SHAPE.contact(np.asarray(end), R).p_BR, atol=1e-12)
    inward_end = _heading(-SHAPE.contact(np.asarray(end), R).n)
    np.testing.assert_allclose(wrap_angle(phi[-1] - inward_end), 0.0, atol=1e-9)
    assert refs[-1].done.all() and not refs[0].done.any()
    # the places are the path's, in the same order: the same clearance
    d = np.linalg.norm(p[:, :, None] - p[:, None], axis=3) + np.eye(n) * 1.0
    assert d.min() - 2 * R == pytest.approx(path.clearance, abs=2e-3)
    # a robot turning has its centre still; a moving one moves along its heading
    dp = np.diff(p, axis=0) / np.diff(times)[:, None, None]
    h = np.stack([np.cos(phi[:-1]), np.sin(phi[:-1])], axis=2)
    across = dp[..., 0] * h[..., 1] - dp[..., 1] * h[..., 0]
    assert np.abs(across).max() < 2e-3  # [m/s]: the central differences at the corners
    assert np.median(np.abs(across)) < 1e-9
    turning = (np.abs(omega[:-1]) == RATE) & (np.abs(omega[1:]) == RATE)
    assert turning.any() and np.all(np.linalg.norm(dp[turning], axis=-1) < 1e-12)
    assert np.all(v[:-1][turning] == 0.0)
    # one robot at a time when they move one after the other
    if path.sequential:
        active = (np.linalg.norm(dp, axis=2) > 1e-9) | (np.abs(omega[:-1]) > 0)
        assert active.sum(axis=1).max() == 1
    # its (v, omega) are the rates of its place and heading (but for the steps in which a
    # turn ends or a stage changes: a few per robot and corner)
    along = np.sum(dp * h, axis=2)
    rate = wrap_angle(np.diff(phi, axis=0)) / np.diff(times)[:, None]
    mid_v, mid_w = 0.5 * (v[:-1] + v[1:]), 0.5 * (omega[:-1] + omega[1:])
    assert np.mean(np.abs(along - mid_v) > 1e-4) < 0.01
    assert np.mean(np.abs(rate - mid_w) > 1e-3) < 0.01


def test_the_unicycle_plan_ignores_lost_robots_and_maps_the_path_time():
    path, plan = _plan([5.2, 4.2, 3.1], [0.0, 4.5, 3.2], [0.3, -0.4, 0.2])
    lost = UnicycleRepositioning(path, np.array([np.nan, *plan.headings[1:]]), RATE)
    assert np.all(lost.turns[0] == 0.0)  # not waited for
    assert lost.turn_time <= plan.turn_time
    out = path.durations[0]
    first = np.abs(plan.turns[:, 0]).max() / RATE
    # the path's clock stands still during the first turn, then runs
    assert plan.path_time(0.5 * first) == (0.0, 0)
    tau, corner = plan.path_time(first + 0.5 * out)
    assert corner is None and tau == pytest.approx(0.5 * out)
    np.testing.assert_allclose(
        plan.angles_and_offsets(first + 0.5 * out)[1], path.angles_and_offsets(0.5 * out)[1]
    )
    with pytest.raises(ValueError, match="turn_rate"):
        UnicycleRepositioning(path, plan.headings, 0.0)


def test_a_path_faster_than_the_robots_is_slowed_keeping_its_places():
    # robot 1 round the bottom's flat side: twice the mean speed at its peak
    start, end = np.array([5.0, 4.5]), np.array([5.62488772, 3.32356397])
    path = RepositioningPath(SHAPE, R, start, end, standoff=0.03, speed=0.08)

    def peak(p):
        times = np.linspace(0.0, p.duration, 400)
        return max(np.linalg.norm(p.velocities(t), axis=1).max() for t in times)

    assert peak(path) > 0.13
    slow = within_speed(path, 0.0975)
    assert peak(slow) <= 0.0975 * 1.01  # sampled
    scale = slow.duration / path.duration
    for f in (0.1, 0.5, 0.9):
        np.testing.assert_allclose(slow.targets(f * slow.duration), path.targets(f * path.duration))
    assert scale == pytest.approx(peak(path) / peak(slow), rel=0.02)
    assert within_speed(path, 1.0) is path


# -- tracking ----------------------------------------------------------------------------
def test_unicycle_tracking_law_closed_forms():
    phi = np.array([0.3, -2.0])
    p = np.array([[0.1, 0.2], [-0.3, 0.05]])
    v_ref, w_ref = np.array([0.05, -0.04]), np.array([0.2, -0.1])
    v, w = track_unicycle(p, phi, p, phi, v_ref, w_ref)  # on the reference: feed-forward
    np.testing.assert_allclose(v, v_ref, atol=1e-15)
    np.testing.assert_allclose(w, w_ref, atol=1e-15)
    h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    h_perp = np.stack([-h[:, 1], h[:, 0]], axis=1)
    v, w = track_unicycle(p, phi, p + 0.01 * h, phi, v_ref, w_ref)  # ahead: speed up
    np.testing.assert_allclose(v, v_ref + TRACK_GAIN * 0.01)
    v, w = track_unicycle(p, phi, p + 0.002 * h_perp, phi, v_ref, w_ref)  # to the left
    np.testing.assert_allclose(w, w_ref + TRACK_LATERAL_GAIN * v_ref * 0.002)
    # driving backwards (robot 1) the left reference is reached by turning clockwise
    assert w[1] < w_ref[1]
    v, w = track_unicycle(p, phi, p, phi + 0.2, np.zeros(2), np.zeros(2))  # turn on the spot
    np.testing.assert_allclose(v, 0.0, atol=1e-15)
    np.testing.assert_allclose(w, TRACK_GAIN * np.sin(0.2))
    # a robot turned off the reference's heading moves slower, and not at all past
    # TRACK_ALIGN: it would go sideways of the path (into a neighbour)
    for e in (0.5 * TRACK_ALIGN, TRACK_ALIGN, 2.0 * TRACK_ALIGN):
        v, w = track_unicycle(p, phi, p, phi + e, v_ref, w_ref)
        np.testing.assert_allclose(
            v, v_ref * np.cos(e) * max(1.0 - e / TRACK_ALIGN, 0.0), atol=1e-15
        )
        np.testing.assert_allclose(w, w_ref + TRACK_GAIN * np.sin(e))


def test_a_kinematic_unicycle_tracking_the_plan_from_off_it_converges():
    path, plan = _plan([5.2, 4.2, 3.1], [5.0, 4.5, 3.2], [0.3, -0.4, 0.2])
    d, dt = 0.01, 2e-3
    ref = plan.reference(0.0)
    p = ref.p + np.array([0.002, -0.002])  # 2.8 mm off
    phi = plan.headings + 0.1
    errors = []
    for k in range(int((plan.duration + 1.0) / dt)):
        r = plan.reference(k * dt)
        errors.append(np.linalg.norm(p - r.p, axis=1))
        v, w = track_unicycle(p, phi, r.p, r.phi, r.v, r.omega)
        v, w = linearise(point_velocity(v, w, phi, d), phi, d)  # through the point ahead
        p = p + dt * v[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        phi = phi + dt * w
    errors = np.array(errors)
    assert errors.max() <= errors[0].max() + 1e-12  # it never strays further
    halfway = int(0.5 * plan.duration / dt)
    assert errors[halfway:].max() < 0.5 * errors[0].max()
    # at rest its error across the heading stays (0.2 mm): the approach law's, in the loop
    end = SHAPE.contact(path.end, R).p_BR
    assert np.linalg.norm(p - end, axis=1).max() < 5e-4
    assert np.abs(wrap_angle(phi - plan.reference(plan.duration).phi)).max() < 1e-3


def _park(law, p, phi, target, seconds, d=0.01, dt=2e-3):
    """Distances from ``target`` of a kinematic unicycle under ``law`` (through the
    linearised point, as in the loop), every ``dt`` for ``seconds``."""
    distances = []
    for _ in range(int(seconds / dt)):
        distances.append(np.linalg.norm(p - target, axis=1))
        v, w = linearise(law(p, phi), phi, d)
        p = p + dt * v[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)
        phi = phi + dt * w
    return np.array(distances)


def test_parking_closes_a_sideways_error_that_linearisation_creeps_over():
    """A robot 3 mm beside its target (square to it, forwards and backwards) is within 1
    mm after 3 s under ``park_unicycle`` (gain 1 1/s: it turns to the line and drives), and
    within 0.2 mm after 10 s; under the approach law through the linearised point, ``u = 1
    1/s (target - p)``, it is still more than 1 mm off after 30 s (the sideways error
    decays only as ``1 / sqrt(t)``)."""
    target = np.zeros((3, 2))
    p = np.array([[0.0, 0.003], [0.0, -0.003], [0.003, 0.0]])
    phi = np.array([0.0, np.pi, np.pi / 2])  # across the error; the third along it
    parked = _park(
        lambda q, h: point_velocity(*park_unicycle(q, h, target, 1.0), h, 0.01),
        p,
        phi,
        target,
        10.0,
    )
    assert parked[int(3.0 / 2e-3)].max() < 1e-3
    assert parked[-1].max() < 2e-4
    assert np.all(np.diff(parked, axis=0) <= 1e-12)  # never further
    linearised = _park(lambda q, h: 1.0 * (target[:2] - q), p[:2], phi[:2], target[:2], 30.0)
    assert linearised[-1].min() > 1e-3


def test_wheel_odometry_is_the_wheels_motion_and_matches_the_commands(rng):
    n, d, axle = 3, 0.01, 0.053
    states = rng.normal(size=(n, 6))
    phi, omega = states[:, 2], states[:, 5]
    v = rng.normal(size=n)
    states[:, 3:5] = v[:, None] * np.stack([np.cos(phi), np.sin(phi)], axis=1)  # no slip
    system = WheelOdometry(n, axle_length=axle)
    context = system.CreateDefaultContext()
    system.get_robot_states_input_port().FixValue(context, states.ravel())
    out = system.get_wheel_motion_output_port().Eval(context).reshape(n, 2)
    # half the sum and half the difference of the wheels' rim speeds
    rims = wheel_speeds(v, omega, wheel_radius=0.0205, axle_length=axle) * 0.0205  # [L, R]
    np.testing.assert_allclose(out, np.stack([rims.sum(1) / 2, np.diff(rims)[:, 0] / 2], 1))
    # the motion of the point ahead that feedback linearisation turns into these wheels
    u = point_velocity(v, omega, phi, d)
    np.testing.assert_allclose(wheel_motion(*linearise(u, phi, d), axle_length=axle), out)
    # turning on the spot: the centre stands still, the wheels do not
    assert out[:, 1] == pytest.approx(0.5 * axle * omega)


# -- where the robots are ----------------------------------------------------------------
def test_present_angles_find_the_robots_along_the_object():
    planned = np.array([5.2, 4.2, np.nan])
    actual = np.array([5.25, 4.13, 0.0])
    p_B = SHAPE.contact(actual, R).p_BR + 0.001 * SHAPE.contact(actual, R).n  # 1 mm out
    found = present_angles(SHAPE, R, planned, p_B)
    np.testing.assert_allclose(found[:2], actual[:2], atol=1e-3)
    assert np.isnan(found[2])


def test_a_robot_beside_a_lost_one_steps_away_from_it():
    # no-slip teams push a few mm apart: robot 1 is 3 mm from robot 0, which is lost
    theta = np.array([5.0, 4.0])
    geo = SHAPE.contact(theta, R)
    gap = 0.003
    # robot 1 pushed along the object towards robot 0 until 3 mm away
    grid = np.linspace(4.0, 5.0, 20001)
    d = np.linalg.norm(SHAPE.contact(grid, R).p_BR - geo.p_BR[0], axis=1) - 2 * R
    near = grid[np.argmin(np.abs(d - gap) + 10 * (d < 0))]
    obstacle = geo.p_BR[0][None]
    lower, upper = free_arcs(
        SHAPE, np.array([near]), obstacle, radius=R, clearance=0.005, standoff=0.03
    )
    assert upper[0] <= near and lower[0] < upper[0]  # on the side away from robot 0
    inside = np.linspace(lower[0], upper[0], 501)
    assert np.linalg.norm(SHAPE.contact(inside, R).p_BR - obstacle, axis=1).min() >= 0.105 - 2e-3
    # touching (overlapping) it, it cannot
    touching = grid[np.argmin(np.abs(d + 0.002))]
    with pytest.raises(ValueError, match="within"):
        free_arcs(SHAPE, np.array([touching]), obstacle, radius=R, clearance=0.005, standoff=0.03)


# -- the supervisor's resume -------------------------------------------------------------
def _tick(system, context, t):
    context.SetTime(t)
    state = context.get_discrete_state().Clone()
    system.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)


def test_differential_robots_resume_the_task_only_when_turned_to_push():
    theta = np.array([5.2, 4.2, 3.1])
    rows = np.array([[5.0, 4.5, 3.2]])
    first, then = SHAPE.contact(theta, R), SHAPE.contact(rows[0], R)

    def velocity(tau):
        return np.array([0.0, 0.02, 0.0]) if tau < 10.0 else np.array([0.03, 0.0, 0.0])

    sup = PhaseSupervisor(
        theta,
        first.p_BR,
        period=1 / 128,
        tolerance=0.001,
        n_B=first.n,
        start_velocity=velocity(0.0),
        task_velocity=velocity,
        schedule=(np.array([10.0]), rows),
        shape=SHAPE,
        radius=R,
    )
    ctx = sup.CreateDefaultContext()
    pose = np.zeros(3)
    sup.get_estimated_pose_input_port().FixValue(ctx, pose)
    sup.get_robot_positions_input_port().FixValue(ctx, first.p_BR.ravel())
    sup.get_robot_headings_input_port().FixValue(
        ctx, start_headings(pose, first.p_BR, first.n, velocity(0.0))
    )
    _tick(sup, ctx, 1.0)
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_PUSH
    _tick(sup, ctx, 11.0)  # task time 10: the switch
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_REPOSITION
    sup.get_robot_positions_input_port().FixValue(ctx, then.p_BR.ravel())
    # at the new places, but turned for the task's start (not its velocity at 10 s)
    old = start_headings(pose, then.p_BR, then.n, velocity(0.0))
    new = start_headings(pose, then.p_BR, then.n, velocity(10.0))
    assert np.abs(wrap_angle(new - old)).max() > 0.5
    sup.get_robot_headings_input_port().FixValue(ctx, old)
    _tick(sup, ctx, 15.0)
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_REPOSITION
    assert sup.get_task_start_time_output_port().Eval(ctx)[0] == 5.0  # the clock stands
    sup.get_robot_headings_input_port().FixValue(ctx, new + 0.05)
    _tick(sup, ctx, 16.0)
    assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_PUSH
    assert sup.get_contact_events_output_port().Eval(ctx)[-1] == 1  # one switch
