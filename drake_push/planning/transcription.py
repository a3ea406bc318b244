"""Reference: a plain direct transcription of eq. 6-9 (for benchmarks and tests).

Decision variables ``Theta``, ``Lambda(k)`` and the poses ``x_o(k)``; one Python
callback constraint per knot for eq. 7, evaluated by Drake in ``AutoDiffXd`` through
scalar-generic numpy code; quadratic costs per knot; SNOPT. This is the textbook way
to write the program, kept deliberately independent of :mod:`problem`,
:mod:`force_solver` and :mod:`drake_push.model.grasp` (it re-derives the grasp matrix
of the ellipse with generic scalars) so that it can check them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from pydrake.solvers import MathematicalProgram, SnoptSolver, SolverOptions

from drake_push.errors import ConfigError
from drake_push.planning.clearance import (
    adjacent_distances_and_jacobian,
    adjacent_pairs,
    gap_matrix,
)
from drake_push.planning.contact_optimizer import (
    ContactOptimizer,
    _vector_autodiff,
    baseline_theta,
)
from drake_push.planning.problem import PushingProblem, slide_weight
from drake_push.scenario import Scenario


def _generic_grasp_block(theta, a: float, b: float):
    """3 x 2 grasp block at polar angle theta, for float or AutoDiffXd theta."""
    c, s = np.cos(theta), np.sin(theta)
    rho = a * b / np.sqrt(b * b * c * c + a * a * s * s)
    px, py = rho * c, rho * s
    gx, gy = px / (a * a), py / (b * b)  # gradient of x^2/a^2 + y^2/b^2 (outward)
    norm = np.sqrt(gx * gx + gy * gy)
    zx, zy = -gx / norm, -gy / norm  # inward normal
    tx, ty = zy, -zx  # tangent: z = J t  =>  t = -J z
    return np.array([[tx, zx], [ty, zy], [px * ty - py * tx, px * zy - py * zx]])


@dataclass
class TranscriptionResult:
    theta: np.ndarray
    cost: float
    success: bool
    status: str
    solve_time_s: float


def solve_transcription(
    scenario: Scenario, theta0=None, *, max_iterations: int = 3000
) -> TranscriptionResult:
    """Solves eq. 6-9 by plain direct transcription with SNOPT (slow; for reference).

    Raises:
        ConfigError: a slide term (:func:`~drake_push.planning.problem.slide_weight` > 0,
        e.g. differential robots by default): this reference has none.
    """
    if slide_weight(scenario) > 0:
        raise ConfigError(
            "optimizer.slide_weight",
            "the plain direct transcription is the paper's program (eq. 6-9) and has no "
            f"slide term; set it to 0, got {slide_weight(scenario)}",
        )
    p = PushingProblem.from_scenario(scenario)
    n, N = p.num_robots, p.num_knots
    if scenario.object.shape != "ellipse":
        raise ValueError("the reference transcription is written for an ellipse only")
    a, b = scenario.object.semi_axis_a, scenario.object.semi_axis_b
    dt = p.dt
    H, Fhat = p.H, p.Fhat
    theta0 = np.asarray(theta0 if theta0 is not None else baseline_theta(scenario), dtype=float)

    prog = MathematicalProgram()
    theta = prog.NewContinuousVariables(n, "theta")
    lam = prog.NewContinuousVariables(N, 2 * n, "lambda")
    X = prog.NewContinuousVariables(N + 1, 3, "x")
    prog.AddBoundingBoxConstraint(p.lambda_min, np.inf, lam.ravel())  # eq. 9 (with the preload)
    prog.AddBoundingBoxConstraint(p.X_d[0], p.X_d[0], X[0])
    for k in range(N):
        prog.AddQuadraticErrorCost(np.diag(p.q), p.X_d[k + 1], X[k + 1])
        prog.AddQuadraticCost(np.diag(p.r), np.zeros(2 * n), lam[k], is_convex=True)

    def defect(z):
        th, L, x, x_next = z[:n], z[n : 3 * n], z[3 * n : 3 * n + 3], z[3 * n + 3 :]
        G = np.hstack([_generic_grasp_block(th[i], a, b) for i in range(n)])
        V = H @ (G @ (Fhat @ L))
        c, s = np.cos(x[2]), np.sin(x[2])
        step = np.array([c * V[0] - s * V[1], s * V[0] + c * V[1], V[2]])
        return x_next - x - dt * step

    for k in range(N):
        prog.AddConstraint(
            defect, np.zeros(3), np.zeros(3), np.concatenate([theta, lam[k], X[k], X[k + 1]])
        )
    if n >= 2:
        D, thetabar = gap_matrix(n)
        eps = ContactOptimizer(scenario, p).gap_lower_bound()
        prog.AddLinearConstraint(D, np.full(n, eps) - thetabar, np.full(n, np.inf), theta)
        if scenario.optimizer.gap_constraint == "clearance":
            need = 2 * p.robot_radius + scenario.optimizer.clearance_margin
            m = len(adjacent_pairs(n))
            prog.AddConstraint(
                _vector_autodiff(
                    lambda th: adjacent_distances_and_jacobian(p.shape, th, p.robot_radius)
                ),
                lb=np.full(m, need),
                ub=np.full(m, np.inf),
                vars=theta,
            )
    lam0 = p.initial_lambda(theta0)
    prog.SetInitialGuess(theta, theta0)
    prog.SetInitialGuess(lam, lam0)
    prog.SetInitialGuess(X, p.predict(theta0, lam0))
    solver = SnoptSolver()
    options = SolverOptions()
    options.SetOption(solver.solver_id(), "Major iterations limit", max_iterations)
    options.SetOption(
        solver.solver_id(), "Major optimality tolerance", scenario.optimizer.tolerance
    )
    options.SetOption(
        solver.solver_id(), "Major feasibility tolerance", scenario.optimizer.tolerance
    )
    start = time.perf_counter()
    result = solver.Solve(prog, None, options)
    elapsed = time.perf_counter() - start
    th = result.GetSolution(theta)
    L = np.maximum(result.GetSolution(lam), 0.0)
    return TranscriptionResult(
        theta=th,
        cost=p.cost(th, L),  # re-evaluated on the exact dynamics from x_d(0)
        success=bool(result.is_success()),
        status=f"{result.get_solution_result().name} "
        f"(SNOPT info {result.get_solver_details().info})",
        solve_time_s=elapsed,
    )
