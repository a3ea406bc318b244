"""Build the closed-loop diagram yourself, simulate it and read the logs.

python examples/simulate_diagram.py [--short]

Full run measured on this project's 2-core machine (2 s): after 12 s (approach, then
the task) the object is at [0.0025, 0.365, -0.0003] and the robots push with
[0.98, 0.78, 0.10] N.
"""

import argparse

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_push.diagram import build_diagram
from drake_push.scenario import load_scenario
from drake_push.sim.plant import set_initial_state
from drake_push.simulate import start_positions

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="2 s only (test suite)")
args = parser.parse_args()

scenario = load_scenario("paper_bspline_3")
theta = np.array([5.238, 4.175, 3.141])  # from `drake-push optimize paper_bspline_3`
built = build_diagram(scenario, theta)
simulator = Simulator(built.diagram)
context = simulator.get_mutable_context()
plant_context = built.plant.GetMyMutableContextFromRoot(context)
x0 = built.task.pose_at(0.0)
set_initial_state(
    built.plant, plant_context, built.plant_handles, x0, start_positions(scenario, theta, x0)
)
estimator = built.systems["object_state_estimator"]
estimator.set_initial_estimate(estimator.GetMyMutableContextFromRoot(context), x0)
simulator.AdvanceTo(2.0 if args.short else 12.0)

log = built.loggers["true_pose"].FindLog(context)
forces = built.loggers["achieved_forces"].FindLog(context).data()
print("subsystems:", ", ".join(sorted(built.systems)))
print(f"object pose at t = {log.sample_times()[-1]:.2f} s: {log.data()[:, -1].round(4)}")
print("robot force norms now [N]:", np.linalg.norm(forces[:, -1].reshape(-1, 2), axis=1).round(3))
