import json
import subprocess
import sys

import pytest
import yaml

from drake_push.cli import main
from drake_push.scenario import DIAGRAMS_DIR


@pytest.fixture
def small_yaml(tmp_path):
    text = (DIAGRAMS_DIR / "paper_bspline_3.yaml").read_text()
    path = tmp_path / "small.yaml"
    path.write_text(text + "optimizer:\n  knots: 20\n")
    return path


def test_optimize_json(small_yaml, capsys):
    assert main(["optimize", str(small_yaml), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    for key in (
        "theta",
        "cost",
        "cost_tracking",
        "cost_effort",
        "success",
        "status",
        "solver",
        "solve_time_s",
        "min_robot_clearance_m",
        "baseline",
    ):
        assert key in out
    assert out["success"] and out["solver"] == "snopt" and len(out["theta"]) == 3
    assert {"theta", "cost", "converged"} <= set(out["baseline"])
    assert out["baseline"]["cost"] > out["cost"]
    assert out["authority"] > 0 and out["authority_replanned"] is None  # docs/authority.md


def test_optimize_prints_the_plans_authority(small_yaml, capsys):
    assert main(["optimize", str(small_yaml)]) == 0
    line = [x for x in capsys.readouterr().out.splitlines() if x.startswith("wrench authority")]
    assert len(line) == 1 and float(line[0].split()[2]) > 0


@pytest.mark.parametrize(
    "key,value,args,field",
    [
        (None, None, ["--solver", "gurobi"], "optimizer.solver"),
        (None, None, ["--starts", "0"], "--starts"),
        ("object.semi_axis_a", -0.25, [], "object.semi_axis_a"),
        ("object.mass", 0.0, [], "object.mass"),
        ("object.inertia", 0.0, [], "object.inertia"),
        ("robots.radius", 0.0, [], "robots.radius"),
        ("friction.robot_object", -0.2, [], "friction.robot_object"),
        ("robots.count", 30, [], "robots.count"),
        ("task.points", [], [], "task.points"),
        ("task.points", [[0.0, 0.0], [float("nan"), 1.0]], [], "task.points[1]"),
        ("typo_key", 1, [], "typo_key"),
        ("object.mass", "heavy", [], "object.mass"),
    ],
)
def test_bad_input_exits_2_and_names_the_field(tmp_path, capsys, key, value, args, field):
    data = yaml.safe_load((DIAGRAMS_DIR / "paper_bspline_3.yaml").read_text())
    if key is not None:
        *parents, leaf = key.split(".")
        node = data
        for parent in parents:
            node = node[parent]
        node[leaf] = value
        if key == "robots.count":  # else the 3-angle baseline is reported first
            data.pop("baseline_theta")
            data.pop("paper_theta")
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(data))
    assert main(["optimize", str(path), *args]) == 2
    err = capsys.readouterr().err
    assert field in err and "Traceback" not in err


def test_unknown_scenario_name_exits_2(capsys):
    assert main(["optimize", "no_such_scenario"]) == 2
    assert "paper_bspline_3" in capsys.readouterr().err


def test_solver_failure_exits_1(tmp_path, capsys):
    path = tmp_path / "fail.yaml"
    text = (DIAGRAMS_DIR / "paper_bspline_3.yaml").read_text()
    path.write_text(text + "optimizer:\n  knots: 20\n  max_iterations: 1\n")
    assert main(["optimize", str(path)]) == 1
    assert "kIterationLimit" in capsys.readouterr().err


def test_console_script_has_no_traceback_on_bad_input(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("object:\n  mass: -1\n")
    proc = subprocess.run(
        [sys.executable, "-m", "drake_push.cli", "optimize", str(path)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "object.mass" in proc.stderr and "Traceback" not in proc.stderr
