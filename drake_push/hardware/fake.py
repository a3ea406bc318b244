"""The fake hardware: the simulated plant as a separate process on the hardware's LCM
channels (``drake-push fake-hardware``), so that ``drake-push run --hardware`` can be run,
whole, on one machine.

It is :class:`~drake_push.diagram.PlantStation` (the ``MultibodyPlant`` with the
scenario's ``truth``, and the pose noise, rate and delay of ``controller``, exactly as
``simulate`` builds them) with LCM in place of the controller::

    plant --> pose sensor [--> noise] [--> delay] --> PoseSender --> LcmPublisherSystem (object)
    plant --> robot positions, headings --> PoseSender --> LcmPublisherSystem (robot i)
    LcmSubscriberSystem (robot i command) --> CommandReceiver --> servos [wheels] --> plant

Poses go out every ``controller.period``, or at ``controller.pose_rate`` (every ``round(1
/ (rate period))`` ticks), the object's ``pose_delay`` late and stamped with the time
they were measured; the robots' poses exactly, every period (in ``simulate`` the
controller reads the robots' plant state). A robot whose newest command is older than
``hardware.command_timeout`` stops (``CommandReceiver``). The robots start where
``simulate`` starts them, ``approach_standoff`` outside their contacts at ``theta``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
)

from drake_push.diagram import PlantStation, _Assembly, check_theta
from drake_push.hardware.interface import CommandReceiver, PoseSender
from drake_push.hardware.interrupts import held_interrupts
from drake_push.hardware.messages import command_type, pose2d_t
from drake_push.hardware.warm_up import warm_up
from drake_push.hardware.wire import WireMonitor, stream_stats
from drake_push.scenario import Scenario, command_channels, robot_pose_channels
from drake_push.sim.plant import set_initial_state
from drake_push.sim.wheels import WheelDrive
from drake_push.simulate import initial_headings, reference_task, start_positions
from drake_push.systems.sensor_faults import pose_fault_ticks

LAG_WARNING = 0.1  # the plant this far behind the wall clock [s of the scenario] is reported


def _interleave(n: int) -> np.ndarray:
    """``[positions (2n); headings (n)]`` -> ``[x_i, y_i, phi_i]`` per robot (3n x 3n)."""
    m = np.zeros((3 * n, 3 * n))
    for i in range(n):
        m[3 * i, 2 * i] = m[3 * i + 1, 2 * i + 1] = m[3 * i + 2, 2 * n + i] = 1.0
    return m


class FakeHardware:
    """The fake hardware's diagram and simulator (module docstring).

    Args:
        scenario: the validated scenario (channels in ``hardware``).
        theta: the contact angles the controller will use [rad] (n,), or a schedule's
            (K, n): the robots start outside the first row's contacts.
        lcm: the ``DrakeLcm`` to talk on.
        clock: the stamps' and ages' clock (:mod:`~drake_push.hardware.clock`).
        seed: the pose noise's seed (``simulate``'s default is 0).
    """

    def __init__(self, scenario: Scenario, theta, *, lcm, clock, seed: int = 0):
        self.scenario, self.lcm, self.clock = scenario, lcm, clock
        theta = check_theta(scenario, theta)
        self.theta = theta
        first = theta if theta.ndim == 1 else theta[0]
        task = reference_task(scenario, theta)
        a = _Assembly(scenario, first, None, task)
        self._a, n, period = a, a.n, a.period
        station = PlantStation()
        station.add_world(a)
        true_pose, measured = station.add_measurement(a)
        robot_state = station.add_robot_state(a)
        forces, _ = station.add_force_measurement(a)
        a.add("lcm_interface", LcmInterfaceSystem(lcm))

        # poses out: the object's at the sensor's rate and delay, the robots' every tick
        every, delay = pose_fault_ticks(scenario.controller)
        self.pose_period = every * period
        object_sender = a.add(
            "object_pose_sender",
            PoseSender(
                1,
                clock=clock,
                period=self.pose_period,
                offset=delay * period,
                delay=delay * period,
            ),
        )
        a.connect(measured, object_sender.get_poses_input_port())
        headings = robot_state.headings
        if headings is None:
            headings = a.add("no_headings", ConstantVectorSource(np.zeros(n))).get_output_port()
        stack = a.add("robot_pose_mux", Multiplexer([2 * n, n]))
        a.connect(robot_state.positions, stack.get_input_port(0))
        a.connect(headings, stack.get_input_port(1))
        poses = a.add("robot_poses", MatrixGain(_interleave(n)))
        a.connect(stack.get_output_port(), poses.get_input_port())
        robot_sender = a.add("robot_pose_sender", PoseSender(n, clock=clock, period=period))
        a.connect(poses.get_output_port(), robot_sender.get_poses_input_port())
        self.pose_channels = [scenario.hardware.object_channel, *robot_pose_channels(scenario)]
        senders = [(object_sender, 0, delay * period, self.pose_period)] + [
            (robot_sender, i, 0.0, period) for i in range(n)
        ]
        for channel, (sender, i, offset, every_s) in zip(self.pose_channels, senders, strict=True):
            publisher = a.add(
                f"{channel}_publisher",
                LcmPublisherSystem.Make(
                    channel, pose2d_t, lcm, publish_period=every_s, publish_offset=offset
                ),
            )
            a.connect(sender.get_message_output_port(i), publisher.get_input_port())

        # commands in
        drive = scenario.robots.drive
        self.command_channels = command_channels(scenario)
        receiver = a.add(
            "command_receiver",
            CommandReceiver(drive, n, clock=clock, timeout=scenario.hardware.command_timeout),
        )
        for i, channel in enumerate(self.command_channels):
            subscriber = a.add(
                f"robot_{i}_command_subscriber",
                LcmSubscriberSystem.Make(channel, command_type(drive), lcm),
            )
            a.connect(subscriber.get_output_port(), receiver.get_command_input_port(i))
        self._add_actuation(a, receiver.get_commands_output_port(), station)

        self.loggers = {}
        for name, port in (
            ("true_pose", true_pose),
            ("robot_positions", robot_state.positions),
            ("achieved_forces", forces),
            ("received_commands", receiver.get_commands_output_port()),
            ("command_ages", receiver.get_command_ages_output_port()),
        ):
            self.loggers[name] = LogVectorOutput(port, a.builder, scenario.controller.log_period)
            self.loggers[name].set_name(f"log_{name}")
        self.diagram = a.builder.Build()
        self.diagram.set_name(f"fake_hardware_{scenario.name or 'scenario'}")

        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.diagram.SetRandomContext(self.context, RandomGenerator(seed))
        plant_context = a.plant.GetMyMutableContextFromRoot(self.context)
        x0 = task.pose_at(0.0)
        set_initial_state(
            a.plant,
            plant_context,
            a.handles,
            x0,
            start_positions(scenario, first, x0),
            initial_headings(scenario, first, x0),
        )
        self.wire = WireMonitor(lcm, {c: command_type(drive) for c in self.command_channels})
        self.wall_time = 0.0  # in advance_to
        self.elapsed = 0.0  # wall seconds since serve started the simulator
        self.warm_up_s = 0.0  # wall seconds serve took to load the compiled kernels
        self.max_lag = 0.0  # its worst lag behind the wall clock [s of the scenario's time]
        self.cpu_time = 0.0  # the process's CPU seconds meanwhile

    @staticmethod
    def _add_actuation(a, commands, station: PlantStation) -> None:
        """Received commands to the servos: ``[0, 0, v_x, v_y]`` per holonomic robot, the
        wheels' servo states (:class:`~drake_push.sim.wheels.WheelDrive`) for differential
        ones."""
        n, scenario = a.n, a.scenario
        if a.differential:
            r = scenario.robots
            wheels = a.add(
                "wheel_drive",
                WheelDrive(
                    n,
                    time_step=scenario.plant.time_step,
                    wheel_radius=r.wheel_radius,
                    axle_length=r.axle_length,
                ),
            )
            a.connect(commands, wheels.get_wheel_speeds_input_port())
            mux = station._robot_state[0]  # the robots' plant states (6n)
            a.connect(mux.get_output_port(), wheels.get_robot_states_input_port())
            desired, size = wheels.get_desired_states_output_port(), 6
        else:
            to_servo = np.zeros((4 * n, 2 * n))
            for i in range(n):
                to_servo[4 * i + 2, 2 * i] = to_servo[4 * i + 3, 2 * i + 1] = 1.0
            servo = a.add("robot_desired_states", MatrixGain(to_servo))
            a.connect(commands, servo.get_input_port())
            desired, size = servo.get_output_port(), 4
        split = a.add("robot_desired_state_demux", Demultiplexer([size] * n))
        a.connect(desired, split.get_input_port())
        for i, instance in enumerate(a.handles.robot_instances):
            a.connect(split.get_output_port(i), a.plant.get_desired_state_input_port(instance))

    @property
    def time(self) -> float:
        return self.context.get_time()

    def initialize(self, *, realtime_rate: float = 0.0) -> None:
        """Initialises the simulator (publishing the first poses); ``realtime_rate`` > 0
        paces it against the wall clock."""
        self.simulator.set_target_realtime_rate(realtime_rate)
        self.simulator.Initialize()

    def advance_to(self, t: float) -> None:
        start = time.perf_counter()
        with held_interrupts():  # Ctrl-C raised after the step, not inside a callback
            self.simulator.AdvanceTo(t)
        self.wall_time += time.perf_counter() - start

    def logs(self) -> dict[str, np.ndarray]:
        out = {}
        for name, logger in self.loggers.items():
            log = logger.FindLog(self.context)
            out[name] = log.data().T.copy()
            out["time"] = log.sample_times().copy()
        return out

    def summary(self) -> dict:
        """The fake hardware's own figures: how well it kept the wall clock, and every
        robot's commands as they arrived (:func:`~drake_push.hardware.wire.stream_stats`)."""
        rate = self.clock.rate
        period_wall = self.scenario.controller.period / rate
        return {
            "scenario": self.scenario.name,
            "sim_time_s": self.time,
            "wall_time_s": self.elapsed,
            "rate": rate,
            "achieved_rate": self.time / max(self.elapsed, 1e-9),
            "warm_up_s": self.warm_up_s,  # loading the compiled kernels, before the clock
            "max_lag_s": self.max_lag,  # scenario time behind the wall clock, at worst
            "cpu_time_s": self.cpu_time,  # the process's CPU time while it ran
            "commands": {
                channel: stream_stats(self.wire.array(channel), interval=period_wall)
                for channel in self.command_channels
            },
        }

    def write(self, out_dir: Path, summary: dict) -> list[Path]:
        """Writes ``fake_log.npz`` (true pose, robots, contact forces, received commands)
        and ``fake_summary.json`` into ``out_dir``."""
        out_dir.mkdir(parents=True, exist_ok=True)
        log, text = out_dir / "fake_log.npz", out_dir / "fake_summary.json"
        np.savez_compressed(log, **self.logs())
        text.write_text(json.dumps(summary, indent=2) + "\n")
        return [log, text]


def serve(
    fake: FakeHardware,
    *,
    duration: float | None = None,
    idle_exit: float | None = None,
    chunk: float = 0.05,
    warn=None,
) -> None:
    """Runs the fake hardware against the wall clock at ``fake.clock.rate`` until
    ``duration`` seconds of the scenario's time, or (``idle_exit``) that many wall
    seconds without a command after the first, or Ctrl-C (``KeyboardInterrupt`` goes
    to the caller); ``fake.elapsed``, ``max_lag`` and ``cpu_time`` say how it went.
    ``warn(text)`` is told, once, when the plant falls more than ``LAG_WARNING``
    behind the wall clock: its poses then no longer follow real time (the scenario's
    time runs slow), which real robots never do. The compiled kernels are loaded first
    (:func:`~drake_push.hardware.warm_up.warm_up`; ``fake.warm_up_s`` says how long)."""
    fake.warm_up_s = warm_up(fake.scenario, fake.theta)
    fake.initialize(realtime_rate=fake.clock.rate)
    start, cpu = time.perf_counter(), time.process_time()
    try:
        while duration is None or fake.time < duration - 1e-9:
            target = fake.time + chunk
            fake.advance_to(target if duration is None else min(target, duration))
            fake.elapsed = time.perf_counter() - start
            fake.cpu_time = time.process_time() - cpu
            lag = fake.elapsed * fake.clock.rate - fake.time
            if warn is not None and lag > LAG_WARNING >= fake.max_lag:
                warn(
                    f"the plant is {lag:.2f} s behind the wall clock at t = {fake.time:.2f} s "
                    f"(at rate {fake.clock.rate:g}): it cannot keep up; run both processes "
                    "with a lower --rate"
                )
            fake.max_lag = max(fake.max_lag, lag)
            if idle_exit is not None and _idle(fake, idle_exit):
                break
    finally:
        fake.wire.close()


def _idle(fake: FakeHardware, seconds: float) -> bool:
    """Whether commands arrived once, but none for ``seconds`` of wall time."""
    last = [r[-1][0] for r in fake.wire.records.values() if r]
    if not last:
        return False
    return time.time() - max(last) * 1e-6 > seconds
