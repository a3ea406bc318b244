"""Run the contact optimiser with your own weights and compare with the defaults.

python examples/optimize_custom_weights.py [--short]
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
