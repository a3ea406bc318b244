"""The one-robot contact bench (SPEC 11.2) and the differential contact laws (SPEC 11.1)."""

import numpy as np
import pytest

from drake_push.model.shapes import Ellipse
from drake_push.scenario import load_scenario, replace
from drake_push.sim.contact_bench import BenchCase, figures, run_bench, spec_cases
from drake_push.systems.differential_drive import linearise
from drake_push.systems.robot_controller import PHASE_PUSH, RobotController

D = 0.01  # the e-puck default control point [m]


def _controller(law, theta=4.2, kv=0.02):
    contacts = Ellipse(0.5, 0.2).contact(np.array([theta]), 0.05)
    c = RobotController(
        contacts,
        period=1 / 128,
        kp=0.5,
        kv=kv,
        max_speed=10.0,
        standoff=0.1,
        headings=True,
        law=law,
        control_point=D,
        friction=0.2,
    )
    return c, contacts


def _at_place(contacts, pose, velocity):
    """A robot at its place on the object at ``pose``, headed along the object's velocity
    at the robot's centre (SPEC 11.1: the heading that keeps its place)."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    R = np.array([[c, -s], [s, c]])
    r = R @ contacts.p_BR[0]
    p = pose[:2] + r
    V_p = velocity[:2] + velocity[2] * np.array([-r[1], r[0]])
    return p, np.arctan2(V_p[1], V_p[0]), V_p


@pytest.mark.parametrize("law", ["at_b", "heading"])
def test_a_robot_headed_along_its_centres_velocity_turns_with_the_object(law):
    """Evaluated at B, the command of a robot at its place with no force to make has
    feedback linearisation turn it at exactly the object's rate and move it at exactly
    the object's velocity at its centre; evaluated at the centre (the shipped law) it
    does not turn at all, the bias of SPEC 11.1."""
    pose, velocity = np.array([0.3, -0.1, 0.4]), np.array([0.02, 0.045, 0.24])
    for name, expect_turn in ((law, velocity[2]), ("centre", 0.0)):
        c, contacts = _controller(name)
        p, phi, V_p = _at_place(contacts, pose, velocity)
        u = c.commands(p, pose, velocity, np.zeros(2), PHASE_PUSH, headings=np.array([phi]))
        v, omega = linearise(u, np.array([phi]), D)
        np.testing.assert_allclose(omega[0], expect_turn, atol=1e-12)
        np.testing.assert_allclose(v[0], np.hypot(*V_p), rtol=1e-12)


def test_the_heading_law_presses_along_the_heading():
    """Law "heading": the pressing part is along the heading, of size
    ``K_VR f_n (cos g + mu |sin g|)`` (``g`` the heading from the inward normal)."""
    pose, velocity = np.zeros(3), np.array([0.03, 0.04, 0.0])
    kv, f_n, mu = 0.02, 0.4, 0.2
    c, contacts = _controller("heading", kv=kv)
    p, phi, V_p = _at_place(contacts, pose, velocity)
    u = c.commands(p, pose, velocity, np.array([0.0, f_n]), PHASE_PUSH, headings=np.array([phi]))
    h = np.array([np.cos(phi), np.sin(phi)])
    g = np.arccos(h @ contacts.z[0])
    press = u[0] - V_p  # no turn: V(B) = V(p)
    np.testing.assert_allclose(press, kv * f_n * (np.cos(g) + mu * abs(np.sin(g))) * h, atol=1e-12)


@pytest.fixture(scope="module")
def epuck():
    return load_scenario("paper_bspline_3_differential")


@pytest.mark.slow
def test_a_normal_push_holds_its_place_and_force(epuck):
    """The rig on the pure normal push, the shipped law: SPEC 11.2's marks hold, and the
    soft wheel servo's closed form: jammed at the object's speed, the robot is commanded
    that plus the pressing speed ``f_d / k_d`` and presses with ``f_d``."""
    case = BenchCase("normal", duration=8.0)
    log = run_bench(epuck, case)
    f = figures(log)
    assert f.passes(), f
    kd = epuck.plant.robot_damping
    f_d = log.desired_force
    # jammed at the object's speed: v_cmd = 5 cm/s + f_d / k_d, measured 5 cm/s
    late = log.t > 4.0
    np.testing.assert_allclose(log.v_meas[late], case.speed, rtol=0.02)
    np.testing.assert_allclose(log.v_cmd[late], case.speed + f_d / kd, rtol=0.02)
    np.testing.assert_allclose(log.normal_force[late], f_d, rtol=0.05)


@pytest.mark.slow
def test_stiff_wheels_are_a_velocity_source_and_the_heading_law_holds_30_degrees(epuck):
    """With k_d = 500 N s/m the measured (v, omega) are within 5 % of the commanded ones
    in contact, and law "heading" keeps the marks on the 30-degree translation (the
    bench's table: the shipped law ends 8.6 mm off its place there)."""
    stiff = replace(epuck, plant={"robot_damping": 500.0})
    case = next(c for c in spec_cases() if c.name == "translate 30 deg")
    f = figures(run_bench(stiff, case, law="heading"))
    assert f.v_error < 0.05 and f.omega_error < 0.05, f
    assert f.passes(), f
