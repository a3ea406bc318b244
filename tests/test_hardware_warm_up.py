"""The compiled kernels loaded before a wall-clock run: after the warm-up, a whole
hardware run calls no kernel for the first time (in a fresh process, where every first
call would compile or load from the cache, and a cold one stalled the first tick 8 s)."""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from drake_push import jit

pytestmark = pytest.mark.slow

SCRIPT = textwrap.dedent(
    """
    import json, sys
    sys.path.insert(0, {tests!r})
    from test_hardware_loop import in_process, short_task
    from drake_push import jit
    from drake_push.hardware.warm_up import warm_up

    scenario, theta = short_task()
    before = jit.compiled_signatures()
    seconds = warm_up(scenario, theta)
    warmed = jit.compiled_signatures()
    run, _ = in_process(scenario, theta)  # the lock step: no warm-up of its own
    run.run()
    after = jit.compiled_signatures()
    print(json.dumps({{"before": before, "warmed": warmed, "after": after,
                      "seconds": seconds, "started": run.task_start_time()}}))
    """
)


@pytest.mark.skipif(not jit.ENABLED, reason="compilation is off: no kernel to load")
def test_after_the_warm_up_a_hardware_run_calls_no_kernel_for_the_first_time():
    script = SCRIPT.format(tests=str(Path(__file__).parent))
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=600, check=True
    )
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert sum(r["before"].values()) == 0  # a fresh process: nothing loaded yet
    assert sum(r["warmed"].values()) >= 5  # the warm-up called the loop's kernels
    new = {k: n for k, n in r["after"].items() if n > r["warmed"].get(k, 0)}
    assert new == {}, f"first called during the run, after the warm-up: {new}"
    assert r["started"] >= 0 and r["seconds"] > 0  # the run did push


def test_the_warm_up_runs_into_the_task_and_stops(monkeypatch):
    from drake_push import simulate
    from drake_push.hardware import warm_up as module
    from drake_push.scenario import load_scenario

    times = []  # (t, the task's start) after every chunk

    class Recording(simulate.PushingSimulation):
        def advance_to(self, t):
            super().advance_to(t)
            times.append((self.time, self.task_start_time()))

    monkeypatch.setattr(simulate, "PushingSimulation", Recording)
    s = load_scenario("small_diagonal_2")
    module.warm_up(s, s.paper_theta, task_time=0.3)
    t, start = times[-1]
    assert start >= 0 and t == pytest.approx(start + 0.3, abs=module.WARM_UP_CHUNK + 1e-9)
    assert all(not (s_ >= 0 and t_ >= s_ + 0.3 + 1e-9) for t_, s_ in times[:-1])


def test_a_failing_simulation_only_shortens_the_warm_up(monkeypatch):
    from drake_push import simulate
    from drake_push.hardware.warm_up import warm_up
    from drake_push.scenario import load_scenario

    class Failing(simulate.PushingSimulation):
        def advance_to(self, t):
            raise RuntimeError("the simulated plant diverged")

    monkeypatch.setattr(simulate, "PushingSimulation", Failing)
    s = load_scenario("small_diagonal_2")
    with pytest.warns(UserWarning, match="stopped early: the simulated plant diverged"):
        assert warm_up(s, s.paper_theta) > 0
