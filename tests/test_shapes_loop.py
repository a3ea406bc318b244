"""Boxes and polygons through the planner and the closed loop (the shipped scenarios)."""

import numpy as np
import pytest

from drake_push.cli import resolve_contacts
from drake_push.model.shape_factory import make_shape
from drake_push.planning.contact_optimizer import ContactOptimizer, optimize_contacts
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import PushingSimulation

pytestmark = pytest.mark.slow

# First 10 s of the task, default settings, measured on this project's 2-core machine:
# RMS position error box_bspline_3 0.3 mm, hexagon_arc_3 0.3 mm, every robot in contact
# >= 99 % of the time.
BOUNDS_10S = {"box_bspline_3": 0.003, "hexagon_arc_3": 0.003}


def test_the_box_plan_keeps_its_contacts_off_the_corners():
    s = replace(load_scenario("box_bspline_3"), optimizer={"knots": 40})
    result = optimize_contacts(s)
    assert result.success
    shape = make_shape(s.object)
    value, _ = shape.corner_distance(result.theta, s.robots.radius)
    assert np.all(value >= s.optimizer.corner_margin - 1e-6)
    assert result.rms_position_error() < 0.01  # trackable (SPEC 9)
    # without the margin the optimum puts robots on the box's corners (measured: two of
    # three), the contacts the closed loop loses (docs/shapes.md)
    free = replace(s, optimizer={"knots": 40, "corner_margin": 0.0})
    loose = optimize_contacts(free)
    value, _ = shape.corner_distance(loose.theta, s.robots.radius)
    assert np.min(value) < 0.005


def test_off_corners_moves_an_angle_to_the_nearest_side_point():
    s = load_scenario("box_bspline_3")
    opt = ContactOptimizer(s)
    corner = np.arctan2(-0.25, 0.33)  # the robot centre round the (0.3, -0.2) corner
    moved = opt.off_corners(np.array([corner, np.pi]))
    value, _ = opt.problem.shape.corner_distance(moved, 0.05)
    assert value[0] == pytest.approx(0.03, abs=0.002) and moved[1] == np.pi


@pytest.mark.parametrize("name", list(BOUNDS_10S))
def test_short_closed_loop_run_on_a_polygon_tracks_and_keeps_contact(name):
    scenario = load_scenario(name)
    sim = PushingSimulation(scenario, resolve_contacts(scenario, "optimal"))
    while not np.isfinite(sim.task_start_time()):
        sim.advance_to(sim.time + 0.25)
        assert sim.time < 20, "approach did not finish"
    sim.advance_to(sim.task_start_time() + 10.0)
    m = sim.result().metrics
    assert m["rms_position_error_m"] < BOUNDS_10S[name]
    assert max(m["out_of_contact_fraction"]) < 0.05
    assert m["allocator_failures"] == 0
    assert m["min_robot_clearance_m"] > 0
