"""Refuses scenarios that cannot run before anything is optimised or simulated.

:func:`check_feasible` raises :class:`~drake_push.errors.ConfigError` (CLI exit 2, the
field named) when

- the task is faster than the robots: a robot in contact moves with its contact point,
  whose speed is at most ``|v_d| + |omega_d| rho_max`` (``rho_max`` the largest distance
  of a robot centre from the CoM, the outline's largest radius + ``r``; ``omega_d`` the
  task's, not a plan's turn rate); if that peak exceeds ``robots.max_speed`` no
  controller can keep up (a 3 m path in 2 s was accepted before and ended 160 cm off);
- the robots cannot fit around the object (checked by the optimiser's own fit test,
  :meth:`~drake_push.planning.contact_optimizer.ContactOptimizer`);
- a patch floor's grid is too fine (:func:`drake_push.sim.floor.floor_patch_grid`);
- ``optimizer.knots`` is so large that the inner solver's dense Gauss-Newton matrices,
  ``8 (N 2n)^2`` bytes and an ``(N, N, 3)`` table, would not fit in
  :data:`MAX_OPTIMIZER_BYTES` of memory (100000 knots ended in a MemoryError).
"""

from __future__ import annotations

import numpy as np

from drake_push.errors import ConfigError
from drake_push.scenario import Scenario
from drake_push.tasks import Task, make_task

MAX_OPTIMIZER_BYTES = 2**30  # memory the optimiser's inner solver may use [bytes]
SPEED_SAMPLES = 1001  # samples of the task when looking for its peak speed [-]


def peak_contact_speed(scenario: Scenario, task: Task | None = None) -> float:
    """An upper bound of the speed a robot in contact must reach [m/s]:
    ``max_t |v_d(t)| + |omega_d(t)| (rho_max + r)``."""
    task = task or make_task(scenario.task)
    _, V = task.sample(np.linspace(0.0, task.duration, SPEED_SAMPLES))
    from drake_push.model.shape_factory import make_shape

    reach = make_shape(scenario.object).max_radius + scenario.robots.radius
    return float(np.max(np.linalg.norm(V[:, :2], axis=1) + np.abs(V[:, 2]) * reach))


def optimizer_memory_bytes(scenario: Scenario) -> float:
    """Memory of the inner solver's dense matrices at ``optimizer.knots`` [bytes]."""
    N, m = scenario.optimizer.knots, 2 * scenario.robots.count
    return 8.0 * N**2 * (m**2 + 3)


def check_feasible(scenario: Scenario, task: Task | None = None) -> None:
    """Raises :class:`ConfigError` naming the field when the scenario cannot run."""
    from drake_push.planning.contact_optimizer import ContactOptimizer

    need = optimizer_memory_bytes(scenario)
    if need > MAX_OPTIMIZER_BYTES:
        n = scenario.robots.count
        most = int(np.sqrt(MAX_OPTIMIZER_BYTES / (8.0 * ((2 * n) ** 2 + 3))))
        raise ConfigError(
            "optimizer.knots",
            f"{scenario.optimizer.knots} knots need about {need / 2**30:.1f} GiB in the "
            f"optimiser (limit {MAX_OPTIMIZER_BYTES / 2**30:.0f} GiB); must be in [2, {most}] "
            f"for {n} robots",
        )
    task = task or make_task(scenario.task)
    peak = peak_contact_speed(scenario, task)
    top = scenario.robots.max_speed
    if peak > top:
        raise ConfigError(
            "task.duration",
            f"the task needs robots moving at up to {peak:.3f} m/s (path "
            f"{task.path_length():.2f} m in {task.duration:g} s), faster than "
            f"robots.max_speed = {top:g} m/s; make task.duration at least "
            f"{task.duration * peak / top:.1f} s",
        )
    ContactOptimizer(scenario)  # raises when the robots do not fit around the object
    if scenario.truth.floor_patches.size > 0:
        from drake_push.sim.floor import floor_patch_grid

        floor_patch_grid(scenario)  # raises when the patch grid is too fine
