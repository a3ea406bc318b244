"""The optimiser's retry (optimizer.retry_starts): a fixed-contacts plan that is not
trackable, or that no start reached, is planned again from more starts."""

import numpy as np
import pytest

from drake_push.campaign.config import load_campaign
from drake_push.campaign.generator import make_trial
from drake_push.errors import ConfigError, SolverError
from drake_push.planning import contact_optimizer
from drake_push.planning.contact_optimizer import TRACKABLE_PLAN_RMS, optimize_contacts
from drake_push.scenario import load_scenario, replace, validate


class _Plan:
    """A stand-in result with a predicted RMS error [m]."""

    def __init__(self, rms, starts):
        self.rms, self.starts = rms, starts

    def rms_position_error(self):
        return self.rms


def _fake(monkeypatch, outcomes):
    """``_optimize_contacts`` answering from ``outcomes`` (starts -> RMS, or an
    exception), recording the starts of every call."""
    calls = []

    def plan(scenario, *, starts=None, **_):
        starts = starts or scenario.optimizer.starts
        calls.append(starts)
        outcome = outcomes[starts]
        if isinstance(outcome, Exception):
            raise outcome
        return _Plan(outcome, starts)

    monkeypatch.setattr(contact_optimizer, "_optimize_contacts", plan)
    # the authority margin acts after the retry (tests/test_authority.py): not here
    monkeypatch.setattr(contact_optimizer, "_with_authority", lambda scenario, plan, **_: plan)
    return calls


@pytest.fixture
def scenario():
    return load_scenario("paper_bspline_3")


def test_a_trackable_plan_is_returned_without_a_retry(monkeypatch, scenario):
    calls = _fake(monkeypatch, {1: 0.004, 8: 0.001})
    assert optimize_contacts(scenario).starts == 1
    assert calls == [1]


def test_an_untrackable_plan_is_replaced_only_by_a_better_one(monkeypatch, scenario):
    calls = _fake(monkeypatch, {1: 0.05, 8: 0.002})
    assert optimize_contacts(scenario).rms == 0.002 and calls == [1, 8]
    calls = _fake(monkeypatch, {1: 0.05, 8: 0.07})
    assert optimize_contacts(scenario).rms == 0.05 and calls == [1, 8]


def test_a_failed_plan_is_retried_and_the_first_failure_raised_if_both_fail(monkeypatch, scenario):
    first = SolverError("snopt", "kInfeasibleConstraints (SNOPT info 13)", "no start of 1")
    _fake(monkeypatch, {1: first, 8: 0.03})
    assert optimize_contacts(scenario).rms == 0.03  # untrackable, but a plan
    _fake(monkeypatch, {1: first, 8: SolverError("snopt", "kIterationLimit", "no start of 8")})
    with pytest.raises(SolverError, match="info 13"):
        optimize_contacts(scenario)
    calls = _fake(monkeypatch, {1: 0.2, 8: first})
    assert optimize_contacts(scenario).rms == 0.2 and calls == [1, 8]


def test_no_retry_when_off_with_enough_starts_or_a_schedule(monkeypatch, scenario):
    calls = _fake(monkeypatch, {1: 0.05, 8: 0.001, 12: 0.05})
    assert optimize_contacts(replace(scenario, optimizer={"retry_starts": 0})).rms == 0.05
    assert optimize_contacts(scenario, starts=12).rms == 0.05
    assert optimize_contacts(replace(scenario, optimizer={"segments": 2})).rms == 0.05
    assert calls == [1, 12, 1]


def test_retry_starts_must_be_a_non_negative_integer(scenario):
    for bad in (-1, 2.5):
        with pytest.raises(ConfigError, match=r"optimizer\.retry_starts.*integer >= 0"):
            validate(replace(scenario, optimizer={"retry_starts": bad}))


@pytest.mark.slow
def test_a_poor_local_optimum_on_a_box_is_left_for_a_trackable_plan():
    """random_shapes' trial 12 (a 0.37 x 0.32 m box, 2 robots, a straight path) on a
    coarse grid: from the baseline SNOPT ends in an optimum whose own rollout is 11.6 cm
    off (measured); the retry's best start is trackable, at a lower cost, and its first
    start is the same solve."""
    campaign = load_campaign("random_shapes")
    box, _ = make_trial(campaign, load_scenario(campaign.base_scenario), 12)
    box = replace(box, optimizer={"knots": 20})
    once = optimize_contacts(replace(box, optimizer={"retry_starts": 0}), with_baseline=False)
    assert once.rms_position_error() > TRACKABLE_PLAN_RMS  # the set-up
    again = optimize_contacts(box, workers=1, with_baseline=False)
    assert again.starts == box.optimizer.retry_starts == len(again.all_costs)
    assert again.success and again.rms_position_error() <= TRACKABLE_PLAN_RMS
    assert again.cost < once.cost
    assert again.all_costs[0] == pytest.approx(once.cost, rel=1e-9)
    assert np.all(np.isfinite(again.theta))
