"""Builds the closed-loop pushing diagram from a scenario (SPEC sections 5-6).

::

    TaskTrajectorySource --x_d, v_d--> WrenchController --F_od--> ContactForceAllocator
          ^ task_start_time                 ^ x_o, v_o                  | F_c
    PhaseSupervisor <--p_i, x_o--+          |                           v
          | phase                ObjectStateEstimator <-- ObjectPoseSensor <-- plant
          +-----------------------> RobotController --u_i--> plant (velocity servos)

The plant (:mod:`drake_push.sim.plant`) holds the floor, the object and the robots;
:class:`ContactForceMeter` reads the achieved forces from its contact results.

With the robot-loss detection (``controller.loss_time`` > 0, the default) or a contact
schedule (``theta`` of shape (K, n)), the supervisor is also the
source of the contacts in use: its ``contact_angles`` and ``working_robots`` outputs
feed the allocator and the robot controller, and it reads the robot controller's
``expected_velocities`` and the robots' velocities. With differential robots whose
places roll (``controller.differential_places: rolling``), the allocator's contacts are
the robot controller's ``places_in_use`` (the rolled places) instead. ``drop_robot`` inserts an
:class:`~drake_push.systems.robot_loss.ActuatorFailure` before the robots' servos.

The plant side sits behind a **station** (the seam of Drake's ``hardware_sim``): the
controller (estimator, supervisor, wrench law, allocator, robot law) is built against
the ports a station gives, :class:`PlantStation` (the ``MultibodyPlant``, the default)
or :class:`~drake_push.hardware.station.HardwareStation` (LCM to real robots, or to the
fake hardware process). A station adds, in this order, its world, the object's
measured pose, the robots' state, the robots' actuation and the force measurement.

Measurement path, sensor to estimator: ``ObjectPoseSensor`` (true pose; NaN during an
injected dropout), then, only when configured, Gaussian noise (``controller.pose_noise_*``),
then :class:`~drake_push.systems.sensor_faults.PoseSensorFaults` (``controller.pose_rate``:
a measurement every ``round((1 / rate) / period)`` ticks, NaN between; then
``controller.pose_delay``: ``round(delay / period)`` ticks late). Unconfigured faults add
no systems, so the default diagram is the fault-free one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.common import RandomDistribution
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    Demultiplexer,
    Gain,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    RandomSource,
    VectorLogSink,
)

from drake_push.errors import ConfigError
from drake_push.model.friction_cone import friction_cone_matrix
from drake_push.model.grasp import friction_turns_it, grasp_matrix
from drake_push.model.shape_factory import make_shape
from drake_push.planning.clearance import min_robot_clearance
from drake_push.planning.problem import nominal_limit_surface, switch_times
from drake_push.planning.replan import Replanner
from drake_push.scenario import Scenario, approach_tolerance, max_wheel_speed
from drake_push.sim.plant import PlantHandles, add_pushing_plant
from drake_push.sim.wheels import WheelDrive
from drake_push.systems.allocator import ContactForceAllocator
from drake_push.systems.contact_meter import ContactForceMeter
from drake_push.systems.differential_drive import FeedbackLinearization, WheelOdometry
from drake_push.systems.estimator import ObjectPoseSensor, ObjectStateEstimator
from drake_push.systems.gains import allocation_weight, derive_gains
from drake_push.systems.lean import lean_settings
from drake_push.systems.robot_controller import GATE_FILTER, RobotController
from drake_push.systems.robot_loss import ActuatorFailure
from drake_push.systems.sensor_faults import PoseSensorFaults, pose_fault_ticks
from drake_push.systems.supervisor import LossHandling, PhaseSupervisor
from drake_push.systems.trajectory_source import TaskTrajectorySource
from drake_push.systems.wrench_controller import WrenchController
from drake_push.tasks import Task, make_task

LOGGED = (
    "desired_pose",
    "true_pose",
    "estimated_pose",
    "estimated_velocity",
    "robot_positions",
    "velocity_commands",
    "commanded_forces",
    "achieved_forces",
    "desired_body_wrench",
    "wrench_residual",
    "phase",
    "task_start_time",
    "allocator_failures",
    "rejected_measurements",
    "max_penetration",
)
DIFFERENTIAL_LOGGED = ("robot_headings", "wheel_speeds")  # with robots.drive: differential
# with loss detection (controller.loss_time) or a contact schedule
LOSS_LOGGED = ("contact_events", "contact_angles")


@dataclass
class PushingDiagram:
    """The built diagram and handles to its parts."""

    diagram: Diagram
    plant_handles: PlantHandles | None  # None behind a hardware station
    task: Task
    theta: np.ndarray
    systems: dict  # name -> LeafSystem
    loggers: dict[str, VectorLogSink]  # name (see LOGGED) -> logger

    @property
    def plant(self):
        return None if self.plant_handles is None else self.plant_handles.plant


def check_theta(scenario: Scenario, theta) -> np.ndarray:
    """Refuses contact angles that make robots overlap (before simulating anything):
    ``theta`` (n,), or a contact schedule's (K, n), one row per segment."""
    theta = np.asarray(theta, dtype=float)
    n = scenario.robots.count
    if theta.ndim == 2 and theta.shape[1] == n and len(theta) >= 1:
        return np.array([check_theta(scenario, row) for row in theta])
    if theta.shape != (n,) or not np.all(np.isfinite(theta)):
        raise ConfigError("theta", f"needs {n} finite angles [rad], got {theta.tolist()}")
    shape = make_shape(scenario.object)
    clearance = min_robot_clearance(shape, theta, scenario.robots.radius)
    if clearance < 0:
        raise ConfigError(
            "theta",
            f"robots at {np.round(theta, 4).tolist()} rad overlap by {-clearance * 1000:.1f} mm "
            f"(radius {scenario.robots.radius} m); choose angles further apart",
        )
    return theta


class RobotStatePorts(NamedTuple):
    """The robots' state as a station gives it (W): ``positions`` (2n) [m], ``velocities``
    (2n) [m/s] and, for differential robots, ``headings`` (n) [rad] (None otherwise)."""

    positions: object  # OutputPort
    velocities: object
    headings: object | None


class _Assembly:
    """What the parts of :func:`build_diagram` share: the builder, the named systems, the
    scenario's derived quantities and the plant (None behind a hardware station)."""

    def __init__(self, scenario: Scenario, theta: np.ndarray, schedule, task: Task):
        self.scenario, self.theta, self.schedule, self.task = scenario, theta, schedule, task
        self.c, self.n = scenario.controller, scenario.robots.count
        self.period = self.c.period
        self.differential = scenario.robots.drive == "differential"
        self.shape = make_shape(scenario.object)
        self.contacts = self.shape.contact(theta, scenario.robots.radius)
        self.builder = DiagramBuilder()
        self.handles = self.plant = None  # a PlantStation's add_world sets them
        self.detects_loss = True  # the station can tell a lost robot (station.detects_loss)
        self.plan_rms = None  # the plan's predicted RMS error at theta, if the caller has it [m]
        self.follows = False  # the places follow holonomic robots (follows_robots)
        self.systems = {}

    def add(self, name, system):
        system.set_name(name)
        self.systems[name] = self.builder.AddSystem(system)
        return self.systems[name]

    def connect(self, output, input_):
        self.builder.Connect(output, input_)


def _add_sensing(a: _Assembly, pose_dropout):
    """The plant's measurement path, sensor to the estimator's input (module docstring):
    returns the true and the measured pose output ports."""
    c, period = a.c, a.period
    true_pose = a.add("object_pose_sensor", ObjectPoseSensor(dropout=pose_dropout))
    a.connect(
        a.plant.get_state_output_port(a.handles.object_instance),
        true_pose.get_object_state_input_port(),
    )
    measured = true_pose.get_measured_pose_output_port()
    noise_std = np.array([c.pose_noise_position, c.pose_noise_position, c.pose_noise_orientation])
    if np.any(noise_std > 0):
        noise = a.add("pose_noise", RandomSource(RandomDistribution.kGaussian, 3, period))
        scale = a.add("pose_noise_scale", Gain(noise_std))
        adder = a.add("noisy_pose", Adder(2, 3))
        a.connect(noise.get_output_port(), scale.get_input_port())
        a.connect(measured, adder.get_input_port(0))
        a.connect(scale.get_output_port(), adder.get_input_port(1))
        measured = adder.get_output_port()  # seeded through the context (see simulate)
    every, delay = pose_fault_ticks(c)  # rate and delay in whole control ticks
    if every > 1 or delay > 0:
        faults = a.add("pose_sensor_faults", PoseSensorFaults(period, every=every, delay=delay))
        a.connect(measured, faults.get_measured_pose_input_port())
        measured = faults.get_delivered_pose_output_port()
    return true_pose.get_pose_output_port(), measured


def _add_estimator(a: _Assembly, measured):
    """The object's state estimator on the ``measured`` pose port (NaN: no measurement)."""
    c, period = a.c, a.period
    every, delay = pose_fault_ticks(c)  # rate and delay in whole control ticks
    estimator = a.add(
        "object_state_estimator",
        ObjectStateEstimator(
            period,
            measurement_noise=(c.pose_noise_position, c.pose_noise_orientation),
            accel_noise=(c.estimator_acceleration_noise, c.estimator_angular_acceleration_noise),
            measurement_every=every,
            measurement_delay=delay,
            compensate_delay=c.pose_delay_compensation,
        ),
    )
    a.connect(measured, estimator.get_measured_pose_input_port())
    return estimator


def _add_robot_state(a: _Assembly):
    """The robots' plant states multiplexed, and the positions, velocities and (for
    differential robots) headings picked from them: ``(mux, positions, velocities,
    headings)``. Each robot's state is ``[x, y, v_x, v_y]``, or ``[x, y, phi, v_x, v_y,
    omega]`` for differential robots."""
    n = a.n
    s = 6 if a.differential else 4
    mux = a.add("robot_state_mux", Multiplexer([s] * n))
    for i, instance in enumerate(a.handles.robot_instances):
        a.connect(a.plant.get_state_output_port(instance), mux.get_input_port(i))

    def pick(name, offsets):  # a MatrixGain picking these entries of every robot's state
        select = np.zeros((len(offsets) * n, s * n))
        for i in range(n):
            for k, offset in enumerate(offsets):
                select[len(offsets) * i + k, s * i + offset] = 1.0
        gain = a.add(name, MatrixGain(select))
        a.connect(mux.get_output_port(), gain.get_input_port())
        return gain

    positions = pick("robot_positions", (0, 1))
    velocities = pick("robot_velocities", (s // 2, s // 2 + 1))
    headings = pick("robot_headings", (2,)) if a.differential else None
    return mux, positions, velocities, headings


def _add_supervisor(a: _Assembly, estimator, positions, headings):
    """The phase supervisor, with the robot-loss handling (``controller.loss_time`` > 0)
    and the contact schedule: returns it and whether the contacts in use can change
    (``follow``) and whether a loss is handled."""
    scenario, c = a.scenario, a.c
    loss = None
    if c.loss_time > 0 and a.detects_loss:  # robot loss: detect, re-plan, re-position
        opt = scenario.optimizer
        replanner = Replanner(
            scenario,
            a.task,
            knots=opt.replan_knots,
            tolerance=opt.replan_tolerance,
            theta=a.theta if a.schedule is None else None,
        )
        loss = LossHandling(replanner, c.loss_time, task_duration=a.task.duration)
    supervisor = a.add(
        "phase_supervisor",
        PhaseSupervisor(
            a.theta,
            a.contacts.p_BR,
            period=a.period,
            tolerance=approach_tolerance(scenario),
            n_B=a.contacts.n if a.differential else None,
            start_velocity=a.task.velocity_at(0.0) if a.differential else None,
            task_velocity=a.task.velocity_at if a.differential else None,
            twist_headings=c.differential_law == "twist",
            wheels=(scenario.robots.control_point, scenario.robots.axle_length)
            if a.differential
            else None,
            loss=loss,
            schedule=a.schedule,
            shape=a.shape,
            radius=scenario.robots.radius,
        ),
    )
    follow = loss is not None or a.schedule is not None  # the contacts in use can change
    a.connect(positions, supervisor.get_robot_positions_input_port())
    a.connect(
        estimator.get_estimated_pose_output_port(), supervisor.get_estimated_pose_input_port()
    )
    if a.differential:
        a.connect(headings, supervisor.get_robot_headings_input_port())
    return supervisor, follow, loss is not None


def weighs_motion(scenario: Scenario, theta, plan_rms: float | None = None) -> bool:
    """Whether the allocator measures its residual in the object's motion
    (``controller.allocator_weight``): ``motion``, or ``auto`` (the default) where the
    contacts ``theta`` make their torque from friction and the plan says they hold the
    orientation: holonomic robots; a grasp in which no contact's normal force turns the
    object more than its friction can (:func:`~drake_push.model.grasp.friction_turns_it`,
    every segment of a schedule); an orientation weight at least the holding one
    (:func:`~drake_push.planning.problem.holding_orientation_weight`); and the plan's
    rollout at ``theta`` trackable (SPEC 9; ``plan_rms`` [m], the rollout's RMS error
    where the caller has it, else evaluated here). Where a normal force has the longer
    lever the paper's QP makes the torque without spending friction, and the weight only
    traded force for the torque a mismatched model asks for (the poor-sensing campaign's
    low-friction trials). A plan that lets the object turn gives up the torque it would
    take to hold it, and contacts whose plan cannot track cannot make it: weighing that
    torque residual had the allocator give up the force for it (docs/closed_loop.md).
    Differential robots keep the paper's QP, with which their law was designed."""
    weight = scenario.controller.allocator_weight
    if weight != "auto":
        return weight == "motion"
    if scenario.robots.drive == "differential":
        return False
    from drake_push.planning.problem import holding_orientation_weight, orientation_weight

    if orientation_weight(scenario) < holding_orientation_weight(scenario):
        return False
    shape, mu = make_shape(scenario.object), scenario.friction.robot_object
    rows = np.atleast_2d(np.asarray(theta, dtype=float))
    if not all(friction_turns_it(shape.contact(row, scenario.robots.radius), mu) for row in rows):
        return False
    return _trackable(scenario, theta, plan_rms)  # the plan's evaluation last: it costs


def _trackable(scenario: Scenario, theta, plan_rms: float | None) -> bool:
    """Whether the plan at ``theta`` is trackable (SPEC 9): ``plan_rms`` [m] where the
    caller has it, else the plan evaluated here."""
    from drake_push.planning.contact_optimizer import TRACKABLE_PLAN_RMS, evaluate_plan

    if plan_rms is None:
        plan_rms = evaluate_plan(scenario, theta).rms_position_error()
    return plan_rms <= TRACKABLE_PLAN_RMS


def follows_robots(scenario: Scenario, theta, plan_rms: float | None = None) -> bool:
    """Whether the places follow holonomic robots that slid along the object
    (``controller.holonomic_places``; :meth:`RobotController._followed`): ``follow``, or
    ``auto`` (the default) where the plan at ``theta`` is trackable (SPEC 9; ``plan_rms``
    as for :func:`weighs_motion`). Contacts whose plan cannot track (the paper's
    baselines) drift further when their slid robots keep pushing where they are (7.35 ->
    24 cm RMS on paper_bspline_3's): there the robots are brought back to the plan's
    places. Differential robots have their own places (``controller.differential_places``)."""
    places = scenario.controller.holonomic_places
    if scenario.robots.drive == "differential" or places == "plan":
        return False
    return places == "follow" or _trackable(scenario, theta, plan_rms)


def _planned_rms(a: _Assembly) -> float:
    """The RMS position error [m] the plan at the diagram's contacts predicts."""
    from drake_push.planning.contact_optimizer import evaluate_plan

    return evaluate_plan(a.scenario, _planned_theta(a)).rms_position_error()


def _planned_theta(a: _Assembly) -> np.ndarray:
    """The contacts (n,), or the whole schedule (K, n), the diagram was built for."""
    return a.theta if a.schedule is None else np.vstack([a.theta[None], a.schedule[1]])


def _noisy_poses(a: _Assembly) -> bool:
    return a.c.pose_noise_position > 0 or a.c.pose_noise_orientation > 0


def _add_control(a: _Assembly, estimator, supervisor, follow: bool, robot_state):
    """The paper's controller: the task source, the wrench law (eq. 10-11), the allocator
    (eq. 12-14) and the robot law (eq. 15), connected; returns ``(source, wrench,
    allocator, robots)``."""
    scenario, c, n, period = a.scenario, a.c, a.n, a.period
    positions, velocities, headings = robot_state
    gains = derive_gains(scenario, a.contacts)
    if a.plan_rms is None and not a.differential and c.holonomic_places == "auto":
        a.plan_rms = _planned_rms(a)  # evaluated once, for both rules below
    a.follows = follows_robots(scenario, _planned_theta(a), a.plan_rms)
    source = a.add("task_trajectory_source", TaskTrajectorySource(a.task, period=period))
    a.connect(supervisor.get_task_start_time_output_port(), source.get_task_start_time_input_port())

    wrench = a.add(
        "wrench_controller",
        WrenchController(nominal_limit_surface(scenario), kp=gains.kp, kd=gains.kd),
    )
    a.connect(source.get_desired_pose_output_port(), wrench.get_desired_pose_input_port())
    a.connect(source.get_desired_velocity_output_port(), wrench.get_desired_velocity_input_port())
    a.connect(estimator.get_estimated_pose_output_port(), wrench.get_estimated_pose_input_port())
    a.connect(
        estimator.get_estimated_velocity_output_port(), wrench.get_estimated_velocity_input_port()
    )

    allocator = a.add(
        "contact_force_allocator",
        ContactForceAllocator(
            grasp_matrix(a.contacts),
            friction_cone_matrix(scenario.friction.robot_object, n),
            period=period,
            rho=c.allocator_regularisation,
            solver=c.allocator_solver,
            min_normal_force=gains.min_normal_force,
            contacts_model=(a.shape, scenario.robots.radius, scenario.friction.robot_object)
            if follow or _rolls(a) or a.follows
            else None,
            theta=a.theta,
            weight=allocation_weight(gains.damping, a.shape.max_radius)
            if weighs_motion(scenario, _planned_theta(a), a.plan_rms)
            else None,
            weight_filter=c.allocator_weight_filter if _noisy_poses(a) else 0.0,
        ),
    )
    a.connect(
        wrench.get_desired_body_wrench_output_port(), allocator.get_desired_body_wrench_input_port()
    )

    # holonomic robots with noisy poses: the ray gate on a low-passed distance (measured
    # to do worse with differential robots, docs/sensing.md)
    filtered = not a.differential and _noisy_poses(a)
    robots = a.add(
        "robot_controller",
        RobotController(
            a.contacts,
            period=period,
            kp=c.kp_robot,
            kv=gains.kv,
            max_speed=scenario.robots.max_speed,
            standoff=c.approach_standoff,
            keep_rate=c.contact_keeping,
            keep_force=gains.min_normal_force,
            separation=c.robot_separation,
            radius=scenario.robots.radius,
            start_velocity=a.task.velocity_at(0.0),
            headings=a.differential,
            place_tolerance=approach_tolerance(scenario),
            shape=a.shape if follow else None,
            reposition=(c.reposition_standoff, c.reposition_speed),
            law=c.differential_law if a.differential else "centre",
            twist_gains=(c.position_bandwidth, c.orientation_bandwidth),
            feedforward=c.robot_feedforward if not a.differential else "task",
            control_point=scenario.robots.control_point,
            friction=scenario.friction.robot_object,
            object_shape=a.shape if a.differential or a.follows else None,
            places=c.differential_places,
            roll_bound=c.rolling_bound,
            lean=lean_settings(
                c, scenario.plant, law=c.differential_law, differential=a.differential
            ),
            gate_filter=GATE_FILTER if filtered else 0.0,
            follow=a.follows,
        ),
    )
    if a.differential:
        a.connect(headings, robots.get_robot_headings_input_port())
    a.connect(positions, robots.get_robot_positions_input_port())
    a.connect(velocities, robots.get_robot_velocities_input_port())
    a.connect(estimator.get_estimated_pose_output_port(), robots.get_estimated_pose_input_port())
    a.connect(source.get_desired_velocity_output_port(), robots.get_desired_velocity_input_port())
    a.connect(source.get_desired_pose_output_port(), robots.get_desired_pose_input_port())
    a.connect(allocator.get_contact_forces_output_port(), robots.get_contact_forces_input_port())
    a.connect(supervisor.get_phase_output_port(), robots.get_phase_input_port())
    if _rolls(a) or a.follows:  # the allocator's grasp map at the places in use
        a.connect(robots.get_places_in_use_output_port(), allocator.get_contact_angles_input_port())
    return source, wrench, allocator, robots


def _rolls(a: _Assembly) -> bool:
    """Whether the robots' places roll along the object (places "rolling", law "twist")."""
    c = a.c
    return a.differential and c.differential_law == "twist" and c.differential_places == "rolling"


def _connect_contact_set(a: _Assembly, supervisor, allocator, robots, loss_velocities, loss: bool):
    """With loss handling or a schedule: the supervisor's contacts in use feed the
    allocator and the robot law; with loss handling it reads the robots' expected and
    actual velocities (``loss_velocities()``, the station's: differential robots' are
    their wheels' motion, :class:`WheelOdometry`, against which the supervisor sets the
    commands' wheel motion)."""
    for system in (robots, allocator):
        # places that roll or follow their robots: the robot law's places feed the allocator
        if system is robots or not (_rolls(a) or a.follows):
            a.connect(
                supervisor.get_contact_angles_output_port(), system.get_contact_angles_input_port()
            )
        a.connect(
            supervisor.get_working_robots_output_port(), system.get_working_robots_input_port()
        )
    if loss:
        a.connect(
            robots.get_expected_velocities_output_port(),
            supervisor.get_expected_velocities_input_port(),
        )
        a.connect(loss_velocities(), supervisor.get_robot_velocities_input_port())


def add_feedback_linearization(
    add, connect, scenario: Scenario, *, commands, desired_headings, headings
):
    """The differential robots' :class:`FeedbackLinearization` of the robot law's
    ``commands``, with its ``desired_headings`` and ``headings`` inputs connected (output
    ports); ``add`` and ``connect`` as in :func:`add_differential_drive`. Returns it (the
    plant's side, the contact bench and the hardware station share it)."""
    r = scenario.robots
    linearization = add(
        "feedback_linearization",
        FeedbackLinearization(
            r.count,
            control_point=r.control_point,
            wheel_radius=r.wheel_radius,
            axle_length=r.axle_length,
            max_wheel_speed=max_wheel_speed(scenario),
        ),
    )
    connect(desired_headings, linearization.get_desired_headings_input_port())
    connect(commands, linearization.get_velocity_commands_input_port())
    connect(headings, linearization.get_robot_headings_input_port())
    return linearization


def add_differential_drive(
    add, connect, scenario: Scenario, *, commands, desired_headings, headings, states, failed=None
):
    """Differential robots' commands to their servos: ``u_i`` drives the point d ahead of
    each axle (:class:`FeedbackLinearization`), whose wheel speeds (through ``failed``, an
    optional actuator fault) feed the wheels' servos (:class:`WheelDrive`). ``add(name,
    system)`` adds a system, ``connect(output, input)`` connects ports; ``commands``,
    ``desired_headings``, ``headings`` (n) and ``states`` (the robots' plant states, 6n)
    are output ports. Returns the feedback linearisation and the servos' desired-state
    output port (the loop's diagram and the contact bench)."""
    r, n = scenario.robots, scenario.robots.count
    linearization = add_feedback_linearization(
        add,
        connect,
        scenario,
        commands=commands,
        desired_headings=desired_headings,
        headings=headings,
    )
    servo = add(
        "wheel_drive",
        WheelDrive(
            n,
            time_step=scenario.plant.time_step,
            wheel_radius=r.wheel_radius,
            axle_length=r.axle_length,
        ),
    )
    wheels = linearization.get_wheel_speeds_output_port()
    connect(wheels if failed is None else failed(wheels), servo.get_wheel_speeds_input_port())
    connect(states, servo.get_robot_states_input_port())
    return linearization, servo.get_desired_states_output_port()


def _add_actuation(a: _Assembly, robots, supervisor, robot_state, drop_robot):
    """The robots' commands to the plant's servos: feedback linearisation and the wheel
    drive for differential robots, ``[0, 0, u_x, u_y]`` for holonomic ones, with an
    actuator failure in between for ``drop_robot``. Returns the feedback linearisation
    (None for holonomic robots)."""
    n, scenario = a.n, a.scenario
    mux, _, _, headings = robot_state
    s = 6 if a.differential else 4

    def failed(commands):  # the actuators' commands: robot i's die with drop_robot (i, tau)
        if drop_robot is None:
            return commands
        i, tau = drop_robot
        failure = a.add(
            "actuator_failure", ActuatorFailure(n, robot=i, task_time=tau, period=a.period)
        )
        a.connect(commands, failure.get_commands_input_port())
        a.connect(
            supervisor.get_task_start_time_output_port(), failure.get_task_start_time_input_port()
        )
        return failure.get_delivered_commands_output_port()

    linearization = None
    if a.differential:
        linearization, desired = add_differential_drive(
            a.add,
            a.connect,
            scenario,
            commands=robots.get_velocity_commands_output_port(),
            desired_headings=robots.get_desired_headings_output_port(),
            headings=headings.get_output_port(),
            states=mux.get_output_port(),
            failed=failed,
        )
    else:
        # the plant's velocity servos (k_p = 0) take [0, 0, u_x, u_y] per robot
        to_servo = np.zeros((4 * n, 2 * n))
        for i in range(n):
            to_servo[4 * i + 2, 2 * i] = to_servo[4 * i + 3, 2 * i + 1] = 1.0
        servo = a.add("robot_desired_states", MatrixGain(to_servo))
        a.connect(failed(robots.get_velocity_commands_output_port()), servo.get_input_port())
        desired = servo.get_output_port()
    split = a.add("robot_desired_state_demux", Demultiplexer([s] * n))
    a.connect(desired, split.get_input_port())
    for i, instance in enumerate(a.handles.robot_instances):
        a.connect(split.get_output_port(i), a.plant.get_desired_state_input_port(instance))
    return linearization


def _add_logging(a: _Assembly, sources: dict, follow: bool) -> dict:
    """A ``VectorLogSink`` per logged signal (``LOGGED``, plus the differential and
    contact-set ones), every ``controller.log_period``."""
    loggers = {}
    extra = (DIFFERENTIAL_LOGGED if a.differential else ()) + (LOSS_LOGGED if follow else ())
    for name in LOGGED + extra:
        loggers[name] = LogVectorOutput(sources[name], a.builder, a.c.log_period)
        loggers[name].set_name(f"log_{name}")
    return loggers


class PlantStation:
    """The simulated side of the station seam (module docstring): the ``MultibodyPlant``
    (:func:`~drake_push.sim.plant.add_pushing_plant`) with its pose sensor and sensing
    faults, the robots' plant state, their servos (and wheels) and the contact meter.

    Args:
        pose_dropout: optional ``(t0, t1)`` during which the pose measurement is NaN.
        drop_robot: optional ``(i, tau)``: robot i's actuators die at task time tau.
    """

    def __init__(self, *, pose_dropout=None, drop_robot=None):
        self._pose_dropout, self._drop_robot = pose_dropout, drop_robot
        self._robot_state = None

    def add_world(self, a: _Assembly) -> None:
        a.handles = add_pushing_plant(a.builder, a.scenario)
        a.plant = a.handles.plant

    def add_measurement(self, a: _Assembly):
        """``(true_pose, measured_pose)`` output ports (W; measured NaN when none)."""
        return _add_sensing(a, self._pose_dropout)

    def add_robot_state(self, a: _Assembly) -> RobotStatePorts:
        self._robot_state = _add_robot_state(a)
        _, positions, velocities, headings = self._robot_state
        return RobotStatePorts(
            positions.get_output_port(),
            velocities.get_output_port(),
            None if headings is None else headings.get_output_port(),
        )

    def detects_loss(self, a: _Assembly) -> bool:
        """Whether this station gives the loss detection the robots' motion: always."""
        return True

    def loss_velocities(self, a: _Assembly, velocities):
        """The robots' motion the loss detection compares with their commands: the
        ``velocities`` port, or for differential robots their wheels' motion
        (:class:`WheelOdometry` of the plant states)."""
        if not a.differential:
            return velocities
        odometry = a.add(
            "wheel_odometry", WheelOdometry(a.n, axle_length=a.scenario.robots.axle_length)
        )
        mux = self._robot_state[0]
        a.connect(mux.get_output_port(), odometry.get_robot_states_input_port())
        return odometry.get_wheel_motion_output_port()

    def add_actuation(self, a: _Assembly, robots, supervisor):
        """The robot controller's commands to the servos; returns the wheel speeds'
        output port (differential robots) or None."""
        linearization = _add_actuation(a, robots, supervisor, self._robot_state, self._drop_robot)
        return None if linearization is None else linearization.get_wheel_speeds_output_port()

    def add_force_measurement(self, a: _Assembly):
        """``(achieved_forces, max_penetration)`` output ports, from the contact results."""
        meter = a.add(
            "contact_force_meter",
            ContactForceMeter(a.plant, a.handles.object_body, a.handles.robot_bodies),
        )
        a.connect(a.plant.get_contact_results_output_port(), meter.get_contact_results_input_port())
        return meter.get_robot_forces_output_port(), meter.get_max_penetration_output_port()


def build_diagram(
    scenario: Scenario,
    theta,
    *,
    task: Task | None = None,
    plan_rms: float | None = None,
    pose_dropout: tuple[float, float] | None = None,
    drop_robot: tuple[int, float] | None = None,
    station=None,
) -> PushingDiagram:
    """Builds plant + controller for contact angles ``theta``, one part per concern:
    the station's world (:func:`~drake_push.sim.plant.add_pushing_plant` for the
    default :class:`PlantStation`), sensing (:func:`_add_sensing`) and estimation
    (:func:`_add_estimator`), the robots' state (:func:`_add_robot_state`), supervision
    (:func:`_add_supervisor`), the paper's controller (:func:`_add_control`), the contact
    set in use (:func:`_connect_contact_set`), actuation and faults
    (:func:`_add_actuation`), the contact meter and logging (:func:`_add_logging`).

    Args:
        scenario: the validated scenario.
        theta: contact angles (n,) [rad], e.g. ``optimize_contacts(scenario).theta``, or
            a contact schedule (K, n) (``segment_theta``): segment k's contacts from task
            time ``switch_times(scenario, K)[k - 1]`` on.
        task: the desired trajectory (default: built from ``scenario.task``).
        plan_rms: the RMS position error [m] the plan at ``theta`` predicts, where the
            caller evaluated it (:func:`~drake_push.simulate.reference_plan`); None: the
            allocator's ``auto`` weight evaluates the plan itself.
        pose_dropout: optional ``(t0, t1)`` during which the pose measurement is NaN.
        drop_robot: optional ``(i, tau)``: robot i's actuators die at task time tau
            (:class:`~drake_push.systems.robot_loss.ActuatorFailure`).
        station: what the controller drives: None = a :class:`PlantStation` (with
            ``pose_dropout`` and ``drop_robot``), or e.g. a
            :class:`~drake_push.hardware.station.HardwareStation`.

    Returns:
        A :class:`PushingDiagram`. The diagram exports the output ports
        ``object_pose`` (true, W), ``desired_pose``, ``robot_positions``,
        ``velocity_commands``, ``contact_forces`` (commanded, C_i frames) and
        ``achieved_forces`` (W).

    Raises:
        ConfigError: if the robots would overlap at ``theta``.
    """
    theta = check_theta(scenario, theta)
    schedule = None
    if theta.ndim == 2:  # a contact schedule: the first segment's contacts to begin with
        schedule = (switch_times(scenario, len(theta)), theta[1:])
        theta = theta[0]
    task = task or make_task(scenario.task)
    a = _Assembly(scenario, theta, schedule, task)
    a.plan_rms = plan_rms
    if station is None:
        station = PlantStation(pose_dropout=pose_dropout, drop_robot=drop_robot)
    station.add_world(a)
    a.detects_loss = station.detects_loss(a)

    true_pose, measured_pose = station.add_measurement(a)
    estimator = _add_estimator(a, measured_pose)
    robot_state = station.add_robot_state(a)
    positions, velocities, headings = robot_state
    supervisor, follow, loss = _add_supervisor(a, estimator, positions, headings)
    source, wrench, allocator, robots = _add_control(a, estimator, supervisor, follow, robot_state)
    if follow:
        _connect_contact_set(
            a, supervisor, allocator, robots, lambda: station.loss_velocities(a, velocities), loss
        )
    wheel_speeds = station.add_actuation(a, robots, supervisor)
    achieved_forces, max_penetration = station.add_force_measurement(a)

    sources = {
        "desired_pose": source.get_desired_pose_output_port(),
        "true_pose": true_pose,
        "estimated_pose": estimator.get_estimated_pose_output_port(),
        "estimated_velocity": estimator.get_estimated_velocity_output_port(),
        "robot_positions": positions,
        "velocity_commands": robots.get_velocity_commands_output_port(),
        "commanded_forces": allocator.get_contact_forces_output_port(),
        "achieved_forces": achieved_forces,
        "desired_body_wrench": wrench.get_desired_body_wrench_output_port(),
        "wrench_residual": allocator.get_wrench_residual_output_port(),
        "phase": supervisor.get_phase_output_port(),
        "task_start_time": supervisor.get_task_start_time_output_port(),
        "allocator_failures": allocator.get_allocator_failures_output_port(),
        "rejected_measurements": estimator.get_rejected_measurements_output_port(),
        "max_penetration": max_penetration,
    }
    if follow:
        sources["contact_events"] = supervisor.get_contact_events_output_port()
        sources["contact_angles"] = supervisor.get_contact_angles_output_port()
    if a.differential:
        sources["robot_headings"] = headings
        sources["wheel_speeds"] = wheel_speeds
    loggers = _add_logging(a, sources, follow)

    builder = a.builder
    builder.ExportOutput(true_pose, "object_pose")
    builder.ExportOutput(source.get_desired_pose_output_port(), "desired_pose")
    builder.ExportOutput(positions, "robot_positions")
    builder.ExportOutput(robots.get_velocity_commands_output_port(), "velocity_commands")
    builder.ExportOutput(allocator.get_contact_forces_output_port(), "contact_forces")
    builder.ExportOutput(achieved_forces, "achieved_forces")
    diagram = builder.Build()
    diagram.set_name(f"drake_push_{scenario.name or 'scenario'}")
    return PushingDiagram(diagram, a.handles, task, theta, a.systems, loggers)
