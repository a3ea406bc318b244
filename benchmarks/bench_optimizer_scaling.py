"""How the optimiser's cost grows with the number of knots N.

    python benchmarks/bench_optimizer_scaling.py [--scenario paper_bspline_3]
        [--knots 50 100 200 400 800] [--record-knots 100] [--points FILE.npy]
        [--solve-knots 100 400] [--runs 3]

The outer solver's unit of work is one evaluation of the reduced cost and its gradient
(``ContactOptimizer.reduced_cost_and_gradient``: the inner force solve, warm-started
from the nearest point solved so far, then the adjoint gradient). This records the
trial points SNOPT evaluates in a full solve at ``--record-knots`` (or loads them from
``--points``, so that two checkouts replay the same ones), then, for each N,
replays that same sequence on a fresh optimiser at N and prints the median time per
evaluation, the time per Gauss-Newton iteration of the inner solve (all evaluations'
time over all their iterations), and the ratio of each to the previous N (2.0 per
doubling is linear). With ``--solve-knots`` it also times full solves
(``ContactOptimizer.solve``, median of ``--runs``) and prints each against the first.

It uses only what the optimiser had before issue 21 too, so that the same file can time
an older checkout in the same session: ``PYTHONPATH=<checkout> python <this file>``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from threadpoolctl import threadpool_limits

from drake_push.planning.contact_optimizer import ContactOptimizer
from drake_push.scenario import load_scenario, replace


def trial_points(scenario) -> list:
    """The Theta SNOPT evaluates, in order, in a full solve of ``scenario``."""
    optimizer = ContactOptimizer(scenario)
    points = []
    evaluate = optimizer._reduced_cost

    def recording(theta):
        points.append(theta.copy())
        return evaluate(theta)

    optimizer._reduced_cost = recording  # bound into the program when it is built
    optimizer.solve()
    return points


def replay(scenario, points) -> dict:
    """Times each evaluation of ``points`` on a fresh optimiser, on one BLAS thread as
    ``ContactOptimizer.solve`` runs them."""
    optimizer = ContactOptimizer(scenario)
    times, iterations = [], []
    with threadpool_limits(1, user_api="blas"):
        for theta in points:
            before = optimizer._inner_iterations
            start = time.perf_counter()
            optimizer.reduced_cost_and_gradient(theta)
            times.append(time.perf_counter() - start)
            iterations.append(optimizer._inner_iterations - before)
    return {
        "evaluation": statistics.median(times),
        "iteration": sum(times) / max(sum(iterations), 1),
        "iterations": sum(iterations) / len(points),
        "total": sum(times),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_bspline_3")
    parser.add_argument("--knots", type=int, nargs="+", default=[50, 100, 200, 400, 800])
    parser.add_argument("--record-knots", type=int, default=100)
    parser.add_argument(
        "--points", help="a .npy file of trial points: loaded if it exists, else written"
    )
    parser.add_argument("--solve-knots", type=int, nargs="*", default=[])
    parser.add_argument("--runs", type=int, default=3, help="full solves per N")
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    if args.points and os.path.exists(args.points):
        points, origin = list(np.load(args.points)), f"from {args.points}"
    else:
        points = trial_points(replace(base, optimizer={"knots": args.record_knots}))
        origin = f"of the N = {args.record_knots} solve"
        if args.points:
            np.save(args.points, np.array(points))
    print(
        f"scenario {base.name}: {base.robots.count} robots, {os.cpu_count()} CPUs; "
        f"{len(points)} trial points {origin}, replayed at each N"
    )
    print(
        f"{'N':>5} {'eval [ms]':>10} {'x prev':>7} {'GN iter [ms]':>13} {'x prev':>7} "
        f"{'GN iters/eval':>14} {'all evals [s]':>14}"
    )
    previous = None
    for N in args.knots:
        row = replay(replace(base, optimizer={"knots": N}), points)
        ratio_e = row["evaluation"] / previous["evaluation"] if previous else float("nan")
        ratio_i = row["iteration"] / previous["iteration"] if previous else float("nan")
        print(
            f"{N:>5} {1e3 * row['evaluation']:>10.2f} {ratio_e:>7.2f} "
            f"{1e3 * row['iteration']:>13.3f} {ratio_i:>7.2f} {row['iterations']:>14.2f} "
            f"{row['total']:>14.2f}"
        )
        previous = row

    first = None
    for N in args.solve_knots:
        scenario = replace(base, optimizer={"knots": N})
        times = []
        for _ in range(args.runs):
            optimizer = ContactOptimizer(scenario)
            start = time.perf_counter()
            result = optimizer.solve()
            times.append(time.perf_counter() - start)
        median = statistics.median(times)
        first = first or median
        print(
            f"solve N = {N}: median {median:.3f} s over {args.runs} "
            f"(min {min(times):.3f}, max {max(times):.3f}), x{median / first:.2f} the first; "
            f"cost {result.cost:.6f}, {result.evaluations} evaluations, "
            f"{result.inner_iterations} GN iterations, success {result.success}"
        )


if __name__ == "__main__":
    main()
