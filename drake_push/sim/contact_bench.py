"""The one-robot contact bench (SPEC 11.2): one robot against an object whose motion is
prescribed, to design and check a robot's contact law apart from the team.

The object is the scenario's elliptic prism (the loop's mesh and friction) on an x, y,
heading joint chain whose stiff servos follow a prescribed motion, so only the robot is
free. The robot is the loop's (:func:`~drake_push.sim.plant.add_robot`: bumper, wheels,
tyres and servo gains of ``robots.drive``), driven by the loop's
:class:`~drake_push.systems.robot_controller.RobotController` (one robot, the pushing
phase, the allocated force ``[0, f_d]`` fixed) through
:class:`~drake_push.systems.differential_drive.FeedbackLinearization` and
:class:`~drake_push.sim.wheels.WheelDrive`. Sensing is exact: the law reads the object's
true pose and the robot's true state; its desired pose and velocity (the loop's trajectory
source) are the prescribed motion's. (Fed the object's measured velocity instead, the law
closed a loop through the object's servo, which the team does not have: a 10.7 Hz limit
cycle of the turn rate on a straight push.)

The contact is at the object's polar angle ``3 pi / 2`` (the middle of the long side,
inward normal ``z = +y`` of B, tangent ``t = +x``). A case (:class:`BenchCase`) moves
the object, in B, at ``speed`` along ``cos(angle) z + sin(angle) t`` (ramped up over
1 s from rest after 1 s of standing), plus a spin ``Omega`` ramped from 0 to ``omega``
over 2 s at 6 s, held to 14 s and ramped back to 0 by 16 s, about a point of B on the
contact's tangent line ``lever`` from the contact (so the spin moves the contact along
its normal by ``Omega lever``; the robot's centre, ``r`` out along the normal, also
moves along the tangent by ``-Omega r``).

Logged, every ``log_period`` (:class:`BenchLog`): the robot's place along the object
``s - s_d`` (the robot centre's tangential offset from its place, in B; on the 1.25 m
radius of curvature there the arc length differs by less than 1 % at 1 cm), the normal
force ``f_n`` (plant contact results), the slip speed (the robot centre's velocity
relative to the object's material point under it, along the tangent), the heading error
(the heading against the object's velocity at the robot's centre, SPEC 11.1) and the
commanded against the measured ``(v, omega)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PdControllerGains,
    PrismaticJoint,
    RevoluteJoint,
    RotationalInertia,
    SpatialInertia,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Demultiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from drake_push.diagram import add_differential_drive
from drake_push.errors import ConfigError
from drake_push.model.dynamics import rotation, wrap_angle
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import (
    Scenario,
    contact_preload,
    max_wheel_speed,
    object_inertia,
    replace,
)
from drake_push.sim.plant import add_object_collision, add_robot, geometry_friction, plant_config
from drake_push.systems.contact_meter import ContactForceMeter
from drake_push.systems.differential_drive import unicycle
from drake_push.systems.gains import velocity_gain
from drake_push.systems.lean import lean_settings
from drake_push.systems.robot_controller import (
    RobotController,
    contact_velocities,
    desired_headings,
)

CONTACT_ANGLE = 1.5 * np.pi  # the contact's polar angle on the object [rad]
OBJECT_SERVO = ((1e5, 2e3), (1e3, 20.0))  # (kp, kd) of the object's x-y and heading joints
START, RAMP = 1.0, 1.0  # the object stands for START, then speeds up over RAMP [s]
SPIN = (6.0, 2.0, 14.0, 16.0)  # spin: starts, ramp length, held until, back to 0 by [s]


@dataclass(frozen=True)
class BenchCase:
    """One prescribed motion of the object (module docstring)."""

    name: str
    angle: float = 0.0  # of the translation from the inward normal [rad]
    speed: float = 0.05  # [m/s]
    omega: float = 0.0  # peak spin [rad/s]
    lever: float = 0.0  # the centre of rotation's distance from the contact along t [m]
    duration: float = 20.0  # [s]
    sweep: float = 0.0  # the translation's angle turns by this and back, as the spin [rad]

    def speed_scale(self, t):
        """0 until START, a smooth ramp to 1 over RAMP."""
        x = np.clip((np.asarray(t) - START) / RAMP, 0.0, 1.0)
        return x * x * (3 - 2 * x)

    def spin(self, t):
        """``Omega(t)`` [rad/s]."""
        return self.omega * _spin_schedule(t)

    def direction_angle(self, t):
        """The translation's angle from the inward normal at ``t`` [rad]."""
        return self.angle + self.sweep * _spin_schedule(t)


def _spin_schedule(t):
    """0 until SPIN's start, a smooth ramp to 1, held, a smooth ramp back to 0."""
    t0, ramp, _, end = SPIN
    up = np.clip((np.asarray(t) - t0) / ramp, 0.0, 1.0)
    down = np.clip((end - np.asarray(t)) / ramp, 0.0, 1.0)
    x = np.minimum(up, down)
    return x * x * (3 - 2 * x)


def spec_cases(duration: float = 20.0) -> list[BenchCase]:
    """SPEC 11.2's cases: translation at 5 cm/s at 0, 30, 60, 80, 100 deg from the inward
    normal; a push along the normal at 5 cm/s with the spin ramped to +-0.24 rad/s, the
    contact 0.1 m and 0.3 m from the centre of rotation."""
    cases = [
        BenchCase(f"translate {a:g} deg", angle=np.radians(a), duration=duration)
        for a in (0, 30, 60, 80, 100)
    ]
    for lever in (0.1, 0.3):
        for omega in (0.24, -0.24):
            cases.append(
                BenchCase(
                    f"spin {omega:+g} lever {lever:g}", omega=omega, lever=lever, duration=duration
                )
            )
    return cases


def sweep_cases(duration: float = 20.0) -> list[BenchCase]:
    """Beyond SPEC 11.2: a translation at 5 cm/s whose direction turns, with the spin's
    schedule, from 30 deg to 120 deg from the inward normal and back (the contact's
    velocity turning out of the object, as a plan's corner turns it), and from 0 to 60 deg
    (inside the range the law holds)."""
    return [
        BenchCase(
            f"sweep {a:g}->{a + s:g} deg",
            angle=np.radians(a),
            sweep=np.radians(s),
            duration=duration,
        )
        for a, s in ((0, 60), (30, 90))
    ]


FORCE_TOLERANCE = 0.3  # SPEC 11.2's force mark: f_n within 30 % of f_d [-]


def force_band(angle, mu: float) -> tuple[float, float]:
    """The normal forces ``(lo, hi)`` [N per N of motor force] a no-slip robot makes when
    its motors push with force ``F`` along a heading ``angle`` [rad] from the inward
    normal ``z`` and the contact's friction (``mu``) may be anywhere in its cone.

    The robot's balance along its heading ``h = cos(g) z + sin(g) t`` is ``F = f_n cos g
    + f_t sin g``; across it the tyres take whatever is left (they do not slip). Which
    ``f_t`` in ``[-mu f_n, mu f_n]`` the contact carries is set by the tyres' and the
    contact's compliance, not by ``F``, so ``f_n`` lies anywhere in ``[F / (cos g + mu sin
    |g|), F / (cos g - mu sin |g|)]``; the upper end is unbounded where ``mu tan |g| >= 1``
    (the contact can jam) and the band is empty past 90 deg (the motors cannot press)."""
    g = abs(float(angle))
    c, s = np.cos(g), np.sin(g)
    if c <= 0.0:
        return 0.0, np.inf
    return 1.0 / (c + mu * s), (1.0 / (c - mu * s) if c - mu * s > 0.0 else np.inf)


def force_mark_attainable(angle, mu: float, tolerance: float = FORCE_TOLERANCE) -> bool:
    """Whether some motor force puts :func:`force_band` within ``+-tolerance`` of one
    ``f_d``: ``hi / lo = (1 + mu tan g) / (1 - mu tan g) <= (1 + tol) / (1 - tol)``, i.e.
    ``mu tan |g| <= tolerance`` (and ``|g| < 90`` deg)."""
    g = abs(float(angle))
    return g < np.pi / 2 and mu * np.tan(g) <= tolerance


@dataclass(frozen=True)
class CaseDemands:
    """What a case asks of a no-slip robot that keeps its place (SPEC 11.1: heading
    along the object's velocity at its centre, ``V(p)``), after the speed ramp."""

    max_angle: float  # max |gamma*|, V(p)'s angle from the inward normal [rad]
    # max over time of the heading's angle from the inward normal, min(|gamma*|, pi -
    # |gamma*|): past 90 deg the object comes at the robot, which drives backwards [rad]
    max_heading_angle: float
    max_rim_speed: float  # the outer wheel's rim speed |V(p)| + f_d / k_d + |w| a / 2 [m/s]
    top_speed: float  # the wheels' top rim speed [m/s]
    mu: float  # robot-object friction [-]

    @property
    def force_attainable(self) -> bool:
        return force_mark_attainable(self.max_heading_angle, self.mu)

    @property
    def speed_attainable(self) -> bool:
        return self.max_rim_speed <= self.top_speed

    @property
    def holdable(self) -> bool:
        """Whether any law that sets only the motors' speeds can meet SPEC 11.2's marks."""
        return self.force_attainable and self.speed_attainable


def case_demands(scenario: Scenario, case: BenchCase, desired_force: float | None = None):
    """:class:`CaseDemands` of ``case`` for one robot of ``scenario`` (its radius, axle,
    wheels' top speed, motor servo ``k_d`` and friction), from the prescribed motion in
    the object's frame: ``V(p)`` at the robot's centre ``p = q - r z`` and the heading's
    turn rate ``w = Omega + d/dt angle(V(p))`` (the same for a robot that drives
    backwards, its heading along ``-V(p)``), sampled at 1 kHz from the end of the speed
    ramp. A case is holdable only if :func:`force_mark_attainable` at the heading's
    largest angle from the normal and the outer wheel never needs more than its top
    speed."""
    robots = scenario.robots
    f_d = 3.0 * contact_preload(scenario) if desired_force is None else desired_force
    contacts = make_shape(scenario.object).contact(np.array([CONTACT_ANGLE]), robots.radius)
    q, t_B, z_B = contacts.p_BC[0], contacts.t[0], contacts.z[0]
    p = contacts.p_BR[0]
    centre = q - case.lever * t_B
    times = np.arange(START + RAMP, case.duration, 1e-3)
    omega = case.spin(times)
    a = case.direction_angle(times)
    v = (
        case.speed
        * case.speed_scale(times)[:, None]
        * (np.cos(a)[:, None] * z_B + np.sin(a)[:, None] * t_B)
    )
    r = p - centre
    v = v + omega[:, None] * np.array([-r[1], r[0]])  # Omega J (p - centre)
    along_t, along_z = v @ t_B, v @ z_B
    gamma = np.arctan2(along_t, along_z)
    turn = omega + np.gradient(np.unwrap(np.arctan2(v[:, 1], v[:, 0])), times)
    axle = robots.axle_length
    rim = np.hypot(along_t, along_z) + f_d / scenario.plant.robot_damping
    rim = rim + np.abs(turn) * axle / 2
    return CaseDemands(
        max_angle=float(np.max(np.abs(gamma))),
        max_heading_angle=float(np.max(np.minimum(np.abs(gamma), np.pi - np.abs(gamma)))),
        max_rim_speed=float(np.max(rim)),
        top_speed=float(max_wheel_speed(scenario) * robots.wheel_radius),
        mu=float(scenario.friction.robot_object),
    )


def _object_motion(case: BenchCase, contact_B, t_B, z_B, dt: float = 1.0 / 512):
    """World pose ``[x, y, theta]`` and velocity samples (RK4 of the body twist) as a
    cubic Hermite trajectory."""
    centre = contact_B - case.lever * t_B  # centre of rotation in B

    def rate(t, x):
        omega = float(case.spin(t))
        a = float(case.direction_angle(t))
        v_B = case.speed * float(case.speed_scale(t)) * (np.cos(a) * z_B + np.sin(a) * t_B)
        v_B = v_B + omega * np.array([centre[1], -centre[0]])  # Omega J (0 - centre)
        return np.array([*(rotation(x[2]) @ v_B), omega])

    times = np.arange(0.0, case.duration + 1.0 + dt / 2, dt)
    poses = np.zeros((len(times), 3))
    for k in range(len(times) - 1):
        t, x = times[k], poses[k]
        k1 = rate(t, x)
        k2 = rate(t + dt / 2, x + dt / 2 * k1)
        k3 = rate(t + dt / 2, x + dt / 2 * k2)
        k4 = rate(t + dt, x + dt * k3)
        poses[k + 1] = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    velocities = np.array([rate(t, x) for t, x in zip(times, poses, strict=True)])
    return PiecewisePolynomial.CubicHermite(times, poses.T, velocities.T)


@dataclass
class BenchLog:
    """Time series of one bench run (module docstring); lengths in m, angles in rad."""

    t: np.ndarray
    place_error: np.ndarray  # s - s_d
    # the law's own place, from s_d (places "rolling": rolled with the heading; else 0)
    reference: np.ndarray
    normal_force: np.ndarray  # f_n [N]
    sensed_force: np.ndarray  # the f_n the law's lean read from the drive (0: off) [N]
    desired_force: float  # f_d [N]
    slip: np.ndarray  # the centre's tangential speed relative to the object [m/s]
    heading_error: np.ndarray  # heading - angle of V(p)
    v_cmd: np.ndarray
    v_meas: np.ndarray
    omega_cmd: np.ndarray
    omega_meas: np.ndarray


@dataclass
class BenchFigures:
    """A run's figures against SPEC 11.2's pass marks (the window: the last 4 s, after
    every ramp; "after the ramp": from 1 s after the object reached its speed)."""

    steady: float  # max |s - s_d| over the window [m]
    drift: float  # |slope| of s - s_d over the window [m/s]
    peak: float  # max |s - s_d| after the start [m]
    force_error: float  # max |f_n - f_d| / f_d after the ramp [-]
    min_force: float  # min f_n after the ramp [N]
    slip: float  # RMS slip speed after the ramp [m/s]
    heading: float  # RMS heading error over the window [rad]
    v_error: float  # median |v_meas - v_cmd| / max(|v_cmd|, 1 cm/s) after the ramp [-]
    omega_error: float  # median |w_meas - w_cmd| / max(|w_cmd|, 0.1 rad/s) after the ramp

    def passes(self) -> bool:
        return (
            self.steady < 2e-3
            and self.drift < 1e-4
            and self.peak < 5e-3
            and self.force_error <= 0.3
            and self.min_force > 0.0
        )


def figures(log: BenchLog, against: str = "plan") -> BenchFigures:
    """The run's figures, the place error measured ``against`` the plan's place ``s_d``
    ("plan") or the law's own place (``"own"``: rolled, for places "rolling")."""
    if against not in ("plan", "own"):
        raise ValueError(f"against must be 'plan' or 'own', got {against!r}")
    t = log.t
    e = log.place_error - (log.reference if against == "own" else 0.0)
    window = t >= t[-1] - 4.0
    after = t >= START + RAMP + 1.0
    slope = np.polyfit(t[window], e[window], 1)[0]
    f = log.normal_force[after]
    v_ref = np.maximum(np.abs(log.v_cmd), 0.01)
    w_ref = np.maximum(np.abs(log.omega_cmd), 0.1)
    return BenchFigures(
        steady=float(np.max(np.abs(e[window]))),
        drift=float(abs(slope)),
        peak=float(np.max(np.abs(e[t >= START]))),
        force_error=float(np.max(np.abs(f - log.desired_force)) / log.desired_force),
        min_force=float(np.min(f)),
        slip=float(np.sqrt(np.mean(log.slip[after] ** 2))),
        heading=float(np.sqrt(np.mean(log.heading_error[window] ** 2))),
        v_error=float(np.median((np.abs(log.v_meas - log.v_cmd) / v_ref)[after])),
        omega_error=float(np.median((np.abs(log.omega_meas - log.omega_cmd) / w_ref)[after])),
    )


def run_bench(
    scenario: Scenario,
    case: BenchCase,
    *,
    law: str = "centre",
    desired_force: float | None = None,
    log_period: float = 1.0 / 64,
) -> BenchLog:
    """Runs one case with one robot of the scenario's drive (its plant and controller
    settings) under ``law`` (one of :data:`~drake_push.scenario.DIFFERENTIAL_LAWS`),
    pressing with ``desired_force`` [N] (default: the scenario's contact preload x 3)."""
    scenario = replace(scenario, robots={"count": 1}, baseline_theta=[], paper_theta=[])
    obj, robots, c = scenario.object, scenario.robots, scenario.controller
    if robots.drive != "differential":
        raise ConfigError(
            "robots.drive", f"the contact bench needs differential, got {robots.drive}"
        )
    f_d = 3.0 * contact_preload(scenario) if desired_force is None else desired_force
    shape = make_shape(obj)
    contacts = shape.contact(np.array([CONTACT_ANGLE]), robots.radius)
    contact_B, t_B, z_B = contacts.p_BC[0], contacts.t[0], contacts.z[0]
    place_B = contacts.p_BR[0]
    motion = _object_motion(case, contact_B, t_B, z_B)

    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(plant_config(scenario), builder)
    _, mu_object, mu_robot = geometry_friction(
        scenario.friction.object_floor, scenario.friction.robot_object
    )
    base = plant.AddFrame(
        FixedOffsetFrame(
            "base", plant.world_body().body_frame(), RigidTransform([0, 0, 0.5 * obj.height])
        )
    )
    # the object on an x, y, heading chain with stiff servos
    inertia = object_inertia(obj)
    instance = plant.AddModelInstance("object")
    small = SpatialInertia.SolidSphereWithMass(1e-3, 0.01)
    bodies = [plant.AddRigidBody(f"object_{k}", instance, small) for k in "xy"]
    body = plant.AddRigidBody(
        "object",
        instance,
        SpatialInertia.MakeFromCentralInertia(
            obj.mass, np.zeros(3), RotationalInertia(inertia, inertia, inertia)
        ),
    )
    joints = [
        plant.AddJoint(PrismaticJoint("object_x", base, bodies[0].body_frame(), [1, 0, 0])),
        plant.AddJoint(
            PrismaticJoint("object_y", bodies[0].body_frame(), bodies[1].body_frame(), [0, 1, 0])
        ),
        plant.AddJoint(
            RevoluteJoint("object_yaw", bodies[1].body_frame(), body.body_frame(), [0, 0, 1])
        ),
    ]
    for joint, (kp, kd) in zip(
        joints, (OBJECT_SERVO[0], OBJECT_SERVO[0], OBJECT_SERVO[1]), strict=True
    ):
        actuator = plant.AddJointActuator(joint.name(), joint, 1e4)
        actuator.set_controller_gains(PdControllerGains(p=kp, d=kd))
    add_object_collision(plant, body, scenario, mu_object)
    robot = add_robot(plant, scenario, 0, base, mu_robot)
    plant.Finalize()

    source = builder.AddSystem(TrajectorySource(motion, output_derivative_order=1))
    builder.Connect(source.get_output_port(), plant.get_desired_state_input_port(instance))

    law_system = builder.AddSystem(
        RobotController(
            contacts,
            period=c.period,
            kp=c.kp_robot,
            kv=velocity_gain(scenario),
            max_speed=robots.max_speed,
            standoff=c.approach_standoff,
            keep_rate=c.contact_keeping,
            keep_force=contact_preload(scenario),
            radius=robots.radius,
            headings=True,
            law=law,
            control_point=robots.control_point,
            friction=scenario.friction.robot_object,
            object_shape=shape,  # as in the loop (diagram.py)
            places=c.differential_places,
            roll_bound=c.rolling_bound,
            lean=lean_settings(c, scenario.plant, law=law, differential=True),
        )
    )
    state = plant.get_state_output_port(robot.instance)  # [x, y, phi, vx, vy, omega]
    robot_split = builder.AddSystem(Demultiplexer([2, 1, 2, 1]))
    builder.Connect(state, robot_split.get_input_port())
    motion_split = builder.AddSystem(Demultiplexer([3, 3]))  # the prescribed pose: no error
    builder.Connect(source.get_output_port(), motion_split.get_input_port())
    object_split = builder.AddSystem(Demultiplexer([3, 3]))
    builder.Connect(plant.get_state_output_port(instance), object_split.get_input_port())
    builder.Connect(robot_split.get_output_port(0), law_system.get_robot_positions_input_port())
    builder.Connect(robot_split.get_output_port(2), law_system.get_robot_velocities_input_port())
    builder.Connect(robot_split.get_output_port(1), law_system.get_robot_headings_input_port())
    builder.Connect(object_split.get_output_port(0), law_system.get_estimated_pose_input_port())
    builder.Connect(motion_split.get_output_port(1), law_system.get_desired_velocity_input_port())
    builder.Connect(motion_split.get_output_port(0), law_system.get_desired_pose_input_port())
    for port, value in (
        (law_system.get_contact_forces_input_port(), [0.0, f_d]),
        (law_system.get_phase_input_port(), [1.0]),
        (law_system.get_contact_angles_input_port(), [CONTACT_ANGLE]),
        (law_system.get_working_robots_input_port(), [1.0]),
    ):
        builder.Connect(builder.AddSystem(ConstantVectorSource(value)).get_output_port(), port)

    def add(name, system):
        system.set_name(name)
        return builder.AddSystem(system)

    linearization, desired = add_differential_drive(
        add,
        builder.Connect,
        scenario,
        commands=law_system.get_velocity_commands_output_port(),
        desired_headings=law_system.get_desired_headings_output_port(),
        headings=robot_split.get_output_port(1),
        states=state,
    )
    builder.Connect(desired, plant.get_desired_state_input_port(robot.instance))
    meter = builder.AddSystem(ContactForceMeter(plant, body, [robot.body]))
    builder.Connect(plant.get_contact_results_output_port(), meter.get_input_port())
    diagram = builder.Build()

    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = plant.GetMyMutableContextFromRoot(context)
    # the robot at its place, turned as the loop's approach turns it (desired_headings: the
    # object's velocity at full speed, before any spin, leaning inwards)
    v_full = motion.EvalDerivative(START + RAMP + 0.5, 1).ravel()
    heading = desired_headings(np.array([v_full[:2]]), -np.array([z_B]))[0]
    robot.joints[0].set_translation(plant_context, place_B[0])
    robot.joints[1].set_translation(plant_context, place_B[1])
    robot.yaw_joint.set_angle(plant_context, heading)
    simulator.Initialize()
    wheels_port = linearization.get_wheel_speeds_output_port()

    rows = []
    lin_context = linearization.GetMyContextFromRoot(context)
    meter_context = meter.GetMyContextFromRoot(context)
    law_context = law_system.GetMyContextFromRoot(context)
    times = np.arange(0.0, case.duration + 1e-9, log_period)
    for t in times:
        simulator.AdvanceTo(t)
        x = plant.GetPositions(plant_context, robot.instance)
        v = plant.GetVelocities(plant_context, robot.instance)
        pose = plant.GetPositions(plant_context, instance)
        twist = plant.GetVelocities(plant_context, instance)
        f_W = meter.get_output_port(0).Eval(meter_context)
        w = wheels_port.Eval(lin_context).reshape(1, 2)
        v_cmd, omega_cmd = unicycle(
            w, wheel_radius=robots.wheel_radius, axle_length=robots.axle_length
        )
        rolled = shape.contact(law_system.rolled_angles(law_context), robots.radius).p_BR[0]
        reference = float(t_B @ (rolled - place_B))
        sensed = law_system.sensed_forces(law_context)[0]
        rows.append((t, x, v, pose, twist, f_W, v_cmd[0], omega_cmd[0], reference, sensed))
    return _log(rows, place_B, t_B, z_B, f_d)


def _log(rows, place_B, t_B, z_B, f_d) -> BenchLog:
    t = np.array([r[0] for r in rows])
    x = np.array([r[1] for r in rows])
    v = np.array([r[2] for r in rows])
    pose = np.array([r[3] for r in rows])
    twist = np.array([r[4] for r in rows])
    f_W = np.array([r[5] for r in rows])
    c, s_ = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    R = np.stack([np.stack([c, -s_], axis=1), np.stack([s_, c], axis=1)], axis=1)  # (T, 2, 2)
    rel = x[:, :2] - pose[:, :2]  # the robot centre from the object's origin (W)
    t_W, z_W = R @ t_B, R @ z_B
    place = np.einsum("ij,j->i", np.einsum("tji,tj->ti", R, rel), t_B) - t_B @ place_B
    normal = np.sum(f_W * z_W, axis=1)
    V_p = np.array([contact_velocities(w, r[None])[0] for w, r in zip(twist, rel, strict=True)])
    slip = np.sum((v[:, :2] - V_p) * t_W, axis=1)
    moving = np.hypot(V_p[:, 0], V_p[:, 1]) > 1e-3
    heading = np.where(moving, wrap_angle(x[:, 2] - np.arctan2(V_p[:, 1], V_p[:, 0])), 0.0)
    h = np.stack([np.cos(x[:, 2]), np.sin(x[:, 2])], axis=1)
    return BenchLog(
        t=t,
        place_error=place,
        reference=np.array([r[8] for r in rows]),
        normal_force=normal,
        sensed_force=np.array([r[9] for r in rows]),
        desired_force=f_d,
        slip=slip,
        heading_error=heading,
        v_cmd=np.array([r[6] for r in rows]),
        v_meas=np.sum(h * v[:, :2], axis=1),
        omega_cmd=np.array([r[7] for r in rows]),
        omega_meas=v[:, 2],
    )
