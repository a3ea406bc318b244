"""Closed-loop speed on a paper scenario: real-time factor and the controller's share.

    python benchmarks/bench_closed_loop.py [--scenario paper_bspline_3] [--seconds 10]
        [--runs 3] [--contact-model hydroelastic_with_fallback|point] [--time-step 0.005]
        [--allocator nnls|clarabel|osqp|nnls,clarabel,...] [--drive holonomic|differential]
        [--floor]
        [--clock wall|cpu]

Simulates ``--seconds`` of the task (after the approach), single-threaded, and prints
the median real-time factor of (a) the full closed loop and (b) the same plant and
diagram with the controller's discrete updates replaced by constant commands (the
robots driven at the speeds the controller commanded at the end of the window;
differential robots through their wheel drive at the last wheel speeds), and the
ratio: the controller's overhead.

``--allocator nnls,clarabel`` times the closed loop only, with each allocator in turn,
run by run, and prints each one's run time against the first's.

``--floor`` also times (c) the closed loop with its controller callbacks frozen after
the approach: every Python controller system's update does nothing and its outputs
return their last value, while the plant, the wheel drive, the C++ systems (multiplexers,
gains), the contact meter and the loggers still run. Its ratio to (b) is the overhead
of the diagram's structure alone, the least any Python controller of this layout can
cost (a closed loop "frozen" this way drives the robots at constant speeds, like (b)).
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, Multiplexer
from threadpoolctl import threadpool_limits

from drake_push.cli import resolve_contacts
from drake_push.scenario import load_scenario, replace
from drake_push.sim.plant import add_pushing_plant, set_initial_state
from drake_push.sim.wheels import WheelDrive
from drake_push.simulate import PushingSimulation
from drake_push.systems import (
    allocator,
    differential_drive,
    estimator,
    robot_controller,
    supervisor,
    trajectory_source,
    wrench_controller,
)

CLOCK = [time.perf_counter]  # --clock cpu: time.process_time (this process's CPU time)

CONTROLLER_SYSTEMS = (  # the Python systems that --floor freezes (not the plant's WheelDrive)
    allocator.ContactForceAllocator,
    differential_drive.FeedbackLinearization,
    estimator.ObjectStateEstimator,
    supervisor.PhaseSupervisor,
    robot_controller.RobotController,
    trajectory_source.TaskPlayer,
    wrench_controller.WrenchController,
)


@contextlib.contextmanager
def freezable_controller():
    """Systems built inside stop computing while ``frozen[0]`` is true: updates do
    nothing, outputs repeat their last value. (The callbacks are bound when a system
    is built, so the classes are patched before.)"""
    frozen, saved, last = [False], [], {}
    for cls in CONTROLLER_SYSTEMS:
        for name, method in list(vars(cls).items()):
            if name == "_update":  # the periodic update (not its helpers)

                def update(self, context, state, _method=method):
                    if not frozen[0]:
                        _method(self, context, state)

                wrapper = update
            elif name.startswith("_calc"):

                def calc(self, context, output, _method=method, _name=name):
                    key = (id(self), _name)
                    if frozen[0] and key in last:
                        output.SetFromVector(last[key])
                    else:
                        _method(self, context, output)
                        last[key] = output.get_value().copy()

                wrapper = calc
            else:
                continue
            saved.append((cls, name, method))
            setattr(cls, name, wrapper)
    try:
        yield frozen
    finally:
        for cls, name, method in saved:
            setattr(cls, name, method)


def closed_loop_rtf(scenario, theta, seconds, frozen=None):
    sim = PushingSimulation(scenario, theta)
    while not np.isfinite(sim.task_start_time()):
        sim.advance_to(sim.time + 0.25)
    start = sim.time
    if frozen is not None:
        frozen[0] = True
    t0 = CLOCK[0]()
    sim.advance_to(start + seconds)
    wall = CLOCK[0]() - t0
    if frozen is not None:
        frozen[0] = False
    logs = sim.logs()
    commands = logs["wheel_speeds" if "wheel_speeds" in logs else "velocity_commands"][-1]
    return seconds / wall, sim, commands


def plant_only_rtf(scenario, sim, commands, seconds):
    """The same plant (and pose) driven by constant commands: no controller systems."""
    builder = DiagramBuilder()
    handles = add_pushing_plant(builder, scenario)
    plant = handles.plant
    r = scenario.robots
    if r.drive == "differential":  # wheel speeds through the robots' one wheel drive
        n = r.count
        source = builder.AddSystem(ConstantVectorSource(np.asarray(commands, dtype=float)))
        drive = builder.AddSystem(
            WheelDrive(
                n,
                time_step=scenario.plant.time_step,
                wheel_radius=r.wheel_radius,
                axle_length=r.axle_length,
            )
        )
        states = builder.AddSystem(Multiplexer([6] * n))
        split = builder.AddSystem(Demultiplexer([6] * n))
        builder.Connect(source.get_output_port(), drive.get_wheel_speeds_input_port())
        builder.Connect(states.get_output_port(), drive.get_robot_states_input_port())
        builder.Connect(drive.get_desired_states_output_port(), split.get_input_port())
        for i, instance in enumerate(handles.robot_instances):
            builder.Connect(plant.get_state_output_port(instance), states.get_input_port(i))
            builder.Connect(split.get_output_port(i), plant.get_desired_state_input_port(instance))
    else:
        for i, instance in enumerate(handles.robot_instances):
            u = commands[2 * i : 2 * i + 2]
            source = builder.AddSystem(ConstantVectorSource([0.0, 0.0, *u]))
            builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    src = sim.built.plant
    pose = sim.built.systems["object_pose_sensor"]
    x = pose.get_pose_output_port().Eval(pose.GetMyContextFromRoot(sim.context))
    logs = sim.logs()
    positions = logs["robot_positions"][-1].reshape(-1, 2)
    headings = logs["robot_headings"][-1] if "robot_headings" in logs else None
    set_initial_state(plant, plant_context, handles, x, positions, headings)
    del src
    simulator.Initialize()
    t0 = CLOCK[0]()
    simulator.AdvanceTo(seconds)
    return seconds / (CLOCK[0]() - t0)


def compare_allocators(scenario, solvers, args) -> None:
    """``--allocator a,b,...``: the closed loop with each allocator, interleaved run by
    run (a, b, a, b, ...: a noisy machine's drift falls on all alike), the median
    real-time factor of each and the median of each run's ratio to the first's."""
    theta = resolve_contacts(scenario, "optimal")
    rtf = {solver: [] for solver in solvers}
    with threadpool_limits(1):
        for _ in range(args.runs):
            for solver in solvers:
                s = replace(scenario, controller={"allocator_solver": solver})
                rtf[solver].append(closed_loop_rtf(s, theta, args.seconds)[0])
    print(
        f"{scenario.name}: {args.seconds:g} s of task, {args.runs} interleaved runs, "
        f"{scenario.robots.drive} robots, {args.clock} clock"
    )
    first = solvers[0]
    for solver in solvers:
        ratios = [a / b for a, b in zip(rtf[first], rtf[solver], strict=True)]
        print(
            f"{solver}: median real-time factor {statistics.median(rtf[solver]):.2f} "
            f"(runs {[round(x, 2) for x in rtf[solver]]}); its run time / {first}'s: "
            f"median {statistics.median(ratios):.3f}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="paper_bspline_3")
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--contact-model", default=None)
    parser.add_argument("--time-step", type=float, default=None)
    parser.add_argument("--allocator", default=None, help="nnls | clarabel | osqp")
    parser.add_argument("--drive", default=None, help="holonomic | differential")
    parser.add_argument(
        "--floor", action="store_true", help="also time the loop with its controller frozen"
    )
    parser.add_argument(
        "--clock",
        default="wall",
        choices=("wall", "cpu"),
        help="wall time, or this process's CPU time (steadier on a machine shared with "
        "other jobs; the loop is single-threaded)",
    )
    args = parser.parse_args()
    if args.clock == "cpu":
        CLOCK[0] = time.process_time
    scenario = load_scenario(args.scenario)
    plant = {}
    if args.contact_model:
        plant["contact_model"] = args.contact_model
    if args.time_step:
        plant["time_step"] = args.time_step
    if plant:
        scenario = replace(scenario, plant=plant)
    if args.drive:
        scenario = replace(scenario, robots={"drive": args.drive})
    if args.allocator and "," in args.allocator:
        compare_allocators(scenario, args.allocator.split(","), args)
        return
    if args.allocator:
        scenario = replace(scenario, controller={"allocator_solver": args.allocator})
    theta = resolve_contacts(scenario, "optimal")
    closed, open_, floor = [], [], []
    with threadpool_limits(1):
        for _ in range(args.runs):
            rtf, sim, commands = closed_loop_rtf(scenario, theta, args.seconds)
            closed.append(rtf)
            open_.append(plant_only_rtf(scenario, sim, commands, args.seconds))
            if args.floor:
                with freezable_controller() as frozen:
                    floor.append(closed_loop_rtf(scenario, theta, args.seconds, frozen)[0])
    c, o = statistics.median(closed), statistics.median(open_)
    print(
        f"{scenario.name}: {scenario.plant.contact_model}, time step "
        f"{scenario.plant.time_step * 1000:g} ms, mesh rings {scenario.plant.mesh_rings}, "
        f"{args.seconds:g} s of task, {args.runs} runs, allocator "
        f"{scenario.controller.allocator_solver}, {scenario.robots.drive} robots, "
        f"{args.clock} clock"
    )
    print(f"closed loop: median real-time factor {c:.2f} (runs {[round(x, 2) for x in closed]})")
    print(f"plant only (constant commands): median real-time factor {o:.2f}")
    print(f"controller overhead: closed-loop wall time / plant-only wall time = {o / c:.2f}")
    if floor:
        f = statistics.median(floor)
        runs = [round(x, 2) for x in floor]
        print(f"frozen controller: median real-time factor {f:.2f} (runs {runs})")
        print(f"structural overhead: frozen-loop wall time / plant-only wall time = {o / f:.2f}")


if __name__ == "__main__":
    main()
