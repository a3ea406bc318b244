"""The in-loop re-plan after a robot loss: its compute time, median of repeated solves.

    python benchmarks/bench_replan.py [--scenario paper_bspline_3] [--drop-robot 0:20]
        [--runs 20]

Simulates the scenario with the robot's failure until the supervisor re-plans, then
solves that same re-plan again ``--runs`` times from the state it had (task time,
estimated pose, contacts in use, robot positions) and prints the median, min and max
wall time, beside the one measured in the loop. One thread, as in the loop.
"""

from __future__ import annotations

import argparse
import statistics

import numpy as np
from threadpoolctl import threadpool_limits

from drake_push.cli import parse_drop_robot, resolve_contacts
from drake_push.scenario import load_scenario
from drake_push.simulate import PushingSimulation, check_drop_robot


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_bspline_3")
    parser.add_argument("--drop-robot", default="0:20")
    parser.add_argument("--runs", type=int, default=20)
    args = parser.parse_args()
    scenario = load_scenario(args.scenario)
    drop = check_drop_robot(scenario, parse_drop_robot(args.drop_robot))
    theta = resolve_contacts(scenario, "optimal")
    with threadpool_limits(1):
        sim = PushingSimulation(scenario, theta, drop_robot=drop)
        supervisor = sim.built.systems["phase_supervisor"]
        while supervisor.last_replan is None and sim.time < 200.0:
            sim.advance_to(sim.time + 0.5)
        first = supervisor.last_replan
        if first is None:
            raise SystemExit("the robot was never found lost")
        replanner = supervisor._loss.replanner
        times, costs = [], []
        for _ in range(args.runs):
            result = replanner.replan(  # from the first plan's contacts, as in the loop
                first.tau, first.pose, theta, first.working, first.robot_positions
            )
            times.append(result.solve_time_s)
            costs.append(result.plan.cost)
    print(
        f"{scenario.name}, robot {drop[0]} fails at task time {drop[1]:g} s, found lost at "
        f"task time {first.tau:.3f} s; re-plan for {int(first.working.sum())} robots, "
        f"{replanner.knots} knots, tolerance {replanner.tolerance:g}"
    )
    print(
        f"new Theta {np.round(first.theta, 4).tolist()}, plan RMS "
        f"{first.plan.rms_position_error() * 100:.2f} cm, cost {first.plan.cost:.3f}"
    )
    print(f"in the loop: {first.solve_time_s:.3f} s")
    print(
        f"re-plan: median {statistics.median(times):.3f} s (min {min(times):.3f}, max "
        f"{max(times):.3f}, {args.runs} runs; costs {min(costs):.4f}..{max(costs):.4f})"
    )


if __name__ == "__main__":
    main()
