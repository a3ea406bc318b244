"""Campaigns: schema errors, trial generation, the Ray engine's guarantees, refusals."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from drake_push.campaign.config import load_campaign
from drake_push.campaign.generator import make_trial, min_turn_radius
from drake_push.campaign.runner import TRIALS_FILE, read_records, run_campaign
from drake_push.campaign.trial import FAULT_ENV, judge, run_trial
from drake_push.cli import main
from drake_push.errors import ConfigError
from drake_push.feasibility import check_feasible, peak_contact_speed
from drake_push.scenario import FloorPatchesConfig, load_scenario, replace
from drake_push.tasks import make_task

from .conftest import default_sigint

BASE = """
name: tiny_base
object: {semi_axis_a: 0.2, semi_axis_b: 0.12, mass: 0.3, inertia: 0.004}
robots: {count: 2}
task: {kind: bspline, duration: 4.0, points: [[0, 0], [0, 0.1], [0, 0.2], [0, 0.3]]}
optimizer: {knots: 16}
plant: {time_step: 0.0078125, mesh_rings: 2}
"""


def _campaign_text(base_path, trials=3, extra=""):
    return f"""
name: tiny
base_scenario: {base_path}
trials: {trials}
seed: 3
generator:
  enabled: true
  path_length: {{low: 0.12, high: 0.2}}
  mean_speed: {{low: 0.04, high: 0.05}}
  semi_axes: {{low: 0.15, high: 0.2}}
  robots: [2, 3]
perturbations:
  - {{field: truth.mass, low: -0.2, high: 0.2}}
{extra}
"""


@pytest.fixture
def campaign_file(tmp_path):
    base = tmp_path / "tiny_base.yaml"
    base.write_text(BASE)
    path = tmp_path / "tiny.yaml"
    path.write_text(_campaign_text(base))
    return path


def _comparable(record):
    """A record without the wall-clock figures (a re-plan's too). Equal records need one
    machine: the same binary, inputs and one thread per worker (workers, not machines)."""
    r = json.loads(json.dumps(record))
    r.pop("wall_time_s")
    for key in ("wall_time_s", "real_time_factor", "replan_wall_time_s"):
        (r.get("metrics") or {}).pop(key, None)
    return r


# -- schema -------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, field",
    [
        ("base_scenario: paper_bspline_3\nbogus: 1\n", "bogus"),
        ("base_scenario: paper_bspline_3\ntrials: many\n", "trials"),
        ("base_scenario: paper_bspline_3\ntrials: 0\n", "trials"),
        ("base_scenario: no_such_scenario\n", "base_scenario"),
        ("trials: 3\n", "base_scenario"),
        ("base_scenario: paper_bspline_3\ngenerator: {enabled: 1}\n", "generator.enabled"),
        (
            "base_scenario: paper_bspline_3\ngenerator: {enabled: true, path_kinds: [loop]}\n",
            "generator.path_kinds[0]",
        ),
        (
            "base_scenario: paper_bspline_3\ngenerator: {enabled: true, mass: {low: 2, high: 1}}\n",
            "generator.mass",
        ),
        (
            "base_scenario: paper_bspline_3\nperturbations: [{field: object.mass}]\n",
            "perturbations[0].field",
        ),
        (
            "base_scenario: paper_bspline_3\nperturbations: [{field: truth.mass, "
            "distribution: cauchy}]\n",
            "perturbations[0].distribution",
        ),
        (
            "base_scenario: paper_bspline_3\nperturbations: [{field: controller.pose_delay, "
            "mode: relative}]\n",
            "perturbations[0].mode",
        ),
        (
            "base_scenario: paper_bspline_3\nperturbations: [{field: truth.mass, low: 1, "
            "high: 0}]\n",
            "perturbations[0].low",
        ),
        (
            "base_scenario: paper_bspline_3\nsuccess: {min_contact_fraction: 1.5}\n",
            "success.min_contact_fraction",
        ),
    ],
)
def test_campaign_yaml_errors_name_the_field(text, field):
    with pytest.raises(ConfigError) as info:
        load_campaign(data=text)
    assert info.value.field == field


def test_cli_refuses_an_unknown_campaign_with_exit_2(capsys):
    assert main(["campaign", "no_such_campaign", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "campaign" in err and "random_tasks" in err and "Traceback" not in err


def test_shipped_campaigns_load_with_the_asked_sizes():
    random_tasks = load_campaign("random_tasks")
    assert random_tasks.trials >= 100 and random_tasks.generator.enabled
    mismatch = load_campaign("paper_bspline_3_mismatch")
    assert mismatch.trials == 200
    assert {p.field for p in mismatch.perturbations} >= {
        "truth.mass",
        "truth.inertia",
        "truth.object_floor",
        "truth.robot_object",
        "truth.com_offset",
        "truth.floor_patches.size",
        "controller.pose_delay",
    }


def test_every_shipped_campaign_draws_valid_trials():
    """Each campaign file loads, and its first trials' scenarios pass the scenario's
    checks (make_trial validates what it draws)."""
    from drake_push.campaign.config import campaign_names

    names = campaign_names()
    assert "paper_polynomial_3_poor_sensing" in names
    for name in names:
        campaign = load_campaign(name)
        base = load_scenario(campaign.base_scenario)
        for index in range(3):
            scenario, _ = make_trial(campaign, base, index)
            assert scenario.robots.count >= 1
    poor = make_trial(
        load_campaign("paper_polynomial_3_poor_sensing"), load_scenario("paper_polynomial_3"), 0
    )[0]
    assert (poor.controller.pose_rate, poor.controller.pose_delay) == (30.0, 0.04)


# -- trial generation ---------------------------------------------------------------


def test_trial_is_a_pure_function_of_campaign_and_index():
    c = load_campaign("random_tasks")
    base = load_scenario(c.base_scenario)
    a, drawn_a = make_trial(c, base, 5)
    make_trial(c, base, 6)  # drawing another trial in between changes nothing
    b, drawn_b = make_trial(c, base, 5)
    assert a == b and drawn_a == drawn_b
    assert make_trial(c, base, 6)[0] != a


def test_random_tasks_cover_the_documented_ranges_and_turn_both_ways():
    c = load_campaign("random_tasks")
    base = load_scenario(c.base_scenario)
    draws = [make_trial(c, base, i) for i in range(c.trials)]
    drawn = [d for _, d in draws]
    assert {d["path_kind"] for d in drawn} == {"bspline", "arc", "s_curve", "straight"}
    turns = [d["path_turn_rad"] for d in drawn if d["path_kind"] == "arc"]
    assert min(turns) < -0.2 and max(turns) > 0.2  # left and right
    assert {d["robots"] for d in drawn} == {2, 3, 4}
    g = c.generator
    for s, _ in draws:
        assert g.semi_axes.low <= s.object.semi_axis_b <= s.object.semi_axis_a <= g.semi_axes.high
        assert g.mass.low <= s.object.mass <= g.mass.high
        assert g.object_floor.low <= s.friction.object_floor <= g.object_floor.high
        assert g.robot_object.low <= s.friction.robot_object <= g.robot_object.high
        task = make_task(s.task)
        assert task.mean_speed() <= g.mean_speed.high * 1.01
        # the B-spline's speed is nearly constant (no 3x spikes at the clamped ends)
        assert peak_contact_speed(s, task) <= 1.05 * task.mean_speed()
    radii = [min_turn_radius(s.task.points) for s, d in draws if d["path_kind"] != "straight"]
    assert min(radii) >= 0.8 * g.min_turn_radius


def test_perturbations_set_the_truth_relative_to_the_nominal():
    c = load_campaign("paper_bspline_3_mismatch")
    base = load_scenario(c.base_scenario)
    masses, offsets = [], []
    for i in range(40):
        s, d = make_trial(c, base, i)
        assert s.object == base.object and s.friction == base.friction  # nominal untouched
        masses.append(s.truth.mass / base.object.mass - 1)
        offsets.append(np.hypot(*s.truth.com_offset))
        assert s.truth.floor_patches.size == 0.5 and s.truth.floor_patches.spread == 0.15
        assert s.controller.pose_delay == 0.02
        assert d["truth.mass"] == s.truth.mass
    assert -0.2 <= min(masses) < -0.1 and 0.1 < max(masses) <= 0.2
    assert max(offsets) <= 0.01 and max(offsets) > 0.005


def test_judge_classifies_by_the_campaign_thresholds():
    c = load_campaign("random_tasks")
    good = {
        "allocator_failures": 0,
        "min_robot_clearance_m": 0.01,
        "out_of_contact_fraction": [0.0, 0.01],
        "rms_position_error_m": 0.01,
        "max_position_error_m": 0.03,
    }
    assert judge(good, 0.005, c) == (True, None, [])
    assert judge({**good, "rms_position_error_m": 0.03}, 0.005, c)[1] == "diverged"
    assert judge({**good, "out_of_contact_fraction": [0.0, 0.06]}, 0.005, c)[1] == "lost_contact"
    assert judge({**good, "min_robot_clearance_m": -0.001}, 0.005, c)[1] == "overlap"
    assert judge({**good, "allocator_failures": 2}, 0.005, c)[1] == "allocator"
    # a failed run of a plan that predicted 2 cm is the planner's failure
    assert judge({**good, "rms_position_error_m": 0.03}, 0.02, c)[1] == "plan_untrackable"
    assert judge(good, 0.02, c)[0]  # an untrackable plan that still succeeds succeeds


# -- refusals -----------------------------------------------------------------------


def test_impossible_scenarios_are_refused_naming_the_field():
    s = load_scenario("paper_bspline_3")
    fast = replace(
        s, task={"kind": "piecewise_linear", "points": [[0, 0], [3, 0]], "duration": 2.0}
    )
    with pytest.raises(ConfigError) as info:
        check_feasible(fast)
    assert info.value.field == "task.duration" and "robots.max_speed" in str(info.value)
    with pytest.raises(ConfigError) as info:
        check_feasible(replace(s, optimizer={"knots": 100000}))
    assert info.value.field == "optimizer.knots"
    crowded = replace(s, robots={"count": 30}, baseline_theta=[], paper_theta=[])
    with pytest.raises(ConfigError) as info:
        check_feasible(crowded)
    assert info.value.field == "robots.count"
    check_feasible(s)  # the paper's task is fine


def test_cli_refuses_a_too_fast_task_with_exit_2(tmp_path, capsys):
    path = tmp_path / "fast.yaml"
    path.write_text(
        "task: {kind: piecewise_linear, duration: 2.0, points: [[0, 0], [3, 0]]}\n"
        "robots: {count: 2}\n"
    )
    assert main(["simulate", str(path), "--quiet", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "task.duration" in err and "Traceback" not in err
    assert main(["optimize", "paper_bspline_3", "--knots", "100000"]) == 2
    assert "optimizer.knots" in capsys.readouterr().err


def test_generated_trials_that_are_impossible_are_recorded_as_refused(tmp_path):
    base = tmp_path / "tiny_base.yaml"
    base.write_text(BASE)
    text = _campaign_text(base).replace("{low: 0.04, high: 0.05}", "{low: 0.5, high: 0.6}")
    c = load_campaign(data=text)
    record = run_trial(c, load_scenario(str(base)), 0)
    assert record["failure"] == "refused" and not record["success"]
    assert record["error"]["field"] == "task.duration"
    assert record["metrics"] is None


# -- the engine ---------------------------------------------------------------------


@pytest.mark.slow
def test_trial_records_do_not_depend_on_the_number_of_workers(campaign_file, tmp_path):
    c = load_campaign(str(campaign_file))
    one = run_campaign(c, tmp_path / "one", workers=1, quiet=True)
    two = run_campaign(c, tmp_path / "two", workers=2, quiet=True)
    assert one["trials"] == two["trials"] == 3
    a, b = read_records(tmp_path / "one"), read_records(tmp_path / "two")
    assert sorted(a) == sorted(b) == [0, 1, 2]
    for i in a:
        assert _comparable(a[i]) == _comparable(b[i])
        assert a[i]["metrics"] is not None  # every trial really ran
    assert (tmp_path / "two" / "report.md").is_file()
    assert (tmp_path / "two" / "error_distribution.png").is_file()
    summary = json.loads((tmp_path / "two" / "summary.json").read_text())
    for key in ("trials", "succeeded", "success_rate", "trackable", "trackable_success_rate"):
        assert key in summary
    assert summary["workers"] == 2 and summary["engine"].startswith("ray")


@pytest.mark.slow
def test_a_killed_worker_has_its_trial_retried_and_recorded_once(
    campaign_file, tmp_path, monkeypatch
):
    monkeypatch.setenv(FAULT_ENV, f"kill:1:{tmp_path}")
    c = load_campaign(str(campaign_file))
    run_campaign(c, tmp_path / "out", workers=2, quiet=True)
    assert (tmp_path / ".fault_killed_1").exists()  # the worker running trial 1 did die
    lines = (tmp_path / "out" / TRIALS_FILE).read_text().splitlines()
    trials = [json.loads(line)["trial"] for line in lines]
    assert sorted(trials) == [0, 1, 2]
    record = next(json.loads(line) for line in lines if json.loads(line)["trial"] == 1)
    assert record["failure"] != "error" and record["metrics"] is not None


def test_a_raising_trial_is_recorded_with_its_error(campaign_file, tmp_path, monkeypatch):
    monkeypatch.setenv(FAULT_ENV, "raise:0")
    c = load_campaign(str(campaign_file))
    summary = run_campaign(c, tmp_path / "out", trials=2, quiet=True, engine="inprocess")
    records = read_records(tmp_path / "out")
    assert records[0]["failure"] == "error" and not records[0]["success"]
    assert "fault injected" in records[0]["error"]["message"]
    assert "Traceback" in records[0]["error"]["traceback"]
    assert records[1]["failure"] != "error"  # the campaign went on
    assert summary["failures"]["error"] == 1 and summary["trials"] == 2


def test_an_existing_output_needs_resume(campaign_file, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / TRIALS_FILE).write_text('{"trial": 0}\n')
    with pytest.raises(ConfigError) as info:
        run_campaign(load_campaign(str(campaign_file)), out, quiet=True, engine="inprocess")
    assert info.value.field == "--out"


@pytest.mark.slow
def test_an_interrupted_campaign_resumes_without_losing_or_repeating_trials(
    campaign_file, tmp_path
):
    out = tmp_path / "out"
    command = [sys.executable, "-m", "drake_push.cli", "campaign", str(campaign_file)]
    command += ["--trials", "4", "--workers", "1", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(  # SIGINT at its default in the child: see default_sigint
        command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=default_sigint
    )
    deadline = time.time() + 120
    while time.time() < deadline:
        if (out / TRIALS_FILE).is_file() and (out / TRIALS_FILE).read_text().count("\n") >= 1:
            break
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()
    assert b"--resume" in err
    first = read_records(out)
    assert 1 <= len(first) < 4
    with (out / TRIALS_FILE).open("a") as f:  # a write torn by the interruption
        f.write('{"trial": 3, "seed": [3, ')
    assert main([*command[3:], "--resume"]) == 0
    lines = (out / TRIALS_FILE).read_text().splitlines()
    trials = [json.loads(line)["trial"] for line in lines]
    assert sorted(trials) == [0, 1, 2, 3]  # each trial once, none lost
    for i, record in first.items():  # the finished ones were not run again
        assert json.loads(lines[trials.index(i)]) == record


def test_resume_refuses_another_campaigns_output(campaign_file, tmp_path):
    c = load_campaign(str(campaign_file))
    out = tmp_path / "out"
    run_campaign(c, out, trials=1, quiet=True, engine="inprocess")
    other = load_campaign(data=campaign_file.read_text().replace("seed: 3", "seed: 4"))
    with pytest.raises(ConfigError) as info:
        run_campaign(other, out, resume=True, quiet=True, engine="inprocess")
    assert info.value.field == "--resume"


def test_resume_refuses_when_the_base_scenario_changed(tmp_path):
    base = tmp_path / "tiny_base.yaml"
    base.write_text(BASE)
    path = tmp_path / "tiny.yaml"
    path.write_text(_campaign_text(base))
    out = tmp_path / "out"
    run_campaign(load_campaign(str(path)), out, trials=1, quiet=True, engine="inprocess")
    base.write_text(BASE.replace("mass: 0.3", "mass: 0.35"))  # same campaign file
    with pytest.raises(ConfigError) as info:
        run_campaign(load_campaign(str(path)), out, resume=True, quiet=True, engine="inprocess")
    assert info.value.field == "--resume" and "base scenario" in str(info.value)


def test_a_trial_that_fails_while_being_drawn_is_recorded(monkeypatch, tmp_path):
    import drake_push.campaign.trial as trial

    def broken(*args):
        raise RuntimeError("drawing failed")

    monkeypatch.setattr(trial, "make_trial", broken)
    base = tmp_path / "tiny_base.yaml"
    base.write_text(BASE)
    c = load_campaign(data=_campaign_text(base))
    record = run_trial(c, load_scenario(str(base)), 0)
    assert record["failure"] == "error" and "drawing failed" in record["error"]["message"]
    assert "Traceback" in record["error"]["traceback"]
    assert set(record) >= {"trial", "seed", "metrics", "success", "wall_time_s"}


def test_a_too_fine_patch_floor_is_refused_before_running():
    patches = FloorPatchesConfig(size=0.02, spread=0.1)
    s = replace(load_scenario("paper_bspline_3"), truth={"floor_patches": patches})
    with pytest.raises(ConfigError) as info:
        check_feasible(s)
    assert info.value.field == "truth.floor_patches.size"


def test_a_campaign_file_that_is_not_a_mapping_names_the_campaign():
    with pytest.raises(ConfigError) as info:
        load_campaign(data="[1, 2]")
    assert info.value.field == "campaign"


def test_friction_ranges_need_not_respect_a_combination_rule():
    """Robot-object friction up to 0.6 with object-floor friction from 0.2: every pair of
    coefficients is reachable (drake_push.sim.plant.geometry_friction), so it is accepted."""
    import dataclasses

    from drake_push.campaign.config import Range, validate_campaign

    c = load_campaign("random_tasks")
    g = dataclasses.replace(
        c.generator, object_floor=Range(low=0.2, high=0.3), robot_object=Range(low=0.3, high=0.6)
    )
    validate_campaign(dataclasses.replace(c, generator=g))


@pytest.mark.slow
def test_a_two_node_cluster_gives_the_local_records_and_survives_losing_its_worker(
    campaign_file, tmp_path
):
    """A real Ray cluster of two nodes on this machine (a head and a worker, one CPU
    each, `ray.cluster_utils.Cluster`), joined with `address` as `campaign --address`
    does. The worker node is removed once the first record is written: its trial in
    flight re-runs on the head; every trial is recorded once, and the records equal
    a local instance's."""
    import threading

    from ray.cluster_utils import Cluster

    c = load_campaign(str(campaign_file))
    trials = 6
    local = run_campaign(c, tmp_path / "local", trials=trials, workers=2, quiet=True)
    assert local["trials"] == trials and local["engine"].startswith("ray local")
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
    try:
        worker = cluster.add_node(num_cpus=1)
        cluster.wait_for_nodes()
        out = tmp_path / "cluster"
        removed = threading.Event()

        def remove_worker_after_the_first_record():
            path = out / TRIALS_FILE
            for _ in range(1200):  # at most 120 s
                if path.exists() and path.read_text().strip():
                    cluster.remove_node(worker)
                    removed.set()
                    return
                threading.Event().wait(0.1)

        killer = threading.Thread(target=remove_worker_after_the_first_record, daemon=True)
        killer.start()
        summary = run_campaign(
            c, out, trials=trials, workers=2, address=cluster.address, quiet=True
        )
        killer.join(timeout=5)
        assert removed.is_set()  # the worker node did go away mid-campaign
        assert summary["engine"].startswith("ray cluster")
        lines = (out / TRIALS_FILE).read_text().splitlines()
        got = sorted((json.loads(line) for line in lines), key=lambda r: r["trial"])
        assert [r["trial"] for r in got] == list(range(trials))  # each once, none lost
        local_records = read_records(tmp_path / "local")
        want = [local_records[i] for i in range(trials)]
        assert [_comparable(r) for r in got] == [_comparable(r) for r in want]
    finally:
        cluster.shutdown()
