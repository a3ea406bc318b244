"""Contact schedules (SPEC 12): K segments with their own Theta, solved together, and a
closed loop that re-positions its robots between them."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import least_squares

from drake_push.cli import main
from drake_push.errors import ConfigError
from drake_push.model.dynamics import wrap_angle
from drake_push.model.shapes import Ellipse
from drake_push.planning.clearance import min_robot_clearance
from drake_push.planning.contact_optimizer import (
    ContactOptimizer,
    optimize_contacts,
    resample_schedule,
)
from drake_push.planning.force_solver import Sensitivity, solve_forces
from drake_push.planning.problem import PushingProblem, segment_of_knots, switch_times
from drake_push.planning.repositioning import RepositioningPath
from drake_push.scenario import DIAGRAMS_DIR as DIAGRAMS
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation
from drake_push.systems.robot_controller import start_headings

SCHEDULE = np.array([[5.4, 4.7, 3.9], [5.0, 4.4, 3.5], [5.6, 4.9, 4.1]])


@pytest.fixture(scope="module")
def tiny():
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": 12, "segments": 3})
    return PushingProblem.from_scenario(s)


def test_segments_split_the_knots_into_equal_durations():
    assert segment_of_knots(12, 3).tolist() == [0] * 4 + [1] * 4 + [2] * 4
    assert segment_of_knots(10, 3).tolist() == [0, 0, 0, 0, 1, 1, 1, 2, 2, 2]
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": 100})
    assert np.allclose(switch_times(s, 4), [10.0, 20.0, 30.0])
    assert switch_times(s, 1).size == 0
    assert np.array_equal(resample_schedule(SCHEDULE, 6), SCHEDULE[[0, 0, 1, 1, 2, 2]])
    assert np.array_equal(resample_schedule(SCHEDULE[:1], 3), np.tile(SCHEDULE[0], (3, 1)))


def test_a_schedule_of_equal_segments_is_the_fixed_contacts(tiny, rng):
    theta = SCHEDULE[0]
    lam = tiny.initial_lambda(np.tile(theta, (3, 1))) + 0.1 * rng.random((12, 6))
    fixed = dataclasses.replace(tiny, segments=None)
    assert tiny.cost(np.tile(theta, (3, 1)), lam) == pytest.approx(fixed.cost(theta, lam), 1e-12)
    J3, d3, l3 = tiny.tracking_and_gradient(np.tile(theta, (3, 1)), lam)
    J1, d1, l1 = fixed.tracking_and_gradient(theta, lam)
    assert J3 == pytest.approx(J1, 1e-12) and np.allclose(l3, l1, rtol=1e-10, atol=1e-12)
    assert np.allclose(d3.sum(axis=0), d1, rtol=1e-9, atol=1e-9)  # the segments' shares


def test_schedule_gradients_match_finite_differences(tiny, rng):
    lam = tiny.initial_lambda(SCHEDULE) + 0.2 * rng.random((12, 6))
    _, dtheta, dlam = tiny.tracking_and_gradient(SCHEDULE, lam)
    h = 1e-6
    for s in range(3):
        for i in range(3):
            E = np.zeros_like(SCHEDULE)
            E[s, i] = h
            fd = (tiny.tracking(SCHEDULE + E, lam) - tiny.tracking(SCHEDULE - E, lam)) / (2 * h)
            assert dtheta[s, i] == pytest.approx(fd, rel=1e-5, abs=1e-6)
    for k, j in ((0, 0), (5, 3), (11, 5)):
        E = np.zeros_like(lam)
        E[k, j] = h
        fd = (tiny.tracking(SCHEDULE, lam + E) - tiny.tracking(SCHEDULE, lam - E)) / (2 * h)
        assert dlam[k, j] == pytest.approx(fd, rel=1e-5, abs=1e-6)


def test_the_per_knot_sensitivity_operator_matches_finite_differences(tiny, rng):
    lam = tiny.initial_lambda(SCHEDULE) + 0.2 * rng.random((12, 6))
    M = tiny.knot_mobility(SCHEDULE)
    assert M.shape == (12, 3, 6)
    op = Sensitivity(tiny, M, lam)
    h = 1e-6
    columns = []
    for c in range(12 * 6):
        E = np.zeros(12 * 6)
        E[c] = h
        plus = tiny.predict(SCHEDULE, lam + E.reshape(12, 6))[1:]
        minus = tiny.predict(SCHEDULE, lam - E.reshape(12, 6))[1:]
        columns.append(((plus - minus) / (2 * h)).ravel())
    A = np.sqrt(np.tile(tiny.q, 12))[:, None] * np.array(columns).T  # (36, 72)
    x, y, d = rng.random(72), rng.random(36), rng.random(72)
    assert np.allclose(op.matvec(x), A @ x, rtol=1e-5, atol=1e-6)
    assert np.allclose(op.rmatvec(y), A.T @ y, rtol=1e-5, atol=1e-6)
    assert np.allclose(op.gram(d), A @ np.diag(d) @ A.T, rtol=1e-5, atol=1e-6)
    # and the inner problem's optimum on a schedule is the one an independent bounded
    # least-squares solver finds (scipy's trust-region reflective)
    solution = solve_forces(tiny, SCHEDULE, max_iterations=50)

    def residuals(x):
        lam = x.reshape(12, 6)
        e = (tiny.predict(SCHEDULE, lam)[1:] - tiny.X_d[1:]) * np.sqrt(tiny.q)
        return np.concatenate([e.ravel(), np.sqrt(np.tile(tiny.r, 12)) * x])

    x0 = tiny.initial_lambda(SCHEDULE).ravel()
    reference = least_squares(residuals, x0, bounds=(tiny.lambda_min, np.inf), xtol=1e-12)
    assert solution.cost == pytest.approx(0.5 * np.sum(reference.fun**2), rel=1e-4)


def test_the_travel_cost_and_its_gradient():
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": 12, "segments": 3})
    opt = ContactOptimizer(s)
    value, gradient = opt.travel_cost_and_gradient(SCHEDULE)
    h = 1e-6
    for s_, i in ((0, 0), (1, 2), (2, 1)):
        E = np.zeros_like(SCHEDULE)
        E[s_, i] = h
        fd = (
            opt.travel_cost_and_gradient(SCHEDULE + E)[0]
            - opt.travel_cost_and_gradient(SCHEDULE - E)[0]
        ) / (2 * h)
        assert gradient[s_, i] == pytest.approx(fd, rel=1e-6)
    assert opt.travel_cost_and_gradient(np.tile(SCHEDULE[0], (3, 1)))[0] == 0.0
    assert value > 0


def test_a_two_segment_plan_keeps_its_constraints_and_beats_fixed_contacts():
    s = replace(load_scenario("paper_bspline_3"), optimizer={"knots": 20})
    fixed = optimize_contacts(s, with_baseline=False)
    # started at the fixed contacts' optimum (both segments; no travel): a descent from
    # there never ends higher (from the default warm start the two solves were measured
    # to land in different basins, 0.8 % apart at worst: not a guarantee)
    two = optimize_contacts(
        replace(s, optimizer={"segments": 2}), initial_theta=fixed.theta, with_baseline=False
    )
    assert two.success and two.segments == 2 and np.allclose(two.switch_times, [20.0])
    assert np.array_equal(two.theta, two.segment_theta[0])
    assert two.cost <= fixed.cost * (1 + 1e-6)
    shape = Ellipse(0.5, 0.2)
    need = s.optimizer.clearance_margin - 1e-6
    for row in two.segment_theta:  # the clearance in every segment
        assert min_robot_clearance(shape, row, 0.05) >= need
        assert np.all(np.diff(row) < 0) and row[-1] + 2 * np.pi > row[0]  # eq. 8's order
    # the re-positioning between the segments is collision-free, as the plan reports
    path = RepositioningPath(shape, 0.05, two.segment_theta[0], two.segment_theta[1], 0.03, 0.08)
    closest = np.inf
    for t in np.linspace(0.0, path.duration, 200):
        p = path.targets(t)
        d = np.linalg.norm(p[:, None] - p[None], axis=2) + np.eye(3)
        closest = min(closest, d.min() - 2 * 0.05)
    assert closest > 0 and two.pause_time_s == pytest.approx(path.duration)
    assert two.reposition_clearance_m == pytest.approx(closest, abs=2e-3)


def test_the_cli_prints_a_schedule_and_refuses_bad_segments(tmp_path, capsys):
    text = (DIAGRAMS / "paper_bspline_3.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text + "optimizer:\n  segments: -2\n")
    assert main(["optimize", str(bad)]) == 2
    assert "optimizer.segments" in capsys.readouterr().err
    good = tmp_path / "two.yaml"
    good.write_text(text + "optimizer:\n  segments: 2\n  knots: 20\n")
    assert main(["optimize", str(good)]) == 0
    out = capsys.readouterr().out
    assert "segment 1" in out and "from task time 20.00 s" in out and "paused" in out


def test_bad_segment_values_are_named_with_their_range():
    s = load_scenario("paper_bspline_3")
    for value in (-1, 21, 1.5):
        with pytest.raises(ConfigError, match=r"optimizer.segments.*\[0, 20\]"):
            replace(s, optimizer={"segments": value})
    with pytest.raises(ConfigError, match=r"optimizer\.max_segments"):
        replace(s, optimizer={"max_segments": 0})
    with pytest.raises(ConfigError, match=r"optimizer\.travel_weight"):
        replace(s, optimizer={"travel_weight": -1.0})


@pytest.mark.slow
def test_the_closed_loop_follows_a_schedule_and_re_positions_between_segments():
    s = replace(load_scenario("paper_bspline_3"), optimizer={"segments": 2})
    plan = optimize_contacts(s, with_baseline=False)
    sim = PushingSimulation(s, plan.segment_theta)
    sim.run()
    result = sim.result()
    m, logs = result.metrics, result.logs
    assert m["segment_switches"] == 1 and m["robots_lost"] == []
    assert m["pause_time_s"] > 0 and m["min_robot_clearance_m"] > 0
    assert m["rms_position_error_m"] < 0.03
    phase, angles = logs["phase"][:, 0], logs["contact_angles"]
    paused = phase == 2.0
    assert paused.any()
    assert np.allclose(logs["desired_pose"][paused], logs["desired_pose"][paused][0])
    # the contacts in use: segment 0's, then segment 1's from the pause on
    first = np.flatnonzero(paused)[0]
    assert np.allclose(angles[first - 1], plan.segment_theta[0])
    assert np.allclose(angles[-1], plan.segment_theta[1])
    # the switch happens at the switch time of the task clock
    start = m["task_start_time_s"]
    assert logs["time"][first] - start == pytest.approx(plan.switch_times[0], abs=0.05)


@pytest.mark.slow
def test_a_robot_lost_while_the_robots_re_position_is_re_planned_without():
    # the failure at the switch time: it is found on the way to segment 1's contacts,
    # the others re-plan (fixed contacts for the rest) and the task completes
    s = replace(load_scenario("paper_bspline_3"), optimizer={"segments": 2})
    plan = optimize_contacts(s, with_baseline=False)
    sim = PushingSimulation(s, plan.segment_theta, drop_robot=(0, plan.switch_times[0]))
    sim.run()
    m = sim.result().metrics
    assert m["robots_lost"] == [0] and m["segment_switches"] == 1
    assert m["failure_time_s"] is not None
    assert 0.25 - 1e-9 <= m["detection_delay_s"] <= 0.6
    assert np.isnan(m["replan_theta"][0]) and m["rms_position_error_m"] < 0.03


@pytest.mark.slow
def test_differential_robots_follow_a_schedule_turning_on_the_spot_between_segments():
    """paper_bspline_3's e-pucks on a 2-segment schedule (fixed angles, no optimiser), run
    until 1 s after the switch: the object rests while the robots re-position, they turn
    on the spot and resume turned to push at segment 1's contacts; no robot is found
    lost (the detection is on)."""
    s = replace(load_scenario("paper_bspline_3_differential"), optimizer={"segments": 2})
    schedule = np.array([[5.428, 4.985, 3.413], [5.343, 4.909, 3.181]])
    sim = PushingSimulation(s, schedule)
    supervisor = sim.built.systems["phase_supervisor"]
    events = supervisor.get_contact_events_output_port()

    def state():
        context = supervisor.GetMyContextFromRoot(sim.context)
        return events.Eval(context)[-1], supervisor.get_phase_output_port().Eval(context)[0]

    while state() != (1.0, 1.0) and sim.time < 80.0:
        sim.advance_to(sim.time + 0.25)
    sim.advance_to(sim.time + 1.0)
    m, logs = sim.result().metrics, sim.logs()
    assert m["segment_switches"] == 1 and m["robots_lost"] == []
    assert m["min_robot_clearance_m"] > 0
    t, phase = logs["time"], logs["phase"][:, 0]
    paused = np.flatnonzero(phase == 2.0)
    start = m["task_start_time_s"]
    assert t[paused[0]] - start == pytest.approx(20.0, abs=0.05)  # the switch time
    pose = logs["true_pose"][paused]
    assert np.abs(pose - pose[0]).max() < 1e-3  # nobody pushes the resting object
    phi = logs["robot_headings"][paused]
    p = logs["robot_positions"][paused].reshape(len(paused), 3, 2)
    dt = np.diff(t[paused])[:, None]
    on_the_spot = (np.abs(np.diff(phi, axis=0)) / dt > 1.0) & (
        np.linalg.norm(np.diff(p, axis=0), axis=2) / dt < 0.002
    )
    assert on_the_spot.any(axis=0).all()  # every robot turned on the spot
    resume = paused[-1] + 1
    geo = Ellipse(0.5, 0.2).contact(schedule[1], 0.05)
    want = start_headings(
        logs["estimated_pose"][resume],
        geo.p_BR,
        geo.n,
        sim.built.task.velocity_at(20.0),
        twist=True,
    )
    assert np.abs(wrap_angle(logs["robot_headings"][resume] - want)).max() < 0.15
