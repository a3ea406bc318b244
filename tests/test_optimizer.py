import numpy as np
import pytest
from scipy.optimize import nnls

from drake_push.errors import ConfigError, SolverError
from drake_push.model.dynamics import step
from drake_push.planning.clearance import (
    adjacent_distances_and_jacobian,
    angular_gaps,
    gap_matrix,
    pairwise_clearances,
    safe_angular_gap,
)
from drake_push.planning.contact_optimizer import ContactOptimizer, optimize_contacts
from drake_push.planning.transcription import solve_transcription
from drake_push.scenario import load_scenario, replace

from .conftest import PAPER_SCENARIOS


@pytest.fixture(scope="module", params=PAPER_SCENARIOS)
def solved(request):
    scenario = load_scenario(request.param)
    return scenario, optimize_contacts(scenario)


@pytest.mark.slow
def test_paper_scenarios_succeed_within_constraints_and_beat_the_baseline(solved):
    scenario, r = solved
    assert r.success, r.status
    assert r.max_constraint_violation < 1e-6
    margin = scenario.optimizer.clearance_margin
    assert r.min_robot_clearance_m >= margin - 1e-6
    assert np.all(angular_gaps(r.theta) >= -1e-9)
    assert np.all(r.cone_coefficients >= 0)
    assert r.cost < r.baseline_cost
    np.testing.assert_allclose(r.cost, r.cost_tracking + r.cost_effort)


@pytest.mark.slow
def test_predicted_trajectory_is_the_model_rollout(solved):
    scenario, r = solved
    opt = ContactOptimizer(scenario)
    M = opt.problem.mobility_map(r.theta)
    x = r.desired_poses[0]
    for k in range(opt.N):
        x = step(x, M @ r.cone_coefficients[k], opt.problem.dt)
        np.testing.assert_allclose(x, r.poses[k + 1], atol=1e-12)


@pytest.mark.slow
def test_local_optimality(solved):
    """No feasible small perturbation of Theta* (Lambda re-optimised) lowers the cost."""
    scenario, r = solved
    opt = ContactOptimizer(scenario)
    need = scenario.optimizer.clearance_margin
    n = len(r.theta)
    directions = list(np.eye(n)) + list(-np.eye(n)) + [np.ones(n), -np.ones(n)]
    checked = 0
    for d in directions:
        for delta in (0.01, 0.05):
            theta = r.theta + delta * d
            if (
                np.min(pairwise_clearances(opt.problem.shape, theta, opt.problem.robot_radius))
                < need
            ):
                continue  # infeasible perturbation
            checked += 1
            assert opt.evaluate(theta).cost >= r.cost - 1e-6 * r.cost
    assert checked >= 2


def test_agrees_with_plain_direct_transcription(small_scenario):
    """The plain transcription of SPEC 4 (SNOPT on Theta, Lambda and the poses) and the
    reduced-space program are the same problem: what holds on any machine is that ours
    ends at a KKT point, that the exact inner minimum at the reference's Theta is no
    worse than the reference's own forces there, and that descending from the reference's
    Theta never ends higher. (Their two optima were measured 2 % apart, the reference
    stalling short of a stationary point: comparing the optima's digits would test where
    SNOPT gives up on this machine.)"""
    opt = ContactOptimizer(small_scenario)
    ours = opt.solve()
    ref = solve_transcription(small_scenario)
    assert ours.success and ref.success
    residual, cost = first_order_residual(opt, ours.theta)
    assert residual <= 1e-3 * cost
    at_ref = ContactOptimizer(small_scenario).evaluate(ref.theta)
    assert at_ref.cost <= ref.cost * (1 + 1e-6)
    assert ContactOptimizer(small_scenario).solve(ref.theta).cost <= at_ref.cost * (1 + 1e-9)


def first_order_residual(opt: ContactOptimizer, theta, active_within: float = 1e-5):
    """``min_{mu >= 0} |grad J - sum_j mu_j grad c_j|`` over the constraints ``c_j >= lb_j``
    active at ``theta`` (within ``active_within``: metres for the clearances, radians for
    the angular gaps): the KKT stationarity residual [cost/rad], by NNLS; and the cost."""
    cost, gradient = opt.reduced_cost_and_gradient(theta)
    rows = []
    n, r = len(theta), opt.problem.robot_radius
    if opt.config.gap_constraint == "clearance" and n >= 2:
        need = 2 * r + opt.config.clearance_margin
        d, J = adjacent_distances_and_jacobian(opt.problem.shape, theta, r)
        rows += [J[k] for k in range(len(d)) if d[k] - need < active_within]
    D, thetabar = gap_matrix(n)
    slack = D @ theta + thetabar - opt.gap_lower_bound()
    rows += [D[k] for k in range(n) if n >= 2 and slack[k] < active_within]
    if not rows:
        return float(np.linalg.norm(gradient)), cost
    return float(nnls(np.array(rows).T, gradient)[1]), cost


def test_ipopt_is_selectable_and_finds_a_local_optimum(small_scenario):
    """Both solvers end at a KKT point of the program, feasible; IPOPT started at SNOPT's
    optimum stays there; the two costs agree to 2 %.

    What is asserted holds on any machine. The two solvers may land in different basins
    from the same start (from the baseline, IPOPT was measured on two machines to end at
    12.1626 against SNOPT's 12.0665, a different configuration): from 8 random starts
    each, both found the same local optima, 12.0665 and 12.1626 (0.80 % apart) and
    17.16-17.82 (42 % above); 2 % accepts either of the two good basins and refuses the
    poor ones. Stationarity: the measured residuals were 1.9e-4 J (SNOPT) and 1.9e-5 J
    (IPOPT) per radian; 1e-3 J per radian means a 1 mrad step changes J by less than
    1e-6 of itself."""
    # on the paper's program (Lambda >= 0): with the loop's preload as the bound, IPOPT was
    # measured to stop with "Error in step computation" from this start (README)
    paper = replace(small_scenario, controller={"preload": 0.0, "min_preload": 0.0})
    ipopt_scenario = replace(paper, optimizer={"solver": "ipopt"})
    snopt = ContactOptimizer(paper).solve()
    ipopt = ContactOptimizer(ipopt_scenario).solve()
    assert snopt.success, snopt.status
    assert ipopt.success, ipopt.status
    assert ipopt.solver == "ipopt" and "IPOPT" in ipopt.status
    opt = ContactOptimizer(paper)
    margin = paper.optimizer.clearance_margin
    for r in (snopt, ipopt):
        residual, cost = first_order_residual(opt, r.theta)
        assert residual <= 1e-3 * cost, (r.solver, residual, cost)
        assert r.min_robot_clearance_m >= margin - 1e-6
        assert r.max_constraint_violation < 1e-6
        assert np.all(angular_gaps(r.theta) >= -1e-9)
        assert np.all(r.cone_coefficients >= 0)
    # IPOPT from SNOPT's optimum: measured 1.2e-7 rad away and 1e-10 of J lower
    again = ContactOptimizer(ipopt_scenario).solve(snopt.theta)
    assert again.success, again.status
    np.testing.assert_allclose(again.theta, snopt.theta, atol=1e-3)
    assert abs(again.cost - snopt.cost) <= 1e-6 * snopt.cost
    np.testing.assert_allclose(ipopt.cost, snopt.cost, rtol=0.02)


def test_multistart_keeps_the_best(small_scenario):
    single = optimize_contacts(small_scenario, with_baseline=False)
    multi = optimize_contacts(small_scenario, starts=3, workers=1, with_baseline=False)
    assert len(multi.all_costs) == 3
    assert multi.cost <= single.cost + 1e-9
    assert multi.cost == pytest.approx(min(c for c in multi.all_costs if np.isfinite(c)))


def test_angular_gap_mode_keeps_robots_apart(small_scenario):
    s = replace(small_scenario, optimizer={"gap_constraint": "angular"})
    r = ContactOptimizer(s).solve()
    eps = safe_angular_gap(ContactOptimizer(s).problem.shape, 0.05, s.optimizer.clearance_margin)
    assert r.success
    assert np.all(angular_gaps(r.theta) >= eps - 1e-6)  # SNOPT's minor feasibility tolerance
    assert r.min_robot_clearance_m >= s.optimizer.clearance_margin - 1e-6


def test_too_many_robots_is_refused(small_scenario):
    with pytest.raises(ConfigError) as info:
        ContactOptimizer(
            replace(small_scenario, robots={"count": 30}, baseline_theta=[], paper_theta=[])
        )
    assert info.value.field == "robots.count" and "fit" in str(info.value)
    with pytest.raises(ConfigError, match=r"robots\.count"):
        ContactOptimizer(
            replace(
                small_scenario,
                robots={"count": 4},
                baseline_theta=[],
                paper_theta=[],
                optimizer={"gap_constraint": "angular", "min_angular_gap": 2.0},
            )
        )


def test_solver_failure_carries_the_status(small_scenario):
    s = replace(small_scenario, optimizer={"max_iterations": 1})
    with pytest.raises(SolverError, match="kIterationLimit"):
        optimize_contacts(s, with_baseline=False)


@pytest.mark.parametrize("R", [0.051, 0.06, 0.1, 0.15, 0.2, 0.25, 0.3])
def test_robots_that_fit_round_a_circle_against_the_closed_form(R):
    """Robots of radius 5 cm spaced 10.5 cm round a disc of radius R - 5 cm: the closed
    form is the largest n with 2 R sin(pi / n) >= spacing; the count may err by one
    towards more (a refusal is never a sampling artefact)."""
    from drake_push.model.shapes import Ellipse
    from drake_push.planning.clearance import robots_that_fit

    spacing = 0.105
    exact = 1 if spacing > 2 * R else int(np.floor(np.pi / np.arcsin(spacing / (2 * R))))
    fit = robots_that_fit(Ellipse(R - 0.05, R - 0.05), 0.05, spacing)
    assert exact <= fit <= exact + 1


def test_robots_that_cannot_be_spaced_round_a_tiny_object_are_refused(small_scenario):
    """Three 5 cm robots round a 1 mm object: the centre curve is long enough (0.32 m for
    0.31 m of spacing) but its chords are 0.088 m: refused, not an infeasible solve."""
    tiny = replace(small_scenario, object={"semi_axis_a": 0.001, "semi_axis_b": 0.001})
    with pytest.raises(ConfigError) as info:
        ContactOptimizer(tiny)
    assert info.value.field == "robots.count" and "at most 1 fit" in str(info.value)


@pytest.mark.slow
def test_the_banded_inner_solver_keeps_paper_bspline_3s_optimum(monkeypatch):
    """Issue 21: the O(N) inner solver is a pure speed change. On paper_bspline_3 as
    configured (N = 100, its own weights), SNOPT over the banded inner solves and over the
    dense path (the 3N x 3N Cholesky systems the optimiser used before) ends at the same
    optimum: both are KKT points (stationarity residual as in the transcription test),
    their costs agree far below SNOPT's tolerance (J is flat at an optimum) and their
    Theta* within 1e-4 rad (measured 1e-6 apart); and the reduced gradient is the same by
    either path a little off the optimum (at the optimum it is round-off, ~1e-5)."""
    import functools

    from drake_push.planning import contact_optimizer
    from drake_push.planning.force_solver import solve_forces

    scenario = load_scenario("paper_bspline_3")
    banded = ContactOptimizer(scenario).solve()
    dense_solve = functools.partial(solve_forces, linear_algebra="dense")
    with monkeypatch.context() as patch:
        patch.setattr(contact_optimizer, "solve_forces", dense_solve)
        dense = ContactOptimizer(scenario).solve()
        off = banded.theta + np.array([0.02, -0.02, 0.01])
        _, dense_gradient = ContactOptimizer(scenario).reduced_cost_and_gradient(off)
    assert banded.success and dense.success, (banded.status, dense.status)
    for r in (banded, dense):
        residual, cost = first_order_residual(ContactOptimizer(scenario), r.theta)
        assert residual <= 1e-3 * cost, (residual, cost)
        assert r.max_constraint_violation < 1e-6
    assert banded.cost == pytest.approx(dense.cost, rel=1e-9)
    np.testing.assert_allclose(banded.theta, dense.theta, atol=1e-4)
    _, gradient = ContactOptimizer(scenario).reduced_cost_and_gradient(off)
    assert np.abs(gradient).max() > 1.0  # far from stationary
    np.testing.assert_allclose(gradient, dense_gradient, atol=1e-5 * np.abs(gradient).max())
