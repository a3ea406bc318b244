"""Whole-diagram tests: short closed-loop runs with measured bounds, and faults."""

import json

import numpy as np
import pytest

from drake_push.cli import main, resolve_contacts
from drake_push.diagram import build_diagram, check_theta
from drake_push.errors import ConfigError
from drake_push.scenario import DIAGRAMS_DIR, load_scenario, replace
from drake_push.simulate import PushingSimulation

pytestmark = pytest.mark.slow

# RMS position error over the first 10 s of the task with the one default controller,
# measured on this project's 2-core machine (1/128 s plant step, hydroelastic):
# paper_bspline_3 1.02 mm, paper_polynomial_3 0.77 mm, paper_diagonal_2 0.85 mm,
# real_ellipse_diagonal_2 0.69 mm, small_bspline_3 1.01 mm; paper_bspline_2 7.61 mm (its
# contacts give little torque; with the task's velocity alone as the robots' feed-forward
# the object turned away, 21.6 mm: docs/closed_loop.md).
BOUNDS_10S = {
    "paper_bspline_3": 0.005,
    "paper_polynomial_3": 0.005,
    "paper_diagonal_2": 0.012,
    "real_ellipse_diagonal_2": 0.005,
    "small_bspline_3": 0.005,
    "paper_bspline_2": 0.015,
}


def _start(sim: PushingSimulation) -> float:
    while not np.isfinite(sim.task_start_time()):
        sim.advance_to(sim.time + 0.25)
        assert sim.time < 20, "approach did not finish"
    return sim.task_start_time()


@pytest.mark.parametrize("name", list(BOUNDS_10S))
def test_short_closed_loop_run_tracks(name):
    scenario = load_scenario(name)
    sim = PushingSimulation(scenario, resolve_contacts(scenario, "optimal"))
    start = _start(sim)
    sim.advance_to(start + 10.0)
    m = sim.result().metrics
    assert m["rms_position_error_m"] < BOUNDS_10S[name]
    assert m["allocator_failures"] == 0
    assert m["min_robot_clearance_m"] > 0
    assert m["max_robot_penetration_m"] < 1e-3


def test_overlapping_contacts_are_refused_before_simulating():
    scenario = load_scenario("paper_bspline_3")
    with pytest.raises(ConfigError, match="overlap") as info:
        build_diagram(scenario, [4.75, 4.65, 3.0])
    assert info.value.field == "theta"
    # the paper's own Theta* overlaps on the half-size (0.25 x 0.10 m) ellipse ...
    small = load_scenario("small_bspline_3")
    with pytest.raises(ConfigError, match="overlap"):
        check_theta(small, small.paper_theta)
    # ... and leaves its robots apart on the 0.5 x 0.2 m one (issue 11)
    check_theta(scenario, scenario.paper_theta)


def test_knocked_off_robot_returns_and_the_task_goes_on():
    scenario = load_scenario("paper_bspline_3")
    sim = PushingSimulation(scenario, resolve_contacts(scenario, "optimal"))
    start = _start(sim)
    sim.advance_to(start + 4.0)
    handles, plant = sim.built.plant_handles, sim.built.plant
    robot = handles.robot_instances[0]
    p = plant.GetPositions(sim.plant_context, robot)
    pose = sim.built.systems["object_pose_sensor"]
    x = pose.get_pose_output_port().Eval(pose.GetMyContextFromRoot(sim.context))
    normal = sim.built.systems["robot_controller"]._n_B[0]
    c, s = np.cos(x[2]), np.sin(x[2])
    plant.SetPositions(
        sim.plant_context,
        robot,
        p + 0.06 * np.array([c * normal[0] - s * normal[1], s * normal[0] + c * normal[1]]),
    )
    sim.advance_to(start + 12.0)
    logs = sim.logs()
    late = logs["time"] > start + 10.0
    force = np.linalg.norm(logs["achieved_forces"][late].reshape(-1, 3, 2)[:, 0], axis=1)
    assert np.mean(force > 0.02) > 0.9  # back in contact
    m = sim.result().metrics
    assert m["rms_position_error_m"] < 0.01  # measured 3.4 mm (6 cm knock at 4 s)


def test_nan_pose_measurements_are_rejected_not_propagated():
    scenario = load_scenario("paper_bspline_3")
    sim = PushingSimulation(
        scenario, resolve_contacts(scenario, "optimal"), pose_dropout=(5.0, 5.3)
    )
    start = _start(sim)
    sim.advance_to(start + 8.0)
    logs = sim.logs()
    assert logs["rejected_measurements"][-1, 0] >= 30  # 0.3 s at 128 Hz
    for name in ("estimated_pose", "velocity_commands", "commanded_forces", "true_pose"):
        assert np.all(np.isfinite(logs[name])), name
    assert sim.result().metrics["rms_position_error_m"] < 0.01


def test_one_millisecond_reference_gives_the_same_path():
    scenario = load_scenario("paper_bspline_3")
    theta = resolve_contacts(scenario, "optimal")
    paths = {}
    default = scenario.plant.time_step
    for dt in (default, 0.001):
        sim = PushingSimulation(replace(scenario, plant={"time_step": dt}), theta)
        start = _start(sim)
        sim.advance_to(start + 10.0)
        logs = sim.logs()
        keep = logs["time"] >= start
        paths[dt] = (logs["time"][keep] - start, logs["true_pose"][keep, :2])
    t5, p5 = paths[default]
    t1, p1 = paths[0.001]
    n = min(len(t5), len(t1))
    np.testing.assert_allclose(t5[:n], t1[:n], atol=0.01)
    rms = np.sqrt(np.mean(np.sum((p5[:n] - p1[:n]) ** 2, axis=1)))
    assert rms < 0.005  # measured 1.2 mm


def test_simulate_cli_writes_metrics_and_plots(tmp_path, capsys):
    text = (DIAGRAMS_DIR / "paper_bspline_3.yaml").read_text()
    # a 4 s task slow enough for the robots: the first 0.2 m of the path, along +y
    start = text.index("  points:")
    end = text.index("  orientation:", start)
    text = text[:start] + "  points: [[0, 0], [0, 0.07], [0, 0.14], [0, 0.2]]\n" + text[end:]
    text = text.replace("duration: 40.0", "duration: 4.0") + "optimizer: {knots: 20}\n"
    path = tmp_path / "short.yaml"
    path.write_text(text)
    out = tmp_path / "out"
    assert (
        main(["simulate", str(path), "--contacts", "baseline", "--out", str(out), "--quiet"]) == 0
    )
    metrics = json.loads((out / "metrics.json").read_text())
    for key in (
        "rms_position_error_m",
        "max_position_error_m",
        "rms_orientation_error_rad",
        "final_position_error_m",
        "contact_force_mean_N",
        "contact_force_max_N",
        "rms_wrench_residual",
        "out_of_contact_fraction",
        "min_robot_clearance_m",
        "allocator_failures",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "theta",
    ):
        assert key in metrics
    assert len(metrics["contact_force_mean_N"]) == 3
    for name in ("log.npz", "path.png", "error.png", "forces.png", "residual.png"):
        assert (out / name).is_file()
    assert main(["simulate", str(path), "--contacts", "4.75,4.65,3.0", "--quiet"]) == 2
    assert "overlap" in capsys.readouterr().err


def test_the_motion_weighted_allocator_holds_a_torque_poor_grasps_orientation():
    """small_bspline_2 (half-size object, both normals within 3.5 mm of the centre), the
    first 10 s of the task: with the allocator's residual measured in the object's
    motion (controller.allocator_weight: motion, which the default auto chooses for
    this holding plan, tests/test_systems.py) the object turns at most 0.073 rad
    off its plan and the tip robot stays in contact (2.8 % out), as measured on this
    project's machine; with the paper's QP it turns 0.27 rad away and the tip robot is
    out of contact 70 % of the time (docs/closed_loop.md)."""
    turned, out = {}, {}
    for weight in ("motion", "wrench"):
        scenario = replace(
            load_scenario("small_bspline_2"), controller={"allocator_weight": weight}
        )
        sim = PushingSimulation(scenario, resolve_contacts(scenario, "optimal"))
        start = _start(sim)
        sim.advance_to(start + 10.0)
        result = sim.result()
        assert result.metrics["allocator_weighs_motion"] is (weight == "motion")
        task = result.logs["time"] >= start
        error = result.logs["true_pose"][task, 2] - result.logs["desired_pose"][task, 2]
        turned[weight] = np.max(np.abs(error))
        out[weight] = max(result.metrics["out_of_contact_fraction"])
    assert turned["motion"] < 0.12 and out["motion"] < 0.05
    assert turned["wrench"] > 2 * turned["motion"]
