"""One campaign trial: optimise Theta* on the nominal model, simulate against the truth,
judge it (SPEC section 9). :func:`run_trial` never raises: whatever happens ends up in
the returned record.

Failure modes, the first that applies (``violations`` lists every criterion missed):

- ``refused``: the drawn scenario is invalid or impossible (:mod:`drake_push.feasibility`,
  or the plant builder, e.g. a patch grid too fine); it is not run (or stops there);
- ``error``: the trial raised (message and traceback recorded), the planner failed
  (its status recorded), or the fault injection below fired;
- ``plan_untrackable``: the run failed and the optimiser's own rollout already
  predicted more than ``success.trackable_plan_rms`` RMS: the planner's failure;
- ``allocator``: an allocation QP failed at least once;
- ``overlap``: two robots touched (minimum robot-robot clearance <= 0);
- ``lost_contact``: a robot was in contact less than ``success.min_contact_fraction``
  of the task (or the robots never reached their contacts, for a trackable plan);
- ``diverged``: RMS or maximum position error over its bound.

The simulation's own random source (the pose noise) is seeded with the trial index ``i``
alone, so two campaigns that differ only in ``seed`` share their noise realisations.

Fault injection for tests: ``DRAKE_PUSH_CAMPAIGN_FAULT=raise:I`` makes trial I raise,
``kill:I:DIR`` makes the process running trial I exit at once, the first time only
(a marker file in DIR remembers it), as a crashed worker would.
"""

import math
import os
import time
import traceback
from pathlib import Path

import numpy as np
import yaml

from drake_push.campaign.config import CampaignConfig
from drake_push.campaign.generator import make_trial
from drake_push.errors import ConfigError, SimulationError, SolverError
from drake_push.scenario import Scenario, dump_scenario

FAILURE_MODES = (
    "refused",
    "error",
    "plan_untrackable",
    "allocator",
    "overlap",
    "lost_contact",
    "diverged",
)
FAULT_ENV = "DRAKE_PUSH_CAMPAIGN_FAULT"
PATH_SAMPLE_PERIOD = 0.5  # the record keeps the paths at this period [s]


def _inject_fault(index: int) -> None:
    spec = os.environ.get(FAULT_ENV, "")
    if not spec:
        return
    kind, _, rest = spec.partition(":")
    target, _, where = rest.partition(":")
    if not target or int(target) != index:
        return
    if kind == "raise":
        raise RuntimeError(f"fault injected by {FAULT_ENV}={spec}")
    if kind == "kill":
        marker = Path(where or ".") / f".fault_killed_{index}"
        if not marker.exists():
            marker.touch()
            os._exit(17)


def _paths(result) -> dict:
    """The task-window paths, sampled every :data:`PATH_SAMPLE_PERIOD` s, for pictures
    (from the first start of the task clock: a robot loss pauses it)."""
    logs = result.logs
    t = logs["time"] - result.metrics["task_start_time_s"]
    end = result.task_start_time - result.metrics["task_start_time_s"]  # the pauses
    window = (t >= 0) & (t <= end + result.metrics["task_duration_s"] + 1e-9)
    idx = np.flatnonzero(window)
    if len(idx) == 0:
        return {}
    step = max(round(PATH_SAMPLE_PERIOD / max(np.median(np.diff(t)), 1e-9)), 1)
    idx = np.unique(np.concatenate([idx[::step], idx[-1:]]))
    return {
        "t": np.round(t[idx], 4).tolist(),
        "desired": np.round(logs["desired_pose"][idx], 5).tolist(),
        "actual": np.round(logs["true_pose"][idx], 5).tolist(),
        "robots": np.round(logs["robot_positions"][idx], 4).tolist(),
    }


def judge(
    metrics: dict, plan_rms: float, campaign: CampaignConfig
) -> tuple[bool, str | None, list]:
    """``(success, failure mode, violated criteria)`` of a finished run."""
    s = campaign.success
    violations = []
    if metrics["allocator_failures"] > 0:
        violations.append("allocator")
    clearance = metrics["min_robot_clearance_m"]
    if clearance is not None and clearance <= 0:
        violations.append("overlap")
    contact = 1.0 - np.asarray(metrics["out_of_contact_fraction"])
    if np.any(contact < s.min_contact_fraction):
        violations.append("lost_contact")
    if (
        metrics["rms_position_error_m"] >= s.max_rms_position_error
        or metrics["max_position_error_m"] >= s.max_position_error
        or not math.isfinite(metrics["rms_position_error_m"])
    ):
        violations.append("diverged")
    if not violations:
        return True, None, []
    if plan_rms > s.trackable_plan_rms:
        return False, "plan_untrackable", violations
    return False, violations[0], violations


def empty_record(campaign: CampaignConfig, index: int) -> dict:
    """The record of trial ``index`` before anything is known (every key present)."""
    return {
        "trial": index,
        "seed": [campaign.seed, index],
        "scenario": None,
        "drawn": {},
        "theta": None,
        "plan_rms_position_error_m": None,
        "plan_orientation": None,  # a no-slip team's plan: "holding" or "turning" (no_slip.py)
        "plan_starts": None,  # the starts of the plan kept (more: optimizer.retry_starts')
        # the plan's wrench authority and its re-plan within narrowed cones (None: not
        # needed; True: kept; False: tried, not kept), optimizer.authority_margin
        "plan_authority": None,
        "plan_authority_replanned": None,
        "trackable": None,
        "metrics": None,
        "success": False,
        "failure": None,
        "violations": [],
        "error": None,
        "warnings": [],  # drake_push.feasibility's (a start or end faster than the robots)
        "wall_time_s": None,
    }


def _error(error: Exception) -> dict:
    return {"message": f"{type(error).__name__}: {error}", "traceback": traceback.format_exc()}


def run_trial(campaign: CampaignConfig, base: Scenario, index: int) -> dict:
    """Trial ``index`` of ``campaign`` (base scenario ``base``), as a JSON-able record."""
    from drake_push.feasibility import check_feasible
    from drake_push.planning.contact_optimizer import optimize_contacts, schedule_of
    from drake_push.simulate import PushingSimulation

    start = time.perf_counter()
    record = empty_record(campaign, index)
    try:
        scenario, record["drawn"] = make_trial(campaign, base, index)
        record["scenario"] = yaml.safe_load(dump_scenario(scenario))
        record["warnings"] = check_feasible(scenario)
    except ConfigError as error:
        record.update(failure="refused", error={"message": str(error), "field": error.field})
        record["wall_time_s"] = time.perf_counter() - start
        return record
    except Exception as error:  # drawing the trial itself failed
        record.update(failure="error", error=_error(error))
        record["wall_time_s"] = time.perf_counter() - start
        return record
    try:
        _inject_fault(index)
        plan = optimize_contacts(scenario, with_baseline=False, workers=1)
        record["theta"] = schedule_of(plan).tolist()  # (n,), or a schedule's (K, n)
        plan_rms = plan.rms_position_error()
        record["plan_rms_position_error_m"] = plan_rms
        record["trackable"] = plan_rms <= campaign.success.trackable_plan_rms
        record["plan_status"] = plan.status
        record["plan_orientation"] = plan.orientation or None
        record["plan_starts"] = plan.starts
        record["plan_authority"] = plan.authority
        record["plan_authority_replanned"] = plan.authority_replanned
        sim = PushingSimulation(scenario, schedule_of(plan), seed=index)
        try:
            sim.run(settle_time=campaign.settle_time)
        except SimulationError as error:  # the robots never reached their contacts
            mode = "lost_contact" if record["trackable"] else "plan_untrackable"
            record.update(
                failure=mode,
                violations=["lost_contact"],
                error={"message": str(error), "traceback": None},
            )
            return record
        result = sim.result()
        record["metrics"] = result.metrics
        record["path"] = _paths(result)
        record["success"], record["failure"], record["violations"] = judge(
            result.metrics, plan_rms, campaign
        )
    except ConfigError as error:  # found out late (e.g. by the plant builder): not run
        record.update(failure="refused", error={"message": str(error), "field": error.field})
    except SolverError as error:
        record.update(failure="error", error={"message": str(error), "traceback": None})
    except Exception as error:
        record.update(failure="error", error=_error(error))
    finally:
        record["wall_time_s"] = time.perf_counter() - start
    return record
