"""Task-oriented contact placement ``Theta*`` (paper eq. 6-9, SPEC section 4).

The program of eq. 6-9 is solved in *reduced space* (variable projection): a Drake
``MathematicalProgram`` over the contact angles ``Theta`` alone, solved by SNOPT (or
IPOPT), whose cost is the optimal value of the inner problem over ``Lambda``,

    J*(Theta) = min_{Lambda >= 0} J(Theta, Lambda)        (eq. 6, with eq. 7 substituted),

computed by :func:`~drake_push.planning.force_solver.solve_forces`. The bound
``Lambda >= 0`` does not depend on ``Theta``, so by the envelope theorem the exact
gradient of ``J*`` is the partial gradient ``dJ/dTheta`` at ``Lambda*``, which
:meth:`PushingProblem.tracking_and_gradient` gives by an adjoint pass. The paper's
cyclic angular gaps (eq. 8) are a native linear constraint and the exact robot-robot
clearance a small callback with an analytic Jacobian.

Why not hand SNOPT all of ``(Theta, Lambda)``: with N = 100 and 3 robots that is 603
variables, ~600 of them superbasic, and the problem is ill-conditioned (tracking
weights 1e4 against effort weights 1); measured here, SNOPT's quasi-Newton then runs
past 5000 major iterations (116 s) without converging. The inner problem, in
contrast, is nearly linear least squares and Gauss-Newton solves it in 3-6 steps; the
outer problem has 2-3 variables. The optimum is the same (see the tests, which compare
with a plain direct transcription).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff
from pydrake.solvers import (
    IpoptSolver,
    MathematicalProgram,
    SnoptSolver,
    SolverOptions,
)
from threadpoolctl import threadpool_limits

from drake_push.errors import ConfigError, SolverError
from drake_push.planning.authority import authority
from drake_push.planning.clearance import (
    adjacent_distances_and_jacobian,
    adjacent_pairs,
    angular_gaps,
    centre_curve_perimeter,
    gap_matrix,
    min_robot_clearance,
    robots_that_fit,
    safe_angular_gap,
)
from drake_push.planning.force_solver import ForceSolution, solve_forces
from drake_push.planning.problem import (
    PushingProblem,
    holding_orientation_weight,
    orientation_weight,
    segment_starts,
    slide_weight,
)
from drake_push.planning.repositioning import RepositioningPath
from drake_push.scenario import OptimizerConfig, Scenario, replace

TRACKABLE_PLAN_RMS = 0.01  # a plan predicting at most this RMS error is trackable (SPEC 9) [m]
WARM_START_TOLERANCE = 1e-4  # of the fixed-contacts solve that warm-starts a schedule [-]
WARM_START_MIN_KNOTS = 10  # ... on a quarter of the knots, at least this many [-]


def default_baseline(n: int) -> np.ndarray:
    """The paper's baseline for 3 robots, ``[7/4, 3/2, 5/4] pi``; for other n, robots
    ``min(pi / 4, 2 pi / n)`` apart centred below the object (``3/2 pi``)."""
    spacing = min(np.pi / 4, 2 * np.pi / n)
    return 1.5 * np.pi + spacing * ((n - 1) / 2 - np.arange(n))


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
    evaluations: int  # evaluations of J*(Theta) by the outer solver (iterations are not exposed)
    inner_iterations: int  # Gauss-Newton iterations of the inner problem, all evaluations
    solve_time_s: float  # wall time of the solve [s]
    min_robot_clearance_m: float  # smallest robot-robot clearance [m] (negative: overlap)
    min_angular_gap_rad: float  # smallest cyclic angular gap [rad]
    max_constraint_violation: float  # of the program's constraints at the answer
    initial_theta: np.ndarray
    baseline_theta: np.ndarray | None = None
    baseline_cost: float | None = None
    baseline_converged: bool | None = None  # False: baseline_cost is an upper bound
    starts: int = 1
    all_costs: list[float] = field(default_factory=list)  # one per start (multi-start)
    # contact schedules (optimizer.segments > 1): each segment's Theta (K, n) [rad], its
    # first row is ``theta``; the task times of the switches (K - 1) [s]; the travel term
    segment_theta: np.ndarray | None = None
    switch_times: np.ndarray | None = None
    cost_travel: float = 0.0
    # the re-positioning between segments (planning/repositioning.py): the time the task
    # clock stands still for it in all [s], and the closest two robots come on the way [m]
    pause_time_s: float = 0.0
    reposition_clearance_m: float | None = None
    # optimizer.slide_weight > 0: the slide term J_slide, part of ``cost`` [-]
    cost_slide: float = 0.0
    # no-slip teams with the default orientation weight (planning/no_slip.py): "holding"
    # or "turning", the weight it stands for [1/rad^2], and the holding plan's share of
    # each robot's moving knots past the holdable angle while the path turns [-]
    orientation: str = ""
    orientation_weight: float | None = None
    steep_turning_share: list[float] = field(default_factory=list)
    # plans with authority (planning/authority.py, optimizer.authority_margin): the plan's
    # wrench authority [-] (None: not measured, a schedule, or no knot with a force) and
    # its re-plan within narrowed friction cones: None = not needed, True = that plan is
    # this one, False = tried and not kept (not trackable, or short of the margin too), or
    # it failed
    authority: float | None = None
    authority_replanned: bool | None = None

    @property
    def segments(self) -> int:
        return 1 if self.segment_theta is None else len(self.segment_theta)

    def rms_position_error(self) -> float:
        """RMS of the plan's own predicted position error over the knots 1..N [m]: the
        plan is *trackable* (SPEC section 9) when this is at most 1 cm."""
        e = np.linalg.norm(self.poses[1:, :2] - self.desired_poses[1:, :2], axis=1)
        return float(np.sqrt(np.mean(e**2)))

    def to_dict(self) -> dict:
        return {
            "theta": self.theta.tolist(),
            "plan_rms_position_error_m": self.rms_position_error(),
            "cost": self.cost,
            "cost_tracking": self.cost_tracking,
            "cost_effort": self.cost_effort,
            "success": self.success,
            "status": self.status,
            "solver": self.solver,
            "evaluations": self.evaluations,
            "inner_iterations": self.inner_iterations,
            "solve_time_s": self.solve_time_s,
            "min_robot_clearance_m": self.min_robot_clearance_m,
            "min_angular_gap_rad": self.min_angular_gap_rad,
            "max_constraint_violation": self.max_constraint_violation,
            "initial_theta": self.initial_theta.tolist(),
            "starts": self.starts,
            "all_costs": self.all_costs,
            "segments": self.segments,
            "segment_theta": None if self.segment_theta is None else self.segment_theta.tolist(),
            "switch_times": None if self.switch_times is None else self.switch_times.tolist(),
            "cost_travel": self.cost_travel,
            "cost_slide": self.cost_slide,
            "orientation": self.orientation,
            "orientation_weight": self.orientation_weight,
            "steep_turning_share": self.steep_turning_share,
            "authority": self.authority,
            "authority_replanned": self.authority_replanned,
            "pause_time_s": self.pause_time_s,
            "reposition_clearance_m": self.reposition_clearance_m,
            "baseline": {
                "theta": None if self.baseline_theta is None else self.baseline_theta.tolist(),
                "cost": self.baseline_cost,
                "converged": self.baseline_converged,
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
        theta_bounds: optional ``(lower, upper)`` (n,) bounds on each angle [rad]
            (default: every angle in ``[-2 pi, 4 pi]``), e.g. the arcs a re-plan must
            keep its robots in (:mod:`drake_push.planning.replan`).
    """

    def __init__(
        self,
        scenario: Scenario,
        problem: PushingProblem | None = None,
        *,
        theta_bounds: tuple[np.ndarray, np.ndarray] | None = None,
    ):
        self.scenario = scenario
        self.theta_bounds = theta_bounds
        self.config: OptimizerConfig = scenario.optimizer
        self.problem = problem or PushingProblem.from_scenario(scenario)
        self.n = scenario.robots.count
        self.N = self.problem.num_knots
        segs = self.problem.segments
        self.K = 1 if segs is None else int(segs.max()) + 1  # contact segments
        # the robots' centre curve [m]: the fit check's room and the travel cost's radius
        self._perimeter = centre_curve_perimeter(self.problem.shape, self.problem.robot_radius)
        self._check_fit()
        self._program = self._free_program = None
        self._cache: list[tuple[np.ndarray, ForceSolution]] = []  # recent inner solutions
        self._evaluations = self._inner_iterations = self._inner_failures = 0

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
            spacing = 2 * r + self.config.clearance_margin
            fit = robots_that_fit(self.problem.shape, r, spacing)
            if n > fit:
                raise ConfigError(
                    "robots.count",
                    f"{n} robots of radius {r} m cannot all be {spacing:.3f} m apart (centre "
                    f"to centre, optimizer.clearance_margin included) around this object; "
                    f"at most {fit} fit",
                )
            need = n * (2 * r + self.config.clearance_margin) if n > 2 else 0.0
            perimeter = self._perimeter
            if need > perimeter:
                raise ConfigError(
                    "robots.count",
                    f"{n} robots of radius {r} m need {need:.3f} m around the object but "
                    f"the robots' centre curve is only {perimeter:.3f} m long; at most "
                    f"{int(perimeter // (2 * r + self.config.clearance_margin))} fit",
                )

    # -- program -------------------------------------------------------------------
    def inner(self, theta: np.ndarray, max_iterations: int = 20) -> ForceSolution:
        """``Lambda*(Theta)``, warm-started from the previous inner solution."""
        theta = np.array(theta, dtype=float)
        warm = None
        if self._cache:  # warm start from the nearest configuration solved so far
            near_theta, warm = min(self._cache, key=lambda e: np.max(np.abs(e[0] - theta)))
            if np.array_equal(near_theta, theta) and (warm.converged or max_iterations <= 20):
                return warm  # solvers re-evaluate the same point
        lam0, active0 = (warm.lam, warm.active) if warm is not None else (None, None)
        solution = solve_forces(self.problem, theta, lam0, active0, max_iterations=max_iterations)
        if not solution.converged and warm is not None:
            # the warm start may come from a poor trial point: try the cold start too
            cold = solve_forces(self.problem, theta, max_iterations=max_iterations)
            self._inner_iterations += solution.iterations
            solution = min(solution, cold, key=lambda s: (not s.converged, s.cost))
        self._inner_iterations += solution.iterations
        if not solution.converged:
            self._inner_failures += 1
        self._cache = [*self._cache[-7:], (theta, solution)]
        return solution

    def _shaped(self, theta) -> np.ndarray:
        """The program's flat variables as the problem's Theta: (n,) or (K, n)."""
        theta = np.asarray(theta, dtype=float)
        return theta if self.K == 1 else theta.reshape(self.K, self.n)

    def travel_cost_and_gradient(self, theta) -> tuple[float, np.ndarray]:
        """``sum_s sum_i 1/2 w (rho (theta_{s+1,i} - theta_{s,i}))^2`` of a (K, n)
        schedule and its gradient: the robots' way round the object between segments,
        ``rho`` the mean radius of the robots' centre curve (its perimeter / 2 pi) and
        ``w = optimizer.travel_weight`` [1/m^2]."""
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 1:
            return 0.0, np.zeros_like(theta)
        rho = self._perimeter / (2 * np.pi)
        w = self.config.travel_weight * rho**2
        step = np.diff(theta, axis=0)  # (K - 1, n)
        gradient = np.zeros_like(theta)
        gradient[1:] += w * step
        gradient[:-1] -= w * step
        return 0.5 * w * float(np.sum(step**2)), gradient

    def reduced_cost_and_gradient(self, theta) -> tuple[float, np.ndarray]:
        """The program's cost ``J*(Theta) = min_{Lambda >= 0} J(Theta, Lambda)`` (plus the
        schedule's travel cost) and its gradient w.r.t. the flat ``Theta`` (the envelope
        theorem's partial gradient at ``Lambda*``): what the NLP solver sees."""
        return self._reduced_cost(theta)

    def _reduced_cost(self, theta):
        self._evaluations += 1
        theta = self._shaped(theta)
        solution = self.inner(theta)
        _, dtheta, _ = self.problem.tracking_and_gradient(theta, solution.lam)
        if self.problem.slide_weight > 0:
            dtheta = dtheta + self.problem.slide_and_gradient(theta, solution.lam)[1]
        travel, dtravel = self.travel_cost_and_gradient(theta)
        return solution.cost + travel, (dtheta + dtravel).ravel()

    def _clearance_value_and_jacobian(self, theta):
        return adjacent_distances_and_jacobian(self.problem.shape, theta, self.problem.robot_radius)

    def _corner_value_and_jacobian(self, theta):
        value, rate = self.problem.shape.corner_distance(theta, self.problem.robot_radius)
        return value, np.diag(rate)

    @property
    def _keeps_off_corners(self) -> bool:
        return hasattr(self.problem.shape, "corner_distance") and self.config.corner_margin > 0

    def off_corners(self, theta) -> np.ndarray:
        """``theta`` with every angle closer than ``optimizer.corner_margin`` to a corner
        moved to the nearest angle that is not (on a 0.1 degree grid) [rad]: the start
        of the corner-margin solve, on the sides the unconstrained optimum chose."""
        theta = np.array(theta, dtype=float)
        if not self._keeps_off_corners:
            return theta
        grid = np.linspace(0.0, 2 * np.pi, 3600, endpoint=False)
        value, _ = self.problem.shape.corner_distance(grid, self.problem.robot_radius)
        ok = grid[value >= self.config.corner_margin * (1 + 1e-6)]
        if ok.size == 0:
            return theta
        flat = theta.ravel()
        value, _ = self.problem.shape.corner_distance(flat, self.problem.robot_radius)
        for k in np.flatnonzero(value < self.config.corner_margin):
            step = np.mod(ok - flat[k] + np.pi, 2 * np.pi) - np.pi  # signed, wrapped
            flat[k] += step[np.argmin(np.abs(step))]
        return flat.reshape(theta.shape)

    def _build(self, corners: bool = True):
        """The program (cached); ``corners=False`` without the corner-margin constraint."""
        if not corners:
            if self._free_program is None:
                self._free_program = self._build_program(corners=False)
            return self._free_program
        if self._program is None:
            self._program = self._build_program(corners=True)
        return self._program

    def _build_program(self, corners: bool):
        n, K = self.n, self.K
        prog = MathematicalProgram()
        theta = prog.NewContinuousVariables(K * n, "theta")  # segment by segment
        lower, upper = self.theta_bounds or (np.full(n, -2 * np.pi), np.full(n, 4 * np.pi))
        prog.AddBoundingBoxConstraint(np.tile(lower, K), np.tile(upper, K), theta)
        prog.AddCost(_scalar_autodiff(self._reduced_cost), vars=theta, description="J*(Theta)")
        D, thetabar = gap_matrix(n)
        eps = self.gap_lower_bound()
        for s in range(K if n >= 2 else 0):  # eq. 8 and the clearance in every segment
            segment = theta[s * n : (s + 1) * n]
            prog.AddLinearConstraint(D, np.full(n, eps) - thetabar, np.full(n, np.inf), segment)
            if self.config.gap_constraint == "clearance":
                need = 2 * self.problem.robot_radius + self.config.clearance_margin
                m = len(adjacent_pairs(n))
                prog.AddConstraint(
                    _vector_autodiff(self._clearance_value_and_jacobian),
                    lb=np.full(m, need),
                    ub=np.full(m, np.inf),
                    vars=segment,
                    description=f"clearance (segment {s})",
                )
        if corners and self._keeps_off_corners:
            # polygons: keep every contact on a side, corner_margin from its ends (a corner
            # pushes a robot round it: Polygon.corner_distance)
            for s in range(K):
                prog.AddConstraint(
                    _vector_autodiff(self._corner_value_and_jacobian),
                    lb=np.full(n, self.config.corner_margin),
                    ub=np.full(n, np.inf),
                    vars=theta[s * n : (s + 1) * n],
                    description=f"corner margin (segment {s})",
                )
        return (prog, theta)

    def _solver_and_options(self):
        cfg = self.config
        options = SolverOptions()
        if cfg.solver == "snopt":
            solver = SnoptSolver()
            sid = solver.solver_id()
            options.SetOption(sid, "Major optimality tolerance", cfg.tolerance)
            options.SetOption(sid, "Major feasibility tolerance", cfg.tolerance)
            options.SetOption(sid, "Major iterations limit", cfg.max_iterations)
            # Keeps trial steps within ~0.5 rad: far-off trial configurations cost many
            # inner iterations and are rejected anyway.
            options.SetOption(sid, "Major step limit", 0.1)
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

    def _stalled(self, result) -> bool:
        return (
            not result.is_success()
            and self.config.solver == "snopt"
            and result.get_solver_details().info == 41
        )

    @staticmethod
    def _status(solver_name: str, result) -> str:
        details = result.get_solver_details()
        name = result.get_solution_result().name
        if solver_name == "snopt":
            return f"{name} (SNOPT info {details.info})"
        return f"{name} (IPOPT {details.ConvertStatusToString()})"

    def _check_theta(self, theta0) -> np.ndarray:
        if theta0 is None:
            theta0 = self.config.initial_theta or baseline_theta(self.scenario)
        theta0 = np.asarray(theta0, dtype=float)
        if self.K > 1 and theta0.shape == (self.n,):
            theta0 = np.tile(theta0, (self.K, 1))  # every segment starts from the same Theta
        elif theta0.ndim == 2 and theta0.shape[1] == self.n and len(theta0) != self.K:
            theta0 = resample_schedule(theta0, self.K)
        shape = (self.n,) if self.K == 1 else (self.K, self.n)
        if theta0.shape != shape or not np.all(np.isfinite(theta0)):
            raise ConfigError("theta", f"needs {shape} finite angles [rad], got {theta0}")
        return theta0

    def evaluate(self, theta) -> ContactPlacementResult:
        """The configuration ``theta`` as given, with only ``Lambda`` optimised: this
        is how the baseline's (and the paper's) cost is evaluated."""
        theta = self._check_theta(theta)
        self._cache = []
        self._inner_iterations = self._inner_failures = 0
        start = time.perf_counter()
        with threadpool_limits(1, user_api="blas"):
            solution = self.inner(theta, max_iterations=200)  # cold start: allow more steps
        elapsed = time.perf_counter() - start
        status = (
            f"inner solve converged (KKT residual {solution.kkt_residual:.1e})"
            if solution.converged
            else f"inner solve not converged (KKT residual {solution.kkt_residual:.1e})"
        )
        return self._result(
            theta, solution, theta, solution.converged, status, "gauss-newton", 0.0, elapsed
        )

    def solve(self, theta0=None) -> ContactPlacementResult:
        """Solves from ``theta0`` (default: the scenario's initial or baseline Theta)."""
        theta0 = self._check_theta(theta0)
        prog, theta = self._build()
        solver, options = self._solver_and_options()
        self._cache = []
        self._evaluations = self._inner_iterations = self._inner_failures = 0
        start = time.perf_counter()
        with threadpool_limits(1, user_api="blas"):  # small dense systems: threads only contend
            first = theta0.ravel()
            if self._keeps_off_corners:
                # polygons: the optimum without the corner margin chooses the sides (its
                # robots often sit at corners, the ends of the largest lever arms); moved
                # off the corners it starts the solve with the margin, which cannot cross
                # a corner (Polygon.corner_distance)
                free, free_theta = self._build(corners=False)
                loose = solver.Solve(free, first, options)
                first = self.off_corners(loose.GetSolution(free_theta))
            result = solver.Solve(prog, first, options)
            if self._stalled(result):
                # SNOPT info 41 ("current point cannot be improved"): its line search met
                # the inner solve's round-off (~1e-10 of J). A restart from that point
                # with a fresh Hessian approximation settles it (or reports a real failure).
                result = solver.Solve(prog, result.GetSolution(theta), options)
        th = self._shaped(result.GetSolution(theta))
        solution = self.inner(th, max_iterations=200)  # the answer: converge it fully
        elapsed = time.perf_counter() - start
        violation = 0.0
        for binding in prog.GetAllConstraints():
            value = result.EvalBinding(binding)
            lb, ub = binding.evaluator().lower_bound(), binding.evaluator().upper_bound()
            violation = max(violation, float(np.max(np.maximum(lb - value, value - ub), initial=0)))
        status = self._status(self.config.solver, result)
        success = bool(result.is_success()) and solution.converged
        tolerance = _stall_violation_tolerance(self.config)
        if self._stalled(result) and solution.converged and violation <= tolerance:
            # Stalled again after the restart (seen on paper_polynomial_3: the point is the
            # optimum that 8 random starts find, to 1e-11 of J). A feasible point that SNOPT
            # cannot improve twice is accepted, and the status says so.
            success = True
            status += "; stalled again after a restart, accepted: feasible, inner solve converged"
        if self._inner_failures:
            status += (
                f"; the inner solve stopped early at {self._inner_failures} trial point(s),"
                " whose cost is then an upper bound"
            )
        return self._result(
            th, solution, theta0, success, status, self.config.solver, violation, elapsed
        )

    def _result(self, th, solution, theta0, success, status, solver, violation, elapsed):
        p = self.problem
        L = solution.lam
        # the same configuration, shifted by whole turns so that theta_1 lies in [0, 2 pi)
        # (every segment by the same turns: their differences are the robots' ways round)
        th = np.asarray(th, dtype=float)
        th = th - 2 * np.pi * np.floor(th.flat[0] / (2 * np.pi))
        tracking = p.tracking(th, L)
        effort = p.effort(L)
        slide = p.slide(th, L)
        travel, _ = self.travel_cost_and_gradient(th)
        first = th if th.ndim == 1 else th[0]
        segments = None if th.ndim == 1 else th
        switches, pause, clearance = None, 0.0, None
        if segments is not None:  # the task time at which each later segment starts
            switches = segment_starts(p.segments) * p.dt
            pause, clearance = self.repositioning(segments)
        return ContactPlacementResult(
            theta=first,
            poses=p.predict(th, L),
            desired_poses=p.X_d,
            cone_coefficients=L,
            forces=L @ p.Fhat.T,
            cost=tracking + effort + travel + slide,  # + 0.0 when the slide term is off
            cost_tracking=tracking,
            cost_effort=effort,
            success=success,
            status=status,
            solver=solver,
            evaluations=self._evaluations,
            inner_iterations=self._inner_iterations,
            solve_time_s=elapsed,
            min_robot_clearance_m=min(
                min_robot_clearance(p.shape, row, p.robot_radius) for row in np.atleast_2d(th)
            ),
            min_angular_gap_rad=min(float(angular_gaps(row).min()) for row in np.atleast_2d(th))
            if self.n > 1
            else 2 * np.pi,
            max_constraint_violation=violation,
            initial_theta=theta0,
            segment_theta=segments,
            switch_times=switches,
            cost_travel=travel,
            pause_time_s=pause,
            reposition_clearance_m=clearance,
            cost_slide=slide,
        )

    def repositioning_paths(self, schedule) -> list[RepositioningPath]:
        """The robots' paths between consecutive segments of a (K, n) ``schedule``, at
        the closed loop's ``controller.reposition_standoff`` and ``reposition_speed``."""
        c = self.scenario.controller
        return [
            RepositioningPath(
                self.problem.shape,
                self.problem.robot_radius,
                a,
                b,
                c.reposition_standoff,
                c.reposition_speed,
            )
            for a, b in pairwise(schedule)
        ]

    def repositioning(self, schedule) -> tuple[float, float]:
        """``(pause, clearance)``: the paths' total duration [s] and the smallest
        robot-robot clearance along them (:attr:`RepositioningPath.clearance`) [m]."""
        paths = self.repositioning_paths(schedule)
        return (
            float(sum(path.duration for path in paths)),
            min((path.clearance for path in paths), default=float("inf")),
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


def _stall_violation_tolerance(config: OptimizerConfig) -> float:
    """Largest constraint violation (clearance [m], angular gaps [rad]) accepted at a
    twice-stalled SNOPT point: ten times the optimiser's tolerance, at least 1e-6."""
    return max(10 * config.tolerance, 1e-6)


def _solve_one(args):
    scenario, theta0 = args
    return ContactOptimizer(scenario).solve(theta0)


def optimize_contacts(
    scenario: Scenario,
    *,
    starts: int | None = None,
    workers: int | None = None,
    with_baseline: bool = True,
    initial_theta=None,
) -> ContactPlacementResult:
    """Theta* for a scenario: the best of ``starts`` local solves (the first from the
    scenario's initial Theta, the others random), plus the baseline's cost. A no-slip
    team with the default orientation weight gets the plan that holds the orientation
    or the one that turns it (:mod:`drake_push.planning.no_slip`; the result's
    ``orientation``).

    With fixed contacts (``optimizer.segments`` 1), a plan that is not trackable (its
    predicted RMS error above :data:`TRACKABLE_PLAN_RMS`), or no plan at all because every
    start failed, is planned again from ``optimizer.retry_starts`` starts (the first the
    same as before, the others random from ``optimizer.seed``); the plan with the lower
    predicted RMS is kept, so a retry never makes the plan worse (:func:`_retried`). A
    trackable first plan is returned as it is. The result's ``starts`` says how many
    starts its plan had.

    Args:
        scenario: validated scenario.
        starts: number of initial configurations (default ``optimizer.starts``).
        workers: processes for multi-start (default: the number of CPUs, at most starts).
        with_baseline: also evaluate the cost at the baseline configuration.
        initial_theta: the first start's Theta (default ``optimizer.initial_theta`` or the
            baseline), (n,), or a schedule (K', n) resampled to the scenario's segments.

    Returns:
        The best successful :class:`ContactPlacementResult`.

    Raises:
        SolverError: when no start succeeds (the message carries the solver status).
    """
    kwargs = dict(
        starts=starts, workers=workers, with_baseline=with_baseline, initial_theta=initial_theta
    )
    retry = scenario.optimizer.retry_starts
    if scenario.optimizer.segments != 1:
        return _optimize_contacts(scenario, **kwargs)
    if retry <= (starts or scenario.optimizer.starts):
        plan = _optimize_contacts(scenario, **kwargs)
    else:
        plan = _retried(scenario, retry, **kwargs)
    return _with_authority(scenario, plan, **kwargs)


def plan_authority(scenario: Scenario, plan: ContactPlacementResult) -> float:
    """The wrench authority of a fixed-contacts ``plan`` (:mod:`drake_push.planning.authority`)
    with the scenario's friction cones, at the plan's own cone coefficients; NaN when no
    knot of the plan has a force."""
    return authority(PushingProblem.from_scenario(scenario), plan.theta, plan.cone_coefficients)


def _full_cones_plan(scenario: Scenario, theta: np.ndarray) -> ContactPlacementResult:
    """The plan at ``theta`` with the scenario's own friction cones, as the loop will
    follow it: for a no-slip team with the default weight the holding plan where it
    passes the check, else the turning one (the rule the loop's reference follows,
    :func:`~drake_push.planning.no_slip.orientation_choice`), with its orientation fields."""
    from drake_push.planning.no_slip import chooses_orientation, orientation_choice

    if not chooses_orientation(scenario):
        return ContactOptimizer(scenario).evaluate(theta)
    holds, share, weight, plan = orientation_choice(scenario, theta)
    if not holds:
        turning = replace(scenario, optimizer={"q_orientation": weight})
        plan = ContactOptimizer(turning).evaluate(theta)
    plan.orientation = "holding" if holds else "turning"
    plan.orientation_weight = weight
    plan.steep_turning_share = share
    return plan


def _with_authority(
    scenario: Scenario, plan: ContactPlacementResult, **kwargs
) -> ContactPlacementResult:
    """:func:`optimize_contacts`'s margin (``optimizer.authority_margin``): a plan with
    less wrench authority than the margin is planned again from its own Theta within
    friction cones narrowed to ``optimizer.authority_friction`` times mu, so that its
    forces keep off the cones' edges. That plan, evaluated with the full cones, replaces
    it where it is trackable and its authority meets the margin (``docs/authority.md``).
    ``plan.authority`` is measured in any case (None where no knot has a force: nothing
    to re-plan for); ``plan.authority_replanned`` says what the margin did.

    A kept re-plan's cost, forces, predicted poses (and a no-slip team's orientation
    choice) are the full cones'; its solver record (status, evaluations, starts and
    ``all_costs``) is the narrowed program's, and its solve time both solves'."""
    opt = scenario.optimizer
    value = plan_authority(scenario, plan)
    plan.authority = value if np.isfinite(value) else None
    if plan.authority is None or opt.authority_margin <= 0:
        return plan
    if plan.authority >= opt.authority_margin or scenario.friction.robot_object == 0:
        return plan  # (frictionless cones cannot be narrowed)
    mu = scenario.friction.robot_object * opt.authority_friction
    narrowed = replace(scenario, friction={"robot_object": mu})
    plan.authority_replanned = False
    try:
        again = _optimize_contacts(
            narrowed, **{**kwargs, "initial_theta": plan.theta, "with_baseline": False}
        )
    except SolverError:
        return plan
    full = _full_cones_plan(scenario, again.theta)
    if not full.success or full.rms_position_error() > TRACKABLE_PLAN_RMS:
        return plan
    full.authority = plan_authority(scenario, full)
    if not full.authority >= opt.authority_margin:  # (NaN: not kept either)
        return plan
    for name in ("solver", "evaluations", "inner_iterations", "starts", "all_costs"):
        setattr(full, name, getattr(again, name))
    full.status = (
        f"{again.status}; planned again from the first plan (authority {plan.authority:.3f})"
        f" within cones at {opt.authority_friction:g} mu (optimizer.authority_margin)"
    )
    full.success = again.success
    full.initial_theta = again.initial_theta
    full.solve_time_s = plan.solve_time_s + again.solve_time_s
    full.max_constraint_violation = again.max_constraint_violation
    full.authority_replanned = True
    if plan.baseline_theta is not None:
        full.baseline_theta, full.baseline_cost = plan.baseline_theta, plan.baseline_cost
        full.baseline_converged = plan.baseline_converged
    return full


def _retried(scenario: Scenario, retry: int, **kwargs) -> ContactPlacementResult:
    """:func:`optimize_contacts`'s retry: the plan of ``kwargs``' starts if it is
    trackable, else the one of ``retry`` starts where its predicted RMS is lower (or the
    first failed). Raises the first attempt's :class:`SolverError` when both fail."""
    try:
        plan = _optimize_contacts(scenario, **kwargs)
    except SolverError as error:
        plan, failure = None, error
    if plan is not None and plan.rms_position_error() <= TRACKABLE_PLAN_RMS:
        return plan
    try:
        again = _optimize_contacts(scenario, **{**kwargs, "starts": retry})
    except SolverError:
        if plan is None:
            raise failure from None
        return plan
    if plan is None or again.rms_position_error() < plan.rms_position_error():
        return again
    return plan


def _optimize_contacts(
    scenario: Scenario,
    *,
    starts: int | None = None,
    workers: int | None = None,
    with_baseline: bool = True,
    initial_theta=None,
) -> ContactPlacementResult:
    """:func:`optimize_contacts` without the retry (every plan it makes on the way, e.g.
    a no-slip team's two and the paper program's start of the slide term, is this)."""
    from drake_push.planning.no_slip import chooses_orientation

    if chooses_orientation(scenario):
        return _no_slip_plan(
            scenario,
            starts=starts,
            workers=workers,
            with_baseline=with_baseline,
            initial_theta=initial_theta,
        )
    if scenario.optimizer.segments == 0:
        return _fewest_trackable_segments(
            scenario, starts=starts, workers=workers, with_baseline=with_baseline
        )
    if scenario.optimizer.segments > 1 and initial_theta is None:
        # a schedule starts from the fixed contacts' optimum, found on a coarser grid
        # (a quarter of the knots) to WARM_START_TOLERANCE: it is only a start. Measured
        # on hairpin_3, figure_eight_3 and paper_bspline_3: the same 2-segment optimum
        # as from the full-grid one, in a third to a half of the time in all.
        opt = scenario.optimizer
        warm = {
            "segments": 1,
            "tolerance": max(opt.tolerance, WARM_START_TOLERANCE),
            "knots": max(WARM_START_MIN_KNOTS, opt.knots // 4),
        }
        initial_theta = _optimize_contacts(
            replace(scenario, optimizer=warm),
            starts=starts,
            workers=workers,
            with_baseline=False,
        ).theta
    if initial_theta is None and slide_weight(scenario) > 0:
        # the slide term (differential robots) starts from the paper's program's optimum:
        # from the baseline it made SNOPT end in worse optima (random_tasks_differential
        # trial 29: a contact moving straight away from its robot, 2.2 mm predicted,
        # where the program without the term has every contact within 26 deg, 0.65 mm)
        initial_theta = _optimize_contacts(
            replace(scenario, optimizer={"slide_weight": 0.0}),
            starts=starts,
            workers=workers,
            with_baseline=False,
        ).theta
    starts = starts or scenario.optimizer.starts
    if starts < 1:
        raise ConfigError("starts", f"must be >= 1, got {starts}")
    from drake_push.feasibility import check_feasible

    check_feasible(scenario)
    optimizer = ContactOptimizer(scenario)
    rng = np.random.default_rng(scenario.optimizer.seed)
    initial = [initial_theta] + [optimizer.random_initial_theta(rng) for _ in range(starts - 1)]
    total_start = time.perf_counter()
    if starts == 1:
        results = [optimizer.solve(initial[0])]
    else:
        if initial_theta is None:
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
        evaluated = optimizer.evaluate(base)
        best.baseline_cost, best.baseline_converged = evaluated.cost, evaluated.success
    return best


def _no_slip_plan(scenario: Scenario, **kwargs) -> ContactPlacementResult:
    """:func:`optimize_contacts` for a no-slip team with the default orientation weight
    (:mod:`drake_push.planning.no_slip`): the plan that holds the orientation if it passes
    :func:`~drake_push.planning.no_slip.holding_check`, else the one that turns the
    object with its path (held after all where its contacts pass the check: the loop's
    reference decides by the contacts, :func:`~drake_push.planning.no_slip.planned_scenario`)."""
    from drake_push.planning.no_slip import holding_check

    holding_weight = holding_orientation_weight(scenario)
    plan = _optimize_contacts(
        replace(scenario, optimizer={"q_orientation": holding_weight}), **kwargs
    )
    holds, share, _ = holding_check(scenario, plan.theta)
    if not holds:
        turning_weight = orientation_weight(scenario)  # the paper's ratio (no-slip default)
        plan = _optimize_contacts(
            replace(scenario, optimizer={"q_orientation": turning_weight}), **kwargs
        )
        holds, _, held = holding_check(scenario, plan.theta)
        if holds:  # what the loop's reference will do at these contacts
            plan = held
    plan.orientation = "holding" if holds else "turning"
    plan.orientation_weight = holding_weight if holds else orientation_weight(scenario)
    plan.steep_turning_share = share
    return plan


def resample_schedule(theta, segments: int) -> np.ndarray:
    """A (K', n) schedule as ``segments`` rows of equal duration: each new segment takes
    the old segment its midpoint falls in (the warm start of a finer schedule)."""
    theta = np.asarray(theta, dtype=float)
    midpoints = (np.arange(segments) + 0.5) / segments
    return theta[np.minimum((midpoints * len(theta)).astype(int), len(theta) - 1)]


def _fewest_trackable_segments(scenario: Scenario, **kwargs) -> ContactPlacementResult:
    """``optimizer.segments: 0``: K = 1, 2, ... up to ``max_segments`` until a plan is
    trackable (predicted RMS <= :data:`TRACKABLE_PLAN_RMS`); else the best RMS found.
    Each K starts from the previous K's plan (:func:`resample_schedule`), so it is never
    worse than it (but for the travel cost)."""
    best, previous = None, None
    for K in range(1, scenario.optimizer.max_segments + 1):
        warm = None if previous is None else schedule_of(previous)
        result = _optimize_contacts(
            replace(scenario, optimizer={"segments": K}), initial_theta=warm, **kwargs
        )
        previous = result
        if best is None or result.rms_position_error() < best.rms_position_error():
            best = result
        if result.rms_position_error() <= TRACKABLE_PLAN_RMS:
            return result
    return best


def schedule_of(result: ContactPlacementResult) -> np.ndarray:
    """What the closed loop follows: ``theta`` (n,), or the schedule's (K, n)."""
    return result.theta if result.segment_theta is None else result.segment_theta


def evaluate_plan(scenario: Scenario, theta) -> ContactPlacementResult:
    """:meth:`ContactOptimizer.evaluate` of fixed contacts (n,) or of a schedule (K, n)
    (whatever ``optimizer.segments`` says: the schedule's own K)."""
    theta = np.asarray(theta, dtype=float)
    K = len(theta) if theta.ndim == 2 else 1
    if scenario.optimizer.segments != K:
        scenario = replace(scenario, optimizer={"segments": K})
    return ContactOptimizer(scenario).evaluate(theta)


def compare_with_paper(scenario: Scenario, result: ContactPlacementResult) -> dict:
    """The paper's Theta* evaluated in this program beside ``result`` (for reports):
    its cost, its robot clearance and the per-angle difference ``theta_i - paper_i``
    (wrapped to (-pi, pi]) [rad]."""
    paper = np.asarray(scenario.paper_theta, dtype=float)
    evaluated = ContactOptimizer(scenario).evaluate(paper)
    difference = np.angle(np.exp(1j * (np.asarray(result.theta) - paper)))
    return {
        "paper_theta": paper.tolist(),
        "theta_difference": difference.tolist(),
        "mean_abs_theta_difference": float(np.mean(np.abs(difference))),
        "paper_theta_cost": evaluated.cost,
        "paper_theta_cost_converged": evaluated.success,  # False: an upper bound
        "clearance_m": result.min_robot_clearance_m,
        "paper_clearance_m": evaluated.min_robot_clearance_m,
    }
