"""Re-planning the contacts of the robots left when one is lost (SPEC section 12).

At task time ``tau`` the object is at ``x_o`` (estimated) and some robots no longer
work: they stay where they stopped, obstacles nobody may touch. The program of eq. 6-9
is solved again for the working robots only, over the rest of the task,

    x_o(0) = the current pose,   x_d(k) = x_d(tau + k dt'),   k = 0..N',  dt' = (T - tau) / N',

with ``N' = optimizer.replan_knots`` (coarser than the plan's knots: the re-plan runs in
the loop and must be quick) and ``optimizer.replan_tolerance``, warm-started at the
working robots' present angles. When that plan predicts more than ``RETRY_PLAN_RMS``
(a local optimum near the present angles: measured on paper_polynomial_3, whose two
left robots must split, one going to the bottom), ``CANDIDATES`` configurations drawn in
the free arcs are screened by a few inner iterations and the program is solved again
from the best; the cheaper plan is kept. Every working robot must stay in the *free arc* it is
in now: the angles whose robot centre, at the contact and all the way out to the
re-positioning standoff, keeps ``2 r + clearance_margin`` from every lost robot. A robot
that re-positions along its own arc (:mod:`drake_push.planning.repositioning`) then never
passes a lost robot, and the cyclic order of eq. 8 keeps it from crossing the others.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from drake_push.errors import SolverError
from drake_push.model.dynamics import rotation
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.shapes import Shape
from drake_push.planning.clearance import angular_gaps, min_robot_clearance
from drake_push.planning.contact_optimizer import (
    TRACKABLE_PLAN_RMS,
    ContactOptimizer,
    ContactPlacementResult,
)
from drake_push.planning.no_slip import planned_scenario
from drake_push.planning.problem import PushingProblem
from drake_push.scenario import Scenario, replace
from drake_push.tasks import Task

ARC_SAMPLES = 720  # angles sampled to find each robot's free arc [-]
FUTURE_POSES = 200  # poses of the rest of the task at which the obstacles are checked [-]
RETRY_PLAN_RMS = TRACKABLE_PLAN_RMS  # a re-plan predicting more is tried again [m]
CANDIDATES = 8  # ... from the best of this many configurations drawn in the free arcs [-]
SCREEN_ITERATIONS = 5  # inner Gauss-Newton iterations of each candidate's screening [-]
FEASIBILITY = 1e-6  # a re-plan the solver did not converge is kept if this feasible [m, rad]


def free_arcs(
    shape: Shape,
    theta: np.ndarray,
    obstacles_B: np.ndarray,
    *,
    radius: float,
    clearance: float,
    standoff: float,
    future_B: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` (n,) [rad]: the contact angles each robot may take, an
    interval around (or next to) its present angle ``theta_i``, unwrapped.

    A robot must not pass an obstacle on its way: its interval lies in the largest arc
    around ``theta_i`` (``upper - lower < 2 pi``) of angles whose robot centre ``p_BR(t)
    + s n(t)``, for every ``s`` in ``[0, standoff]``, keeps ``2 radius + clearance``
    from every obstacle centre ``obstacles_B`` (m, 2) (object frame B, now). And it must
    not push into one later: ``future_B`` (k, 2) are the obstacles' positions in B
    over the rest of the task (the object moving along its path); the interval is the
    run of that arc whose contacts keep the same distance from all of them, the run
    containing ``theta_i`` or else the nearest. With no obstacle, ``[theta_i - pi,
    theta_i + pi]``: the order constraints alone bound the robots.

    A robot within ``2 radius + clearance`` of an obstacle now (its neighbour, lost beside
    it: no-slip teams push 3-5 mm apart) but not touching it steps away: its arc is
    that of the nearest free angle it reaches along the object, either way round,
    without coming within ``2 radius`` of the obstacle on the way (so the interval lies
    next to ``theta_i``, on the side away from the obstacle).

    Raises:
        ValueError: if ``theta_i`` is blocked now and cannot step away so, or every
            angle of its arc is blocked later.
    """
    theta = np.asarray(theta, dtype=float)
    obstacles_B = np.reshape(np.asarray(obstacles_B, dtype=float), (-1, 2))
    future_B = np.reshape(np.asarray(future_B if future_B is not None else []), (-1, 2))
    step = 2 * np.pi / ARC_SAMPLES
    lower, upper = theta - np.pi, theta + np.pi
    if len(obstacles_B) == 0 and len(future_B) == 0:
        return lower, upper
    need = 2 * radius + clearance

    def blocked(angles, points: np.ndarray, offsets: np.ndarray, distance=need) -> np.ndarray:
        if len(points) == 0:
            return np.zeros(len(angles), dtype=bool)
        geo = shape.contact(angles, radius)
        centres = geo.p_BR[:, None, :] + offsets[None, :, None] * geo.n[:, None, :]
        d = np.linalg.norm(centres[:, :, None, :] - points[None, None], axis=3)
        return np.any(d < distance, axis=(1, 2))

    def step_away(i: int, t: float) -> float:
        """The nearest free angle robot i reaches from ``t`` without touching (above)."""
        best = None
        for side in (1.0, -1.0):
            way = t + side * np.arange(ARC_SAMPLES // 2) * step
            close = blocked(way, obstacles_B, offsets)
            k = int(np.argmin(close))  # the first free sample (0 if none is)
            if close[k] or blocked(way[: k + 1], obstacles_B, offsets, 2 * radius).any():
                continue
            if best is None or k < best[0]:
                best = (k, float(way[k]))
        if best is None:
            raise ValueError(f"robot {i}'s angle {t:.3f} rad is within {need:.3f} m of an obstacle")
        return best[1]

    offsets = np.linspace(0.0, standoff, 4)
    ks = np.arange(1, ARC_SAMPLES)
    for i, t in enumerate(theta):
        if blocked(np.array([t]), obstacles_B, offsets)[0]:
            t = step_away(i, t)
        up = blocked(t + ks * step, obstacles_B, offsets)
        down = blocked(t - ks * step, obstacles_B, offsets)
        # the last free sample on each side (up[k] is the sample k + 1 steps away)
        k_up = np.argmax(up) if up.any() else ARC_SAMPLES // 2
        k_down = np.argmax(down) if down.any() else ARC_SAMPLES // 2
        if up.any() != down.any():  # blocked on one side only: the arc runs round to it
            k_up, k_down = (
                (k_up, ARC_SAMPLES - 2 - k_up)
                if up.any()
                else (
                    ARC_SAMPLES - 2 - k_down,
                    k_down,
                )
            )
        grid = t + np.arange(-k_down, k_up + 1) * step  # the arc, increasing
        free = ~blocked(grid, future_B, np.zeros(1))
        if not free.any():
            raise ValueError(f"robot {i}: every contact of its arc meets an obstacle later")
        # runs of free samples; the one containing t (index k_down), else the nearest
        edges = np.flatnonzero(np.diff(np.concatenate([[0], free.astype(int), [0]])))
        runs = edges.reshape(-1, 2)  # [first, last + 1) of each run
        gap = np.maximum(runs[:, 0] - k_down, 0) + np.maximum(k_down - (runs[:, 1] - 1), 0)
        first, stop = runs[np.argmin(gap)]
        lower[i], upper[i] = grid[first], grid[stop - 1]
    return lower, upper


@dataclass
class ReplanResult:
    """What a re-plan returns."""

    theta: np.ndarray  # (n,) new contact angles of every robot, NaN for the lost ones [rad]
    working: np.ndarray  # (n,) bool: the robots the plan uses
    plan: ContactPlacementResult  # the working robots' plan over the rest of the task
    bounds: tuple[np.ndarray, np.ndarray]  # the free arcs the working robots kept to [rad]
    solve_time_s: float  # wall time of the whole re-plan [s]
    tau: float  # the task time it planned from [s]
    pose: np.ndarray  # the object's (estimated) pose it planned from (W)
    robot_positions: np.ndarray  # (n, 2) the robots' positions then (W) [m]
    status: str  # the solver's


class Replanner:
    """Re-plans the contacts for the working robots (see the module docstring).

    Args:
        scenario: the validated scenario (its nominal model, as the first plan).
        reference: the closed loop's reference task (its orientation reference too).
        knots: ``N'``, knots of the re-plan over the rest of the task.
        tolerance: the solver's optimality and feasibility tolerance.
        theta: the first plan's contacts (n,) [rad]: a no-slip team's re-plans then weigh
            the orientation as its plan did (:func:`~drake_push.planning.no_slip.planned_scenario`).
    """

    def __init__(
        self, scenario: Scenario, reference: Task, *, knots: int, tolerance: float, theta=None
    ):
        self.scenario = scenario
        self.theta = theta
        self.reference = reference
        self.knots, self.tolerance = knots, tolerance
        self._base = None
        self.standoff = scenario.controller.reposition_standoff

    @property
    def base(self) -> PushingProblem:
        """The first plan's problem (built on first use: most runs never re-plan)."""
        if self._base is None:
            scenario = self.scenario
            if self.theta is not None:
                scenario = planned_scenario(scenario, self.theta)
            self._base = PushingProblem.from_scenario(scenario, self.reference)
        return self._base

    def problem(self, tau: float, pose, n_working: int) -> PushingProblem:
        """The rest of the task from ``tau`` [s], starting at ``pose`` (W), for
        ``n_working`` robots."""
        T = self.reference.duration
        tau = float(np.clip(tau, 0.0, T))
        X_d, _ = self.reference.sample(np.linspace(tau, T, self.knots + 1))
        X_d[0] = pose
        return dataclasses.replace(
            self.base,
            Fhat=friction_cone_matrix(self.base.mu, n_working),
            X_d=X_d,
            dt=max(T - tau, 1e-3) / self.knots,
            r=np.full(2 * n_working, self.base.r[0]),
            segments=None,  # the rest of the task with fixed contacts (a schedule ends)
        )

    def replan(self, tau: float, pose, theta, working, robot_positions) -> ReplanResult:
        """New angles for the ``working`` (n,) robots, from their present ``theta``
        (n,) [rad], with the object at ``pose`` (W) at task time ``tau`` [s] and the
        robots at ``robot_positions`` (n, 2) (W) [m]: the others are obstacles.

        Raises:
            SolverError: no working robot is left, or the solver fails (its status).
        """
        start = time.perf_counter()
        working = np.asarray(working, dtype=bool)
        theta = np.asarray(theta, dtype=float)
        n_working = int(working.sum())
        if n_working == 0:
            raise SolverError("replan", "no robot left", "every robot is lost")
        pose = np.asarray(pose, dtype=float)
        positions = np.reshape(np.asarray(robot_positions, dtype=float), (-1, 2))
        lost = positions[~working]
        obstacles_B = (lost - pose[:2]) @ rotation(pose[2])  # R_o^T (p - p_o)
        # where the lost robots will be, seen from the object moving along its path
        X, _ = self.reference.sample(np.linspace(tau, self.reference.duration, FUTURE_POSES))
        future_B = np.einsum("kji,kmj->kmi", rotation(X[:, 2]), lost[None] - X[:, None, :2])
        kept = theta[working]
        try:
            bounds = free_arcs(
                self.base.shape,
                kept,
                obstacles_B,
                radius=self.base.robot_radius,
                clearance=self.scenario.optimizer.clearance_margin,
                standoff=self.standoff,
                future_B=future_B,
            )
        except ValueError as error:
            raise SolverError("replan", "no free contact", str(error)) from None
        scenario = replace(
            self.scenario,
            robots={"count": n_working},
            baseline_theta=[],
            paper_theta=[],
            optimizer={
                "knots": self.knots,
                "tolerance": self.tolerance,
                "initial_theta": [],
                "segments": 1,
            },
        )
        problem = self.problem(tau, pose, n_working)
        optimizer = ContactOptimizer(scenario, problem, theta_bounds=bounds)
        plan = optimizer.solve(np.clip(kept, *bounds))  # (a robot stepping away: outside)
        if not plan.success or plan.rms_position_error() > RETRY_PLAN_RMS:
            # a local optimum near the present angles that cannot track: screen a few
            # spread configurations in the free arcs and solve again from the best
            candidates = self._candidates(bounds, CANDIDATES)
            if candidates:
                best = min(candidates, key=lambda th: optimizer.inner(th, SCREEN_ITERATIONS).cost)
                second = optimizer.solve(best)
                if second.success and (not plan.success or second.cost < plan.cost):
                    plan = second
        status = plan.status
        if not plan.success:
            # in the loop a feasible point is better than none: SNOPT's "requested
            # accuracy could not be achieved" (info 3) is accepted, with its status
            if not (plan.max_constraint_violation <= FEASIBILITY and np.isfinite(plan.cost)):
                raise SolverError(plan.solver, plan.status, "the re-plan after a robot loss failed")
            status += "; not converged, accepted: feasible"
        new = np.full(len(theta), np.nan)
        # the result is shifted by whole turns (theta_1 in [0, 2 pi)): undo it, so each
        # robot keeps the unwrapping of its arc (the answer lies in [lower, upper])
        turns = np.floor((plan.theta[0] - bounds[0][0] + 1e-9) / (2 * np.pi))
        new[working] = plan.theta - 2 * np.pi * turns
        elapsed = time.perf_counter() - start
        return ReplanResult(new, working, plan, bounds, elapsed, tau, pose, positions, status)

    def _candidates(self, bounds, count: int) -> list[np.ndarray]:
        """Up to ``count`` configurations drawn in the free arcs (a fixed seed): in the
        robots' order, clear of each other by ``2 r + clearance_margin``."""
        lower, upper = bounds
        rng = np.random.default_rng(0)
        margin = self.scenario.optimizer.clearance_margin
        found = []
        for _ in range(20 * count):
            theta = rng.uniform(lower, upper)
            if np.all(angular_gaps(theta) > 0) and (  # the cyclic order (eq. 8)
                min_robot_clearance(self.base.shape, theta, self.base.robot_radius) >= margin
            ):
                found.append(theta)
                if len(found) == count:
                    break
        return found
