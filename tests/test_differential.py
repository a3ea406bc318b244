"""Differential-drive robots (issue 10): feedback linearisation, wheel saturation, the
no-slip wheels in the plant, the wheel drive's anchors and the scenario fields."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from drake_push.errors import ConfigError
from drake_push.model.dynamics import wrap_angle
from drake_push.scenario import load_scenario, max_wheel_speed, replace
from drake_push.sim.plant import add_pushing_plant, differential_servo_gains, set_initial_state
from drake_push.sim.wheels import WheelDrive, project_anchors
from drake_push.systems.differential_drive import (
    TURN_GAIN,
    FeedbackLinearization,
    linearise,
    point_velocity,
    saturate_wheels,
    unicycle,
    wheel_speeds,
)

R_W, AXLE = 0.0205, 0.053


def test_linearise_inverts_the_point_kinematics(rng):
    u, phi = rng.normal(size=(5, 2)), rng.uniform(-np.pi, np.pi, 5)
    v, omega = linearise(u, phi, 0.03)
    np.testing.assert_allclose(point_velocity(v, omega, phi, 0.03), u, atol=1e-12)
    # the closed form of SPEC 11: [v; omega] = [[c, s], [-s / d, c / d]] u
    c, s = np.cos(phi[0]), np.sin(phi[0])
    np.testing.assert_allclose(
        [v[0], omega[0]], np.array([[c, s], [-s / 0.03, c / 0.03]]) @ u[0], atol=1e-12
    )


def test_wheel_speeds_and_unicycle_are_inverse(rng):
    v, omega = rng.normal(size=4), rng.normal(size=4)
    w = wheel_speeds(v, omega, wheel_radius=R_W, axle_length=AXLE)
    np.testing.assert_allclose(w[:, 0], (v - omega * AXLE / 2) / R_W)  # left
    np.testing.assert_allclose(w[:, 1], (v + omega * AXLE / 2) / R_W)  # right
    v2, omega2 = unicycle(w, wheel_radius=R_W, axle_length=AXLE)
    np.testing.assert_allclose(v2, v)
    np.testing.assert_allclose(omega2, omega)


def _integrate_unicycle(u_of_t, d, *, T=4.0, steps=40000, phi0=0.4):
    """RK4 of the kinematic unicycle driven by the feedback linearisation of u(t);
    returns the point P = c + d h at T and the integral of u."""
    x = np.array([0.0, 0.0, phi0])

    def f(t, x):
        v, omega = linearise(u_of_t(t)[None, :], np.array([x[2]]), d)
        return np.array([v[0] * np.cos(x[2]), v[0] * np.sin(x[2]), omega[0]])

    dt = T / steps
    P0 = x[:2] + d * np.array([np.cos(phi0), np.sin(phi0)])
    integral = np.zeros(2)
    for k in range(steps):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        integral += dt / 6 * (u_of_t(t) + 4 * u_of_t(t + dt / 2) + u_of_t(t + dt))
    P = x[:2] + d * np.array([np.cos(x[2]), np.sin(x[2])])
    return P - P0, integral


@pytest.mark.parametrize(
    "u_of_t",
    [
        lambda t: np.array([0.05, -0.02]),
        lambda t: np.array([0.04 * np.cos(1.3 * t), 0.03 * np.sin(0.7 * t) + 0.01]),
    ],
)
def test_the_linearised_point_of_a_kinematic_unicycle_follows_u_exactly(u_of_t):
    moved, integral = _integrate_unicycle(u_of_t, 0.025)
    np.testing.assert_allclose(moved, integral, atol=1e-9)


def test_wheel_saturation_keeps_the_direction_of_motion(rng):
    d = 0.025
    u = rng.normal(scale=0.2, size=(50, 2))
    phi = rng.uniform(-np.pi, np.pi, 50)
    v, omega = linearise(u, phi, d)
    w = wheel_speeds(v, omega, wheel_radius=R_W, axle_length=AXLE)
    limit = 6.0
    w_sat = saturate_wheels(w, limit)
    assert np.all(np.abs(w_sat) <= limit + 1e-12)
    clipped = np.max(np.abs(w), axis=1) > limit
    assert clipped.any() and (~clipped).any()
    np.testing.assert_array_equal(w_sat[~clipped], w[~clipped])  # unsaturated: unchanged
    v2, omega2 = unicycle(w_sat, wheel_radius=R_W, axle_length=AXLE)
    P = point_velocity(v2, omega2, phi, d)
    cross = P[:, 0] * u[:, 1] - P[:, 1] * u[:, 0]
    np.testing.assert_allclose(cross, 0.0, atol=1e-12)  # parallel to u ...
    assert np.all(np.sum(P * u, axis=1) > 0)  # ... and the same way
    # a per-wheel clip instead would turn the motion: the test can tell the difference
    v3, omega3 = unicycle(np.clip(w, -limit, limit), wheel_radius=R_W, axle_length=AXLE)
    P3 = point_velocity(v3, omega3, phi, d)
    assert np.max(np.abs(P3[:, 0] * u[:, 1] - P3[:, 1] * u[:, 0])) > 1e-4


def _fl_system(n=2, d=0.025, limit=100.0):
    system = FeedbackLinearization(
        n, control_point=d, wheel_radius=R_W, axle_length=AXLE, max_wheel_speed=limit
    )
    return system, system.CreateDefaultContext()


def test_feedback_linearization_system_outputs_the_wheel_speeds(rng):
    system, context = _fl_system()
    u, phi = rng.normal(scale=0.05, size=(2, 2)), rng.uniform(-3, 3, 2)
    system.get_velocity_commands_input_port().FixValue(context, u.ravel())
    system.get_robot_headings_input_port().FixValue(context, phi)
    system.get_desired_headings_input_port().FixValue(context, [np.nan, np.nan])
    out = system.get_wheel_speeds_output_port().Eval(context).reshape(2, 2)
    v, omega = linearise(u, phi, 0.025)
    np.testing.assert_allclose(out, wheel_speeds(v, omega, wheel_radius=R_W, axle_length=AXLE))


def test_a_finite_desired_heading_turns_the_robot_on_the_spot():
    system, context = _fl_system()
    system.get_velocity_commands_input_port().FixValue(context, [0.01, 0.0, 0.01, 0.0])
    system.get_robot_headings_input_port().FixValue(context, [0.0, 3.0])
    system.get_desired_headings_input_port().FixValue(context, [0.5, np.nan])
    out = system.get_wheel_speeds_output_port().Eval(context).reshape(2, 2)
    v, omega = unicycle(out, wheel_radius=R_W, axle_length=AXLE)
    assert v[0] == pytest.approx(0.0, abs=1e-15)  # no forward motion: the centre stays
    assert omega[0] == pytest.approx(TURN_GAIN * 0.5)
    v1, omega1 = linearise(np.array([[0.01, 0.0]]), np.array([3.0]), 0.025)
    assert (v[1], omega[1]) == pytest.approx((v1[0], omega1[0]))  # NaN: plain linearisation
    # wrapping: from 3 rad to -3 rad is a turn of 2 pi - 6 rad the short way round
    system.get_robot_headings_input_port().FixValue(context, [3.0, 0.0])
    system.get_desired_headings_input_port().FixValue(context, [-3.0, np.nan])
    out = system.get_wheel_speeds_output_port().Eval(context).reshape(2, 2)
    _, omega = unicycle(out, wheel_radius=R_W, axle_length=AXLE)
    assert omega[0] == pytest.approx(TURN_GAIN * wrap_angle(-6.0))


def test_project_anchors_keeps_the_sideways_offset():
    heading = np.array([0.3])
    h, h_perp = np.array([np.cos(0.3), np.sin(0.3)]), np.array([-np.sin(0.3), np.cos(0.3)])
    p = np.array([[1.0, 2.0]])
    anchor = p + 0.7 * h + 0.002 * h_perp  # ahead and 2 mm to the side
    a = project_anchors(anchor, p, heading)
    np.testing.assert_allclose(a, p + 0.002 * h_perp, atol=1e-12)
    np.testing.assert_allclose(project_anchors([np.nan, np.nan], p, heading), p)


def _differential(scenario="paper_bspline_3", **robots):
    s = load_scenario(scenario)
    return replace(s, robots={"drive": "differential", **robots})


class _OneRobot:
    """One differential robot in the plant, its wheels at a constant speed, an external
    force on its body."""

    def __init__(self, wheel, heading, force_W):
        s = replace(
            load_scenario("paper_bspline_3"),
            robots={"drive": "differential", "count": 1},
            baseline_theta=[4.7],
            paper_theta=[4.7],
        )
        builder = DiagramBuilder()
        h = add_pushing_plant(builder, s)
        self.plant, self.h, self.s = h.plant, h, s
        drive = builder.AddSystem(
            WheelDrive(1, time_step=s.plant.time_step, wheel_radius=R_W, axle_length=AXLE)
        )
        source = builder.AddSystem(ConstantVectorSource([wheel, wheel]))
        builder.Connect(source.get_output_port(), drive.get_wheel_speeds_input_port())
        instance = h.robot_instances[0]
        builder.Connect(
            self.plant.get_state_output_port(instance), drive.get_robot_states_input_port()
        )
        builder.Connect(
            drive.get_desired_states_output_port(),
            self.plant.get_desired_state_input_port(instance),
        )
        self.simulator = Simulator(builder.Build())
        self.pc = self.plant.GetMyMutableContextFromRoot(self.simulator.get_mutable_context())
        set_initial_state(self.plant, self.pc, h, [5.0, 5.0, 0.0], [[0.0, 0.0]], [heading])
        push = ExternallyAppliedSpatialForce()
        push.body_index = h.robot_bodies[0].index()
        push.p_BoBq_B = np.zeros(3)
        push.F_Bq_W = SpatialForce(np.zeros(3), np.asarray(force_W, dtype=float))
        self.plant.get_applied_spatial_force_input_port().FixValue(
            self.pc, AbstractValue.Make([push])
        )
        self.simulator.Initialize()

    def state(self, t):
        self.simulator.AdvanceTo(t)
        instance = self.h.robot_instances[0]
        return self.plant.GetPositions(self.pc, instance), self.plant.GetVelocities(
            self.pc, instance
        )


@pytest.mark.parametrize("forward_speed", [0.0, 0.05])
def test_the_wheels_do_not_slip_sideways_under_a_1_newton_side_push(forward_speed):
    phi = 0.3
    h, h_perp = np.array([np.cos(phi), np.sin(phi)]), np.array([-np.sin(phi), np.cos(phi)])
    rig = _OneRobot(forward_speed / R_W, phi, [*h_perp, 0.0])
    q1, _ = rig.state(0.2)
    lateral = []
    for t in np.arange(0.25, 2.0, 0.25):
        q, v = rig.state(t)
        lateral.append(abs(v[:2] @ h_perp))
        assert q[2] == pytest.approx(phi, abs=1e-9)  # no turn
    q2, v2 = rig.state(2.0)
    assert max(lateral) < 1e-3  # slip speed < 1 mm/s after 0.2 s
    assert abs((q2[:2] - q1[:2]) @ h_perp) / 1.8 < 1e-4  # mean slip 0.2..2 s < 0.1 mm/s
    # the push deflects the tyres by about 1 / stiffness, then holds: no drift
    k_lat = rig.s.plant.wheel_lateral_stiffness
    assert abs(q2[:2] @ h_perp) == pytest.approx(1.0 / k_lat, rel=0.02)
    assert v2[:2] @ h == pytest.approx(forward_speed, abs=1e-6)  # rolls on at its speed


def test_the_wheel_motors_are_velocity_servos_of_gain_robot_damping_along_the_heading():
    phi = -0.7
    h = np.array([np.cos(phi), np.sin(phi)])
    rig = _OneRobot(0.06 / R_W, phi, [*(-0.5 * h), 0.0])  # 0.5 N against the motion
    _, v = rig.state(1.0)
    k_d = rig.s.plant.robot_damping
    assert v[:2] @ h == pytest.approx(0.06 - 0.5 / k_d, abs=1e-6)  # v_d - f / k_d


def test_differential_servo_gains_split_the_damping():
    s = _differential()
    (kp, kd), _, (kp_yaw, kd_yaw) = differential_servo_gains(s)
    assert kp == s.plant.wheel_lateral_stiffness
    assert kd + kp * s.plant.time_step == pytest.approx(s.plant.robot_damping)
    k_turn = s.plant.wheel_turn_damping  # the wheels' turning servo (500 N s/m, the default)
    assert (kp_yaw, kd_yaw) == (0.0, pytest.approx(k_turn * AXLE**2 / 4))
    same = replace(s, plant={"wheel_turn_damping": 0.0})  # 0: the drive servo's gain
    assert differential_servo_gains(same)[2][1] == pytest.approx(
        s.plant.robot_damping * AXLE**2 / 4
    )


def test_top_wheel_speed_gives_the_top_speed():
    s = _differential()
    assert max_wheel_speed(s) * s.robots.wheel_radius == pytest.approx(0.13)
    assert max_wheel_speed(_differential(max_wheel_speed=5.0)) == 5.0


@pytest.mark.parametrize(
    ("robots", "plant", "field"),
    [
        ({"drive": "tracked"}, {}, "robots.drive"),
        ({"drive": "differential", "control_point": 0.0}, {}, "robots.control_point"),
        ({"drive": "differential", "control_point": 0.06}, {}, "robots.control_point"),
        ({"drive": "differential", "wheel_radius": -1.0}, {}, "robots.wheel_radius"),
        ({"drive": "differential"}, {"wheel_lateral_stiffness": 7000.0}, "wheel_lateral_stiffness"),
    ],
)
def test_bad_differential_fields_are_named(robots, plant, field):
    with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
        replace(load_scenario("paper_bspline_3"), robots=robots, plant=plant)


@pytest.mark.slow
def test_differential_robots_approach_turn_and_start_the_task():
    """Closed loop, approach phase: the robots drive in, turn on the spot to the way their
    contacts will move, and only then does the task clock start; the wheels stay within
    their top speed throughout."""
    from drake_push.model.shapes import Ellipse
    from drake_push.simulate import PushingSimulation
    from drake_push.systems.robot_controller import start_headings

    s = _differential()
    sim = PushingSimulation(s, s.paper_theta)
    while not np.isfinite(sim.task_start_time()) and sim.time < 30.0:
        sim.advance_to(sim.time + 0.5)
    start = sim.task_start_time()
    assert np.isfinite(start)
    sim.advance_to(start + 2.0)
    logs = sim.logs()
    at_start = np.searchsorted(logs["time"], start)
    contacts = Ellipse(0.5, 0.2).contact(np.asarray(s.paper_theta), 0.05)
    v0 = sim.built.task.velocity_at(0.0)
    want = start_headings(
        logs["estimated_pose"][at_start], contacts.p_BR, contacts.n, v0, twist=True
    )
    heading_error = wrap_angle(logs["robot_headings"][at_start] - want)
    assert np.all(np.abs(heading_error) < 0.1 + 0.05)  # logged up to 1/32 s later
    assert np.max(np.abs(logs["wheel_speeds"])) <= max_wheel_speed(s) + 1e-9
    misaligned = wrap_angle(want - logs["robot_headings"][0])
    assert np.max(np.abs(misaligned)) > 0.25  # facing the object, robot 2 had to turn


def test_differential_robots_in_contact_drop_the_tangential_position_term():
    """A differential robot 3 mm along the object from its place (within the 1 cm ray
    gate) gets no tangential correction; a holonomic one gets K_PR times the lag."""
    from drake_push.model.shapes import Ellipse
    from drake_push.systems.robot_controller import PHASE_PUSH, RobotController

    contacts = Ellipse(0.5, 0.2).contact(np.array([4.7]), 0.05)
    kw = dict(period=1 / 128, kp=0.5, kv=0.02, max_speed=0.13, standoff=0.15)
    pose = np.zeros(3)
    place = contacts.p_BR[0]
    t = np.array([-contacts.n[0][1], contacts.n[0][0]])  # tangent (W = B here)
    n = contacts.n[0]
    positions = place + 0.003 * t + 0.002 * n  # 3 mm along, 2 mm out
    velocity, forces = np.zeros(3), np.zeros(2)
    args = (positions, pose, velocity, forces, PHASE_PUSH)
    holonomic = RobotController(contacts, **kw).commands(*args)[0]
    differential = RobotController(contacts, headings=True, **kw).commands(*args)[0]
    assert holonomic @ t == pytest.approx(-0.5 * 0.003)
    assert differential @ t == pytest.approx(0.0, abs=1e-15)
    assert differential @ n == pytest.approx(-0.5 * 0.002)  # the normal part is kept
    assert holonomic @ n == pytest.approx(-0.5 * 0.002)
    # off the ray (beyond the 1 cm gate) both run the approach funnel, tangent included
    far = (place + 0.03 * t, pose, velocity, forces, PHASE_PUSH)
    np.testing.assert_allclose(
        RobotController(contacts, headings=True, **kw).commands(*far),
        RobotController(contacts, **kw).commands(*far),
    )
