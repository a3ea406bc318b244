"""The campaign report's plan-against-loop check, from synthetic trial records."""

import json
import math

import pytest

from drake_push.campaign.config import load_campaign
from drake_push.campaign.report import (
    PLAN_GAP_MIN_RMS,
    PLAN_GAP_RATIO,
    _markdown,
    plan_loop_gaps,
    summarise,
    write_report,
)
from drake_push.campaign.runner import CAMPAIGN_FILE, TRIALS_FILE, identity, rewrite_report
from drake_push.cli import main

STEP = 2.0**-7  # 7.8125 mm: 3 x STEP is exact in binary, so the ratio boundary is exact


def _record(i, plan, loop, *, success=False, failure="diverged", metrics=True):
    record = {
        "trial": i,
        "seed": [0, i],
        "drawn": {"mass_kg": 0.3 + 0.01 * i, "path_kind": "arc"},
        "plan_rms_position_error_m": plan,
        "trackable": plan is not None and plan <= 0.01,
        "success": success,
        "failure": None if success else failure,
        "violations": [],
        "error": {"message": "SolverError: no plan"} if failure == "error" else None,
    }
    if metrics:
        record["metrics"] = {
            "rms_position_error_m": loop,
            "max_position_error_m": 2.5 * loop,
            "out_of_contact_fraction": [0.01, 0.02 + 0.001 * i],
            "sim_time_s": 10.0,
        }
    else:
        record["metrics"] = None
    return record


@pytest.fixture
def records():
    return [
        _record(0, 0.001, 0.02),  # 20x and 2 cm: a gap
        _record(1, STEP, 3 * STEP),  # exactly 3x (2.3 cm): on the boundary, not listed
        _record(2, STEP, 3 * STEP * (1 + 1e-9)),  # just over 3x: a gap
        _record(3, 0.001, 0.01),  # 10x but exactly 1 cm: on the boundary, not listed
        _record(4, 0.001, 0.01 * (1 + 1e-9)),  # 10x and just over 1 cm: a gap
        _record(5, 0.0001, 0.009),  # 90x but under 1 cm: not listed
        _record(6, 0.01, 0.025),  # 2.5 cm but only 2.5x: not listed
        _record(7, 0.0, 0.015, success=True),  # a plan of 0 RMS, the loop 1.5 cm: a gap
        _record(8, 0.002, 0.003, success=True),  # the loop as planned: not listed
        _record(9, None, 0.05, failure="error"),  # no plan: not compared
        _record(10, 0.001, None, failure="lost_contact", metrics=False),  # never ran: idem
    ]


def test_the_rule_lists_exactly_the_trials_over_both_bounds(records):
    assert (PLAN_GAP_RATIO, PLAN_GAP_MIN_RMS) == (3.0, 0.01)
    gaps = plan_loop_gaps(records)
    assert [g["trial"] for g in gaps] == [0, 2, 4, 7]
    first = gaps[0]
    assert first["plan_rms_m"] == 0.001 and first["loop_rms_m"] == 0.02
    assert first["ratio"] == pytest.approx(20.0)
    assert first["max_position_error_m"] == pytest.approx(0.05)
    assert first["worst_out_of_contact"] == pytest.approx(0.02)
    assert first["failure"] == "diverged" and not first["success"]
    assert first["drawn"] == {"mass_kg": 0.3, "path_kind": "arc"}
    assert gaps[3]["ratio"] is None  # a plan of 0 RMS
    blown = plan_loop_gaps([_record(11, 0.002, math.inf)])  # a non-finite loop RMS: listed
    assert [g["trial"] for g in blown] == [11]


def test_the_summary_and_the_report_carry_the_gaps(records, tmp_path):
    c = load_campaign("random_tasks")
    s = write_report(
        c, tmp_path, records, wall_time_s=1.0, workers=1, engine="test", ran_now=range(11)
    )
    gap = s["plan_loop_gap"]
    assert gap["ratio_above"] == 3.0 and gap["rms_above_m"] == 0.01
    assert gap["compared"] == 9  # trials 9 and 10 have no plan or no run
    assert [g["trial"] for g in gap["trials"]] == [0, 2, 4, 7]
    saved = json.loads((tmp_path / "summary.json").read_text())
    assert [g["trial"] for g in saved["plan_loop_gap"]["trials"]] == [0, 2, 4, 7]
    text = (tmp_path / "report.md").read_text()
    assert "## Plan against loop" in text
    assert "4 of the 9 simulated trials have loop RMS > 3 x the plan's and > 1 cm" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "arc" in line]
    assert [int(row.split("|")[1]) for row in rows] == [0, 2, 4, 7]
    assert (
        "| 0 | 0.100 | 2.00 | 20.0 | 5.00 | 0.020 | diverged | mass_kg 0.3, path_kind arc |" in text
    )
    assert "| 7 | 0.000 | 1.50 | - | 3.75 | 0.027 | none (success) |" in text
    assert "| 2 | 0.781 | 2.34 | 3.0 | 5.86 | 0.022 | diverged |" in text
    assert (tmp_path / "plan_vs_loop.png").stat().st_size > 10_000
    assert "![plan_vs_loop.png](plan_vs_loop.png)" in text


def test_a_campaign_without_gaps_says_so():
    c = load_campaign("random_tasks")
    records = [_record(0, 0.001, 0.002, success=True), _record(1, 0.004, 0.011)]
    s = summarise(c, records, wall_time_s=1.0, workers=1, engine="test", ran_now=set())
    assert s["plan_loop_gap"]["trials"] == [] and s["plan_loop_gap"]["compared"] == 2
    text = _markdown(s, records, c, [])
    assert "None of the 2 simulated trials has loop RMS > 3 x the plan's and > 1 cm" in text


def test_the_report_is_rewritten_from_a_campaign_directory(records, tmp_path, capsys):
    c = load_campaign("random_tasks")
    out = tmp_path / "campaign"
    out.mkdir()
    assert main(["campaign", "random_tasks", "--out", str(out), "--report"]) == 2
    assert "--report" in capsys.readouterr().err  # no trials there
    (out / CAMPAIGN_FILE).write_text(identity(c))
    (out / TRIALS_FILE).write_text("".join(json.dumps(r) + "\n" for r in records))
    old = {"wall_time_s": 123.0, "trials_run_now": 12, "workers": 2, "engine": "ray local"}
    (out / "summary.json").write_text(json.dumps(old))
    assert main(["campaign", "random_tasks", "--out", str(out), "--report"]) == 0
    assert "4 of 9 simulated trials" in capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert s["wall_time_s"] == 123.0 and s["workers"] == 2 and s["engine"] == "ray local"
    assert [g["trial"] for g in s["plan_loop_gap"]["trials"]] == [0, 2, 4, 7]
    assert (out / "plan_vs_loop.png").is_file() and (out / "report.md").is_file()
    (out / CAMPAIGN_FILE).write_text("name: another\n")
    with pytest.raises(Exception, match="different campaign"):
        rewrite_report(c, out)


def test_the_report_says_which_allocation_qp_ran():
    c = load_campaign("random_tasks")
    records = [_record(i, 0.001, 0.002 * (i + 1), success=i != 2) for i in range(4)]
    for r, weighed in zip(records, (True, True, True, False), strict=True):
        r["metrics"]["allocator_weighs_motion"] = weighed
    records.append(_record(4, 0.001, 0.004, success=True))  # an older record: no metric
    s = summarise(c, records, wall_time_s=1.0, workers=1, engine="test", ran_now=set())
    motion, wrench = s["by_allocator"]["motion"], s["by_allocator"]["wrench"]
    assert (motion["run"], motion["succeeded"]) == (3, 2)
    assert motion["rms_median_m"] == pytest.approx(0.004)  # of 0.002, 0.004, 0.006
    assert (wrench["run"], wrench["succeeded"], wrench["success_rate"]) == (1, 1, 1.0)
    text = _markdown(s, records, c, [])
    assert "motion-weighted: 3 trials, 2 succeeded (66.7 %), RMS median 0.40 cm" in text
    assert "the paper's QP: 1 trial, 1 succeeded (100.0 %), RMS median 0.80 cm" in text
    old = summarise(c, records[4:], wall_time_s=1.0, workers=1, engine="test", ran_now=set())
    assert "allocation QP" not in _markdown(old, records[4:], c, [])  # nothing to say


def test_the_report_lists_the_plans_the_authority_margin_re_planned():
    c = load_campaign("random_shapes")
    records = [_record(i, 0.001, 0.002, success=i != 1) for i in range(5)]
    for r, replanned in zip(records, (True, True, False, None, None), strict=True):
        r["plan_authority_replanned"] = replanned
    del records[4]["plan_authority_replanned"]  # an older record: no field
    s = summarise(c, records, wall_time_s=1.0, workers=1, engine="test", ran_now=set())
    assert s["authority_margin"] == {
        "kept": {"trials": [0, 1], "succeeded": 1},
        "not_kept": {"trials": [2], "succeeded": 1},
    }
    text = _markdown(s, records, c, [])
    assert "the re-plan kept 2 (1 succeeded; trials 0, 1)" in text
    assert "the first plan kept 1 (1 succeeded; trial 2)" in text
    none = summarise(c, records[3:], wall_time_s=1.0, workers=1, engine="test", ran_now=set())
    assert "authority_margin`" not in _markdown(none, records[3:], c, [])  # nothing to say
