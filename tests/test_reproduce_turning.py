"""reproduce's runs with the paper's orientation weight (synthetic logs: no simulation)."""

from types import SimpleNamespace

import numpy as np
import pytest

from drake_push.reproduce import (
    PAPER_Q_ORIENTATION,
    PAPER_TASKS,
    _experiments,
    _turning_figure,
    turning_summary,
)


def _result(plan_turn, loop_turn, out, rms=0.005, maximum=0.02):
    t = np.linspace(-2.0, 12.0, 141)  # 2 s of approach, a 10 s task, 2 s after it
    s = np.clip(t / 10.0, 0.0, 1.0)
    zeros = np.zeros_like(t)
    desired = np.column_stack([zeros, s, plan_turn * np.sin(np.pi * s)])
    # the loop turns furthest outside the task window too: that must not count
    true = np.column_stack([zeros, s, loop_turn * np.sin(np.pi * s) + 5.0 * (t > 10.5)])
    return SimpleNamespace(
        logs={"time": t + 3.0, "desired_pose": desired, "true_pose": true},
        task_start_time=3.0,
        metrics={
            "task_duration_s": 10.0,
            "rms_orientation_error_vs_reference_rad": 0.1,
            "rms_position_error_m": rms,
            "max_position_error_m": maximum,
            "out_of_contact_fraction": out,
            "allocator_failures": 0,
            "min_robot_clearance_m": 0.01,
        },
    )


def test_every_paper_task_is_also_run_with_the_papers_orientation_weight():
    runs = {r.key: r for r in _experiments()}
    for name, figure in PAPER_TASKS:
        run = runs[f"{name}_turning"]
        assert run.scenario.optimizer.q_orientation == PAPER_Q_ORIENTATION
        assert run.contacts == "optimal" and run.figure == figure
        # the same task and object as the default-weight run
        assert run.scenario.task == runs[f"{name}_optimal"].scenario.task
        assert run.scenario.object == runs[f"{name}_optimal"].scenario.object


def test_turning_summary_reads_the_most_turned_headings_within_the_task():
    got = turning_summary(_result(-1.0, -1.2, [0.01, 0.02]), plan_rms=0.002)
    assert got["plan_turn_rad"] == pytest.approx(-1.0, abs=1e-3)
    assert got["loop_turn_rad"] == pytest.approx(-1.2, abs=1e-3)  # not the 5 rad after it
    assert got["worst_out_of_contact"] == pytest.approx(0.02)
    assert got["rms_orientation_error_vs_plan_rad"] == 0.1
    assert got["success"] and got["violations"] == []


@pytest.mark.parametrize(
    "out, rms, maximum, violation",
    [
        ([0.01, 0.06], 0.005, 0.02, "lost_contact"),  # a robot in contact 94 % < 95 %
        ([0.01, 0.02], 0.021, 0.03, "diverged"),  # RMS >= 2 cm
        ([0.01, 0.02], 0.005, 0.051, "diverged"),  # max >= 5 cm
    ],
)
def test_turning_summary_judges_spec_9(out, rms, maximum, violation):
    got = turning_summary(_result(-1.0, -1.0, out, rms, maximum), plan_rms=0.002)
    assert not got["success"] and got["violations"] == [violation]


def test_turning_figure_draws_every_paper_task(tmp_path):
    runs = {
        f"{name}_turning": SimpleNamespace(result=_result(-1.0, -1.1, [0.0, 0.0]))
        for name, _ in PAPER_TASKS
    }
    assert _turning_figure(runs, tmp_path) == "turning.png"
    assert (tmp_path / "turning.png").stat().st_size > 10_000
