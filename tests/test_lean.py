"""The lean (``drake_push/systems/lean.py``): a no-slip robot's normal force read from its
drive and held by turning its heading."""

import numpy as np
import pytest

from drake_push.scenario import load_scenario
from drake_push.sim.contact_bench import START, BenchCase, run_bench
from drake_push.systems.lean import (
    deflection_update,
    drive_forces,
    lean_speeds,
    lean_velocities,
)

K_LAT, K_D = 2000.0, 50.0


def test_the_deflection_grows_with_the_sideways_motion_only():
    """``e' = p' . h_perp``: motion along the heading leaves it, sideways motion adds to
    it at its speed, with the sign of ``h_perp = [-sin phi, cos phi]``."""
    phi = np.array([0.3, 0.3, -2.0])
    h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    h_perp = np.stack([-h[:, 1], h[:, 0]], axis=1)
    v = np.array([0.05 * h[0], 0.002 * h_perp[1], 0.03 * h[2] - 0.001 * h_perp[2]])
    e = deflection_update(np.array([1e-4, 0.0, 2e-4]), v, phi, 0.01)
    np.testing.assert_allclose(e, [1e-4, 2e-5, 2e-4 - 1e-5], rtol=0, atol=1e-15)


def test_the_estimate_is_the_robots_statics():
    """A robot at rest against a wall (inward normal ``z``), its heading ``g`` from ``z``:
    motors pushing ``F`` along ``h`` (a forward speed command ``F / k_d`` it cannot make)
    and tyres deflected ``e``; the wall's normal force balancing both is ``F cos g -
    k_lat e (h_perp . z)`` (written out per component here, with the balance checked
    along the wall too: the friction the contact must carry)."""
    for g in np.radians([0.0, 30.0, 80.0, 95.0]):
        z = np.array([0.0, 1.0])
        phi = np.pi / 2 - g  # h = cos g z + sin g x
        h = np.array([np.cos(phi), np.sin(phi)])
        h_perp = np.array([-h[1], h[0]])
        F, e = 0.4, -3e-5
        tyre = -K_LAT * e * h_perp
        want = (F * h + tyre) @ z  # the robot's balance along z: f_n = (F h + L) . z
        got = drive_forces([e], [F / K_D * h], [[0.0, 0.0]], [phi], damping=K_D, stiffness=K_LAT)
        np.testing.assert_allclose(got[0] @ z, want, rtol=0, atol=1e-12)
        # along the wall: the friction the contact carries, F sin g - k_lat e (h_perp . x)
        x = np.array([1.0, 0.0])
        np.testing.assert_allclose(got[0] @ x, (F * h + tyre) @ x, rtol=0, atol=1e-12)
        np.testing.assert_allclose(want, F * np.cos(g) - K_LAT * e * (h_perp @ z), atol=1e-12)


def test_the_estimate_counts_the_servos_damping_against_the_motion():
    """A robot moving sideways at ``v`` into the wall (no deflection yet) feels the tyres'
    damping ``k_d v`` against that motion; moving along its heading as commanded, none."""
    z = np.array([1.0, 0.0])
    phi = np.pi / 2  # h = +y, h_perp = -x: sideways into the wall is -h_perp
    got = drive_forces(
        [0.0, 0.0],
        [[0.0, 0.05], [0.0, 0.05]],
        [[0.001, 0.05], [0.0, 0.05]],
        [phi, phi],
        damping=K_D,
        stiffness=K_LAT,
    )
    np.testing.assert_allclose(got @ z, [-K_D * 0.001, 0.0], atol=1e-12)


def _force_step(rate, *, dt=1 / 128, duration=4.0, f_k=0.1, lag=0.0, across=1.0):
    """The lean on a tyre-force plant ``f' = k_lat (across^2 w - lag)`` (a heading-servo
    lag ``lag`` [m/s] pulling the robot off its side), from the preload."""
    f, integral, history = f_k, np.zeros(1), []
    for _ in range(int(duration / dt)):
        w, integral = lean_speeds(
            integral,
            [f_k],
            [f],
            [0.0],
            [True],
            [1.0],
            rate=rate,
            stiffness=K_LAT,
            max_speed=0.005,
            dt=dt,
        )
        assert w[0] >= 0.0 and integral[0] >= 0.0  # it never turns the robot away
        f = max(f + dt * K_LAT * (across**2 * w[0] - lag), 0.0)
        history.append(f)
    return np.array(history)


def test_the_lean_keeps_the_preload_against_a_pull_off_the_side():
    """A heading lag of ``l`` m/s takes ``k_lat l`` N/s off a no-slip robot's force:
    without the lean a robot at the 0.1 N preload is out of contact (under 0.02 N) in
    0.05 s at 1 mm/s. With the shipped rate (10 1/s) a pull of 0.4 mm/s leaves it above
    0.04 N, and any pull is taken out by the integral: within 2 % of the preload by 1.3 s
    at 0.4 mm/s, by 1.7 s at 1 mm/s (the proportional part alone, 0.5 mm/s at the whole
    preload's deficit, cannot hold that pull, which opens a gap first), never above it."""
    assert _force_step(0.0, lag=0.001, duration=0.05)[-1] < 0.02
    for lag, settle in ((0.0004, 1.3), (0.001, 1.7)):
        f = _force_step(10.0, lag=lag, duration=4.0)
        t = np.arange(1, len(f) + 1) / 128
        assert np.all(np.abs(f[t > settle] - 0.1) < 0.002)
        assert f.max() <= 0.1 + 1e-9
    assert _force_step(10.0, lag=0.0004).min() > 0.04
    # the heading at 60 deg from the side: the lean acts on (h_perp . z)^2 = 3/4 of it
    slower = _force_step(10.0, lag=0.0002, across=np.cos(np.radians(30.0)), duration=4.0)
    assert abs(slower[-1] - 0.1) < 0.002


def test_the_lean_is_bounded_one_sided_and_closes_a_gap_only_untouched():
    integral = np.array([0.004, 0.004, 0.0, 0.0, 0.003])
    w, i = lean_speeds(
        integral,
        [0.5, 0.5, 0.1, 0.1, 0.1],
        [0.0, 0.0, 0.0, 0.1, 0.3],
        [0.0, 0.0, 2e-4, 2e-4, 0.0],
        [True, False, True, True, True],
        [1.0, 1.0, 1.0, 1.0, 0.0],
        rate=10.0,
        stiffness=K_LAT,
        max_speed=0.005,
        dt=1 / 128,
    )
    assert w[0] == pytest.approx(0.005)  # saturated
    assert w[1] == 0.0 and i[1] == 0.0  # inactive: off, its integral reset
    # the 0.2 mm gap is closed at rate x gap while the drive senses nothing...
    assert w[2] == pytest.approx(10.0 * 0.1 / K_LAT + i[2] + 10.0 * 2e-4)
    assert w[3] == 0.0  # ... and not at all once it presses the preload
    # pressing more than the preload: never turned away; at rest its integral is kept
    assert w[4] == pytest.approx(max(0.0, 10.0 * -0.2 / K_LAT + 0.003)) and i[4] == 0.003


def test_the_lean_turns_the_place_velocity_across_the_heading_inwards():
    """Its part along ``z`` is ``w (h_perp . z)^2`` >= 0 for w > 0; along the heading, 0;
    with the heading along the normal, no lean at all."""
    z = np.array([[0.0, 1.0]] * 3)
    phi = np.array([0.1, 2.5, np.pi / 2])
    v = lean_velocities([0.002, 0.002, 0.002], phi, z)
    h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
    np.testing.assert_allclose(np.sum(v * h, axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(np.sum(v * z, axis=1), 0.002 * np.cos(phi) ** 2, atol=1e-15)
    np.testing.assert_allclose(v[2], 0.0, atol=1e-15)


@pytest.fixture(scope="module")
def epuck():
    return load_scenario("paper_bspline_3_differential")


@pytest.mark.slow
@pytest.mark.parametrize("angle", [80.0, 100.0])
def test_on_the_bench_the_drive_reads_the_plants_contact_force(epuck, angle):
    """The drive's estimate (motors and tyres) against Drake's contact results, an
    independent measure, on the bench's steep translations (the shipped lean): within
    0.03 N once the object moves, where the force is 5-30 times that."""
    assert epuck.controller.differential_lean > 0
    case = BenchCase(f"translate {angle:g} deg", angle=np.radians(angle), duration=8.0)
    log = run_bench(epuck, case, law="twist")
    moving = log.t > START + 2.0
    assert np.max(np.abs(log.sensed_force - log.normal_force)[moving]) < 0.03
    assert np.min(log.normal_force[moving]) > 0.1


def test_the_lean_runs_for_differential_robots_under_law_twist_only(epuck):
    """The loop and the bench take the lean's settings from one place: the scenario's rate
    and the plant's tyre stiffness for no-slip robots under law "twist", off otherwise."""
    from drake_push.systems.lean import lean_settings

    c, p = epuck.controller, epuck.plant
    assert lean_settings(c, p, law="twist", differential=True) == (
        c.differential_lean,
        p.wheel_lateral_stiffness,
    )
    assert lean_settings(c, p, law="centre", differential=True) == (0.0, 0.0)
    assert lean_settings(c, p, law="twist", differential=False) == (0.0, 0.0)
