"""The cost of the optimiser's authority margin (``optimizer.authority_margin``): the
plan's wrench authority by the batched basis enumeration against one
``scipy.optimize.linprog`` per knot and direction, and both against the plan's own solve
(medians of repeated calls, and their ratios, in one run).

    python benchmarks/bench_authority.py [--repeats 5]

The measure runs once per fixed-contacts plan (``optimize_contacts``); the re-plan within
narrowed cones runs only where a plan is short of the margin and is not timed here.
"""

from __future__ import annotations

import argparse
import statistics
import time

from drake_push.planning.authority import knot_authority, wrench_generators
from drake_push.planning.contact_optimizer import ContactOptimizer, plan_authority
from drake_push.scenario import load_scenario, replace

CASES = ["paper_diagonal_2", "paper_bspline_3", "hexagon_arc_3"]


def _median(function, repeats: int, *args) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _solve(scenario):
    ContactOptimizer(scenario).solve()


def _one_lp_each(generators, lam, lambda_min, rho):
    for k in range(len(lam)):
        knot_authority(generators[k], lam[k], lambda_min, rho)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    slow = max(1, args.repeats // 2)
    print(
        f"{'scenario':20s} {'robots':>6s} {'plan solve':>11s} {'authority':>10s} "
        f"{'linprog':>9s} {'linprog / batched':>18s} {'authority / plan':>17s}"
    )
    for name in CASES:
        scenario = replace(load_scenario(name), optimizer={"authority_margin": 0.0})
        optimizer = ContactOptimizer(scenario)
        plan = optimizer.solve()
        problem = optimizer.problem
        generators = wrench_generators(problem, plan.theta)
        rho = float(problem.shape.max_radius)
        solve = _median(_solve, slow, scenario)
        batched = _median(plan_authority, args.repeats, scenario, plan)
        reference = _median(
            _one_lp_each, slow, generators, plan.cone_coefficients, problem.lambda_min, rho
        )
        print(
            f"{name:20s} {scenario.robots.count:6d} {solve * 1e3:9.0f} ms {batched * 1e3:7.1f} ms "
            f"{reference * 1e3:6.0f} ms {reference / batched:17.0f}x {batched / solve:16.3f}x"
        )


if __name__ == "__main__":
    main()
