"""The one-robot contact bench (SPEC 11.2) and the differential contact laws (SPEC 11.1)."""

import numpy as np
import pytest

from drake_push.scenario import load_scenario, replace
from drake_push.sim.contact_bench import BenchCase, figures, run_bench, spec_cases, sweep_cases
from drake_push.systems.differential_drive import linearise
from drake_push.systems.robot_controller import PHASE_PUSH

from .conftest import differential_controller

D = 0.01  # the e-puck default control point [m]


def _controller(law, theta=4.2, kv=0.02):
    return differential_controller(law, [theta], kv=kv, control_point=D)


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
def test_stiff_turning_wheels_follow_their_turn_rate_and_the_heading_law_holds_30_degrees(epuck):
    """With the wheels' turning servo at 500 N s/m the measured turn rate is within 5 % of
    the command in contact (at the loop's 50 N s/m a robot pressed against the object
    turns at a fraction of it: the bench's table), and law "heading" keeps SPEC 11.2's
    marks on the 30-degree translation, where the shipped law ends 10 mm off its place."""
    stiff = replace(epuck, plant={"wheel_turn_damping": 500.0})
    case = next(c for c in spec_cases() if c.name == "translate 30 deg")
    f = figures(run_bench(stiff, case, law="heading"))
    assert f.omega_error < 0.05, f
    assert f.passes(), f
    shipped = figures(run_bench(epuck, case, law="centre"))
    assert shipped.steady > 5e-3  # the bench tells the laws apart


@pytest.mark.slow
def test_a_stiff_drive_servo_is_a_velocity_source(epuck):
    """At k_d = 500 N s/m the robot in contact moves within 5 % of its commanded forward
    speed (at 50 N s/m, 17 % slower: the pressing speed f_d / k_d)."""
    stiff = replace(epuck, plant={"robot_damping": 500.0})
    f = figures(run_bench(stiff, BenchCase("normal", duration=8.0)))
    assert f.v_error < 0.05, f


def test_the_heading_law_closes_a_gap_along_the_normal():
    """A robot more than CONTACT_SLACK outside its place moves and presses along the inward
    normal, whatever its heading (turned along the object, pressing along the heading
    would close the gap at only cos g of the pressing speed)."""
    from drake_push.systems.robot_controller import CONTACT_SLACK

    pose, velocity = np.zeros(3), np.zeros(3)
    kv, f_n, kp = 0.02, 0.4, 0.5
    c, contacts = _controller("heading", kv=kv)
    z = contacts.z[0]
    gap = 2 * CONTACT_SLACK
    p = contacts.p_BR[0] - gap * z  # outside, on the normal ray
    phi = np.arctan2(z[1], z[0]) + 1.2  # turned 69 deg away from the normal
    u = c.commands(p, pose, velocity, np.array([0.0, f_n]), PHASE_PUSH, headings=np.array([phi]))
    np.testing.assert_allclose(u[0], (kp * gap + kv * f_n) * z, atol=1e-12)


def test_the_approach_tolerance_is_the_drives():
    """The approach ends within controller.differential_approach_tolerance for
    differential robots, controller.approach_tolerance for holonomic ones."""
    from drake_push.scenario import approach_tolerance

    diff = load_scenario("paper_bspline_3_differential")
    diff = replace(diff, controller={"differential_approach_tolerance": 0.001})
    assert approach_tolerance(diff) == 0.001
    holo = load_scenario("paper_bspline_3")
    assert approach_tolerance(holo) == holo.controller.approach_tolerance == 0.005


@pytest.mark.slow
@pytest.mark.parametrize(
    "name",
    ["translate 0 deg", "translate 30 deg", "spin +0.24 lever 0.1", "spin -0.24 lever 0.1"],
)
def test_the_twist_law_with_shared_places_meets_the_benchs_marks(epuck, name):
    """The shipped law "twist" (wheel_turn_damping 500) with places "shared" (the earlier
    default; rolling places give up the spins' marks: docs/differential_drive.md), which
    holds the plan's place by slipping the contact, keeps SPEC 11.2's marks (steady
    |s - s_d| < 2 mm, drift < 0.1 mm/s, peak < 5 mm, f_n within 30 % and never zero) on
    the cases a no-slip robot can hold with its motors (docs/differential_drive.md has
    the others: past 60 deg the normal force fails)."""
    assert epuck.controller.differential_law == "twist"
    shared = replace(epuck, controller={"differential_places": "shared"})
    case = next(c for c in spec_cases() if c.name == name)
    f = figures(run_bench(shared, case, law="twist"))
    assert f.passes(), f


@pytest.mark.slow
@pytest.mark.parametrize("name", ["translate 0 deg", "translate 30 deg"])
def test_rolling_places_meet_the_marks_where_the_heading_holds(epuck, name):
    """Places "rolling" roll the place with the robot's heading: where the heading the
    task asks for does not change (a translation), the robot keeps SPEC 11.2's marks
    against the plan's place and against its own, which rolls by less than 2 mm over the
    ramp from rest."""
    rolling = replace(epuck, controller={"differential_places": "rolling"})
    case = next(c for c in spec_cases() if c.name == name)
    log = run_bench(rolling, case, law="twist")
    assert figures(log).passes(), figures(log)
    assert figures(log, against="own").passes(), figures(log, against="own")
    assert np.max(np.abs(log.reference)) < 2e-3


@pytest.mark.slow
def test_the_twist_law_holds_its_place_at_60_degrees(epuck):
    """At 60 deg it still holds its place (the force is what fails there)."""
    case = next(c for c in spec_cases() if c.name == "translate 60 deg")
    f = figures(run_bench(epuck, case, law="twist"))
    assert f.steady < 2e-3 and f.peak < 5e-3 and f.drift < 1e-4, f


@pytest.mark.slow
@pytest.mark.parametrize("places", ["rolling", "shared"])
def test_the_bench_feeds_the_law_the_prescribed_velocity(epuck, places):
    """The law's feed-forward is the task's velocity, in the loop the trajectory source's
    and on the bench the prescribed motion's, not the object's measured velocity: fed the
    measured one, the servo-held object's velocity followed the robot's force (by about
    f / k_d of its servo) and closed a loop the robot's law does not have in the team, a
    10.7 Hz limit cycle of the turn rate (+-0.12 rad/s) on a straight push. On the 0-degree
    translation the shipped law now commands a turn rate constant to 1e-4 rad/s, the
    wheels follow it (SPEC 11.2: within 5 %) and the heading stays on the object's
    velocity."""
    scenario = replace(epuck, controller={"differential_places": places})
    case = next(c for c in spec_cases(8.0) if c.name == "translate 0 deg")
    log = run_bench(scenario, case, law="twist")
    late = log.t >= log.t[-1] - 4.0
    assert np.ptp(log.omega_cmd[late]) < 1e-4
    f = figures(log)
    assert f.omega_error < 0.05, f
    assert f.heading < 1e-3, f
    assert f.passes(), f


def test_a_sweep_turns_the_translation_and_back():
    """A sweep case turns the translation's direction by ``sweep`` with the spin's
    schedule (held from 8 s to 14 s) and back by 16 s, at the case's speed; the prescribed
    object's velocity (in B) follows it."""
    from drake_push.sim.contact_bench import _object_motion, sweep_cases

    case = next(c for c in sweep_cases() if c.name == "sweep 30->120 deg")
    assert case.direction_angle(4.0) == pytest.approx(np.radians(30))
    assert case.direction_angle(10.0) == pytest.approx(np.radians(120))
    assert case.direction_angle(17.0) == pytest.approx(np.radians(30))
    z_B, t_B = np.array([0.0, 1.0]), np.array([1.0, 0.0])
    motion = _object_motion(case, np.array([0.0, -0.1]), t_B, z_B)
    for t in (4.0, 7.0, 10.0, 15.0):
        x = motion.value(t).ravel()
        v = motion.EvalDerivative(t, 1).ravel()
        c, s = np.cos(x[2]), np.sin(x[2])
        v_B = np.array([[c, s], [-s, c]]) @ v[:2]
        a = case.direction_angle(t)
        np.testing.assert_allclose(v_B, 0.05 * (np.cos(a) * z_B + np.sin(a) * t_B), atol=1e-6)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name", ["spin +0.24 lever 0.1", "spin -0.24 lever 0.1", "sweep 0->60 deg"]
)
def test_rolled_places_bounded_by_their_robots_meet_the_marks_where_the_heading_turns(epuck, name):
    """The shipped law (places "rolling", bounded by their robots with
    ``controller.rolling_bound``): through a spin about a centre 0.1 m from the contact,
    and a sweep of the object's motion from 0 to 60 deg off the normal, the robot slips
    rather than roll; its place goes no further than it does, and it meets SPEC 11.2's
    marks in the 20 s case. Unbounded, the place rolls 3-45 mm away, the robot chases it
    and misses them (at -0.24 rad/s and on the sweep it also loses its force)."""
    assert epuck.controller.differential_places == "rolling"
    assert epuck.controller.rolling_bound > 0
    case = next(c for c in spec_cases() + sweep_cases() if c.name == name)
    f = figures(run_bench(epuck, case, law="twist"))
    assert f.passes(), f
    unbounded = replace(epuck, controller={"rolling_bound": 0.0})
    u = figures(run_bench(unbounded, case, law="twist"))
    assert not u.passes() and u.peak > 4e-3, u


def _statics_band(angle, mu):
    """The normal forces a no-slip robot can carry per N of motor force along its heading,
    by linear programming on its balance (an independent check of force_band): the motors'
    ``F h``, the tyres' lateral force ``F_lat h_perp`` (any) and the contact's ``f_n z +
    f_t t`` with ``|f_t| <= mu f_n``; ``np.inf`` where the maximum is unbounded."""
    from scipy.optimize import linprog

    z, t = np.array([0.0, 1.0]), np.array([1.0, 0.0])
    h = np.cos(angle) * z + np.sin(angle) * t
    h_perp = np.array([-h[1], h[0]])
    A_eq = np.column_stack([z, t, -h_perp])  # f_n z + f_t t - F_lat h_perp = F h
    A_ub = np.array([[-mu, 1.0, 0.0], [-mu, -1.0, 0.0]])  # |f_t| <= mu f_n
    bounds = [(0, None), (None, None), (None, None)]
    out = []
    for sign in (1.0, -1.0):
        res = linprog(
            [sign, 0, 0], A_ub=A_ub, b_ub=[0, 0], A_eq=A_eq, b_eq=h, bounds=bounds, method="highs"
        )
        out.append(np.inf if res.status == 3 else sign * res.fun)
    return tuple(out)


def test_the_force_band_is_the_robots_statics():
    from drake_push.sim.contact_bench import force_band, force_mark_attainable

    rng = np.random.default_rng(3)
    for _ in range(40):
        angle = rng.uniform(-np.radians(89), np.radians(89))
        mu = rng.uniform(0.05, 0.6)
        lo, hi = force_band(angle, mu)
        want_lo, want_hi = _statics_band(angle, mu)
        assert lo == pytest.approx(want_lo, rel=1e-7)
        if np.isinf(want_hi):
            assert np.isinf(hi) and mu * np.tan(abs(angle)) >= 1.0 - 1e-9
        else:
            assert hi == pytest.approx(want_hi, rel=1e-7)
        # the mark is attainable iff the band fits within +-30 % of one force
        assert force_mark_attainable(angle, mu) == (hi / lo <= 1.3 / 0.7 + 1e-12)
    # mu = 0.2: the last angle at which the 30 % mark can be made certain is atan(1.5)
    assert force_mark_attainable(np.arctan(1.5) - 1e-6, 0.2)
    assert not force_mark_attainable(np.arctan(1.5) + 1e-6, 0.2)
    assert force_band(np.radians(80), 0.2)[1] == np.inf  # jams: mu tan 80 deg > 1
    assert force_band(np.radians(100), 0.2) == (0.0, np.inf)  # the motors cannot press


def test_case_demands_of_the_spec_cases(epuck):
    """SPEC 11.2's cases against what a no-slip robot can hold: the rim speed of the
    fast spin's outer wheel by its closed form, the rest by the angles."""
    from drake_push.scenario import contact_preload
    from drake_push.sim.contact_bench import case_demands

    cases = {c.name: c for c in spec_cases()}
    holdable = {name: case_demands(epuck, c).holdable for name, c in cases.items()}
    assert holdable == {
        "translate 0 deg": True,
        "translate 30 deg": True,
        "translate 60 deg": False,  # 0.2 tan 60 deg = 0.35 > 0.3
        "translate 80 deg": False,
        "translate 100 deg": False,  # backwards, 80 deg from the normal
        "spin +0.24 lever 0.1": True,
        "spin -0.24 lever 0.1": True,
        "spin +0.24 lever 0.3": False,  # the outer wheel past its top speed
        "spin -0.24 lever 0.3": False,  # the contact's motion reverses through 90 deg
    }
    fast = case_demands(epuck, cases["spin +0.24 lever 0.3"])
    r, robots = epuck.robots.radius, epuck.robots
    v = np.hypot(0.05 + 0.24 * 0.3, 0.24 * r)  # V(p) in the held spin
    rim = v + 3 * contact_preload(epuck) / epuck.plant.robot_damping + 0.24 * robots.axle_length / 2
    assert fast.max_rim_speed == pytest.approx(rim, rel=1e-3)
    assert fast.force_attainable and not fast.speed_attainable
    assert np.degrees(case_demands(epuck, cases["translate 100 deg"]).max_heading_angle) == (
        pytest.approx(80.0)
    )
