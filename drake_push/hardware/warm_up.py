"""The compiled kernels loaded before a run on the wall clock starts.

The controller's per-tick kernels (:mod:`drake_push.jit`) are compiled, or loaded from
numba's on-disk cache, on their first call in a process. In a simulation that first
call only delays the result; against the wall clock it stalls the loop: on a machine
whose cache is cold (a fresh install), the first control tick of ``drake-push run
--hardware`` took 8 s to compile, the newest pose was then 8 s old and the watchdog
stopped every robot at t = 0 (measured: ``tests/test_hardware_e2e.py`` with the cache
deleted). :func:`warm_up` calls every kernel the loop will call before the clock
starts, by running the same scenario's controller against the simulated plant through
its approach and into the task: the same systems with the same types, so the same
machine code. The hardware run (:class:`~drake_push.hardware.run.HardwareRun`) and the
fake hardware's server (:func:`~drake_push.hardware.fake.serve`) call it first.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

from drake_push.scenario import Scenario

WARM_UP_TASK_TIME = 0.5  # run this far into the task (every per-tick kernel has run) [s]
WARM_UP_MAX_TIME = 10.0  # ... or this much simulated time, whichever comes first [s]
WARM_UP_CHUNK = 0.1  # simulated seconds between checks of the task's start [s]


def warm_up(
    scenario: Scenario,
    theta,
    *,
    task_time: float = WARM_UP_TASK_TIME,
    max_time: float = WARM_UP_MAX_TIME,
) -> float:
    """Runs ``scenario``'s closed loop in simulation at the contacts ``theta`` until
    ``task_time`` seconds into the task (or ``max_time`` simulated seconds) and
    returns the wall seconds it took. Nothing of the run is kept; a simulation that
    fails (the simulated plant is not the hardware) ends the warm-up with a warning,
    the kernels it reached loaded."""
    from drake_push.simulate import PushingSimulation  # the simulated loop, built alike

    started = time.perf_counter()
    try:
        sim = PushingSimulation(scenario, theta)
        while sim.time < max_time - 1e-9:
            start = sim.task_start_time()
            if np.isfinite(start) and sim.time >= start + task_time - 1e-9:
                break
            sim.advance_to(min(sim.time + WARM_UP_CHUNK, max_time))
    except Exception as error:  # any failure only shortens the warm-up
        warnings.warn(f"the kernels' warm-up stopped early: {error}", stacklevel=2)
    return time.perf_counter() - started
