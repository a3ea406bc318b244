"""The hardware side of :func:`drake_push.diagram.build_diagram`'s station seam.

::

    LcmSubscriberSystem (object, robot i) --> PoseReceiver --measured pose--> estimator
                    robot i's frames --> StampedVelocityEstimator --> robot velocities
                    pose_utimes --> PoseWatchdog --stop--+
    robot law --u--> [FeedbackLinearization] --> CommandSender --> LcmPublisherSystem (i)

The controller (estimator, supervisor, wrench law, allocator, robot law) is the one
:func:`~drake_push.diagram.build_diagram` builds for the plant; only this side differs.
Differential robots get their wheel speeds from the same
:class:`~drake_push.systems.differential_drive.FeedbackLinearization` as in simulation
(it runs on the controller, so the command on the wire is the wheels'); holonomic
robots get ``u_i``. The robots' positions and headings are their newest valid poses;
their velocities (the robot law's contact keeper and the loss detection read them; the
plant gives them exactly) are the slope of each robot's last frames over the frames' own
stamps (:class:`~drake_push.hardware.velocity.StampedVelocityEstimator`: a filter that
takes every frame as of the tick it arrived on turned the arrivals' jitter into velocity
noise, and paper_bspline_3 at half speed tracked 1.50 cm RMS instead of 0.23).
No contact force is measured: ``achieved_forces`` and
``max_penetration`` are NaN.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.lcm import LcmInterfaceSystem, LcmPublisherSystem, LcmSubscriberSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
)

from drake_push.diagram import RobotStatePorts, add_feedback_linearization
from drake_push.hardware.interface import CommandSender, PoseReceiver
from drake_push.hardware.messages import command_type, pose2d_t
from drake_push.hardware.velocity import StampedVelocityEstimator
from drake_push.hardware.watchdog import PoseWatchdog
from drake_push.scenario import Scenario, command_channels, robot_pose_channels


class HardwareStation:
    """Poses in and commands out over LCM, behind the ports of
    :class:`~drake_push.diagram.PlantStation` (module docstring).

    Args:
        scenario: the validated scenario (channels and watchdog in ``hardware``).
        lcm: the ``DrakeLcm`` the diagram talks on (``memq://`` in one process).
        clock: a :mod:`~drake_push.hardware.clock` clock, the stamps' and ages' time.
    """

    def __init__(self, scenario: Scenario, lcm, clock):
        self.scenario, self.lcm, self.clock = scenario, lcm, clock
        self.pose_channels = [scenario.hardware.object_channel, *robot_pose_channels(scenario)]
        self.command_channels = command_channels(scenario)
        self.loggers = {}  # name -> VectorLogSink: command_stamps, sent_commands, watchdog
        self.receiver = self.watchdog = self.sender = None
        self._subscribers = []  # the pose streams' LcmSubscriberSystems, object first

    def add_world(self, a) -> None:
        a.add("lcm_interface", LcmInterfaceSystem(self.lcm))
        self.receiver = a.add("pose_receiver", PoseReceiver(a.n, period=a.period))
        for k, channel in enumerate(self.pose_channels):
            name = "object" if k == 0 else f"robot_{k - 1}"
            subscriber = a.add(
                f"{name}_pose_subscriber", LcmSubscriberSystem.Make(channel, pose2d_t, self.lcm)
            )
            a.connect(subscriber.get_output_port(), self.receiver.get_message_input_port(k))
            self._subscribers.append(subscriber)

    def add_measurement(self, a):
        """``(object_pose, measured_object_pose)``: the newest valid pose (logged as the
        run's ``true_pose``: what the tracker saw) and each frame once (the estimator's)."""
        return (
            self.receiver.get_object_pose_output_port(),
            self.receiver.get_measured_object_pose_output_port(),
        )

    def add_robot_state(self, a) -> RobotStatePorts:
        estimator = a.add(
            "robot_velocity_estimator",
            StampedVelocityEstimator(a.n, period=a.period, rate=self.clock.rate),
        )
        for i, subscriber in enumerate(self._subscribers[1:]):
            a.connect(subscriber.get_output_port(), estimator.get_message_input_port(i))
        return RobotStatePorts(
            self.receiver.get_robot_positions_output_port(),
            estimator.get_velocities_output_port(),
            self.receiver.get_robot_headings_output_port() if a.differential else None,
        )

    def detects_loss(self, a) -> bool:
        """Robot-loss detection needs each robot's motion: holonomic robots' velocities
        come from their frames; differential robots' wheel motion (forward speed and turn
        rate) is not estimated from the frames yet, so for them it is off."""
        return not a.differential

    def loss_velocities(self, a, velocities):
        """The robots' velocities from their frames (holonomic robots)."""
        return velocities

    def add_actuation(self, a, robots, supervisor):
        """The watchdog, the commands' messages and their publishers (every control
        period); returns the wheel speeds' port (differential robots) or None."""
        scenario, n = self.scenario, a.n
        commands, wheels = robots.get_velocity_commands_output_port(), None
        if a.differential:
            linearization = add_feedback_linearization(
                a.add,
                a.connect,
                scenario,
                commands=commands,
                desired_headings=robots.get_desired_headings_output_port(),
                headings=self.receiver.get_robot_headings_output_port(),
            )
            commands = wheels = linearization.get_wheel_speeds_output_port()
        self.watchdog = a.add(
            "pose_watchdog",
            PoseWatchdog(
                n + 1,
                clock=self.clock,
                max_age=scenario.hardware.max_pose_age,
                period=a.period,
            ),
        )
        a.connect(
            self.receiver.get_pose_utimes_output_port(),
            self.watchdog.get_pose_utimes_input_port(),
        )
        self.sender = a.add(
            "command_sender",
            CommandSender(scenario.robots.drive, n, clock=self.clock, period=a.period),
        )
        a.connect(commands, self.sender.get_commands_input_port())
        a.connect(self.watchdog.get_stop_output_port(), self.sender.get_stop_input_port())
        a.connect(
            self.receiver.get_object_pose_utime_output_port(),
            self.sender.get_object_pose_utime_input_port(),
        )
        lcm_type = command_type(scenario.robots.drive)
        for i, channel in enumerate(self.command_channels):
            publisher = a.add(
                f"robot_{i}_command_publisher",
                LcmPublisherSystem.Make(channel, lcm_type, self.lcm, publish_period=a.period),
            )
            a.connect(self.sender.get_command_output_port(i), publisher.get_input_port())
        for name, port, period in (
            ("command_stamps", self.sender.get_command_stamps_output_port(), a.period),
            ("sent_commands", self.sender.get_sent_commands_output_port(), a.period),
            ("watchdog", self.watchdog.get_status_output_port(), a.c.log_period),
        ):
            self.loggers[name] = LogVectorOutput(port, a.builder, period)
            self.loggers[name].set_name(f"log_{name}")
        return wheels

    def add_force_measurement(self, a):
        """No force sensing on the robots: NaN forces (2n) and penetration (1)."""
        forces = a.add("no_force_sensing", ConstantVectorSource(np.full(2 * a.n, np.nan)))
        depth = a.add("no_penetration_sensing", ConstantVectorSource([np.nan]))
        return forces.get_output_port(), depth.get_output_port()
