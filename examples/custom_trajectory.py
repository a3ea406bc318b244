"""Define your own task in YAML (an S-shaped B-spline), optimise and simulate it.

python examples/custom_trajectory.py [--short]

Full run measured on this project's 2-core machine (10 s): Theta* [6.261, 5.294, 3.227],
RMS position error 0.08 cm, max 0.62 cm, every robot in contact >= 99.1 % of the task,
4.9x real time (beside a campaign; 6.6x on a quiet machine with the earlier law). Only
the task is given: everything else is the defaults.
"""

import argparse

import numpy as np

from drake_push.planning.contact_optimizer import optimize_contacts
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="a few seconds only (test suite)")
args = parser.parse_args()

scenario = load_scenario(
    data="""
name: s_curve
description: an S-shaped path, 3 robots, the paper's object
task:
  kind: bspline
  duration: 30.0
  order: 4
  points: [[0, 0], [0, 0.3], [0.3, 0.5], [0.3, 0.8], [0, 1.0], [0, 1.2]]
"""
)
if args.short:
    scenario = replace(scenario, optimizer={"knots": 20})
theta = optimize_contacts(scenario, with_baseline=False).theta
print("Theta* =", theta.round(3))
sim = PushingSimulation(scenario, theta)
if args.short:  # the approach, then 2 s of the task
    while not np.isfinite(sim.task_start_time()):
        sim.advance_to(sim.time + 0.5)
    sim.advance_to(sim.task_start_time() + 2.0)
else:
    sim.run()
m = sim.result().metrics
print(
    f"RMS position error {m['rms_position_error_m'] * 100:.2f} cm, "
    f"max {m['max_position_error_m'] * 100:.2f} cm, "
    f"out of contact {[round(x, 3) for x in m['out_of_contact_fraction']]}, "
    f"real-time factor {m['real_time_factor']:.1f}"
)
