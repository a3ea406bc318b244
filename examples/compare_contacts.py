"""Compare contact configurations on one task: optimal, the paper's baseline, your own.

python examples/compare_contacts.py [--short]

Full run measured on this project's 2-core machine (31 s, beside a campaign): optimal
[5.238, 4.175, 3.141] RMS 0.20 cm; baseline 7.35 cm; [5.2, 4.3, 3.4] 10.46 cm;
[4.75, 4.65, 3.0] refused (the robots would overlap by 79 mm).
"""

import argparse

import numpy as np

from drake_push.cli import resolve_contacts
from drake_push.errors import ConfigError
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation

parser = argparse.ArgumentParser()
parser.add_argument("--short", action="store_true", help="6 s of task only (test suite)")
args = parser.parse_args()

scenario = load_scenario("paper_bspline_3")
if args.short:
    scenario = replace(scenario, optimizer={"knots": 20})
for contacts in ("optimal", "baseline", "5.2,4.3,3.4", "4.75,4.65,3.0"):
    try:
        theta = resolve_contacts(scenario, contacts)
        sim = PushingSimulation(scenario, theta)
    except ConfigError as error:  # e.g. robots that would overlap
        print(f"{contacts:14s} refused: {error}")
        continue
    if args.short:
        while not np.isfinite(sim.task_start_time()):
            sim.advance_to(sim.time + 0.5)
        sim.advance_to(sim.task_start_time() + 6.0)
    else:
        sim.run()
    m = sim.result().metrics
    print(
        f"{contacts:14s} Theta {np.round(theta, 3)}: RMS {m['rms_position_error_m'] * 100:5.2f} cm,"
        f" mean forces {np.round(m['contact_force_mean_N'], 2)} N"
    )
