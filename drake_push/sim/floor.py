"""A non-uniform floor: square friction patches (SPEC section 10).

``truth.floor_patches`` (:class:`~drake_push.scenario.FloorPatchesConfig`) tiles the floor
from the world origin with squares of side ``size`` [m]: patch ``(i, j)`` covers
``[i size, (i + 1) size) x [j size, (j + 1) size)`` in W. Its object-floor friction
coefficient is ``mu_f_true (1 + u_ij)``, with ``u_ij`` uniform in ``[-spread, spread]``
drawn from a generator seeded by ``(seed, i, j)`` alone (:func:`patch_friction`), so a
patch's coefficient does not depend on how much of the floor is built, nor on anything
else in the scenario.

Everything here is plain arithmetic; :mod:`drake_push.sim.plant` turns the grid of
:func:`floor_patch_grid` into one compliant hydroelastic cube per patch (see its module
docstring), which reproduces the half space's contact: ``tests/test_truth.py`` measures
the same sinking depth, and a floor friction within 0.06 % of ``patch_friction x m g``
on one patch and of the patches' mean when straddling two.

Speed (measured on this project's shared 2-core machine, paper_bspline_3: the 1 m x 0.4 m
object, 1/128 s steps, 8 s of task, median of 3): 0.2 m patches (16 x 16 = 256, the
object over ~14 of them, ~950 contact polygons instead of 240) take the closed loop from
5.7x to 1.6x real time, the plant alone from 12.8x to 1.8x; with 0.5 m patches (49) the
closed loop runs at 2.7x. The cost is the contact surfaces (mesh-tetrahedron clipping
and more contact points for the solver), not the number of patches.
"""

from __future__ import annotations

import math

import numpy as np

from drake_push.errors import ConfigError
from drake_push.scenario import FloorPatchesConfig, Scenario, true_parameters

MAX_FLOOR_PATCHES = 2500  # the plant refuses finer grids over the task's region [-]
FLOOR_REGION_MARGIN = 0.25  # extra floor beyond the reachable region, each side [m]
_INDEX_OFFSET = 2**20  # patch indices enter the seed as i + 2^20 >= 0 [-]


def patch_friction(mu_f_true: float, patches: FloorPatchesConfig, i: int, j: int) -> float:
    """The object-floor friction coefficient of patch ``(i, j)``: ``mu_f_true (1 + u)``,
    ``u`` uniform in ``[-spread, spread]`` from ``np.random.default_rng([seed, i + 2^20,
    j + 2^20])``. A pure function of its arguments (only ``seed`` and ``spread`` of
    ``patches`` are read); ``spread = 0`` gives exactly ``mu_f_true``.

    Raises:
        ConfigError: for a negative ``truth.floor_patches.seed`` or a patch index beyond
            +-2^20 (21 km of floor at the smallest allowed patch).
    """
    if not (isinstance(patches.seed, int) and patches.seed >= 0):
        raise ConfigError(
            "truth.floor_patches.seed", f"must be an integer >= 0, got {patches.seed}"
        )
    i, j = int(i), int(j)
    if not (abs(i) < _INDEX_OFFSET and abs(j) < _INDEX_OFFSET):
        raise ConfigError(
            "truth.floor_patches.size", f"patch index ({i}, {j}) is beyond +-2^20 patches"
        )
    rng = np.random.default_rng([patches.seed, i + _INDEX_OFFSET, j + _INDEX_OFFSET])
    u = rng.uniform(-patches.spread, patches.spread)
    return float(mu_f_true * (1.0 + u))


def patch_index(patches: FloorPatchesConfig, point_W) -> tuple[int, int]:
    """The patch ``(i, j) = (floor(x / size), floor(y / size))`` holding the world point
    ``[x, y]`` (or ``[x, y, z]``) [m]. (A point exactly on a patch boundary may land on
    either side by rounding; the plant's boxes meet there.)"""
    if not patches.size > 0:
        raise ConfigError("truth.floor_patches.size", "is 0: the floor has no patches")
    x, y = float(point_W[0]), float(point_W[1])
    return math.floor(x / patches.size), math.floor(y / patches.size)


def floor_friction_at(scenario: Scenario, point_W) -> float:
    """The true object-floor friction coefficient under the world point ``[x, y]``."""
    mu_f = true_parameters(scenario).object_floor
    patches = scenario.truth.floor_patches
    if not patches.size > 0:
        return mu_f
    return patch_friction(mu_f, patches, *patch_index(patches, point_W))


def patch_geometry_friction(mu_pair: float, mu_object: float) -> float:
    """The coefficient a patch geometry needs so that, against the object's geometry
    coefficient ``mu_object``, Drake's rule ``2 mu1 mu2 / (mu1 + mu2)`` gives ``mu_pair``:
    ``mu_patch = mu_pair mu_object / (2 mu_object - mu_pair)``, for ``0 < mu_pair < 2
    mu_object`` (always so for ``mu_pair = mu_f (1 + u)``, ``|u| < 1`` and ``mu_object =
    mu_f``, see :func:`~drake_push.sim.plant.geometry_friction`)."""
    if not (0 < mu_pair < 2 * mu_object):
        raise ConfigError(
            "truth.floor_patches.spread",
            f"a patch coefficient {mu_pair} is not in (0, 2 x {mu_object}) (the object's "
            "geometry coefficient), unreachable under Drake's friction combination rule",
        )
    return mu_pair * mu_object / (2 * mu_object - mu_pair)


def floor_region(scenario: Scenario) -> tuple[float, float, float, float]:
    """``(x_min, x_max, y_min, y_max)`` [m] of the floor the task can reach: the bounding
    box of the task's path (``make_task(scenario.task)``, 2001 samples) grown by the
    object's major semi-axis + a robot diameter + ``controller.approach_standoff`` +
    :data:`FLOOR_REGION_MARGIN`."""
    from drake_push.tasks import make_task  # tasks imports scenario only; kept local

    task = make_task(scenario.task)
    times = np.linspace(task.pose.start_time(), task.pose.end_time(), 2001)
    path = task.sample(times)[0][:, :2]
    from drake_push.model.shape_factory import make_shape

    grow = (
        make_shape(scenario.object).max_radius
        + 2.0 * scenario.robots.radius
        + scenario.controller.approach_standoff
        + FLOOR_REGION_MARGIN
    )
    lo, hi = path.min(axis=0) - grow, path.max(axis=0) + grow
    return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


def floor_patch_grid(scenario: Scenario) -> tuple[range, range]:
    """The patch indices ``(i range, j range)`` covering :func:`floor_region`.

    Raises:
        ConfigError: naming ``truth.floor_patches.size`` if there are no patches, or if
            the grid would hold more than :data:`MAX_FLOOR_PATCHES` of them.
    """
    size = scenario.truth.floor_patches.size
    if not size > 0:
        raise ConfigError("truth.floor_patches.size", "is 0: the floor has no patches")
    x0, x1, y0, y1 = floor_region(scenario)
    i_range = range(math.floor(x0 / size), math.floor(x1 / size) + 1)
    j_range = range(math.floor(y0 / size), math.floor(y1 / size) + 1)
    count = len(i_range) * len(j_range)
    if count > MAX_FLOOR_PATCHES:
        raise ConfigError(
            "truth.floor_patches.size",
            f"{size} m patches over the task's floor region [{x0:.2f}, {x1:.2f}] x "
            f"[{y0:.2f}, {y1:.2f}] m make {len(i_range)} x {len(j_range)} = {count} patches, "
            f"more than {MAX_FLOOR_PATCHES}; choose patches of "
            f"roughly {math.sqrt((x1 - x0) * (y1 - y0) / MAX_FLOOR_PATCHES):.3f} m or more",
        )
    return i_range, j_range
