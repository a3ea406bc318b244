"""Planning time of contact schedules: K segments solved together.

    python benchmarks/bench_schedule.py [--scenario hairpin_3] [--segments 2 3 4] [--runs 3]

For each K prints the median wall time of ``optimize_contacts`` with
``optimizer.segments: K`` (the fixed contacts' solve that warm-starts it included) and
of the K-segment solve alone, with the cost, its travel term and the plan's predicted
RMS error. One process (no multi-start).
"""

from __future__ import annotations

import argparse
import statistics
import time

from drake_push.planning.contact_optimizer import optimize_contacts
from drake_push.scenario import load_scenario, replace


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hairpin_3")
    parser.add_argument("--segments", type=int, nargs="+", default=[2, 3, 4])
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    base = load_scenario(args.scenario)
    print(
        f"{base.name}: {base.task.duration:g} s task, N = {base.optimizer.knots}, "
        f"{base.robots.count} robots"
    )
    for K in args.segments:
        scenario = replace(base, optimizer={"segments": K})
        total, alone = [], []
        for _ in range(args.runs):
            start = time.perf_counter()
            result = optimize_contacts(scenario, with_baseline=False, workers=1)
            total.append(time.perf_counter() - start)
            alone.append(result.solve_time_s)
        print(
            f"K = {K}: median {statistics.median(total):.2f} s in all (runs "
            f"{[round(x, 2) for x in total]}), the K-segment solve {statistics.median(alone):.2f}"
            f" s; cost {result.cost:.3f} (travel {result.cost_travel:.3f}), plan RMS "
            f"{result.rms_position_error() * 100:.2f} cm, {result.status}"
        )


if __name__ == "__main__":
    main()
