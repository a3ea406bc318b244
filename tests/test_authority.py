"""The wrench authority of a plan (planning/authority.py): a closed form, an
independent method (bisection on non-negative least squares) and the plan measure."""

import numpy as np
import pytest
from scipy.optimize import nnls

from drake_push.campaign.config import load_campaign
from drake_push.campaign.generator import make_trial
from drake_push.errors import ConfigError
from drake_push.model.friction_cone import cone_edges
from drake_push.model.grasp import grasp_blocks
from drake_push.model.shapes import Ellipse
from drake_push.planning.authority import (
    EFFORT_BUDGET,
    authority,
    authority_per_knot,
    directions,
    knot_authority,
    knots_authority,
)
from drake_push.planning.contact_optimizer import (
    TRACKABLE_PLAN_RMS,
    ContactOptimizer,
    optimize_contacts,
    plan_authority,
)
from drake_push.scenario import load_scenario, replace, validate


def _generators(shape, theta, mu, radius=0.05):
    blocks = grasp_blocks(shape.contact(np.asarray(theta, dtype=float), radius))
    return np.concatenate(list(blocks), axis=1) @ np.kron(np.eye(len(theta)), cone_edges(mu))


def test_one_robot_on_a_disc_against_its_closed_form():
    """One robot at theta = pi on a disc pushes +x through the centre with force f: it
    can double the force (t = 1: the budget) or reduce it to the preload on both edges,
    but a sideways force at the rim comes with a torque, so it has no authority along
    +-y or in torque alone."""
    mu, f, lmin, R = 0.3, 2.0, 0.1, 0.2
    alpha = np.arctan(mu)
    G = _generators(Ellipse(R, R), [np.pi], mu)
    lam = np.full(2, f / np.cos(alpha) / 2)
    np.testing.assert_allclose((G @ lam)[:2], [f, 0.0], atol=1e-12)
    t = knot_authority(G, lam, lmin, R)
    expected = [1.0, 1 - 2 * lmin * np.cos(alpha) / f, 0.0, 0.0, 0.0, 0.0]
    np.testing.assert_allclose(t, expected, atol=1e-7)
    # the batched enumeration needs three independent generators (one robot has two):
    # every direction reads 0, and so does the knot's smallest t, as it should
    batched = knots_authority(G[None], lam[None], lmin, R)[0]
    np.testing.assert_allclose(batched, np.zeros(6), atol=1e-12)


def _feasible(G, target, lmin, budget):
    """Is ``G lam = target`` with ``lam >= lmin``, ``sum lam <= budget``? (nnls on the
    shifted variables and a slack: feasible iff the residual vanishes)."""
    m = G.shape[1]
    A = np.block([[G, np.zeros((3, 1))], [np.ones((1, m)), np.ones((1, 1))]])
    b = np.concatenate([target - G @ np.full(m, lmin), [budget - m * lmin]])
    _, residual = nnls(A, b)
    return residual < 1e-9


@pytest.mark.parametrize("theta", [[5.238, 4.175, 3.141], [4.742, 3.144], [0.3, 2.2, 3.9, 5.1]])
def test_the_linear_programs_against_bisection_on_nnls(theta):
    """Each direction's largest t equals the bisection's on the feasibility problem."""
    shape, mu, lmin = Ellipse(0.5, 0.2), 0.2, 0.05
    G = _generators(shape, theta, mu)
    rng = np.random.default_rng(len(theta))
    lam = lmin + rng.uniform(0.0, 2.0, G.shape[1])
    t = knot_authority(G, lam, lmin, shape.max_radius)
    batched = knots_authority(G[None], lam[None], lmin, shape.max_radius)[0]
    w = G @ lam
    force = np.linalg.norm(w[:2])
    budget = EFFORT_BUDGET * lam.sum()
    for j, d in enumerate(directions(shape.max_radius)):
        lo, hi = 0.0, 100.0
        assert _feasible(G, w, lmin, budget)
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if _feasible(G, w + mid * force * d, lmin, budget) else (lo, mid)
        assert t[j] == pytest.approx(lo, abs=1e-6), f"direction {j}"
        assert batched[j] == pytest.approx(lo, abs=1e-6), f"direction {j}"


def test_a_knot_without_force_is_left_out():
    G = _generators(Ellipse(0.5, 0.2), [np.pi, 0.0], 0.2)
    lam = np.full(4, 0.5)  # two robots pressing against each other through the centre
    assert np.all(np.isnan(knot_authority(G, lam, 0.0, 0.5)))
    assert np.all(np.isnan(knots_authority(G[None], lam[None], 0.0, 0.5)))


def test_the_enumeration_is_scale_free():
    """The program is homogeneous in (lam, lambda_min): the same knot at a thousand and
    a millionth times the force has the same authority."""
    shape = Ellipse(0.5, 0.2)
    G = _generators(shape, [5.238, 4.175, 3.141], 0.2)
    lam = 0.05 + np.random.default_rng(3).uniform(0.0, 2.0, 6)
    one = knots_authority(G[None], lam[None], 0.05, shape.max_radius)
    for scale in (1e-6, 1e3, 1e6):
        scaled = knots_authority(G[None], scale * lam[None], 0.05 * scale, shape.max_radius)
        np.testing.assert_allclose(scaled, one, atol=1e-7)


def test_the_plan_measure_is_the_knot_measure_at_every_knot():
    """The plan measure on a short straight push by two robots: the batched basis
    enumeration equals one linear program per knot and direction, and the plan's
    authority is the median of its knots' smallest."""
    scenario = replace(
        load_scenario("paper_diagonal_2"),
        optimizer={"knots": 10},
        task={"kind": "piecewise_linear", "points": [[0.0, 0.0], [0.3, 0.05]], "duration": 10.0},
    )
    optimizer = ContactOptimizer(scenario)
    theta = np.array([np.pi, 1.5 * np.pi])
    lam = optimizer.inner(theta, max_iterations=200).lam
    per_knot = authority_per_knot(optimizer.problem, theta, lam)
    assert per_knot.shape == (10, 6)
    G = _generators(optimizer.problem.shape, theta, scenario.friction.robot_object)
    for k in range(10):
        reference = knot_authority(G, lam[k], optimizer.problem.lambda_min, 0.5)
        np.testing.assert_allclose(per_knot[k], reference, atol=1e-7)
    assert authority(optimizer.problem, theta, lam) == pytest.approx(
        np.median(per_knot.min(axis=1)), abs=1e-12
    )


def test_the_batched_enumeration_against_linprog_on_random_knots():
    """Random contacts, friction, preloads and forces: both methods agree (they share
    no code but the directions)."""
    rng = np.random.default_rng(7)
    shape = Ellipse(0.4, 0.15)
    for n in (2, 3, 4):
        theta = np.sort(rng.uniform(0, 2 * np.pi, n))[::-1]
        mu = rng.uniform(0.1, 0.6)
        G = _generators(shape, theta, mu)
        lmin = rng.uniform(0.0, 0.2)
        lam = lmin + rng.exponential(1.0, (12, 2 * n))
        fast = knots_authority(np.broadcast_to(G, (12, *G.shape)), lam, lmin, shape.max_radius)
        for k in range(12):
            slow = knot_authority(G, lam[k], lmin, shape.max_radius)
            np.testing.assert_allclose(fast[k], slow, atol=1e-7, err_msg=f"n={n} knot {k}")


def _trial(index, knots=20):
    campaign = load_campaign("random_shapes")
    scenario, _ = make_trial(campaign, load_scenario(campaign.base_scenario), index)
    return replace(scenario, optimizer={"knots": knots})


def test_a_plan_without_authority_is_planned_again_within_narrowed_cones():
    """random_shapes' trial 45 (a 2-robot box, a straight push) on a coarse grid: its
    plan pushes on a cone's edge, with no authority (measured); within cones at 0.75 mu
    from the same Theta the optimiser finds contacts with authority, trackable with the
    full cones, and the result is that plan evaluated with them."""
    box = _trial(45)
    margin = box.optimizer.authority_margin
    paper = optimize_contacts(replace(box, optimizer={"authority_margin": 0.0}), workers=1)
    assert paper.authority < margin and paper.authority_replanned is None  # the set-up
    plan = optimize_contacts(box, workers=1)
    assert plan.authority_replanned is True
    assert plan.authority >= margin
    assert plan.authority == pytest.approx(plan_authority(box, plan), abs=1e-12)
    assert plan.rms_position_error() <= TRACKABLE_PLAN_RMS
    assert np.max(np.abs(plan.theta - paper.theta)) > 0.1
    full = ContactOptimizer(box).evaluate(plan.theta)  # the full cones' forces and cost
    assert plan.cost == pytest.approx(full.cost, rel=1e-9)
    np.testing.assert_allclose(plan.cone_coefficients, full.cone_coefficients, atol=1e-12)
    assert plan.baseline_cost == paper.baseline_cost  # the baseline as the first plan's
    assert plan.initial_theta == pytest.approx(paper.theta)  # the re-plan's start


def test_a_re_plan_short_of_the_margin_is_not_kept():
    """random_shapes' trial 80 (a 2-robot box): its re-plan within the narrowed cones is
    trackable but has no authority either (measured), so the first plan is returned."""
    box = _trial(80)
    off = replace(box, optimizer={"authority_margin": 0.0})
    paper = optimize_contacts(off, workers=1)
    narrowed = replace(off, friction={"robot_object": 0.75 * box.friction.robot_object})
    again = optimize_contacts(narrowed, workers=1, initial_theta=paper.theta).theta
    full = ContactOptimizer(box).evaluate(again)
    assert full.rms_position_error() <= TRACKABLE_PLAN_RMS
    assert plan_authority(box, full) < box.optimizer.authority_margin  # the set-up
    plan = optimize_contacts(box, workers=1)
    assert plan.authority_replanned is False
    np.testing.assert_array_equal(plan.theta, paper.theta)
    assert plan.cost == paper.cost


def test_a_no_slip_re_plan_is_judged_as_the_loop_will_follow_it():
    """For a no-slip team the kept re-plan's orientation is decided with the full cones,
    as the loop's reference decides it (no_slip.plan_choice), and its cost is that plan's."""
    from drake_push.planning.contact_optimizer import _full_cones_plan
    from drake_push.planning.no_slip import plan_choice

    team = replace(
        load_scenario("paper_diagonal_2"), robots={"drive": "differential"}, optimizer={"knots": 20}
    )
    orientations = set()
    for theta in ([4.775, 3.154], [5.0, 3.3]):  # measured: one holds, one turns
        plan = _full_cones_plan(team, np.array(theta))
        orientations.add(plan.orientation)
        planned, held = plan_choice(team, np.array(theta))
        assert plan.orientation == ("holding" if held is not None else "turning")
        assert plan.orientation_weight == planned.optimizer.q_orientation
        reference = ContactOptimizer(planned).evaluate(np.array(theta))
        assert plan.cost == pytest.approx(reference.cost, rel=1e-9)
    assert orientations == {"holding", "turning"}


def test_a_plan_with_authority_is_the_paper_programs():
    scenario = replace(load_scenario("paper_diagonal_2"), optimizer={"knots": 20})
    paper = optimize_contacts(replace(scenario, optimizer={"authority_margin": 0.0}))
    plan = optimize_contacts(scenario)
    assert plan.authority >= scenario.optimizer.authority_margin
    assert plan.authority_replanned is None
    np.testing.assert_array_equal(plan.theta, paper.theta)
    assert plan.cost == paper.cost
    assert plan.to_dict()["authority"] == plan.authority


@pytest.mark.parametrize(
    "field, bad, allowed",
    [
        ("authority_margin", -0.1, r"\[0, 1\)"),
        ("authority_margin", 1.0, r"\[0, 1\)"),
        ("authority_friction", 0.0, r"\(0, 1\)"),
        ("authority_friction", 1.0, r"\(0, 1\)"),
        ("authority_friction", float("nan"), r"\(0, 1\)"),
    ],
)
def test_the_margin_fields_are_checked(field, bad, allowed):
    with pytest.raises(ConfigError, match=rf"optimizer\.{field}.*{allowed}"):
        validate(replace(load_scenario("paper_diagonal_2"), optimizer={field: bad}))
