"""The controller against the fake hardware in one process, over ``memq://`` LCM, on the
simulator's clock (exactly repeatable): it tracks as ``simulate`` does, the watchdog stops
the robots when the pose stream stops, and a Ctrl-C leaves zero commands."""

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm

from drake_push.hardware.clock import ContextClock
from drake_push.hardware.fake import FakeHardware
from drake_push.hardware.messages import command_values, velocity_command_t
from drake_push.hardware.run import HardwareRun, HardwareStop
from drake_push.scenario import load_scenario, replace
from drake_push.simulate import simulate

pytestmark = pytest.mark.slow


def short_task():
    """small_diagonal_2 on a 0.25 m path in 10 s, at the paper's contacts."""
    s = load_scenario("small_diagonal_2")
    s = replace(s, task={"duration": 10.0, "points": [[0.0, 0.0], [0.0, 0.15], [0.1, 0.25]]})
    return s, np.array(s.paper_theta)


def in_process(scenario, theta):
    lcm, clock = DrakeLcm("memq://"), ContextClock()
    fake = FakeHardware(scenario, theta, lcm=lcm, clock=clock)
    return HardwareRun(scenario, theta, lcm=lcm, clock=clock, companion=fake), lcm


class Listener:
    """The last command message on every command channel, as the robots would see it."""

    def __init__(self, lcm, run):
        self.last = {}
        for channel in run.station.command_channels:
            lcm.Subscribe(channel, lambda data, c=channel: self._got(c, data))

    def _got(self, channel, data):
        self.last[channel] = velocity_command_t.decode(data)


def test_memq_closed_loop_tracks_like_simulate():
    scenario, theta = short_task()
    run, _ = in_process(scenario, theta)
    run.run()
    m = run.result().metrics
    sim = simulate(scenario, theta).metrics
    assert m["watchdog"] is None and m["robots_lost"] == []
    assert m["task_start_time_s"] == pytest.approx(sim["task_start_time_s"], abs=0.1)
    # measured 1.570 cm against simulate's 1.561 cm (max 3.39 against 3.38)
    assert m["rms_position_error_m"] == pytest.approx(sim["rms_position_error_m"], abs=2e-3)
    assert m["max_position_error_m"] == pytest.approx(sim["max_position_error_m"], abs=4e-3)
    assert m["contact_force_mean_N"] is None  # not measured on hardware
    # a pose frame's command goes out three control ticks after it: the lock step hands
    # the frame over on the next tick, then the diagram's two (interface module
    # docstring); every frame arrives (one per tick on the simulator's clock)
    period_ms = 1000 * scenario.controller.period
    assert m["pose_to_command_latency_ms"]["median"] == pytest.approx(3 * period_ms, abs=0.01)
    for stats in m["pose_streams"].values():
        assert stats["lost"] == 0 and stats["received"] >= m["commands_sent"] - 2


def test_watchdog_stops_every_robot_when_the_pose_stream_stops():
    scenario, theta = short_task()
    run, lcm = in_process(scenario, theta)
    listener = Listener(lcm, run)
    cut = {}

    def stop_the_tracker(r):  # from 1 s into the task, the fake hardware stops publishing
        if np.isfinite(r.task_start_time()) and r.time > r.task_start_time() + 1.0:
            cut.setdefault("t", r.time)
            r.companion = None

    with pytest.raises(HardwareStop, match="watchdog"):
        run.run(on_chunk=stop_the_tracker)
    status = run.stopped_at
    age = scenario.hardware.max_pose_age
    assert cut["t"] < status["time"] <= cut["t"] + age + 3 * scenario.controller.period
    run.simulator.AdvanceTo(run.time + 0.25)  # the controller ticks on: the trip holds
    lcm.HandleSubscriptions(0)
    logs = run.logs()
    sent = logs["sent_commands"]
    moving = np.abs(sent).max(axis=1) > 0
    assert moving[logs["command_time"] < cut["t"]].any()  # the robots were commanded before ...
    after = logs["command_time"] > status["time"] + scenario.controller.period
    assert after.any() and not moving[after].any()  # ... and zero after the trip
    for msg in listener.last.values():
        np.testing.assert_array_equal(command_values(msg), [0.0, 0.0])


@pytest.mark.parametrize("error", [KeyboardInterrupt, RuntimeError])
def test_ctrl_c_or_an_exception_leaves_zero_commands(error):
    scenario, theta = short_task()
    run, lcm = in_process(scenario, theta)
    listener = Listener(lcm, run)
    seen_moving = []

    def interrupt(r):
        lcm.HandleSubscriptions(0)
        seen_moving.append(max(np.abs(command_values(m)).max() for m in listener.last.values()))
        if np.isfinite(r.task_start_time()):
            raise error

    with pytest.raises(error):
        run.run(on_chunk=interrupt)
    assert max(seen_moving) > 0.01  # the robots were driving when the Ctrl-C came
    lcm.HandleSubscriptions(0)
    assert set(listener.last) == set(run.station.command_channels)
    for msg in listener.last.values():
        np.testing.assert_array_equal(command_values(msg), [0.0, 0.0])
        assert msg.seq == -1  # the run's stop message, not a tick's
