"""The slide term (``optimizer.slide_weight``, ``optimizer.slide_angle``,
planning/problem.py): the cost of the contacts' motion along the object beyond the slide
angle for no-slip (differential) robots, in the inner problem and in the outer
gradient."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear, minimize

from drake_push.errors import ConfigError
from drake_push.planning.bound_qp import bound_qp
from drake_push.planning.contact_optimizer import evaluate_plan, optimize_contacts
from drake_push.planning.force_solver import Sensitivity, sensitivity, solve_forces
from drake_push.planning.problem import (
    SLIDE_ANGLE,
    SLIDE_SMOOTHING,
    SLIDE_WEIGHT_NO_SLIP,
    PushingProblem,
    contact_motion_angles,
)
from drake_push.scenario import load_scenario, replace

THETA = np.array([5.1, 4.6, 3.6])
SCHEDULE = np.array([[5.4, 4.7, 3.9], [5.0, 4.4, 3.5], [5.6, 4.9, 4.1]])


ANGLE = 0.5  # [rad] a slide angle at which some (robot, knot) pairs are inside it


def _scenario(knots=10, **optimizer):
    return replace(
        load_scenario("paper_bspline_3"),
        robots={"drive": "differential"},
        optimizer={"knots": knots, "slide_weight": 100.0, "slide_angle": ANGLE, **optimizer},
    )


@pytest.fixture(scope="module")
def tiny():
    return PushingProblem.from_scenario(_scenario())


@pytest.fixture(scope="module")
def tiny_schedule():
    return PushingProblem.from_scenario(_scenario(knots=12, segments=3))


@pytest.fixture(scope="module")
def tiny_plain():  # slide angle 0: every slide speed counts
    return PushingProblem.from_scenario(_scenario(slide_angle=0.0))


def test_slide_speeds_are_the_tangential_velocity_at_the_robot_centres(tiny, tiny_plain, rng):
    lam = rng.random((10, 6))
    U = tiny.twists(THETA, lam)
    geo = tiny.shape.contact(THETA, tiny.robot_radius)
    excess = tiny.slide_excess(THETA, lam)
    for i in range(3):
        p, t, z = geo.p_BR[i], geo.t[i], geo.z[i]
        v = U[:, :2] + U[:, 2:] * np.array([-p[1], p[0]])  # U_xy + U_z J p_BR
        np.testing.assert_allclose(tiny.slide_speeds(THETA, lam)[:, i], v @ t, atol=1e-15)
        # the excess from the motion's angle gamma from the inward normal: zero inside the
        # slide angle, else |v| (|sin gamma| - tan(gamma_max) cos gamma); smoothed, it is
        # within [-delta, delta ln 2] of that, delta = SLIDE_SMOOTHING
        delta = SLIDE_SMOOTHING
        gamma = np.arctan2(v @ t, v @ z)
        speed = np.hypot(v[:, 0], v[:, 1])
        x = speed * (np.abs(np.sin(gamma)) - np.tan(ANGLE) * np.cos(gamma))
        hinge = np.maximum(x, 0.0)
        assert np.all(excess[:, i] <= hinge + np.log(2) * delta + 1e-15)
        assert np.all(excess[:, i] >= hinge - delta - 1e-15)
        inside, past = x < -5 * delta, x > 5 * delta  # far from the angle, either side
        assert np.all(excess[inside, i] < 0.01 * delta)
        np.testing.assert_allclose(excess[past, i], hinge[past] - delta, atol=0.1 * delta)
    outside = excess > SLIDE_SMOOTHING
    assert 0 < np.count_nonzero(outside) < excess.size  # both sides of the angle are met
    assert np.count_nonzero(excess < 1e-4) > 0
    assert tiny.slide(THETA, lam) == pytest.approx(0.5 * 100.0 * np.sum(excess**2), rel=1e-14)
    res, B = tiny.slide_residuals(THETA, lam)  # J_slide = 1/2 sum_k |r_k|^2
    assert 0.5 * np.sum(res**2) == pytest.approx(tiny.slide(THETA, lam), rel=1e-12)
    h = 1e-7  # B_k = dr_k / dLambda(k), one block per knot
    for k, j in [(0, 0), (4, 3), (9, 5)]:
        E = np.zeros_like(lam)
        E[k, j] = h
        fd = tiny.slide_residuals(THETA, lam + E)[0] - tiny.slide_residuals(THETA, lam - E)[0]
        np.testing.assert_allclose(fd[k] / (2 * h), B[k, :, j], rtol=1e-5, atol=1e-9)
        assert np.all(np.delete(fd, k, axis=0) == 0)
    assert tiny.cost(THETA, lam) == tiny.tracking(THETA, lam) + tiny.effort(lam) + tiny.slide(
        THETA, lam
    )
    # slide angle 0: every slide speed counts, e = s, and the residuals are B_k Lambda(k)
    S = tiny_plain.slide_speeds(THETA, lam)
    assert tiny_plain.slide(THETA, lam) == pytest.approx(0.5 * 100.0 * np.sum(S**2), rel=1e-14)
    res, B = tiny_plain.slide_residuals(THETA, lam)
    np.testing.assert_allclose(res, np.einsum("kim,km->ki", B, lam), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("which", ["fixed", "schedule", "plain"])
def test_slide_gradients_match_finite_differences(tiny, tiny_schedule, tiny_plain, rng, which):
    p, theta = {
        "fixed": (tiny, THETA),
        "schedule": (tiny_schedule, SCHEDULE),
        "plain": (tiny_plain, THETA),
    }[which]
    lam = rng.random((p.num_knots, 6))
    J, dtheta, dlam = p.slide_and_gradient(theta, lam)
    assert J == pytest.approx(p.slide(theta, lam), rel=1e-13)
    h = 1e-6
    fd = np.zeros_like(theta)
    for idx in np.ndindex(theta.shape):
        E = np.zeros_like(theta)
        E[idx] = h
        fd[idx] = (p.slide(theta + E, lam) - p.slide(theta - E, lam)) / (2 * h)
    np.testing.assert_allclose(dtheta, fd, rtol=1e-6, atol=1e-7)
    for j, c in [(0, 0), (4, 3), (p.num_knots - 1, 5)]:
        E = np.zeros_like(lam)
        E[j, c] = h
        fd = (p.slide(theta, lam + E) - p.slide(theta, lam - E)) / (2 * h)
        assert dlam[j, c] == pytest.approx(fd, rel=1e-6, abs=1e-8)


@pytest.mark.parametrize("which", ["fixed", "schedule"])
def test_the_block_diagonal_gram_matrix_equals_the_dense_product(tiny, tiny_schedule, rng, which):
    p, theta = (tiny, THETA) if which == "fixed" else (tiny_schedule, SCHEDULE)
    N = p.num_knots
    lam = rng.random((N, 6))
    M = p.knot_mobility(theta)
    op = Sensitivity(p, M, lam)
    A = np.column_stack([op.matvec(e) for e in np.eye(6 * N)])
    if which == "fixed":  # the dense reference of the operator itself
        dense = np.sqrt(np.tile(p.q, N))[:, None] * sensitivity(p, M, lam).reshape(3 * N, 6 * N)
        np.testing.assert_allclose(A, dense, rtol=1e-12, atol=1e-12)
    blocks = rng.normal(size=(N, 6, 6))
    W = blocks @ blocks.transpose(0, 2, 1)  # symmetric per-knot blocks
    W_dense = np.zeros((6 * N, 6 * N))
    for k in range(N):
        W_dense[6 * k : 6 * k + 6, 6 * k : 6 * k + 6] = W[k]
    np.testing.assert_allclose(op.gram(W), A @ W_dense @ A.T, rtol=1e-10, atol=1e-9)


def _dense_qp(p, theta, lam, rng):
    """A bound QP of the inner solver (its Hessian D + A'A) as dense matrices."""
    N = p.num_knots
    op = Sensitivity(p, p.knot_mobility(theta), lam)
    A = np.column_stack([op.matvec(e) for e in np.eye(6 * N)])
    _, B = p.slide_residuals(theta, lam)
    B_dense = np.zeros((N * 3, N * 6))
    for k in range(N):
        B_dense[3 * k : 3 * k + 3, 6 * k : 6 * k + 6] = B[k]
    r = np.tile(p.r, N)
    c = rng.normal(size=6 * N) * 5.0
    return op, A, B, B_dense, r, c


@pytest.mark.parametrize("which", ["fixed", "schedule"])
def test_the_block_bound_qp_matches_lsq_linear(tiny, tiny_schedule, rng, which):
    p, theta = (tiny, THETA) if which == "fixed" else (tiny_schedule, SCHEDULE)
    lam = rng.random((p.num_knots, 6))
    op, A, B, B_dense, r, c = _dense_qp(p, theta, lam, rng)
    x, _ = bound_qp(op, r, c, np.zeros(len(c), dtype=bool), B=B)
    # min 1/2 |[A; sqrt(R); B] x - [0; -c/sqrt(r); 0]|^2  s.t. x >= 0: the same QP
    stacked = np.vstack([A, np.diag(np.sqrt(r)), B_dense])
    rhs = np.concatenate([np.zeros(A.shape[0]), -c / np.sqrt(r), np.zeros(B_dense.shape[0])])
    ref = lsq_linear(stacked, rhs, bounds=(0, np.inf), tol=1e-14, lsmr_tol="auto").x
    np.testing.assert_allclose(x, ref, atol=1e-7)
    H = A.T @ A + np.diag(r) + B_dense.T @ B_dense
    g = H @ x + c
    assert np.all(x >= 0)
    assert np.max(np.abs(np.where(x > 0, g, np.minimum(g, 0.0)))) < 1e-9  # KKT
    # the fall-back (no active-set iterations: the interior point, then its polish) solves
    # the same QP
    y, _ = bound_qp(op, r, c, np.zeros(len(c), dtype=bool), max_iterations=0, B=B)
    np.testing.assert_allclose(y, ref, atol=1e-7)


@pytest.mark.parametrize("which", ["fixed", "schedule"])
def test_the_inner_solution_is_the_kkt_point_of_the_new_problem(tiny, tiny_schedule, which):
    p, theta = (tiny, THETA + 0.1) if which == "fixed" else (tiny_schedule, SCHEDULE)
    N, lb = p.num_knots, p.lambda_min
    sol = solve_forces(p, theta, tolerance=1e-10)
    assert sol.converged and np.all(sol.lam >= lb)
    assert np.any(p.slide_excess(theta, sol.lam) > SLIDE_SMOOTHING)  # the term acts there
    _, _, dtrack = p.tracking_and_gradient(theta, sol.lam)
    _, _, dslide = p.slide_and_gradient(theta, sol.lam)
    g = (dtrack + dslide + p.r * sol.lam).ravel()
    x = sol.lam.ravel()
    projected = np.where(x > lb + 1e-12, g, np.minimum(g, 0.0))
    # the solver's own round-off floor (its Gauss-Newton steps stop changing J's 14th digit
    # near 1e-6 N here, as without the term): far below any physical force
    assert np.max(np.abs(projected)) < 1e-5
    assert sol.cost == pytest.approx(p.cost(theta, sol.lam), rel=1e-14)

    if which == "schedule":
        return  # the KKT conditions above; the independent solve once, for fixed contacts

    # an independent method: SciPy's L-BFGS-B on the same bound-constrained problem
    def fun(z):
        lam = z.reshape(N, 6)
        J, _, dtrack = p.tracking_and_gradient(theta, lam)
        S, _, dslide = p.slide_and_gradient(theta, lam)
        return J + S + p.effort(lam), (dtrack + dslide + p.r * lam).ravel()

    ref = minimize(
        fun,
        np.full(6 * N, lb),
        jac=True,
        method="L-BFGS-B",
        bounds=[(lb, None)] * (6 * N),
        options={"maxiter": 50000, "maxcor": 50, "ftol": 1e-14, "gtol": 1e-9},
    )
    ref_cost = float(ref.fun)
    assert sol.cost <= ref_cost + 1e-7 * ref_cost
    assert sol.cost == pytest.approx(ref_cost, rel=1e-6)


@pytest.mark.parametrize("which", ["fixed", "schedule"])
def test_the_outer_gradient_matches_finite_differences_of_the_value_function(
    tiny, tiny_schedule, which
):
    """Envelope theorem with the slide term: d/dTheta min_Lambda J = dJ/dTheta at Lambda*."""
    from drake_push.planning.contact_optimizer import ContactOptimizer

    scenario = _scenario() if which == "fixed" else _scenario(knots=12, segments=3)
    theta = THETA + 0.1 if which == "fixed" else SCHEDULE
    optimizer = ContactOptimizer(scenario)
    sol = solve_forces(optimizer.problem, theta, tolerance=1e-11)
    assert sol.converged
    _, gradient = optimizer.reduced_cost_and_gradient(theta.ravel())
    travel, _ = optimizer.travel_cost_and_gradient(theta)
    h = 1e-5
    fd = []
    for e in np.eye(theta.size):
        E = h * e.reshape(theta.shape)
        plus = solve_forces(optimizer.problem, theta + E, sol.lam, tolerance=1e-11)
        minus = solve_forces(optimizer.problem, theta - E, sol.lam, tolerance=1e-11)
        t_plus, _ = optimizer.travel_cost_and_gradient(theta + E)
        t_minus, _ = optimizer.travel_cost_and_gradient(theta - E)
        fd.append((plus.cost + t_plus - minus.cost - t_minus) / (2 * h))
    assert travel >= 0
    np.testing.assert_allclose(gradient, fd, rtol=1e-4, atol=1e-4)


def test_slide_weight_zero_is_the_paper_program(tiny, tiny_plain, rng):
    import dataclasses

    off = dataclasses.replace(tiny, slide_weight=0.0)
    lam = rng.random((10, 6))
    assert off.cost(THETA, lam) == off.tracking(THETA, lam) + off.effort(lam)
    assert off.slide(THETA, lam) == 0.0
    assert PushingProblem.from_scenario(load_scenario("paper_bspline_3")).slide_weight == 0.0
    # differential robots: the term is on by default
    default = PushingProblem.from_scenario(load_scenario("paper_bspline_3_differential"))
    assert (default.slide_weight, default.slide_angle) == (SLIDE_WEIGHT_NO_SLIP, SLIDE_ANGLE)
    on = solve_forces(tiny_plain, THETA)
    plain = solve_forces(off, THETA)
    assert plain.cost < on.cost  # the term costs something where the contacts slide


def test_a_negative_slide_weight_is_refused():
    with pytest.raises(ConfigError, match=r"optimizer\.slide_weight.*>= 0"):
        replace(load_scenario("paper_bspline_3"), optimizer={"slide_weight": -1.0})
    with pytest.raises(ConfigError, match=r"optimizer\.slide_weight"):
        replace(load_scenario("paper_bspline_3"), optimizer={"slide_weight": float("nan")})
    for angle in (-0.1, np.pi / 2, float("nan")):
        with pytest.raises(ConfigError, match=r"optimizer\.slide_angle.*\[0, pi/2\)"):
            replace(load_scenario("paper_bspline_3"), optimizer={"slide_angle": angle})


def test_the_plain_transcription_refuses_the_slide_term():
    from drake_push.planning.transcription import solve_transcription

    with pytest.raises(ConfigError, match=r"optimizer\.slide_weight"):
        solve_transcription(_scenario())


def _worst_gamma(scenario, theta) -> float:
    """The plan's largest |angle| [deg] between the object's velocity at a robot's centre
    and the robot's inward normal, over knots and robots, from the plan's poses."""
    plan = evaluate_plan(scenario, theta)
    p = PushingProblem.from_scenario(scenario)
    # independent of contact_motion_angles: body-frame finite differences of the poses
    X = plan.poses
    geo = p.shape.contact(plan.theta, p.robot_radius)
    worst = 0.0
    for k in range(len(X) - 1):
        c, s = np.cos(X[k, 2]), np.sin(X[k, 2])
        v_B = np.array([[c, s], [-s, c]]) @ (X[k + 1, :2] - X[k, :2]) / p.dt
        omega = (X[k + 1, 2] - X[k, 2]) / p.dt
        for i in range(len(plan.theta)):
            q = geo.p_BR[i]
            v = v_B + omega * np.array([-q[1], q[0]])
            angle = np.degrees(np.arctan2(v @ geo.t[i], v @ geo.z[i]))
            worst = max(worst, abs(angle))
    gamma = contact_motion_angles(p.shape, plan.theta, p.robot_radius, plan.poses, p.dt)
    assert np.degrees(np.max(np.abs(gamma))) == pytest.approx(worst, rel=1e-9)
    return worst, plan.rms_position_error()


def test_the_slide_term_keeps_the_contacts_moving_along_their_normals():
    """paper_bspline_3 with differential robots: without the term the plan's worst robot
    has the object move at ~78 deg from its normal (it would slide); with the earlier
    term (every slide speed, slide angle 0) well inside 45 deg; with the default (the
    excess past 45 deg) near 45 deg; the plan stays trackable."""
    base = replace(
        load_scenario("paper_bspline_3"), robots={"drive": "differential"}, optimizer={"knots": 25}
    )
    worst = {}
    settings = {"off": (0.0, None), "plain": (300.0, 0.0), "default": (None, None)}
    for name, (w, angle) in settings.items():
        s = replace(base, optimizer={"slide_weight": w, "slide_angle": angle})
        result = optimize_contacts(s, with_baseline=False)
        assert result.success
        worst[name], rms = _worst_gamma(s, result.theta)
        assert rms < 0.01
        assert result.cost == pytest.approx(
            result.cost_tracking + result.cost_effort + result.cost_slide, rel=1e-12
        )
    assert worst["off"] > 60.0
    assert worst["plain"] < 45.0
    assert worst["default"] < np.degrees(SLIDE_ANGLE) + 10.0
