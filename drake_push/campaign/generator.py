"""Trial ``i`` of a campaign as a pure function of ``(campaign, base scenario, i)``.

Each trial draws from its own generator ``numpy.random.default_rng([campaign.seed, i])``,
so a trial's scenario does not depend on how many workers ran or in which order.

Random tasks (``generator.enabled``) are planar paths from the origin in a random
initial direction, built as a sequence of constant-curvature pieces (radius >=
``min_turn_radius``, total heading change <= ``max_turn``) and handed to the scenario as
the control points of a clamped cubic B-spline sampled along the path, so that every
task is smooth (continuous velocity) and its curvature stays near the drawn bound:

- ``straight``: one straight run;
- ``arc``: one arc, turning left or right;
- ``s_curve``: two arcs of opposite turn;
- ``bspline``: three to four pieces of random curvature of either sign.

The object is held at orientation 0 (the paper's setting) while the path's direction is
random, so every side of the object meets the task. The object's inertia is that of a
uniform elliptic lamina, ``m (a^2 + b^2) / 4``.

Object outlines (``generator.shapes``, drawn evenly after everything above, so that a
campaign of ellipses only draws what it always drew): an ellipse with the drawn
semi-axes ``a >= b``; a rectangle ``2a x 2b``; or a random convex polygon of 3-8 corners
on that ellipse (:func:`random_polygon`), re-centred on its centroid, sharp. A box's or
polygon's inertia is its uniform lamina's (:meth:`~drake_push.model.shapes.Shape.lamina_inertia`).
"""

import dataclasses
import math

import numpy as np

from drake_push.campaign.config import PERTURBABLE, CampaignConfig, GeneratorConfig, Perturbation
from drake_push.errors import ConfigError
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import Scenario, replace, validate
from drake_push.tasks import bspline_task

CONTROL_POINT_SPACING = 0.15  # spacing of the B-spline control points along a path [m]
MAX_DRAWS = 50  # paths redrawn (at most this often) until their radius >= 0.8 min_turn_radius


def trial_rng(campaign: CampaignConfig, index: int) -> np.random.Generator:
    """Trial ``index``'s own random generator."""
    return np.random.default_rng([campaign.seed, index])


def _pieces(kind: str, length: float, g: GeneratorConfig, rng) -> list[tuple[float, float]]:
    """``(length [m], curvature [1/m])`` pieces of a path of the given kind."""
    k_max = 1.0 / g.min_turn_radius
    if kind == "straight":
        return [(length, 0.0)]
    if kind == "arc":
        # turn angle within max_turn and the radius bound, drawn between a quarter and all
        turn = rng.uniform(0.25, 1.0) * min(g.max_turn, k_max * length)
        return [(length, rng.choice([-1.0, 1.0]) * turn / length)]
    if kind == "s_curve":
        half = length / 2
        turn = rng.uniform(0.25, 1.0) * min(g.max_turn / 2, k_max * half)
        sign = rng.choice([-1.0, 1.0])
        return [(half, sign * turn / half), (half, -sign * turn / half)]
    # bspline: 3-4 pieces of random curvature, scaled so the total turn stays bounded
    count = int(rng.integers(3, 5))
    lengths = length * rng.dirichlet(np.full(count, 4.0))
    curvatures = rng.uniform(-k_max, k_max, count)
    total = float(np.sum(np.abs(curvatures * lengths)))
    if total > g.max_turn:
        curvatures *= g.max_turn / total
    return list(zip(lengths.tolist(), curvatures.tolist(), strict=True))


def _integrate(pieces, heading: float, step: float = 0.005) -> np.ndarray:
    """Points ``(K, 2)`` of the path made of ``pieces``, from the origin [m]."""
    points, p, h = [np.zeros(2)], np.zeros(2), heading
    for length, curvature in pieces:
        steps = max(math.ceil(length / step), 1)
        ds = length / steps
        for _ in range(steps):
            h_mid = h + 0.5 * ds * curvature
            p = p + ds * np.array([math.cos(h_mid), math.sin(h_mid)])
            h += ds * curvature
            points.append(p)
    return np.array(points)


def _control_points(points: np.ndarray) -> np.ndarray:
    """Control points along the path such that the clamped uniform cubic B-spline moves
    at nearly constant speed: its derivative's control points are ``3 d_0``, ``1.5 d_1``
    and then ``d_i`` per knot interval (``d_i = P_{i+1} - P_i``), so the spacings run
    ``1/3, 2/3, 1, ..., 1, 2/3, 1/3`` times the interior one (evenly spaced control
    points would start and end the task at 3x its mean speed). At least 8 points."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    interior = max(math.ceil(s[-1] / CONTROL_POINT_SPACING) - 2, 3)
    spacing = np.array([1 / 3, 2 / 3] + [1.0] * interior + [2 / 3, 1 / 3])
    targets = s[-1] * np.concatenate([[0.0], np.cumsum(spacing)]) / spacing.sum()
    return np.stack([np.interp(targets, s, points[:, 0]), np.interp(targets, s, points[:, 1])], 1)


def min_turn_radius(points, duration: float = 1.0, samples: int = 1001) -> float:
    """Smallest radius of curvature of the B-spline through ``points`` [m]."""
    task = bspline_task(points, 4, duration)
    t = np.linspace(0.0, duration, samples)[1:-1]
    V = np.array([task.velocity.value(x).ravel()[:2] for x in t])
    A = task.velocity.MakeDerivative(1)
    acc = np.array([A.value(x).ravel()[:2] for x in t])
    speed = np.linalg.norm(V, axis=1)
    curvature = np.abs(V[:, 0] * acc[:, 1] - V[:, 1] * acc[:, 0]) / np.maximum(speed, 1e-9) ** 3
    return float(1.0 / max(curvature.max(), 1e-12))


def random_path(g: GeneratorConfig, rng) -> tuple[np.ndarray, dict]:
    """B-spline control points of a random path and what was drawn."""
    kind = str(rng.choice(g.path_kinds))
    for _ in range(MAX_DRAWS):
        length = rng.uniform(g.path_length.low, g.path_length.high)
        heading = rng.uniform(-math.pi, math.pi)
        pieces = _pieces(kind, length, g, rng)
        control = _control_points(_integrate(pieces, heading))
        radius = min_turn_radius(control)
        if radius >= 0.8 * g.min_turn_radius:
            break
    else:
        raise ConfigError(
            "generator.min_turn_radius",
            f"no {kind} path of {g.path_length.low}-{g.path_length.high} m met a radius of "
            f"{0.8 * g.min_turn_radius:.3f} m in {MAX_DRAWS} draws",
        )
    turn = float(sum(length * k for length, k in pieces))
    drawn = {
        "path_kind": kind,
        "path_heading_rad": float(heading),
        "path_turn_rad": turn,
        "path_min_turn_radius_m": min(radius, 1e3),
    }
    return control, drawn


POLYGON_CORNERS = (3, 8)  # a random polygon's corner count, drawn evenly [-]


def random_polygon(a: float, b: float, rng, corners: int | None = None) -> list[list[float]]:
    """Corners [m] of a random convex polygon on the ellipse ``(a cos phi, b sin phi)``,
    counter-clockwise: ``corners`` (or 3-8, evenly) parameter angles from a uniform
    random start, their gaps half the even spacing ``2 pi / corners`` plus a flat
    Dirichlet share of the other half of the turn, redrawn until no gap exceeds 1.6
    times the even spacing (no sliver sides, no side across the centre; accepted in 25 %
    of the draws at 8 corners, 78 % at 3)."""
    k = (
        int(rng.integers(POLYGON_CORNERS[0], POLYGON_CORNERS[1] + 1))
        if corners is None
        else corners
    )
    even = 2 * math.pi / k
    for _ in range(MAX_DRAWS):
        gaps = 0.5 * even + math.pi * rng.dirichlet(np.ones(k))
        if gaps.max() <= 1.6 * even:
            break
    else:  # (1 - 0.25)^50: once in 1.8 million draws at 8 corners
        gaps = np.full(k, even)
    phi = rng.uniform(0.0, 2 * math.pi) + np.concatenate([[0.0], np.cumsum(gaps[:-1])])
    return np.column_stack([a * np.cos(phi), b * np.sin(phi)]).tolist()


def _random_outline(g: GeneratorConfig, a: float, b: float, rng) -> tuple[dict, dict]:
    """``(object fields, drawn)`` of a random outline from ``generator.shapes``."""

    kind = str(rng.choice(g.shapes))
    fields: dict = {"shape": kind}
    if kind == "rectangle":
        fields["size"] = [2 * a, 2 * b]
    elif kind == "polygon":
        fields["vertices"] = random_polygon(a, b, rng)
    drawn = {"shape": kind}
    if kind == "polygon":
        drawn["polygon_corners"] = len(fields["vertices"])
    return fields, drawn


def _get(scenario: Scenario, dotted: str):
    value = scenario
    for part in dotted.split("."):
        value = getattr(value, part)
    return value


def set_field(scenario: Scenario, dotted: str, value) -> Scenario:
    """A copy of ``scenario`` with the dotted field set (not validated)."""
    head, _, rest = dotted.partition(".")
    if not rest:
        return dataclasses.replace(scenario, **{head: value})
    return dataclasses.replace(scenario, **{head: set_field(getattr(scenario, head), rest, value)})


def draw(p: Perturbation, rng):
    """One value of perturbation ``p`` (before ``relative`` scaling)."""
    if p.distribution == "uniform":
        return float(rng.uniform(p.low, p.high))
    if p.distribution == "normal":
        return float(rng.normal(p.mean, p.std))
    if p.distribution == "disc":
        radius, angle = p.high * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
        return [radius * math.cos(angle), radius * math.sin(angle)]
    return float(p.mean)  # constant


def make_trial(campaign: CampaignConfig, base: Scenario, index: int) -> tuple[Scenario, dict]:
    """Trial ``index``: its scenario (validated) and the values drawn for it.

    Raises:
        ConfigError: when the drawn scenario is invalid (the trial is then *refused*).
    """
    rng = trial_rng(campaign, index)
    drawn: dict = {}
    scenario = dataclasses.replace(base, name=f"{campaign.name or 'campaign'}_{index:04d}")
    g = campaign.generator
    if g.enabled:
        control, drawn = random_path(g, rng)
        a, b = sorted(rng.uniform(g.semi_axes.low, g.semi_axes.high, 2), reverse=True)
        mass = rng.uniform(g.mass.low, g.mass.high)
        mu_f = rng.uniform(g.object_floor.low, g.object_floor.high)
        mu = rng.uniform(g.robot_object.low, g.robot_object.high)
        robots = int(rng.choice(g.robots))
        speed = rng.uniform(g.mean_speed.low, g.mean_speed.high)
        length = bspline_task(control, 4, 1.0).path_length()
        drawn.update(
            path_length_m=float(length),
            mean_speed_mps=float(speed),
            semi_axis_a_m=float(a),
            semi_axis_b_m=float(b),
            mass_kg=float(mass),
            object_floor=float(mu_f),
            robot_object=float(mu),
            robots=robots,
        )
        scenario = dataclasses.replace(
            scenario,
            object=dataclasses.replace(
                scenario.object,
                semi_axis_a=float(a),
                semi_axis_b=float(b),
                mass=float(mass),
                inertia=float(mass * (a**2 + b**2) / 4),
            ),
            robots=dataclasses.replace(scenario.robots, count=robots),
            friction=dataclasses.replace(
                scenario.friction, object_floor=float(mu_f), robot_object=float(mu)
            ),
            task=dataclasses.replace(
                scenario.task,
                kind="bspline",
                points=control.tolist(),
                order=4,
                duration=float(length / speed),
                orientation=0.0,
            ),
            optimizer=dataclasses.replace(scenario.optimizer, initial_theta=[]),
            baseline_theta=[],
            paper_theta=[],
            description=f"random task {index} of campaign {campaign.name}",
        )
        if g.shapes != ["ellipse"]:  # drawn last: an ellipse campaign's draws are unchanged
            fields, outline = _random_outline(g, float(a), float(b), rng)
            obj = dataclasses.replace(scenario.object, **fields)
            if obj.shape != "ellipse":
                obj = dataclasses.replace(obj, inertia=make_shape(obj).lamina_inertia(obj.mass))
            scenario = dataclasses.replace(scenario, object=obj)
            drawn.update(outline)
    for p in campaign.perturbations:
        value = draw(p, rng)
        if p.mode == "relative":
            value = float(_get(scenario, PERTURBABLE[p.field]) * (1.0 + value))
        scenario = set_field(scenario, p.field, value)
        drawn[p.field] = value
    seed = int(rng.integers(2**31 - 1))
    scenario = set_field(scenario, "truth.floor_patches.seed", seed)
    validate(scenario)
    return replace(scenario), drawn
