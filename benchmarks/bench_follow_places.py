"""The robot law's cost per tick with places that follow a slid robot
(``controller.holonomic_places``) against the plan's places, on the paper's ellipse and
on a box (medians of repeated ``RobotController.commands`` calls, and their ratios, in
one run).

    python benchmarks/bench_follow_places.py [--calls 3000] [--repeats 5]

Two cases: the robots at their places (the common one: the rule's cheap check), and
robot 0 slid 3 cm along the object (the nearest-place search runs; on the box it is the
generic Gauss-Newton of ``Shape._nearest``, on the ellipse a compiled kernel).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from drake_push.model.shape_factory import make_shape
from drake_push.scenario import load_scenario
from drake_push.systems.robot_controller import PHASE_PUSH, RobotController, rotation

CASES = {"paper_bspline_3": [5.238, 4.175, 3.141], "box_bspline_3": [5.536, 3.895, 3.133]}


def _per_call(controller, positions, pose, calls: int) -> float:
    """Median-ready time of one ``commands`` call [us] over ``calls`` calls."""
    velocity, forces = np.array([0.01, 0.03, 0.0]), np.tile([0.0, 0.5], 3)
    for _ in range(100):  # warm-up (the compiled kernels)
        controller.commands(positions, pose, velocity, forces, PHASE_PUSH)
    start = time.perf_counter()
    for k in range(calls):  # a new position each call: no memo helps
        controller.commands(positions + 1e-7 * k, pose, velocity, forces, PHASE_PUSH)
    return (time.perf_counter() - start) / calls * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    pose = np.array([0.1, 0.2, 0.3])
    for name, angles in CASES.items():
        shape = make_shape(load_scenario(name).object)
        theta = np.asarray(angles)
        contacts = shape.contact(theta, 0.05)
        speed = np.linalg.norm(contacts.dp_BR[0])
        slid = theta.copy()
        slid[0] += 0.03 / speed  # robot 0, 3 cm along the robot centres' curve
        for case, at in (("at their places", theta), ("robot 0 slid 3 cm", slid)):
            p_B = shape.contact(at, 0.05).p_BR
            positions = (pose[:2] + p_B @ rotation(pose[2]).T).ravel()
            times = {}
            for follow in (False, True):
                controller = RobotController(
                    contacts,
                    period=1 / 128,
                    kp=0.5,
                    kv=0.02,
                    max_speed=0.13,
                    standoff=0.1,
                    object_shape=shape if follow else None,
                    follow=follow,
                )
                times[follow] = statistics.median(
                    _per_call(controller, positions, pose, args.calls) for _ in range(args.repeats)
                )
            print(
                f"{name:16s} {case:18s} plan's places {times[False]:6.1f} us, follow "
                f"{times[True]:6.1f} us: {times[True] / times[False]:.2f}x "
                f"(+{times[True] - times[False]:.1f} us a tick)"
            )


if __name__ == "__main__":
    main()
