"""Task-oriented contact placement ``Theta*`` (paper eq. 6-9, SPEC section 4).

The program is written in a Drake ``MathematicalProgram`` in *condensed* (single
shooting) form: the decision variables are ``Theta`` and ``Lambda`` only, and the poses
``x_o(k)`` are eliminated through the dynamics of eq. 7, which are exact cumulative
sums (see :mod:`drake_push.planning.problem`). This keeps the program small and
well-scaled, and lets one Python callback return the tracking cost with its exact
adjoint gradient; the effort term is folded into the same callback, ``Lambda >= 0`` a native
bounding box, the paper's cyclic angular gaps (eq. 8) a native linear constraint and
the exact robot-robot clearance one small callback with an analytic Jacobian.

The warm start of ``Lambda`` is the per-knot NNLS inverse of eq. 7 along the desired
trajectory (:meth:`PushingProblem.initial_lambda`).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import (
    IpoptSolver,
    MathematicalProgram,
    SnoptSolver,
    SolverOptions,
)

from drake_push.errors import ConfigError, SolverError
from drake_push.planning.clearance import (
    adjacent_distances_and_jacobian,
    adjacent_pairs,
    angular_gaps,
    centre_curve_perimeter,
    gap_matrix,
    min_robot_clearance,
    safe_angular_gap,
)
from drake_push.planning.problem import PushingProblem
from drake_push.scenario import OptimizerConfig, Scenario


def default_baseline(n: int) -> np.ndarray:
    """The paper's baseline for 3 robots, ``[7/4, 3/2, 5/4] pi``; for other n, robots
    ``pi / 4`` apart centred below the object (``3/2 pi``)."""
    return 1.5 * np.pi + (np.pi / 4) * ((n - 1) / 2 - np.arange(n))


def baseline_theta(scenario: Scenario) -> np.ndarray:
    if scenario.baseline_theta:
        return np.asarray(scenario.baseline_theta, dtype=float)
    return default_baseline(scenario.robots.count)


@dataclass
class ContactPlacementResult:
    """What the contact-placement program returns."""

    theta: np.ndarray  # Theta* (n,) [rad], robots in decreasing angle
    poses: np.ndarray  # predicted x_o(0..N), (N+1) x 3 [m, m, rad]
    desired_poses: np.ndarray  # x_d(0..N), (N+1) x 3
    cone_coefficients: np.ndarray  # Lambda, N x 2n [N]
    forces: np.ndarray  # F_c = Fhat Lambda per knot, N x 2n ([f_t, f_n] per robot) [N]
    cost: float  # J of eq. 6
    cost_tracking: float
    cost_effort: float
    success: bool
    status: str  # the solver's status
    solver: str
    evaluations: int  # number of tracking-cost evaluations (solver iterations are not exposed)
    solve_time_s: float  # wall time of the solve [s]
    min_robot_clearance_m: float  # smallest robot-robot clearance [m] (negative: overlap)
    min_angular_gap_rad: float  # smallest cyclic angular gap [rad]
    max_constraint_violation: float  # of the program's constraints at the answer
    initial_theta: np.ndarray
    baseline_theta: np.ndarray | None = None
    baseline_cost: float | None = None
    starts: int = 1
    all_costs: list[float] = field(default_factory=list)  # one per start (multi-start)

    def to_dict(self) -> dict:
        return {
            "theta": self.theta.tolist(),
            "cost": self.cost,
            "cost_tracking": self.cost_tracking,
            "cost_effort": self.cost_effort,
            "success": self.success,
            "status": self.status,
            "solver": self.solver,
            "evaluations": self.evaluations,
            "solve_time_s": self.solve_time_s,
            "min_robot_clearance_m": self.min_robot_clearance_m,
            "min_angular_gap_rad": self.min_angular_gap_rad,
            "max_constraint_violation": self.max_constraint_violation,
            "initial_theta": self.initial_theta.tolist(),
            "starts": self.starts,
            "all_costs": self.all_costs,
            "baseline": {
                "theta": None if self.baseline_theta is None else self.baseline_theta.tolist(),
                "cost": self.baseline_cost,
            },
        }


def _scalar_autodiff(value_and_gradient):
    """Wraps ``z -> (value, gradient)`` as a Drake cost callback (float or AutoDiffXd)."""

    def function(z):
        if z.dtype == object:
            value, gradient = value_and_gradient(ExtractValue(z).ravel())
            return AutoDiffXd(value, ExtractGradient(z).T @ gradient)
        return value_and_gradient(z)[0]

    return function


def _vector_autodiff(value_and_jacobian):
    """Wraps ``z -> (values, jacobian)`` as a Drake constraint callback."""

    def function(z):
        if z.dtype == object:
            values, jacobian = value_and_jacobian(ExtractValue(z).ravel())
            return InitializeAutoDiff(values, jacobian @ ExtractGradient(z)).ravel()
        return value_and_jacobian(z)[0]

    return function


class ContactOptimizer:
    """Builds the program of eq. 6-9 once and solves it from given initial ``Theta``.

    Args:
        scenario: the validated scenario; its ``optimizer`` section sets weights,
            knots, solver, gap constraint, tolerances.
        problem: the discretised problem (built from the scenario if omitted).
    """

    def __init__(self, scenario: Scenario, problem: PushingProblem | None = None):
        self.scenario = scenario
        self.config: OptimizerConfig = scenario.optimizer
        self.problem = problem or PushingProblem.from_scenario(scenario)
        self.n = scenario.robots.count
        self.N = self.problem.num_knots
        self._check_fit()
        self._programs: dict[bool, tuple] = {}
        self._evaluations = 0

    # -- feasibility of the request ------------------------------------------------
    def gap_lower_bound(self) -> float:
        """The eps of eq. 8 in use [rad]."""
        cfg = self.config
        if cfg.gap_constraint == "angular":
            if cfg.min_angular_gap > 0:
                return cfg.min_angular_gap
            return safe_angular_gap(
                self.problem.shape, self.problem.robot_radius, cfg.clearance_margin
            )
        return cfg.min_angular_gap  # with the exact clearance, eq. 8 only keeps the order

    def _check_fit(self):
        n, r = self.n, self.problem.robot_radius
        eps = self.gap_lower_bound()
        if n * eps > 2 * np.pi + 1e-12:
            raise ConfigError(
                "robots.count",
                f"{n} robots need {n} x {eps:.3f} rad of angular gap, more than 2 pi; "
                f"at most {int(2 * np.pi // eps) if np.isfinite(eps) and eps > 0 else 0} fit "
                "(lower robots.count or optimizer.min_angular_gap)",
            )
        if n >= 2:
            need = n * (2 * r + self.config.clearance_margin) if n > 2 else 0.0
            perimeter = centre_curve_perimeter(self.problem.shape, r)
            if need > perimeter:
                raise ConfigError(
                    "robots.count",
                    f"{n} robots of radius {r} m need {need:.3f} m around the object but "
                    f"the robots' centre curve is only {perimeter:.3f} m long; at most "
                    f"{int(perimeter // (2 * r + self.config.clearance_margin))} fit",
                )

    # -- program -------------------------------------------------------------------
    def _cost_value_and_gradient(self, z):
        # One callback for the whole of eq. 6: a native QuadraticCost on all of Lambda
        # would be evaluated by the solver interface in AutoDiffXd at O(dim^3) per call.
        self._evaluations += 1
        theta, lam = z[: self.n], z[self.n :].reshape(self.N, 2 * self.n)
        J, dtheta, dlam = self.problem.tracking_and_gradient(theta, lam)
        r_lam = self.problem.r * lam
        J += 0.5 * float(np.sum(r_lam * lam))
        return J, np.concatenate([dtheta, (dlam + r_lam).ravel()])

    def _clearance_value_and_jacobian(self, theta):
        return adjacent_distances_and_jacobian(self.problem.shape, theta, self.problem.robot_radius)

    def _build(self, fix_theta: bool):
        if fix_theta in self._programs:
            return self._programs[fix_theta]
        n, N = self.n, self.N
        prog = MathematicalProgram()
        theta = prog.NewContinuousVariables(n, "theta")
        lam = prog.NewContinuousVariables(N * 2 * n, "lambda")
        prog.AddBoundingBoxConstraint(0.0, np.inf, lam)
        theta_box = prog.AddBoundingBoxConstraint(
            np.full(n, -2 * np.pi), np.full(n, 4 * np.pi), theta
        )
        prog.AddCost(
            _scalar_autodiff(self._cost_value_and_gradient),
            vars=np.concatenate([theta, lam]),
            description="tracking + effort (eq. 6)",
        )
        if not fix_theta and n >= 2:
            D, thetabar = gap_matrix(n)
            eps = self.gap_lower_bound()
            prog.AddLinearConstraint(D, np.full(n, eps) - thetabar, np.full(n, np.inf), theta)
            if self.config.gap_constraint == "clearance":
                need = 2 * self.problem.robot_radius + self.config.clearance_margin
                m = len(adjacent_pairs(n))
                prog.AddConstraint(
                    _vector_autodiff(self._clearance_value_and_jacobian),
                    lb=np.full(m, need),
                    ub=np.full(m, np.inf),
                    vars=theta,
                    description="clearance",
                )
        self._programs[fix_theta] = (prog, theta, lam, theta_box)
        return self._programs[fix_theta]

    def _solver_and_options(self):
        cfg = self.config
        options = SolverOptions()
        if cfg.solver == "snopt":
            solver = SnoptSolver()
            sid = solver.solver_id()
            options.SetOption(sid, "Major optimality tolerance", cfg.tolerance)
            options.SetOption(sid, "Major feasibility tolerance", cfg.tolerance)
            options.SetOption(sid, "Major iterations limit", cfg.max_iterations)
            options.SetOption(sid, "Iterations limit", 100 * cfg.max_iterations)
        elif cfg.solver == "ipopt":
            solver = IpoptSolver()
            sid = solver.solver_id()
            options.SetOption(sid, "tol", cfg.tolerance)
            options.SetOption(sid, "max_iter", cfg.max_iterations)
            options.SetOption(sid, "print_level", 0)
        else:
            raise ConfigError("optimizer.solver", f"must be snopt or ipopt, got '{cfg.solver}'")
        if not solver.available() or not solver.enabled():
            raise SolverError(cfg.solver, "unavailable", "this pydrake build cannot run it")
        return solver, options

    @staticmethod
    def _status(solver_name: str, result) -> str:
        details = result.get_solver_details()
        name = result.get_solution_result().name
        if solver_name == "snopt":
            return f"{name} (SNOPT info {details.info})"
        return f"{name} (IPOPT {details.ConvertStatusToString()})"

    def solve(self, theta0=None, *, fix_theta: bool = False) -> ContactPlacementResult:
        """Solves from ``theta0`` (default: the scenario's initial or baseline Theta).

        With ``fix_theta`` the angles stay at ``theta0`` and only ``Lambda`` is
        optimised: this is how the baseline configuration's cost is evaluated.
        """
        if theta0 is None:
            theta0 = self.config.initial_theta or baseline_theta(self.scenario)
        theta0 = np.asarray(theta0, dtype=float)
        if theta0.shape != (self.n,) or not np.all(np.isfinite(theta0)):
            raise ConfigError("theta", f"needs {self.n} finite angles [rad], got {theta0}")
        prog, theta, lam, theta_box = self._build(fix_theta)
        if fix_theta:
            theta_box.evaluator().set_bounds(theta0, theta0)
        solver, options = self._solver_and_options()
        guess = np.concatenate([theta0, self.problem.initial_lambda(theta0).ravel()])
        self._evaluations = 0
        start = time.perf_counter()
        result = solver.Solve(prog, guess, options)
        elapsed = time.perf_counter() - start
        z = result.GetSolution(np.concatenate([theta, lam]))
        th, L = z[: self.n], z[self.n :].reshape(self.N, 2 * self.n)
        L = np.maximum(L, 0.0)  # remove round-off below the bound
        violation = 0.0
        for binding in prog.GetAllConstraints():
            value = result.EvalBinding(binding)
            lb, ub = binding.evaluator().lower_bound(), binding.evaluator().upper_bound()
            violation = max(violation, float(np.max(np.maximum(lb - value, value - ub), initial=0)))
        p = self.problem
        tracking = p.tracking(th, L)
        effort = p.effort(L)
        return ContactPlacementResult(
            theta=th,
            poses=p.predict(th, L),
            desired_poses=p.X_d,
            cone_coefficients=L,
            forces=L @ p.Fhat.T,
            cost=tracking + effort,
            cost_tracking=tracking,
            cost_effort=effort,
            success=bool(result.is_success()),
            status=self._status(self.config.solver, result),
            solver=self.config.solver,
            evaluations=self._evaluations,
            solve_time_s=elapsed,
            min_robot_clearance_m=min_robot_clearance(p.shape, th, p.robot_radius),
            min_angular_gap_rad=float(angular_gaps(th).min()) if self.n > 1 else 2 * np.pi,
            max_constraint_violation=violation,
            initial_theta=theta0,
        )

    def random_initial_theta(self, rng: np.random.Generator) -> np.ndarray:
        """A random ordered configuration whose cyclic gaps all exceed eq. 8's eps."""
        n = self.n
        eps = max(self.gap_lower_bound(), 0.0)
        if self.config.gap_constraint == "clearance":
            eps = max(
                eps, safe_angular_gap(self.problem.shape, self.problem.robot_radius, 0.0) * 0.5
            )
        spare = max(2 * np.pi - n * eps, 0.0)
        gaps = eps + spare * rng.dirichlet(np.ones(n))
        start = rng.uniform(0.0, 2 * np.pi)
        return start - np.concatenate([[0.0], np.cumsum(gaps[:-1])])


def _solve_one(args):
    scenario, theta0 = args
    return ContactOptimizer(scenario).solve(theta0)


def optimize_contacts(
    scenario: Scenario,
    *,
    starts: int | None = None,
    workers: int | None = None,
    with_baseline: bool = True,
) -> ContactPlacementResult:
    """Theta* for a scenario: the best of ``starts`` local solves (the first from the
    scenario's initial Theta, the others random), plus the baseline's cost.

    Args:
        scenario: validated scenario.
        starts: number of initial configurations (default ``optimizer.starts``).
        workers: processes for multi-start (default: the number of CPUs, at most starts).
        with_baseline: also evaluate the cost at the baseline configuration.

    Returns:
        The best successful :class:`ContactPlacementResult`.

    Raises:
        SolverError: when no start succeeds (the message carries the solver status).
    """
    starts = starts or scenario.optimizer.starts
    if starts < 1:
        raise ConfigError("starts", f"must be >= 1, got {starts}")
    optimizer = ContactOptimizer(scenario)
    rng = np.random.default_rng(scenario.optimizer.seed)
    initial = [None] + [optimizer.random_initial_theta(rng) for _ in range(starts - 1)]
    total_start = time.perf_counter()
    if starts == 1:
        results = [optimizer.solve(initial[0])]
    else:
        first = optimizer.config.initial_theta or baseline_theta(scenario)
        initial[0] = np.asarray(first, dtype=float)
        workers = workers or min(starts, os.cpu_count() or 1)
        if workers > 1:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                results = list(pool.map(_solve_one, [(scenario, th) for th in initial]))
        else:
            results = [optimizer.solve(th) for th in initial]
    good = [r for r in results if r.success]
    if not good:
        worst = results[0]
        raise SolverError(worst.solver, worst.status, f"no start of {starts} succeeded")
    best = min(good, key=lambda r: r.cost)
    best.starts = starts
    best.all_costs = [r.cost if r.success else float("nan") for r in results]
    if starts > 1:
        best.solve_time_s = time.perf_counter() - total_start
    if with_baseline:
        base = baseline_theta(scenario)
        best.baseline_theta = base
        best.baseline_cost = optimizer.solve(base, fix_theta=True).cost
    return best
