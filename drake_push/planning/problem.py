"""The discretised contact-placement problem (paper eq. 6-7), as plain numpy.

Knots ``k = 0..N`` at ``t_k = k T / N``. Decision data: contact angles ``Theta`` (n) and
cone coefficients ``Lambda`` (N x 2n, row k acts on ``[t_k, t_{k+1})``). The predicted
poses follow eq. 7 from ``x_o(0) = x_d(0)``:

    x_o(k+1) = x_o(k) + dt Rbar(theta_o(k)) H G(Theta) Fhat Lambda(k),

and the cost (eq. 6) is

    J = sum_{k=1..N} 1/2 |x_d(k) - x_o(k)|_Q^2  +  sum_{k=0..N-1} 1/2 |Lambda(k)|_R^2.

(The tracking sum starts at k = 1 because ``x_o(0)`` is fixed; the effort sum ends at
N - 1 because ``Lambda(N)`` would act after the task.) The orientation error is the
plain difference, which is smooth; the trajectories here never wrap.

With ``optimizer.slide_weight`` w > 0 [s^2/m^2] (for no-slip, differential robots, SPEC
11.1; the default for them, :func:`slide_weight`) the cost gains

    J_slide = w/2 sum_{k=0..N-1} sum_i e_ik^2,
    e_ik = max(|s_ik| - tan(gamma_max) c_ik, 0),
    s_ik = a_i(Theta)' U(k),  a_i = [t_i; p_BR_i x t_i],
    c_ik = b_i(Theta)' U(k),  b_i = [z_i; p_BR_i x z_i],

``s_ik`` and ``c_ik`` the speeds [m/s] along robot i's contact tangent ``t_i`` and inward
normal ``z_i`` of the object's material point at the robot's centre ``p_BR_i``, ``v_ik =
U_xy(k) + U_z(k) J p_BR_i``. A no-slip robot keeps its place only while heading along
``v_ik``, and pushes only while that heading stays near its inward normal: the term
penalises the slide speed beyond ``tan(gamma_max)`` times the normal speed, i.e. a
contact moving more than ``gamma_max`` (``optimizer.slide_angle``) from its normal, or
away from its robot. ``gamma_max = 0`` penalises every slide (the earlier term, which
packs the robots where the object meets them head on and costs the grasp its torque).
It is a sum over knots like the tracking term (not scaled by dt): ``w = 1 / v^2`` weighs
an excess speed ``v`` as much as ``q_position = 1 / e^2`` weighs a position error ``e``
at one knot. The hinge is smoothed over ``SLIDE_SMOOTHING``
(:meth:`PushingProblem._excess`), so ``e_ik`` is a smooth function of ``Lambda(k)``
alone: the term is a nonlinear least-squares part of the inner problem (its residuals
and their per-knot Jacobian blocks ``B_k``, :meth:`PushingProblem.slide_residuals`, are
re-taken at each Gauss-Newton iterate), and the envelope theorem keeps giving the exact
outer gradient. With ``gamma_max = 0`` the term is ``e_ik = s_ik``, linear in
``Lambda``.

:meth:`PushingProblem.tracking_and_gradient` gives the tracking term and its exact
gradient by a reverse (adjoint) pass over the two cumulative sums of
:func:`~drake_push.model.dynamics.rollout`: this is what makes the optimiser fast.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls
from scipy.special import expit

from drake_push.model.dynamics import rollout, rotation, step, world_to_body
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import grasp_block_derivatives, grasp_blocks
from drake_push.model.limit_surface import LimitSurface, footprint_mean_radius
from drake_push.model.shape_factory import make_shape
from drake_push.model.shapes import Shape
from drake_push.scenario import Scenario, contact_preload, object_inertia
from drake_push.tasks import Task, make_task, reference_duration


def _reverse_cumsum(a: np.ndarray) -> np.ndarray:
    return np.cumsum(a[::-1], axis=0)[::-1]


PAPER_ORIENTATION_RATIO = 1e-4  # the paper's Q = diag(1e4, 1e4, 1): q_theta / q_p [m^2]


def orientation_weight(scenario: Scenario) -> float:
    """The tracking weight on theta [1/rad^2]: ``optimizer.q_orientation``, or with 0
    (the default):

    - holonomic robots: ``q_position a^2``: an orientation error then costs what the
      displacement ``a theta`` of the object's far end would (``a`` the largest
      distance of the outline from the centroid, the major semi-axis of an ellipse).
      With the paper's weight 1 the optimiser accepts turning the object by up to 1.5 rad
      to save effort, which the holonomic loop cannot execute (README,
      "closed loop");
    - differential robots: the paper's ratio, ``q_position x 1e-4 m^2`` (1 for the
      default ``q_position``). The plans then let the object turn with its path, which
      keeps the contact points moving along their normals, the only way a robot that
      pushes along its heading can follow them (docs/differential_drive.md). This is
      the *turning* weight: ``optimize_contacts`` plans a no-slip team with
      :func:`holding_orientation_weight` where that plan suits it
      (:mod:`drake_push.planning.no_slip`), and the loop's reference follows
      (:func:`~drake_push.planning.no_slip.planned_scenario`).
    """
    opt = scenario.optimizer
    if opt.q_orientation > 0:
        return opt.q_orientation
    if scenario.robots.drive == "differential":
        return opt.q_position * PAPER_ORIENTATION_RATIO
    return holding_orientation_weight(scenario)


def holding_orientation_weight(scenario: Scenario) -> float:
    """``q_position a^2`` [1/rad^2]: the weight with which plans hold the object's
    orientation (the holonomic default; a no-slip team's where that plan suits it,
    :mod:`drake_push.planning.no_slip`)."""
    a = make_shape(scenario.object).max_radius
    return scenario.optimizer.q_position * a**2


SLIDE_WEIGHT_NO_SLIP = 1000.0  # the slide term's weight for differential robots [s^2/m^2]
SLIDE_ANGLE = 0.7853981633974483  # gamma_max of the slide term, 45 deg [rad]
SLIDE_SMOOTHING = 3e-3  # delta: the slide term's excess is smoothed over this speed [m/s]


def slide_weight(scenario: Scenario) -> float:
    """The weight of the contacts' excess slide speed ``J_slide`` [s^2/m^2]:
    ``optimizer.slide_weight``, or by default 0 for holonomic robots (the paper's program)
    and ``SLIDE_WEIGHT_NO_SLIP`` for differential ones (docs/differential_drive.md has
    the measurements that chose it with ``SLIDE_ANGLE``)."""
    w = scenario.optimizer.slide_weight
    if w is not None:
        return w
    return SLIDE_WEIGHT_NO_SLIP if scenario.robots.drive == "differential" else 0.0


def slide_angle(scenario: Scenario) -> float:
    """``gamma_max`` [rad] of the slide term: ``optimizer.slide_angle``, or
    ``SLIDE_ANGLE`` by default."""
    a = scenario.optimizer.slide_angle
    return SLIDE_ANGLE if a is None else a


def slide_rows(contacts) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(a, da, b, db)``: the rows ``a_i = [t_i; p_BR_i x t_i]`` and ``b_i = [z_i; p_BR_i
    x z_i]`` (..., 3) that give the speeds ``a_i' U`` and ``b_i' U`` [m/s] of the object's
    material point at robot i's centre along its contact tangent and its inward normal
    for a body twist ``U``, and their derivatives with respect to ``theta_i``."""
    p, dp = contacts.p_BR, contacts.dp_BR

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    def rows(d, dd):
        r = np.concatenate([d, cross(p, d)[..., None]], axis=-1)
        dr = np.concatenate([dd, (cross(dp, d) + cross(p, dd))[..., None]], axis=-1)
        return r, dr

    a, da = rows(contacts.t, contacts.dt)
    b, db = rows(contacts.z, contacts.dz)
    return a, da, b, db


def contact_motion(shape: Shape, theta, robot_radius: float, poses, dt: float):
    """``(gamma, speed)``, each (N, n): the angle [rad], from each robot's inward normal
    ``z_i``, and the speed [m/s] of the object's material point at the robot's centre,
    on each step of the poses ``x_o(0..N)`` ((N+1) x 3, W) taken dt [s] apart; ``gamma``
    is positive towards ``t_i``. ``theta`` is (n,) or, with one row per step, (N, n).
    ``gamma`` is the heading a no-slip robot must hold to keep its place (SPEC 11.1);
    past about 60 degrees it slides."""
    poses = np.asarray(poses, dtype=float)
    U = np.empty((len(poses) - 1, 3))
    U[:, :2] = np.einsum("kji,kj->ki", rotation(poses[:-1, 2]), np.diff(poses[:, :2], axis=0))
    U[:, :2] /= dt
    U[:, 2] = np.diff(poses[:, 2]) / dt
    geo = shape.contact(theta, robot_radius)
    p = geo.p_BR if geo.p_BR.ndim == 3 else geo.p_BR[None]
    v = U[:, None, :2] + U[:, None, 2:] * np.stack([-p[..., 1], p[..., 0]], axis=-1)
    t = geo.t if geo.t.ndim == 3 else geo.t[None]
    z = geo.z if geo.z.ndim == 3 else geo.z[None]
    gamma = np.arctan2(np.sum(v * t, axis=-1), np.sum(v * z, axis=-1))
    return gamma, np.linalg.norm(v, axis=-1)


def contact_motion_angles(shape: Shape, theta, robot_radius: float, poses, dt: float):
    """``gamma`` (N, n) [rad] of :func:`contact_motion`."""
    return contact_motion(shape, theta, robot_radius, poses, dt)[0]


def preload_lambda(scenario: Scenario) -> float:
    """The bound ``Lambda >= lambda_min`` of the plan: both cone edges of a robot at
    ``lambda_min`` give it the closed loop's normal-force preload
    (:func:`~drake_push.scenario.contact_preload`), so the plan is made of forces the
    loop will really apply (eq. 9 with the paper's bound 0 when the preload is 0)."""
    alpha = np.arctan(scenario.friction.robot_object)
    return contact_preload(scenario) / (2.0 * np.cos(alpha))


def nominal_limit_surface(scenario: Scenario) -> LimitSurface:
    """The limit surface of the nominal model (the optimiser's and the wrench law's):
    ``gamma`` is the paper's ``sqrt(J / m)`` or, with ``friction.gamma: footprint``, the
    footprint's mean radius (SPEC section 3), computed for the object's shape; the
    inertia is ``object.inertia`` or, with null, the uniform lamina's."""
    o, f = scenario.object, scenario.friction
    gamma = footprint_mean_radius(make_shape(o)) if f.gamma == "footprint" else None
    return LimitSurface(o.mass, object_inertia(o), f.object_floor, f.v_eps, gamma_override=gamma)


def segment_of_knots(num_knots: int, segments: int) -> np.ndarray:
    """The segment of each knot ``k = 0..N-1`` when ``[0, T]`` is split into
    ``segments`` of (as nearly as the knots allow) equal duration: ``floor(k K / N)``."""
    return (np.arange(num_knots) * segments) // num_knots


def switch_times(scenario: Scenario, segments: int) -> np.ndarray:
    """The task times [s] at which segments ``1..K-1`` of a ``segments``-segment schedule
    start (:func:`segment_of_knots` on the scenario's knots)."""
    N = scenario.optimizer.knots
    return segment_starts(segment_of_knots(N, segments)) * reference_duration(scenario.task) / N


def segment_starts(segments: np.ndarray) -> np.ndarray:
    """The first knot of each segment after the first, from the knots' segments."""
    return np.flatnonzero(np.diff(segments)) + 1


@dataclass
class PushingProblem:
    """Model data of one scenario, discretised on N knots."""

    shape: Shape
    robot_radius: float  # [m]
    mu: float  # robot-object friction [-]
    limit_surface: LimitSurface
    H: np.ndarray  # 3 x 3 mobility [m/(N s), m/(N s), rad/(N m s)]
    Fhat: np.ndarray  # 2n x 2n friction-cone edges
    X_d: np.ndarray  # (N+1) x 3 desired poses [m, m, rad]
    dt: float  # [s]
    q: np.ndarray  # (3,) diagonal of Q
    r: np.ndarray  # (2n,) diagonal of R
    lambda_min: float = 0.0  # lower bound of every Lambda entry (the loop's preload) [N]
    # contact schedules (SPEC 12): the segment of each knot, (N,) integers 0..K-1, with
    # Theta then (K, n), one row per segment; None = the paper's fixed contacts
    segments: np.ndarray | None = None
    # weight of the contacts' excess slide speeds J_slide (module docstring); 0 = off
    # [s^2/m^2], and the angle from the normal past which a contact's motion counts [rad]
    slide_weight: float = 0.0
    slide_angle: float = 0.0

    @staticmethod
    def from_scenario(scenario: Scenario, task: Task | None = None) -> PushingProblem:
        task = task or make_task(scenario.task)
        o, opt = scenario.object, scenario.optimizer
        n = scenario.robots.count
        ls = nominal_limit_surface(scenario)
        v_ref = opt.v_ref if opt.v_ref > 0 else task.mean_speed()
        N = opt.knots
        times = np.linspace(0.0, task.duration, N + 1)
        X_d, _ = task.sample(times)
        return PushingProblem(
            shape=make_shape(o),
            robot_radius=scenario.robots.radius,
            mu=scenario.friction.robot_object,
            limit_surface=ls,
            H=ls.mobility(v_ref),
            Fhat=friction_cone_matrix(scenario.friction.robot_object, n),
            X_d=X_d,
            dt=task.duration / N,
            q=np.array([opt.q_position, opt.q_position, orientation_weight(scenario)]),
            r=np.full(2 * n, opt.r_effort),
            lambda_min=preload_lambda(scenario),
            segments=segment_of_knots(N, opt.segments) if opt.segments > 1 else None,
            slide_weight=slide_weight(scenario),
            slide_angle=slide_angle(scenario),
        )

    @property
    def num_knots(self) -> int:
        return self.X_d.shape[0] - 1

    @property
    def num_robots(self) -> int:
        return self.Fhat.shape[0] // 2

    def grasp_map(self, theta: np.ndarray) -> np.ndarray:
        """``G(Theta)`` (3 x 2n, eq. 2): the contacts' grasp blocks side by side; for a
        schedule's ``(K, n)`` Theta, one per segment (K, 3, 2n)."""
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 2:
            return np.stack([self.grasp_map(row) for row in theta])
        return np.concatenate(list(grasp_blocks(self.shape.contact(theta, self.robot_radius))), 1)

    def mobility_map(self, theta: np.ndarray) -> np.ndarray:
        """``M(Theta) = H G(Theta) Fhat`` (3 x 2n): body twist per unit Lambda; for a
        schedule's ``(K, n)`` Theta, one per segment (K, 3, 2n)."""
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 2:
            return np.stack([self.mobility_map(row) for row in theta])
        return self.H @ self.grasp_map(theta) @ self.Fhat

    def knot_mobility(self, theta: np.ndarray) -> np.ndarray:
        """The mobility acting at each knot: ``M`` (3 x 2n) for fixed contacts, else
        the knots' segments' (N, 3, 2n)."""
        M = self.mobility_map(theta)
        return M if M.ndim == 2 else M[self.segments]

    def twists(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Body twists ``U(k) = M(k) Lambda(k)`` (N x 3)."""
        M = self.knot_mobility(theta)
        return lam @ M.T if M.ndim == 2 else np.einsum("kij,kj->ki", M, lam)

    def predict(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """Predicted poses ``x_o(0..N)`` ((N+1) x 3), eq. 7."""
        return rollout(self.X_d[0], self.twists(theta, lam), self.dt)

    def tracking(self, theta: np.ndarray, lam: np.ndarray) -> float:
        E = self.predict(theta, lam)[1:] - self.X_d[1:]
        return 0.5 * float(np.sum(self.q * E**2))

    def effort(self, lam: np.ndarray) -> float:
        return 0.5 * float(np.sum(self.r * lam**2))

    def cost(self, theta: np.ndarray, lam: np.ndarray) -> float:
        """``J = J_track + J_effort (+ J_slide when slide_weight > 0)``."""
        if self.slide_weight > 0:
            return self.tracking(theta, lam) + self.effort(lam) + self.slide(theta, lam)
        return self.tracking(theta, lam) + self.effort(lam)

    def knot_slide_rows(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rows ``(a_i, b_i)`` (:func:`slide_rows`) acting at each knot: (n, 3) each
        for fixed contacts, else the knots' segments' (N, n, 3)."""
        a, _, b, _ = slide_rows(self.shape.contact(theta, self.robot_radius))
        return (a, b) if a.ndim == 2 else (a[self.segments], b[self.segments])

    def _speeds(self, rows: np.ndarray, U: np.ndarray) -> np.ndarray:
        return U @ rows.T if rows.ndim == 2 else np.einsum("kij,kj->ki", rows, U)

    def slide_speeds(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``s_ik`` (N x n) [m/s]: the speed of the object's point at each robot's centre
        along the robot's contact tangent."""
        return self._speeds(self.knot_slide_rows(theta)[0], self.twists(theta, lam))

    def _excess(self, S: np.ndarray, C: np.ndarray):
        """``(e, de/dS, de/dC)`` of slide speeds ``S`` and normal speeds ``C`` (module
        docstring): with ``slide_angle`` 0, ``e = S`` (linear in Lambda); otherwise the
        smoothed excess ``e = delta softplus((sqrt(S^2 + delta^2) - delta - c C) / delta)``,
        ``c = tan(gamma_max)``, ``delta = SLIDE_SMOOTHING``: within ``[-delta, delta ln 2]``
        of ``max(|S| - c C, 0)`` (``delta ln 2`` at rest), and twice continuously
        differentiable, so that Gauss-Newton on it converges (on the exact hinge it
        cycled between active sets and stopped early at most trial points of some
        plans)."""
        if self.slide_angle == 0:
            return S, np.ones_like(S), np.zeros_like(C)
        delta, c = SLIDE_SMOOTHING, np.tan(self.slide_angle)
        root = np.sqrt(S**2 + delta**2)
        x = (root - delta - c * C) / delta
        e = delta * np.logaddexp(0.0, x)
        sigma = expit(x)
        return e, sigma * S / root, -c * sigma

    def slide_excess(self, theta: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """``e_ik`` (N x n) [m/s] (module docstring): the slide speed beyond what
        ``slide_angle`` allows."""
        a, b = self.knot_slide_rows(theta)
        U = self.twists(theta, lam)
        return self._excess(self._speeds(a, U), self._speeds(b, U))[0]

    def slide(self, theta: np.ndarray, lam: np.ndarray) -> float:
        """``J_slide = w/2 sum_k sum_i e_ik^2`` (0 when ``slide_weight`` is 0)."""
        if self.slide_weight == 0:
            return 0.0
        return 0.5 * self.slide_weight * float(np.sum(self.slide_excess(theta, lam) ** 2))

    def slide_residuals(self, theta: np.ndarray, lam: np.ndarray):
        """``(r, B)``: the residuals ``r_k = sqrt(w) e_k`` (N, n) of ``J_slide = 1/2 sum_k
        |r_k|^2`` and their Jacobians ``B_k = dr_k / dLambda(k)`` (N, n, 2n), one block per
        knot (a knot's residuals depend on its own Lambda(k) only): row i is ``sqrt(w)
        (de/dS a_i + de/dC b_i)' M``. With slide angle 0, ``r_k = B_k Lambda(k)``."""
        M = self.knot_mobility(theta)
        a, b = self.knot_slide_rows(theta)
        U = self.twists(theta, lam)
        e, dS, dC = self._excess(self._speeds(a, U), self._speeds(b, U))
        rows = dS[..., None] * a + dC[..., None] * b  # (N, n, 3)
        root = np.sqrt(self.slide_weight)
        B = root * (rows @ M if M.ndim == 2 else np.einsum("kij,kjm->kim", rows, M))
        return root * e, B

    def slide_and_gradient(self, theta: np.ndarray, lam: np.ndarray):
        """``(J_slide, dJ_slide/dTheta, dJ_slide/dLambda (N, 2n))``; dTheta has Theta's
        shape, (n,) or a schedule's (K, n). Theta acts through ``M(Theta)`` and through
        ``t_i``, ``z_i`` and ``p_BR_i`` in the rows ``a_i`` and ``b_i``."""
        theta = np.asarray(theta, dtype=float)
        w = self.slide_weight
        rows = theta if theta.ndim == 2 else theta[None]
        knot_segment = self.segments if theta.ndim == 2 else np.zeros(self.num_knots, dtype=int)
        J, dtheta, dlam = 0.0, np.zeros_like(rows), np.zeros_like(lam)
        for s, row in enumerate(rows):
            knots = knot_segment == s
            geo = self.shape.contact(row, self.robot_radius)
            a, da, b, db = slide_rows(geo)  # (n, 3)
            M = self.H @ np.concatenate(list(grasp_blocks(geo)), axis=1) @ self.Fhat
            L = lam[knots]
            U = L @ M.T
            E, eS, eC = self._excess(U @ a.T, U @ b.T)  # (knots, n)
            J += 0.5 * w * float(np.sum(E**2))
            dS, dC = w * E * eS, w * E * eC  # dJ/dS, dJ/dC
            dU = dS @ a + dC @ b  # (knots, 3)
            dlam[knots] = dU @ M
            dtheta[s] = self._dtheta(geo, grasp_block_derivatives(geo), dU.T @ L)
            dtheta[s] += np.sum((dS.T @ U) * da, axis=1) + np.sum((dC.T @ U) * db, axis=1)
        return J, (dtheta if theta.ndim == 2 else dtheta[0]), dlam

    def tracking_and_gradient(self, theta: np.ndarray, lam: np.ndarray):
        """``(J_track, dJ/dTheta (n,), dJ/dLambda (N, 2n))`` by the adjoint of eq. 7."""
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 2:
            return self._schedule_tracking_and_gradient(theta, lam)
        geo = self.shape.contact(theta, self.robot_radius)
        blocks = grasp_blocks(geo)  # (n, 3, 2)
        M = self.H @ np.concatenate(list(blocks), axis=1) @ self.Fhat
        J, dU = self._backward(lam @ M.T)
        dlam = dU @ M
        dM = dU.T @ lam  # 3 x 2n
        return J, self._dtheta(geo, grasp_block_derivatives(geo), dM), dlam

    def _dtheta(self, geo, dblocks, dM) -> np.ndarray:
        """dJ/dTheta (n,) from dJ/dM (3 x 2n) at contacts ``geo``."""
        dG = self.H.T @ dM @ self.Fhat.T
        n = len(geo.theta)
        return np.einsum("nij,nij->n", dG.reshape(3, n, 2).transpose(1, 0, 2), dblocks)

    def _backward(self, U: np.ndarray):
        """The adjoint pass of eq. 7 for body twists ``U`` (N x 3): ``(J, dJ/dU)``."""
        dt = self.dt
        X = rollout(self.X_d[0], U, dt)
        E = X[1:] - self.X_d[1:]
        J = 0.5 * float(np.sum(self.q * E**2))
        gX = self.q * E  # dJ/dx_o(k), k = 1..N (row k-1)
        Gp = _reverse_cumsum(gX[:, :2])  # Gp[j] = sum_{k > j} dJ/dp(k)
        R = rotation(X[:-1, 2])  # R(theta_o(j)), j = 0..N-1
        dU = np.empty_like(U)
        dU[:, :2] = dt * np.einsum("nji,nj->ni", R, Gp)  # dt R_j^T Gp_j
        V_W = np.einsum("nij,nj->ni", R, U[:, :2])
        dRu = np.stack([-V_W[:, 1], V_W[:, 0]], axis=1)  # dR/dtheta u = J R u
        # total derivative with respect to theta_o(j), j = 1..N
        T_theta = gX[:, 2].copy()
        T_theta[:-1] += dt * np.sum(Gp[1:] * dRu[1:], axis=1)
        # theta_o(j) = theta_o(0) + dt sum_{i<j} U[i, 2]
        dU[:, 2] = dt * _reverse_cumsum(T_theta)
        return J, dU

    def _schedule_tracking_and_gradient(self, theta: np.ndarray, lam: np.ndarray):
        """:meth:`tracking_and_gradient` of a schedule: Theta (K, n), dJ/dTheta (K, n).
        The adjoint is the same; each segment's contacts collect the knots they act on."""
        M = self.knot_mobility(theta)  # (N, 3, m)
        J, dU = self._backward(np.einsum("kij,kj->ki", M, lam))
        dlam = np.einsum("ki,kij->kj", dU, M)
        dtheta = np.zeros_like(theta)
        for s, row in enumerate(theta):
            knots = self.segments == s
            geo = self.shape.contact(row, self.robot_radius)
            dM = dU[knots].T @ lam[knots]
            dtheta[s] = self._dtheta(geo, grasp_block_derivatives(geo), dM)
        return J, dtheta, dlam

    def initial_lambda(self, theta: np.ndarray, ridge: float = 1e-3) -> np.ndarray:
        """Warm start: the cone coefficients of a dead-beat closed loop on the model.

        At each knot the wrench that would bring the predicted pose onto the next
        desired pose in one step (eq. 7 inverted) is allocated by NNLS with a small ridge
        ``ridge |Lambda|^2``, and the model is stepped with it. Unlike an open-loop
        inverse, this keeps the warm start's tracking error from accumulating.
        """
        theta = np.asarray(theta, dtype=float)
        rows = theta if theta.ndim == 2 else theta[None]
        segments = self.segments if theta.ndim == 2 else np.zeros(self.num_knots, dtype=int)
        H_inv = np.linalg.inv(self.H)
        stacks, maps = [], []
        for row in rows:
            blocks = grasp_blocks(self.shape.contact(row, self.robot_radius))
            GF = np.concatenate(list(blocks), axis=1) @ self.Fhat
            stacks.append(np.vstack([GF, np.sqrt(ridge) * np.eye(GF.shape[1])]))
            maps.append(self.H @ GF)
        rhs = np.zeros(stacks[0].shape[0])
        lam = np.empty((self.num_knots, stacks[0].shape[1]))
        x = self.X_d[0].copy()
        for k in range(self.num_knots):
            s = segments[k]
            rhs[:3] = H_inv @ world_to_body(x[2], (self.X_d[k + 1] - x) / self.dt)
            lam[k] = np.maximum(nnls(stacks[s], rhs)[0], self.lambda_min)
            x = step(x, maps[s] @ lam[k], self.dt)
        return lam
