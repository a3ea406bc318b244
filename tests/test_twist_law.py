"""Law "twist", the differential robots' contact law (systems/robot_controller.py)."""

import numpy as np
import pytest

from drake_push.model.polygon import Polygon
from drake_push.model.shapes import Ellipse
from drake_push.systems.differential_drive import linearise
from drake_push.systems.law_kernels import shared_slide
from drake_push.systems.robot_controller import (
    PHASE_PUSH,
    RAY_GATE,
    STILL_CONTACT_SPEED,
    TWIST_FADE_SPEED,
    TWIST_FOLLOW_ANGLE,
    TWIST_HEADING_GAIN,
    TWIST_SLIDE_MAX,
    bound_by_robots,
    commanded_twist,
    desired_headings,
    heading_servo,
    motion_angles,
    place_directions,
    roll_update,
)

from .conftest import differential_controller

D = 0.01  # the e-puck default control point [m]


def _controller(theta, kv=0.02, places="shared"):
    return differential_controller("twist", theta, kv=kv, control_point=D, places=places)


def _unit(angle):
    return np.array([np.cos(angle), np.sin(angle)])


def test_the_commanded_twist_is_the_tasks_plus_the_wrapped_pose_error():
    gains = np.array([0.8, 0.8, 1.5])
    v_d = np.array([0.02, -0.01, 0.1])
    x_d = np.array([0.3, 0.2, np.pi - 0.1])
    x_o = np.array([0.25, 0.22, -np.pi + 0.1])  # 0.2 rad behind across the cut
    V = commanded_twist(v_d, x_d, x_o, gains)
    np.testing.assert_allclose(V, v_d + gains * np.array([0.05, -0.02, -0.2]), atol=1e-12)


@pytest.mark.parametrize("backwards", [False, True])
def test_the_heading_servo_turns_towards_the_places_motion_the_nearer_way(backwards):
    """Feedback linearisation of the servo's command gives back v = h . v_c and
    omega = omega_o + TWIST_HEADING_GAIN delta, delta the angle from h to v_c (or to -v_c
    where the robot drives backwards: the turn is the short one)."""
    psi, error, omega_o = 0.7, 0.05, 0.2  # v_c's direction, the heading's lag [rad]
    v_c = 0.04 * _unit(psi)[None]
    phi = psi - error + (np.pi if backwards else 0.0)
    u = heading_servo(_unit(phi)[None], v_c, omega_o, D)
    v, omega = linearise(u, np.array([phi]), D)
    np.testing.assert_allclose(v[0], (-1.0 if backwards else 1.0) * 0.04 * np.cos(error))
    np.testing.assert_allclose(omega[0], omega_o + TWIST_HEADING_GAIN * error, rtol=1e-12)


def test_the_start_heading_is_the_one_the_heading_servo_holds():
    """Law "twist"'s start heading (desired_headings(twist=True)): along the contact's
    velocity, or against it where that leaves the object (the robot then drives
    backwards), the inward normal where the contact stands still; the servo neither
    turns a robot so headed nor changes its speed from h . v_c. The earlier laws' lean
    is not that heading: the servo would turn it at the start."""
    n_W = np.array([_unit(-0.5), _unit(1.0), _unit(2.0)])  # outward normals
    z = -n_W
    v = np.array(
        [
            0.04 * _unit(-0.5 + np.pi + 1.1),  # 1.1 rad (63 deg) from the inward normal
            0.03 * _unit(1.0 + 0.3),  # leaving the object: 107 deg from the inward normal
            0.5 * STILL_CONTACT_SPEED * _unit(0.0),  # standing still
        ]
    )
    phi = desired_headings(v, n_W, twist=True)
    h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    np.testing.assert_allclose(h[0], v[0] / 0.04, atol=1e-12)
    np.testing.assert_allclose(h[1], -v[1] / 0.03, atol=1e-12)  # backwards
    np.testing.assert_allclose(h[2], z[2], atol=1e-12)
    assert np.all(np.sum(h * z, axis=1) > 0)  # every robot faces the object
    u = heading_servo(h[:2], v[:2], 0.0, D)
    speed, omega = linearise(u, phi[:2], D)
    np.testing.assert_allclose(omega, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.abs(speed), [0.04, 0.03], rtol=1e-12)
    lean = desired_headings(v[:1], n_W[:1])  # the earlier laws': leaning inwards
    u = heading_servo(_unit(lean[0])[None], v[:1], 0.0, D)
    _, omega = linearise(u, lean, D)
    assert abs(omega[0]) > 1.0  # the servo would turn it, 1 rad/s and more


def test_the_heading_servo_fades_below_its_speed():
    """A slow place turns the heading in proportion to its speed (no turning towards the
    direction of a standing place)."""
    speed = 0.25 * TWIST_FADE_SPEED
    u = heading_servo(_unit(0.0)[None], speed * _unit(0.1)[None], 0.0, D)
    _, omega = linearise(u, np.array([0.0]), D)
    np.testing.assert_allclose(omega[0], 0.25 * TWIST_HEADING_GAIN * 0.1, rtol=1e-12)


def test_a_robot_at_its_place_moves_and_turns_with_the_object():
    """A robot at its place headed along its place's velocity, with no force to make, is
    commanded exactly that velocity and the object's turn rate."""
    pose, velocity = np.array([0.3, -0.1, 0.4]), np.array([0.02, 0.045, 0.24])
    c, contacts = _controller([4.2])
    R = np.array([[np.cos(pose[2]), -np.sin(pose[2])], [np.sin(pose[2]), np.cos(pose[2])]])
    r = R @ contacts.p_BR[0]
    V_p = velocity[:2] + velocity[2] * np.array([-r[1], r[0]])
    phi = np.arctan2(V_p[1], V_p[0])
    u = c.commands(pose[:2] + r, pose, velocity, np.zeros(2), PHASE_PUSH, headings=np.array([phi]))
    v, omega = linearise(u, np.array([phi]), D)
    np.testing.assert_allclose(omega[0], velocity[2], atol=1e-12)
    np.testing.assert_allclose(v[0], np.hypot(*V_p), rtol=1e-12)


def test_the_motors_make_the_allocated_forces_part_along_the_heading():
    """Pressing changes only the forward speed, by K_VR times the allocated force's
    component along the heading (the tyres take the rest)."""
    kv, f = 0.02, np.array([0.05, 0.4])  # [f_t, f_n] in the contact frame [N]
    c, contacts = _controller([4.2], kv=kv)
    pose, velocity = np.zeros(3), np.zeros(3)
    p = contacts.p_BR[0]
    phi = np.arctan2(contacts.z[0, 1], contacts.z[0, 0]) + 0.3  # 17 deg off the normal
    h = _unit(phi)
    f_W = f[0] * contacts.t[0] + f[1] * contacts.z[0]
    u = c.commands(p[None], pose, velocity, f, PHASE_PUSH, headings=np.array([phi]))
    np.testing.assert_allclose(u[0], kv * (f_W @ h) * h, atol=1e-12)


def test_a_place_follows_its_robot_along_the_object():
    """A robot the object has slid 3 cm along (on the robot centres' curve) is at its
    place: standing, with no force to make, it is commanded nothing, whichever way its
    neighbours slid. Pressing, it presses along the normal where it is, not at the plan's
    place. Slid further than TWIST_SLIDE_MAX, its place stops there: it is off its ray,
    and the funnel takes it back out along the ray, towards the plan's place."""
    theta = np.array([5.0, 4.6, 4.2])
    c, contacts = _controller(theta, places="follow")
    shape = Ellipse(0.5, 0.2)
    pose, velocity, f0 = np.zeros(3), np.zeros(3), np.zeros(6)
    speed = np.linalg.norm(contacts.dp_BR, axis=1)  # [m/rad] along the centres' curve

    def slid(arc):
        return shape.contact(theta + np.asarray(arc) / speed, 0.05)

    for arc in ([0.03, 0.03, 0.03], [0.03, -0.02, 0.0]):
        g = slid(arc)
        heads = np.arctan2(g.z[:, 1], g.z[:, 0])
        u = c.commands(g.p_BR, pose, velocity, f0, PHASE_PUSH, headings=heads)
        np.testing.assert_allclose(u, 0.0, atol=1e-9)
    g = slid([0.03, 0.0, 0.0])
    out = g.p_BR + 0.003 * g.n  # robot 0 is also 3 mm outside the object, turned 0.5 rad
    heads = np.arctan2(g.z[:, 1], g.z[:, 0]) + np.array([0.5, 0.0, 0.0])
    f = np.array([0.0, 0.4, 0.0, 0.0, 0.0, 0.0])  # and has 0.4 N to make
    u = c.commands(out, pose, velocity, f, PHASE_PUSH, headings=heads)
    # it closes the gap along its normal where it is (the plan's is 0.025 rad away)
    np.testing.assert_allclose(u[0, 0] * g.z[0, 1] - u[0, 1] * g.z[0, 0], 0.0, atol=1e-9)
    assert u[0] @ g.z[0] > 0 and abs(contacts.z[0] @ g.t[0]) > 0.02
    far = slid([TWIST_SLIDE_MAX + 1.5 * RAY_GATE, 0.0, 0.0])
    u = c.commands(far.p_BR, pose, velocity, f0, PHASE_PUSH, headings=heads)
    np.testing.assert_allclose(u[1:], 0.0, atol=1e-9)
    stop = slid([TWIST_SLIDE_MAX, 0.0, 0.0])
    assert u[0] @ stop.n[0] > 0  # out along its normal ...
    assert u[0] @ stop.t[0] < 0  # ... and back towards its ray


def test_motion_angles_against_closed_forms():
    """gamma* of a translation along the inward normal is 0, along the tangent 90 deg;
    a spin about the object's origin moves a point at p along J p."""
    shape = Ellipse(0.5, 0.2)
    g = shape.contact(np.array([0.3, 2.0, 4.4]), 0.05)
    R = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    for i in range(3):
        for direction, want in ((g.z[i], 0.0), (g.t[i], np.pi / 2), (-g.t[i], np.pi / 2)):
            v = np.r_[R @ direction * 0.04, 0.0]
            got = motion_angles(v, R, g.p_BR[i : i + 1], g.t[i : i + 1], g.z[i : i + 1])
            np.testing.assert_allclose(got, want, atol=1e-12)
    p = g.p_BR
    spin = np.stack([-p[:, 1], p[:, 0]], axis=1)  # J p, in B
    want = np.abs(np.arctan2(np.sum(spin * g.t, 1), np.sum(spin * g.z, 1)))
    np.testing.assert_allclose(motion_angles([0, 0, 0.3], R, p, g.t, g.z), want, atol=1e-12)


def test_a_place_does_not_follow_into_a_steeper_motion():
    """The object translating at 69 deg from robot 0's normal (past TWIST_FOLLOW_ANGLE):
    robot 0 slid 3 cm towards where its place moves still further from the normal keeps
    the plan's place (it is off its ray: the funnel takes it back); slid 3 cm the other
    way (less steep), or with the object standing, its place follows it (it is at its
    contact)."""
    theta = np.array([4.0])
    c, contacts = _controller(theta, places="follow")
    shape = Ellipse(0.5, 0.2)
    speed = np.linalg.norm(contacts.dp_BR[0])
    a = 1.2
    v = np.r_[0.04 * (np.cos(a) * contacts.z[0] + np.sin(a) * contacts.t[0]), 0.0]
    seen = set()
    for arc in (0.03, -0.03):
        g = shape.contact(theta + arc / speed, 0.05)
        angle = motion_angles(v, np.eye(2), g.p_BR, g.t, g.z)[0]
        steep = angle > TWIST_FOLLOW_ANGLE and angle > a
        seen.add(bool(steep))
        near = c._geometry(g.p_BR, np.zeros(3), True, v).near[0]
        assert near != steep
        assert c._geometry(g.p_BR, np.zeros(3), True, np.zeros(3)).near[0]
    assert seen == {True, False}  # the case covers both sides


def test_the_shared_slide_is_the_part_every_robot_has():
    np.testing.assert_allclose(shared_slide([-0.012, -0.004, -0.02], 0.03), -0.004)
    np.testing.assert_allclose(shared_slide([0.05, 0.04], 0.03), 0.03)  # within the limit
    assert shared_slide([0.01, -0.002, 0.01], 0.03) == 0.0  # not the same way round
    assert shared_slide([0.01], 0.03) == 0.0  # one robot: its own


def test_a_shared_slide_keeps_the_team_at_its_contacts():
    """Three robots slid 15 mm the same way along the object are at their (slid) places:
    standing, with no force to make, they are commanded nothing. One robot slid that far
    alone is off its ray, and the funnel takes it back out and round to it."""
    theta = np.array([5.0, 4.6, 4.2])
    c, contacts = _controller(theta)
    pose, velocity, f = np.zeros(3), np.zeros(3), np.zeros(6)
    slide = 1.5 * RAY_GATE
    headings = np.arctan2(contacts.z[:, 1], contacts.z[:, 0])

    def commands(shift):
        p = contacts.p_BR + shift[:, None] * contacts.t
        return c.commands(p, pose, velocity, f, PHASE_PUSH, headings=headings)

    np.testing.assert_allclose(commands(np.full(3, slide)), 0.0, atol=1e-12)
    alone = commands(np.array([slide, 0.0, 0.0]))
    np.testing.assert_allclose(alone[1:], 0.0, atol=1e-12)
    assert alone[0] @ contacts.n[0] > 0  # out along its normal ...
    assert alone[0] @ contacts.t[0] < 0  # ... and back towards its ray


def _roll(shape, theta0, headings):
    """Rolls places from ``theta0`` while their robots turn through ``headings`` (the
    object's frame) [rad], one row per tick; returns the angles."""
    angles, previous = np.asarray(theta0, dtype=float), np.full(len(theta0), np.nan)
    for psi in headings:
        angles, previous = roll_update(
            angles, previous, np.broadcast_to(psi, angles.shape), shape, 0.05
        )
    return angles


def _gamma(shape, theta, heading):
    """The angle (CCW) of ``heading`` (B) [rad] from the inward normal at ``theta``."""
    g = shape.contact(np.asarray(theta, dtype=float), 0.05)
    h = _unit(heading)
    return np.arctan2(-(g.t @ h), g.z @ h)


def test_a_rolling_place_keeps_s_minus_r_gamma_on_a_circle():
    """SPEC 11.1: robots turning by 0.8 rad on a circle of radius R roll their places by
    ``r dpsi / (R + r)`` in angle, ``ds = r dpsi / (1 + kappa r)`` along the boundary,
    and ``s - r gamma`` stays what it was (gamma measured at the rolled place); turning
    back, they roll back."""
    R0, r = 0.3, 0.05
    circle = Ellipse(R0, R0)
    turns = np.linspace(0.2, 1.0, 801)
    theta0 = np.array([np.pi + 0.2, np.pi + 0.7, np.pi - 0.3])
    rolled = _roll(circle, theta0, turns)
    np.testing.assert_allclose(rolled - theta0, r * 0.8 / (R0 + r), atol=1e-9)
    s_minus_r_gamma = [
        R0 * th - r * _gamma(circle, th, a) for th, a in ((theta0, 0.2), (rolled, 1.0))
    ]
    np.testing.assert_allclose(s_minus_r_gamma[1], s_minus_r_gamma[0], atol=1e-9)
    back = _roll(circle, rolled, turns[::-1])
    np.testing.assert_allclose(back, theta0, atol=1e-9)


def test_a_rolling_place_keeps_s_minus_r_gamma_on_an_ellipse_and_pivots_at_a_corner():
    """On the paper's ellipse (curvature varying along the way) ``s - r gamma`` holds to
    the step's order, ``s`` the arc length along the boundary; at a square's sharp
    corner the robot pivots about the vertex: its angle from the normal stays, the
    normal turning with the robot."""
    shape = Ellipse(0.5, 0.2)
    theta0 = np.array([4.0, 4.6])
    turns = np.linspace(0.3, 0.9, 4001)
    rolled = _roll(shape, theta0, turns)
    for i in range(2):
        grid = np.linspace(theta0[i], rolled[i], 2001)
        ds = np.linalg.norm(np.diff(shape.contact(grid, 0.05).p_BC, axis=0), axis=1).sum()
        dgamma = _gamma(shape, rolled[i : i + 1], 0.9) - _gamma(shape, theta0[i : i + 1], 0.3)
        assert ds > 0.01
        np.testing.assert_allclose(ds, 0.05 * dgamma[0], rtol=1e-3)
    square = Polygon([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    corner = np.array([np.pi + np.pi / 4])  # the ray through the vertex (-0.1, -0.1)
    g0 = square.contact(corner, 0.05)
    start = np.arctan2(g0.z[0, 1], g0.z[0, 0])  # headed along its inward normal
    pivoted = _roll(square, corner, np.linspace(start, start + 0.3, 301))
    g1 = square.contact(pivoted, 0.05)
    np.testing.assert_allclose(g1.p_BC, g0.p_BC, atol=1e-12)  # still at the vertex
    np.testing.assert_allclose(_gamma(square, pivoted, start + 0.3), 0.0, atol=1e-4)


def test_a_place_rolls_neither_without_a_direction_nor_when_the_motion_reverses():
    """No roll on the first tick or where the direction is NaN; a reversal (a robot that
    drives backwards) is no turn; a turn across the angles' cut is the short one."""
    shape = Ellipse(0.5, 0.2)
    theta = np.array([4.2, 4.6])
    nan = np.full(2, np.nan)
    angles, rolled = roll_update(theta, nan, [0.3, 0.1], shape, 0.05)
    np.testing.assert_array_equal(angles, theta)
    np.testing.assert_array_equal(rolled, [0.3, 0.1])
    angles, rolled = roll_update(theta, [0.3, 0.1], nan, shape, 0.05)
    np.testing.assert_array_equal(angles, theta)
    np.testing.assert_array_equal(rolled, [0.3, 0.1])
    back = _roll(shape, theta, [0.3, 0.3 + np.pi, 0.3, 0.3 - np.pi])
    np.testing.assert_allclose(back, theta, atol=1e-12)
    across, _ = roll_update(theta, [np.pi - 0.01] * 2, [-np.pi + 0.01] * 2, shape, 0.05)
    speed = np.linalg.norm(shape.contact(theta, 0.05).dp_BR, axis=1)
    np.testing.assert_allclose(across - theta, 0.05 * 0.02 / speed, atol=1e-12)


def test_a_place_rolls_at_most_max_turn_per_tick_and_catches_up_later():
    """A 0.5 rad turn in one tick with max_turn 0.1 rad rolls 0.1 rad of it per tick, the
    same total after five ticks as without the limit."""
    shape = Ellipse(0.5, 0.2)
    theta = np.array([4.2])
    free, _ = roll_update(theta, [0.0], [0.5], shape, 0.05)
    angles, previous = theta, np.array([0.0])
    for k in range(5):
        angles, previous = roll_update(angles, previous, [0.5], shape, 0.05, max_turn=0.1)
        np.testing.assert_allclose(previous, 0.1 * (k + 1), atol=1e-12)
    np.testing.assert_allclose(angles, free, rtol=1e-3)  # the same roll (Euler steps apart)
    assert angles[0] > theta[0]


def test_a_rolled_place_rolls_no_further_than_its_robot():
    """``bound_by_robots``: a roll that stays between the plan's place and the robot's
    (plus the bound) is kept, and so is a roll back towards the plan's; one past the robot
    stops ``bound`` of arc length beyond it (to first order in the curve's speed: 1 %,
    the arc measured on the ellipse's centre curve by quadrature), on either side; a place
    already further out than that is not pulled back (nor rolled further)."""
    shape, r, bound = Ellipse(0.5, 0.2), 0.05, 0.002
    plan = np.array([4.2, 4.2, 4.2, 4.2, 1.0, 2.0])
    measured = np.array([4.25, 4.25, 4.15, 4.2, 1.0, 2.1])
    before = np.array([4.24, 4.24, 4.16, 4.2, 0.9, 2.05])
    rolled = np.array([4.245, 4.3, 4.1, 4.1, 0.8, 2.01])
    speed = np.hypot(*shape.contact(measured, r).dp_BR.T)
    got = bound_by_robots(rolled, before, measured, plan, speed, bound)
    np.testing.assert_array_equal(got[[0, 5]], rolled[[0, 5]])  # inside: kept
    assert got[4] == before[4]  # further out already: stays, rolls no further
    for k in (1, 2, 3):  # past the robot: bound beyond it, on the side it rolled to
        a = np.linspace(measured[k], got[k], 201)
        arc = np.trapezoid(np.hypot(*shape.contact(a, r).dp_BR.T), a)
        np.testing.assert_allclose(abs(arc), bound, rtol=1e-2)
        assert np.sign(got[k] - measured[k]) == np.sign(rolled[k] - measured[k])
    # unbounded rolls would have gone where they were asked
    assert not np.allclose(got[1:4], rolled[1:4])


def test_place_directions_are_the_commanded_motions_while_the_task_moves():
    """A spin about the object's origin moves each place along J p (B), whatever the
    object's orientation; where the task's own motion is slower than TWIST_FADE_SPEED
    the direction is NaN."""
    g = Ellipse(0.5, 0.2).contact(np.array([0.3, 2.0, 4.4]), 0.05)
    pose = np.array([0.2, -0.1, 0.7])
    got = place_directions([0.0, 0.0, 0.3], [0.0, 0.0, 0.3], pose, g.p_BR)
    want = np.arctan2(g.p_BR[:, 0], -g.p_BR[:, 1])  # J p = (-p_y, p_x)
    np.testing.assert_allclose(got, want, atol=1e-12)
    slow = [0.5 * TWIST_FADE_SPEED, 0.0, 0.0]
    assert np.all(np.isnan(place_directions([0.05, 0.0, 0.0], slow, pose, g.p_BR)))


@pytest.mark.slow
def test_rolling_places_feed_the_allocators_grasp_map():
    """Places "rolling" in the closed loop: once the places have rolled, the allocator
    splits the wrench over the grasp map at the robot law's places_in_use (the rolled
    places), not at the plan's."""
    from drake_push.model.grasp import grasp_matrix
    from drake_push.model.shape_factory import make_shape
    from drake_push.scenario import load_scenario, replace
    from drake_push.simulate import PushingSimulation

    s = replace(
        load_scenario("paper_bspline_3"),
        robots={"drive": "differential"},
        controller={"differential_law": "twist", "differential_places": "rolling"},
    )
    sim = PushingSimulation(s, s.paper_theta)
    while not np.isfinite(sim.task_start_time()) and sim.time < 30.0:
        sim.advance_to(sim.time + 0.5)
    sim.advance_to(sim.task_start_time() + 6.0)
    systems = sim.built.systems
    robots, allocator = systems["robot_controller"], systems["contact_force_allocator"]
    places = robots.get_places_in_use_output_port().Eval(robots.GetMyContextFromRoot(sim.context))
    theta = np.asarray(s.paper_theta)
    assert np.max(np.abs(places - theta)) > 0.004  # the places have rolled
    ctx = allocator.GetMyMutableContextFromRoot(sim.context)
    state = ctx.get_discrete_state().Clone()
    allocator.CalcForcedDiscreteVariableUpdate(ctx, state)
    ctx.SetDiscreteState(state)
    F_od = allocator.get_desired_body_wrench_input_port().Eval(ctx)
    forces = allocator.get_contact_forces_output_port().Eval(ctx)
    shape = make_shape(s.object)
    G_rolled = grasp_matrix(shape.contact(places, s.robots.radius))
    G_plan = grasp_matrix(shape.contact(theta, s.robots.radius))
    residual = allocator.get_wrench_residual_output_port().Eval(ctx)
    np.testing.assert_allclose(residual, F_od - G_rolled @ forces, atol=1e-12)
    assert np.linalg.norm((G_rolled - G_plan) @ forces) > 1e-4  # the two maps differ here
