"""Times the contact-placement optimiser against a plain direct transcription.

    python benchmarks/bench_optimizer.py [--runs 5] [--scenario paper_bspline_3]
        [--skip-reference] [--starts 16]

Prints the median wall time of ``ContactOptimizer.solve`` (reduced space, SNOPT) over
several runs, the same for the plain transcription (one run by default: it takes about
a minute), their ratio and both costs. With ``--starts K`` it also times a K-start
multi-start using every core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

from drake_push.planning.contact_optimizer import ContactOptimizer, optimize_contacts
from drake_push.planning.transcription import solve_transcription
from drake_push.scenario import load_scenario, replace


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_bspline_3")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--reference-runs", type=int, default=1)
    parser.add_argument("--skip-reference", action="store_true")
    parser.add_argument("--starts", type=int, default=0, help="also time a multi-start")
    parser.add_argument("--solver", default="snopt")
    args = parser.parse_args()
    scenario = replace(load_scenario(args.scenario), optimizer={"solver": args.solver})
    print(
        f"scenario {scenario.name}: N = {scenario.optimizer.knots}, "
        f"{scenario.robots.count} robots, {os.cpu_count()} CPUs"
    )

    times, costs = [], []
    for _ in range(args.runs):
        optimizer = ContactOptimizer(scenario)  # includes building the program
        start = time.perf_counter()
        result = optimizer.solve()
        times.append(time.perf_counter() - start)
        costs.append(result.cost)
        assert result.success, result.status
    ours = statistics.median(times)
    print(
        f"reduced-space ({args.solver}): median {ours:.3f} s over {args.runs} runs "
        f"(min {min(times):.3f}, max {max(times):.3f}); cost {min(costs):.6f}; "
        f"Theta* {[round(float(t), 4) for t in result.theta]}"
    )

    if not args.skip_reference:
        ref_times, ref_costs = [], []
        for _ in range(args.reference_runs):
            start = time.perf_counter()
            ref = solve_transcription(scenario)
            ref_times.append(time.perf_counter() - start)
            ref_costs.append(ref.cost)
        reference = statistics.median(ref_times)
        print(
            f"plain transcription (snopt): median {reference:.3f} s over "
            f"{args.reference_runs} run(s); cost {min(ref_costs):.6f}; status {ref.status}; "
            f"Theta* {[round(float(t), 4) for t in ref.theta]}"
        )
        print(
            f"speed-up {reference / ours:.1f}x; cost ours - reference = "
            f"{min(costs) - min(ref_costs):+.3e}"
        )

    if args.starts:
        start = time.perf_counter()
        multi = optimize_contacts(scenario, starts=args.starts, with_baseline=False)
        elapsed = time.perf_counter() - start
        print(
            f"multi-start x{args.starts}: {elapsed:.2f} s wall on {os.cpu_count()} CPUs, "
            f"best cost {multi.cost:.6f}, Theta* {[round(float(t), 4) for t in multi.theta]}"
        )


if __name__ == "__main__":
    main()
