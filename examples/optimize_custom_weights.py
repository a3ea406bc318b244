"""Run the contact optimiser with your own weights and compare with the defaults.

python examples/optimize_custom_weights.py [--short]

Full run measured on this project's 2-core machine (11 s): default Theta* [5.238, 4.175,
3.141] (cost 65.3), effort-heavy [5.215, 4.207, 3.142] (617.6), the paper's orientation
weight 1 [5.056, 4.563, 3.170] (58.7), each below its baseline's cost.
"""

import argparse

from drake_push.planning.contact_optimizer import optimize_contacts
from drake_push.scenario import load_scenario, replace

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="coarse grid (for the test suite)")
args = parser.parse_args()

scenario = load_scenario("paper_bspline_3")
if args.short:
    scenario = replace(scenario, optimizer={"knots": 20})
for label, weights in [
    ("default", {}),  # q_orientation = q_position a^2
    ("effort-heavy", {"r_effort": 10.0}),
    ("paper's q_theta = 1", {"q_orientation": 1.0}),
]:
    result = optimize_contacts(replace(scenario, optimizer=weights))
    print(
        f"{label:20s} Theta* = {result.theta.round(3)}  cost {result.cost:8.3f} "
        f"(tracking {result.cost_tracking:.3f}, effort {result.cost_effort:.3f}), "
        f"baseline {result.baseline_cost:.3f}, {result.solve_time_s:.2f} s, {result.status}"
    )
