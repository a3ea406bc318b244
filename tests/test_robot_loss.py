"""Robot loss (SPEC 12): the failure, its detection, the free arcs, the re-positioning
paths, the re-plan, the allocator's switch and the closed loop that goes on."""

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.optimize import nnls

from drake_push.cli import main, parse_drop_robot
from drake_push.errors import ConfigError, SolverError
from drake_push.model.dynamics import rotation, wrap_angle
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import grasp_matrix
from drake_push.model.shapes import Ellipse
from drake_push.planning.contact_optimizer import ContactOptimizer
from drake_push.planning.replan import Replanner, free_arcs
from drake_push.planning.repositioning import RepositioningPath
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation, check_drop_robot
from drake_push.systems.allocator import ContactForceAllocator
from drake_push.systems.robot_controller import PHASE_PUSH, start_headings
from drake_push.systems.robot_loss import (
    LOSS_MIN_COMMAND,
    ActuatorFailure,
    loss_update,
)
from drake_push.systems.supervisor import LossHandling, PhaseSupervisor
from drake_push.tasks import make_task

SHAPE = Ellipse(0.5, 0.2)
R = 0.05


# -- detection --------------------------------------------------------------------------
def test_a_braked_robot_is_lost_after_the_loss_time_and_a_moving_one_never():
    dt, loss_time = 1 / 128, 0.25
    commands = np.array([0.05, 0.0, 0.04, 0.03, 0.0, 0.005])  # robot 2 asked for 5 mm/s
    velocities = np.array([0.0, 0.0, 0.024, 0.018, 0.0, 0.0])  # robot 1 at 0.6 of its command
    timer, working = np.zeros(3), np.ones(3, dtype=bool)
    lost_tick = None
    for k in range(1, 60):
        timer, lost = loss_update(timer, commands, velocities, working, dt=dt, loss_time=loss_time)
        if lost.any():
            assert lost.tolist() == [True, False, False]
            lost_tick = k
            break
    assert lost_tick == int(np.ceil(loss_time / dt))  # 32 ticks of 1/128 s
    assert timer[1] == 0.0 and timer[2] == 0.0  # follows its command; below the minimum
    assert 0.005 < LOSS_MIN_COMMAND
    # a jammed object: every robot stalls, none follows its command, none is suspect
    stalled = np.array([0.0, 0.0, 0.004, 0.003, 0.0, 0.0])  # robot 1 at 0.1 of its command
    # (the same when robot 1 moves as fast as asked but not the way it is asked)
    sideways = np.array([0.0, 0.0, -0.03, 0.04, 0.0, 0.0])
    timer = np.zeros(3)
    for velocity in (stalled, sideways):
        for _ in range(60):
            timer, lost = loss_update(
                timer, commands, velocity, working, dt=dt, loss_time=loss_time
            )
            assert not lost.any() and np.all(timer == 0.0)
    # a robot that moves (with an object off its reference), though not as expected
    drifting = velocities.copy()
    drifting[:2] = [0.0, 0.02]  # 2 cm/s across its expected velocity
    timer, lost = loss_update(np.zeros(3), commands, drifting, working, dt=dt, loss_time=0.0)
    assert not lost.any() and timer[0] == 0.0
    # a robot already lost is not found again
    timer, lost = loss_update(
        np.array([1.0, 0, 0]),
        commands,
        velocities,
        np.array([False, True, True]),
        dt=dt,
        loss_time=loss_time,
    )
    assert not lost.any() and timer[0] == 0.0
    # one that moves again resets its timer
    moving = velocities.copy()
    moving[:2] = [0.04, 0.0]
    timer, lost = loss_update(
        np.array([0.2, 0, 0]), commands, moving, working, dt=dt, loss_time=loss_time
    )
    assert not lost.any() and timer[0] == 0.0


class _RecordingReplanner:
    """Stands in for the Replanner: records the task times it was asked to plan from."""

    def __init__(self, theta):
        self.theta, self.taus = np.asarray(theta, dtype=float), []

    def replan(self, tau, pose, angles, working, positions):
        self.taus.append(tau)
        theta = np.where(working, self.theta, np.nan)
        return SimpleNamespace(theta=theta, solve_time_s=0.0)


@pytest.mark.parametrize("inside", [True, False])
def test_the_detection_runs_within_the_task_only(inside):
    """A robot that stands still while asked to move is found lost during the task; after
    the task's end (the robots asked to stop, the pose error alone left) it is not."""
    theta = np.array([4.2, 3.1])
    contacts = SHAPE.contact(theta, R)
    replanner = _RecordingReplanner(theta)
    period, duration = 1 / 128, 2.0
    sup = PhaseSupervisor(
        theta,
        contacts.p_BR,
        period=period,
        tolerance=0.005,
        loss=LossHandling(replanner, loss_time=0.25, task_duration=duration),
        shape=SHAPE,
        radius=R,
    )
    ctx = sup.CreateDefaultContext()
    sup.get_estimated_pose_input_port().FixValue(ctx, np.zeros(3))
    sup.get_robot_positions_input_port().FixValue(ctx, contacts.p_BR.ravel())
    sup.get_expected_velocities_input_port().FixValue(ctx, [0.03, 0.0, 0.03, 0.0])
    sup.get_robot_velocities_input_port().FixValue(ctx, [0.0, 0.0, 0.03, 0.0])  # 0 stands
    start = 1.0
    ctx.SetTime(start)
    _tick(sup, ctx)
    assert sup.get_task_start_time_output_port().Eval(ctx)[0] == start
    first = start + (0.5 if inside else duration)  # task time of the first suspect tick
    for k in range(64):  # 0.5 s of ticks, twice the loss time
        ctx.SetTime(first + k * period)
        _tick(sup, ctx)
    if inside:
        assert replanner.taus == pytest.approx([0.5 + 0.25], abs=2 * period)
        assert sup.get_working_robots_output_port().Eval(ctx).tolist() == [0.0, 1.0]
    else:
        assert replanner.taus == []
        assert sup.get_phase_output_port().Eval(ctx)[0] == PHASE_PUSH


def _tick(system, context):
    state = context.get_discrete_state().Clone()
    system.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)


def test_actuator_failure_zeroes_one_robot_from_its_task_time_for_good():
    failure = ActuatorFailure(3, robot=1, task_time=2.0, period=1 / 128)
    context = failure.CreateDefaultContext()
    u = np.arange(1.0, 7.0)
    failure.get_commands_input_port().FixValue(context, u)
    failure.get_task_start_time_input_port().FixValue(context, [5.0])
    out = failure.get_delivered_commands_output_port()

    def tick(t):
        context.SetTime(t)
        failure.CalcForcedDiscreteVariableUpdate(
            context, state := failure.AllocateDiscreteVariables()
        )
        context.SetDiscreteState(state)
        return out.Eval(context)

    assert np.array_equal(tick(6.9), u)  # task time 1.9 s
    assert np.array_equal(tick(7.0), [1, 2, 0, 0, 5, 6])
    failure.get_task_start_time_input_port().FixValue(context, [20.0])  # a paused clock
    assert np.array_equal(tick(8.0), [1, 2, 0, 0, 5, 6])
    with pytest.raises(ValueError, match=r"\[0, 2\]"):
        ActuatorFailure(3, robot=3, task_time=1.0, period=1 / 128)


# -- free arcs ---------------------------------------------------------------------------
def _centre_distances(angles, obstacle, offsets=(0.0,)):
    geo = SHAPE.contact(np.asarray(angles), R)
    return np.array(
        [np.linalg.norm(geo.p_BR + s * geo.n - obstacle, axis=-1) for s in offsets]
    ).min(axis=0)


def test_free_arcs_keep_the_clearance_from_an_obstacle_now_and_on_the_way_out():
    theta = np.array([4.2, 3.1])
    obstacle = SHAPE.contact(np.array([5.3]), R).p_BR[0]  # a lost robot at 5.3 rad
    lower, upper = free_arcs(SHAPE, theta, obstacle[None], radius=R, clearance=0.005, standoff=0.03)
    need = 2 * R + 0.005
    for i in range(2):
        assert lower[i] <= theta[i] <= upper[i] and upper[i] - lower[i] < 2 * np.pi
        inside = np.linspace(lower[i], upper[i], 2001)
        # brute force, on a finer grid of offsets than free_arcs uses
        d = _centre_distances(inside, obstacle, np.linspace(0, 0.03, 13))
        assert d.min() >= need - 2e-3  # within the sampling of the arc (0.5 deg)
        # and the arc ends next to the obstacle: a step further is blocked
        assert _centre_distances([upper[i] + 0.02], obstacle)[0] < need
        assert _centre_distances([lower[i] - 0.02], obstacle)[0] < need
    # nothing near: +- pi, the order constraints bound the robots
    far = free_arcs(SHAPE, theta, np.array([[5.0, 5.0]]), radius=R, clearance=0.0, standoff=0.03)
    assert np.allclose(far[0], theta - np.pi) and np.allclose(far[1], theta + np.pi)
    with pytest.raises(ValueError, match="within"):
        free_arcs(SHAPE, np.array([5.3]), obstacle[None], radius=R, clearance=0.0, standoff=0.03)


def test_free_arcs_leave_out_contacts_that_meet_an_obstacle_later():
    theta = np.array([4.7])  # the bottom of the object
    later = SHAPE.contact(np.array([4.0, 4.05]), R).p_BR  # the obstacle sweeps past 4 rad
    lower, upper = free_arcs(
        SHAPE, theta, np.empty((0, 2)), radius=R, clearance=0.0, standoff=0.03, future_B=later
    )
    assert lower[0] <= theta[0] <= upper[0]
    assert lower[0] > 4.05  # the run that contains 4.7 stops short of the swept contacts
    assert _centre_distances([lower[0]], later[1])[0] >= 2 * R - 1e-9
    # a robot whose own contact is swept later moves to the nearest free run
    lower, upper = free_arcs(
        SHAPE,
        np.array([4.02]),
        np.empty((0, 2)),
        radius=R,
        clearance=0.0,
        standoff=0.03,
        future_B=later,
    )
    assert not (lower[0] <= 4.02 <= upper[0])
    assert min(abs(lower[0] - 4.02), abs(upper[0] - 4.02)) < 0.5


# -- re-positioning paths ----------------------------------------------------------------
def test_repositioning_paths_go_out_around_and_in_without_crossing():
    start, end = np.array([5.2, 4.2, 3.1]), np.array([5.0, 4.5, 3.2])
    path = RepositioningPath(SHAPE, R, start, end, standoff=0.03, speed=0.05)
    assert not path.sequential  # together: nobody comes within 2 r on the way
    out, around, back = path.durations
    assert out == pytest.approx(0.6) and back == pytest.approx(0.6)
    places = lambda a: SHAPE.contact(a, R).p_BR  # noqa: E731
    assert np.allclose(path.targets(0.0), places(start))
    assert np.allclose(path.targets(path.duration), places(end))
    assert np.allclose(path.targets(path.duration + 5.0), places(end))
    times = np.linspace(0.0, path.duration, 801)
    points = np.array([path.targets(t) for t in times])  # (T, n, 2)
    # the fastest robot moves at the speed asked on average (its arc's length over the
    # stage's time), a little faster where the angle covers more arc
    speeds = np.linalg.norm(np.diff(points, axis=0), axis=2) / np.diff(times)[:, None]
    stage = (times[1:] > out) & (times[1:] < out + around)
    assert speeds[stage].mean(axis=0).max() == pytest.approx(0.05, rel=0.01)
    assert 0.05 < speeds.max() < 1.15 * 0.05
    # never inside the contact curve: every target is a contact place pushed outwards
    ellipse = (points[..., 0] / (0.5 + R)) ** 2 + (points[..., 1] / (0.2 + R)) ** 2
    assert ellipse.min() >= 0.97  # the centre curve is not an ellipse: a few % inside at most
    # the order is kept: every angular gap moves between its values at the ends
    d = lambda p, i, j: np.linalg.norm(p[..., i, :] - p[..., j, :], axis=-1)  # noqa: E731
    assert min(d(points, 0, 1).min(), d(points, 1, 2).min()) - 2 * R == pytest.approx(
        path.clearance, abs=2e-3
    )
    assert path.clearance > 0


def test_robots_that_would_meet_on_the_way_move_one_after_the_other():
    # two robots moving the same way: apart at both ends, 45 mm into each other mid-way
    start, end = np.array([5.837, 5.601]), np.array([3.538, 3.248])
    ends = min(np.linalg.norm(np.subtract(*SHAPE.contact(a, R).p_BR)) - 2 * R for a in (start, end))
    assert ends > 0
    path = RepositioningPath(SHAPE, R, start, end, standoff=0.03, speed=0.05)
    assert path.sequential
    times = np.linspace(0.0, path.duration, 2001)
    points = np.array([path.targets(t) for t in times])
    gap = np.linalg.norm(points[:, 0] - points[:, 1], axis=1) - 2 * R
    assert gap.min() >= ends - 1e-6 and gap.min() == pytest.approx(path.clearance, abs=2e-3)
    # the clockwise movers' foremost (robot 1, the smaller angle) goes first
    moved = np.linalg.norm(points - points[0], axis=2) > 1e-9  # (T, 2)
    assert np.argmax(moved[:, 1]) < np.argmax(moved[:, 0])
    assert np.allclose(points[-1], SHAPE.contact(end, R).p_BR)
    assert np.allclose(path.velocities(path.duration + 1.0), 0.0)


# -- the re-plan -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small():
    return replace(load_scenario("paper_bspline_3"), optimizer={"knots": 20})


def test_a_replan_from_the_start_with_every_robot_is_the_first_plan(small):
    task = make_task(small.task)
    theta0 = np.array([5.4, 4.7, 3.9])
    first = ContactOptimizer(small).solve(theta0)
    replanner = Replanner(small, task, knots=20, tolerance=small.optimizer.tolerance)
    far = np.full((3, 2), 10.0)  # no lost robot: nothing is an obstacle
    result = replanner.replan(0.0, task.pose_at(0.0), theta0, np.ones(3, dtype=bool), far)
    assert result.plan.cost == pytest.approx(first.cost, rel=1e-6)
    assert np.allclose(np.mod(result.theta, 2 * np.pi), np.mod(first.theta, 2 * np.pi), atol=1e-4)


def test_a_replan_starts_at_the_given_pose_and_leaves_the_lost_robot_out(small):
    task = make_task(small.task)
    replanner = Replanner(small, task, knots=12, tolerance=1e-4)
    pose = task.pose_at(20.0) + np.array([0.02, -0.01, 0.05])
    problem = replanner.problem(20.0, pose, 2)
    assert np.array_equal(problem.X_d[0], pose)
    assert np.allclose(problem.X_d[-1], task.pose_at(task.duration))
    assert problem.dt == pytest.approx(20.0 / 12) and problem.Fhat.shape == (4, 4)
    theta = np.array([5.24, 4.17, 3.14])
    places = pose[:2] + SHAPE.contact(theta, R).p_BR @ rotation(pose[2]).T
    working = np.array([False, True, True])
    result = replanner.replan(20.0, pose, theta, working, places)
    assert np.isnan(result.theta[0]) and np.all(np.isfinite(result.theta[1:]))
    lower, upper = result.bounds
    assert np.all(result.theta[1:] >= lower - 1e-6) and np.all(result.theta[1:] <= upper + 1e-6)
    assert result.plan.success and result.tau == 20.0
    with pytest.raises(SolverError, match="no robot left"):
        replanner.replan(20.0, pose, theta, np.zeros(3, dtype=bool), places)


# -- the allocator's switch --------------------------------------------------------------
def test_the_allocator_switches_to_the_working_robots_and_gives_the_lost_one_nothing():
    theta = np.array([5.24, 4.17, 3.14])
    mu, n = 0.2, 3
    G, Fhat = grasp_matrix(SHAPE.contact(theta, R)), friction_cone_matrix(mu, n)
    alloc = ContactForceAllocator(
        G, Fhat, period=1 / 128, rho=1e-6, solver="nnls", contacts_model=(SHAPE, R, mu), theta=theta
    )
    context = alloc.CreateDefaultContext()
    F_od = np.array([0.3, 1.2, 0.05])
    alloc.get_desired_body_wrench_input_port().FixValue(context, F_od)
    new = np.array([np.nan, 4.45, 3.14])
    alloc.get_contact_angles_input_port().FixValue(context, new)
    alloc.get_working_robots_input_port().FixValue(context, [0.0, 1.0, 1.0])
    state = alloc.AllocateDiscreteVariables()
    alloc.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)
    forces = alloc.get_contact_forces_output_port().Eval(context).reshape(3, 2)
    assert np.all(forces[0] == 0.0)
    # independently: NNLS on the two working robots' G Fhat with the ridge
    A = grasp_matrix(SHAPE.contact(new[1:], R)) @ friction_cone_matrix(mu, 2)
    lam, _ = nnls(np.vstack([A, 1e-3 * np.eye(4)]), np.concatenate([F_od, np.zeros(4)]))
    assert np.allclose(forces[1:].ravel(), friction_cone_matrix(mu, 2) @ lam, atol=1e-9)


# -- the closed loop goes on -------------------------------------------------------------
@pytest.fixture(scope="module")
def paper():
    s = load_scenario("paper_bspline_3")
    return s, ContactOptimizer(s).solve().theta


@pytest.mark.slow
def test_a_robot_lost_mid_task_is_detected_and_the_others_finish_the_task(paper):
    s, theta = paper
    sim = PushingSimulation(s, theta, drop_robot=(0, 20.0))  # the case
    sim.run()
    result = sim.result()
    m, logs = result.metrics, result.logs
    assert m["robots_lost"] == [0]
    assert 0.25 - 1e-9 <= m["detection_delay_s"] <= 0.6
    # the failure's simulated time is the first start plus 20 s of task (no pause before)
    assert m["failure_time_s"] == pytest.approx(m["task_start_time_s"] + 20.0, abs=0.01)
    assert m["pause_time_s"] > 0.5 and m["replan_wall_time_s"] > 0
    assert np.isnan(m["replan_theta"][0])
    assert m["rms_position_error_m"] < 0.03 and m["min_robot_clearance_m"] > 0
    t, phase = logs["time"], logs["phase"][:, 0]
    paused = phase == 2.0
    assert paused.any()
    # the clock stood still: the desired pose does not move while re-positioning
    desired = logs["desired_pose"][paused]
    assert np.allclose(desired, desired[0])
    # the lost robot gets no command once found, and nothing pushes it
    lost_at = m["robot_lost_time_s"][0]
    after = t > lost_at + 0.1
    assert np.all(logs["velocity_commands"][after][:, :2] == 0.0)
    forces = np.linalg.norm(logs["achieved_forces"].reshape(len(t), 3, 2), axis=2)
    assert forces[t > lost_at + 1.0, 0].max() < 0.02
    # the task window includes the pause: from the first start to the last start + T,
    # and its time averages keep the pushing samples only
    assert m["task_start_time_s"] < logs["task_start_time"][-1, 0] - 0.5
    window = (t >= m["task_start_time_s"]) & (t <= logs["task_start_time"][-1, 0] + 40.0)
    pushing = window & (phase == 1.0)
    e = np.linalg.norm(logs["desired_pose"][:, :2] - logs["true_pose"][:, :2], axis=1)
    assert m["rms_position_error_m"] == pytest.approx(np.sqrt(np.mean(e[pushing] ** 2)))


@pytest.mark.slow
def test_no_robot_is_found_lost_when_none_fails(paper):
    sim = PushingSimulation(*paper)
    sim.run()
    assert sim.result().metrics["robots_lost"] == []


@pytest.mark.slow
def test_a_differential_robot_lost_is_detected_and_the_others_turn_move_and_turn():
    """paper_bspline_3's e-pucks, robot 0 dead at task time 2 s, run until 1 s after the
    task resumes: found lost, the others re-position on the unicycle plan (turning on the
    spot, moving along their headings) and resume turned to push."""
    s = load_scenario("paper_bspline_3_differential")
    sim = PushingSimulation(s, s.paper_theta, drop_robot=(0, 2.0))
    supervisor = sim.built.systems["phase_supervisor"]
    phase = supervisor.get_phase_output_port()

    def now():
        return phase.Eval(supervisor.GetMyContextFromRoot(sim.context))[0]

    while (supervisor.last_replan is None or now() != 1.0) and sim.time < 60.0:
        sim.advance_to(sim.time + 0.25)
    sim.advance_to(sim.time + 1.0)
    m, logs = sim.result().metrics, sim.logs()
    assert m["robots_lost"] == [0]
    assert 0.25 - 1e-9 <= m["detection_delay_s"] <= 0.6
    assert m["min_robot_clearance_m"] > 0 and m["pause_time_s"] > 1.0
    t, ph = logs["time"], logs["phase"][:, 0]
    paused = np.flatnonzero(ph == 2.0)
    assert len(paused) and ph[paused[-1] + 1] == 1.0
    p = logs["robot_positions"].reshape(len(t), 3, 2)[paused, 1:]
    phi = logs["robot_headings"][paused, 1:]
    dt = np.diff(t[paused])[:, None]
    speed = np.linalg.norm(np.diff(p, axis=0), axis=2) / dt
    turn = np.abs(np.diff(phi, axis=0)) / dt
    # turns on the spot (the centre still) and moves along the heading (no sideways slip)
    assert np.any((turn > 1.0) & (speed < 0.002))
    h = np.stack([np.cos(phi[:-1]), np.sin(phi[:-1])], axis=2)
    step = np.diff(p, axis=0) / dt[..., None]
    across = np.abs(step[..., 0] * h[..., 1] - step[..., 1] * h[..., 0])
    moving = speed > 0.02
    assert moving.any() and np.median(across[moving] / speed[moving]) < 0.02
    # back at their new contacts, turned to push there (the tolerance, 1/32 s of logging)
    resume = paused[-1] + 1
    theta = supervisor.last_replan.theta
    pose = logs["estimated_pose"][resume]
    tau = t[resume] - logs["task_start_time"][resume, 0]
    geo = SHAPE.contact(theta[1:], R)
    want = start_headings(pose, geo.p_BR, geo.n, sim.built.task.velocity_at(tau), twist=True)
    assert np.abs(wrap_angle(logs["robot_headings"][resume, 1:] - want)).max() < 0.15
    places = pose[:2] + geo.p_BR @ rotation(pose[2]).T
    gap = np.linalg.norm(logs["robot_positions"][resume].reshape(3, 2)[1:] - places, axis=1)
    assert gap.max() < 0.002  # 1 mm the tolerance, against the pose 1/32 s later
    # the dead robot gets no command once found
    lost_at = m["robot_lost_time_s"][0]
    assert np.all(logs["velocity_commands"][t > lost_at + 0.1][:, :2] == 0.0)


# -- bad input ---------------------------------------------------------------------------
def test_bad_drop_robot_values_are_named_with_their_range(capsys):
    s = load_scenario("paper_bspline_3")
    assert parse_drop_robot("1:20.5") == (1, 20.5) and parse_drop_robot(None) is None
    for text, message in (
        ("x", "I:T"),
        ("1:2:3", "I:T"),
        ("1.5:3", "I:T"),
    ):
        with pytest.raises(ConfigError, match=message):
            parse_drop_robot(text)
    for value, message in (((3, 1.0), r"\[0, 2\]"), ((0, 41.0), r"\[0, 40\] s")):
        with pytest.raises(ConfigError, match=message):
            check_drop_robot(s, value)
    # differential robots too (they were refused before their re-positioning turned)
    assert check_drop_robot(replace(s, robots={"drive": "differential"}), (0, 1.0)) == (0, 1.0)
    with pytest.raises(ConfigError, match="loss_time"):
        check_drop_robot(replace(s, controller={"loss_time": 0.0}), (0, 1.0))
    assert main(["simulate", "paper_bspline_3", "--drop-robot", "7:1", "--quiet"]) == 2
    assert "--drop-robot" in capsys.readouterr().err
