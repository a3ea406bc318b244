"""The hardware interface's pieces, each alone: the clocks, the pose receiver, the
command sender and receiver, the watchdog, the wire figures and the hardware section."""

import numpy as np
import pytest
from pydrake.common.value import AbstractValue

from drake_push.errors import ConfigError
from drake_push.hardware.clock import ContextClock, WallClock
from drake_push.hardware.interface import CommandReceiver, CommandSender, PoseReceiver
from drake_push.hardware.messages import command_message, command_values, pose_message
from drake_push.hardware.run import command_latency
from drake_push.hardware.velocity import StampedVelocityEstimator, stamped_slope
from drake_push.hardware.watchdog import PoseWatchdog
from drake_push.hardware.wire import stream_stats
from drake_push.scenario import command_channels, load_scenario, replace, robot_pose_channels

PERIOD = 1.0 / 128
TASK = "task: {kind: piecewise_linear, points: [[0, 0], [0, 1]]}\n"


class FakeTime:
    """A wall clock the test sets by hand [s]."""

    def __init__(self, now=1000.0):
        self.now = now

    def __call__(self):
        return self.now


def test_wall_clock_ages_are_in_the_scenario_time():
    t = FakeTime()
    clock = WallClock(0.5, source=t)
    stamp = clock.now_utime()
    t.now += 0.2
    assert clock.age(None, stamp) == pytest.approx(0.1)  # half speed: 0.2 s wall = 0.1 s
    assert clock.stamp(None, ago=0.1) == stamp  # 0.1 s of the scenario = 0.2 s wall ago
    assert clock.wall_seconds(1.0) == 2.0
    with pytest.raises(ValueError, match="rate"):
        WallClock(1.5)


def _tripped(watchdog, context):
    watchdog.CalcForcedDiscreteVariableUpdate(
        context, state := context.get_discrete_state().Clone()
    )
    context.SetDiscreteState(state)
    return watchdog.get_stop_output_port().Eval(context)[0]


def test_watchdog_trips_on_a_stale_pose_and_stays_tripped():
    t = FakeTime()
    clock = WallClock(source=t)
    watchdog = PoseWatchdog(2, clock=clock, max_age=0.1, period=PERIOD)
    context = watchdog.CreateDefaultContext()
    stamp = clock.now_utime()
    watchdog.get_pose_utimes_input_port().FixValue(context, [stamp, stamp])
    t.now += 0.09
    assert _tripped(watchdog, context) == 0.0
    watchdog.get_pose_utimes_input_port().FixValue(context, [stamp, clock.now_utime()])
    t.now += 0.02  # stream 0 is now 0.11 s old, stream 1 0.02 s
    assert _tripped(watchdog, context) == 1.0
    status = watchdog.get_status_output_port().Eval(context)
    assert status[2] == 0 and status[3] == pytest.approx(0.11)
    watchdog.get_pose_utimes_input_port().FixValue(context, [clock.now_utime()] * 2)
    assert _tripped(watchdog, context) == 1.0  # fresh poses do not re-arm it


def test_watchdog_at_half_speed_allows_twice_the_wall_time():
    t = FakeTime()
    clock = WallClock(0.5, source=t)
    watchdog = PoseWatchdog(1, clock=clock, max_age=0.1, period=PERIOD)
    context = watchdog.CreateDefaultContext()
    watchdog.get_pose_utimes_input_port().FixValue(context, [clock.now_utime()])
    t.now += 0.19
    assert _tripped(watchdog, context) == 0.0
    t.now += 0.02
    assert _tripped(watchdog, context) == 1.0


def test_watchdog_trips_on_a_stream_that_never_delivered():
    watchdog = PoseWatchdog(2, clock=ContextClock(), max_age=0.1, period=PERIOD)
    context = watchdog.CreateDefaultContext()
    watchdog.get_pose_utimes_input_port().FixValue(context, [1_000_000, 0])
    assert _tripped(watchdog, context) == 1.0
    assert watchdog.get_status_output_port().Eval(context)[2] == 1


def _update(system, context):
    state = context.get_discrete_state().Clone()
    system.CalcForcedDiscreteVariableUpdate(context, state)
    context.SetDiscreteState(state)


def _messages(system, context, frames):
    for k, msg in enumerate(frames):
        system.get_message_input_port(k).FixValue(context, AbstractValue.Make(msg))


def test_pose_receiver_hands_each_frame_over_once_and_holds_the_newest_valid():
    receiver = PoseReceiver(1, period=PERIOD)
    context = receiver.CreateDefaultContext()
    _messages(receiver, context, [pose2(1.0, 2.0, 0.5, 10), pose2(3.0, 4.0, 0.1, 11)])
    measured = receiver.get_measured_object_pose_output_port()
    np.testing.assert_array_equal(measured.Eval(context), [1.0, 2.0, 0.5])
    _update(receiver, context)
    assert np.all(np.isnan(measured.Eval(context)))  # the same frame: taken in already
    assert receiver.get_object_pose_utime_output_port().Eval(context)[0] == 10
    # the object is lost in the next frame: no measurement, the held pose stays
    _messages(receiver, context, [pose2(np.nan, 0.0, 0.0, 20), pose2(3.5, 4.0, 0.2, 21)])
    assert np.all(np.isnan(measured.Eval(context)))
    np.testing.assert_array_equal(receiver.get_object_pose_output_port().Eval(context), [1, 2, 0.5])
    np.testing.assert_array_equal(
        receiver.get_robot_positions_output_port().Eval(context), [3.5, 4]
    )
    np.testing.assert_array_equal(receiver.get_pose_utimes_output_port().Eval(context), [10, 21])
    _update(receiver, context)
    np.testing.assert_array_equal(receiver.get_robot_headings_output_port().Eval(context), [0.2])


def pose2(x, y, theta, utime):
    return pose_message([x, y, theta], utime=utime, seq=utime)


def _sender(drive="holonomic"):
    sender = CommandSender(drive, 2, clock=ContextClock(), period=PERIOD)
    context = sender.CreateDefaultContext()
    sender.get_commands_input_port().FixValue(context, [0.1, 0.2, np.nan, 0.4])
    sender.get_object_pose_utime_input_port().FixValue(context, [777])
    return sender, context


def test_command_sender_sends_the_commands_and_zero_when_stopped():
    sender, context = _sender()
    sender.get_stop_input_port().FixValue(context, [0.0])
    first = sender.get_command_output_port(0).Eval(context)
    np.testing.assert_array_equal(command_values(first), [0.1, 0.2])
    second = sender.get_command_output_port(1).Eval(context)
    np.testing.assert_array_equal(command_values(second), [0.0, 0.0])  # a NaN command: stop
    assert first.pose_utime == 0  # no pose taken in yet
    _update(sender, context)
    assert sender.get_command_output_port(0).Eval(context).pose_utime == 777
    sender.get_stop_input_port().FixValue(context, [1.0])
    for i in range(2):
        np.testing.assert_array_equal(
            command_values(sender.get_command_output_port(i).Eval(context)), [0.0, 0.0]
        )
    np.testing.assert_array_equal(sender.get_sent_commands_output_port().Eval(context), [0] * 4)


def test_command_receiver_stops_a_robot_whose_command_is_old():
    receiver = CommandReceiver("differential", 2, clock=ContextClock(offset=0), timeout=0.1)
    context = receiver.CreateDefaultContext()
    context.SetTime(1.0)
    fresh = command_message("differential", [3.0, 4.0], utime=950_000, seq=1, pose_utime=0)
    old = command_message("differential", [5.0, 6.0], utime=850_000, seq=1, pose_utime=0)
    receiver.get_command_input_port(0).FixValue(context, AbstractValue.Make(fresh))
    receiver.get_command_input_port(1).FixValue(context, AbstractValue.Make(old))
    np.testing.assert_array_equal(receiver.get_commands_output_port().Eval(context), [3, 4, 0, 0])
    np.testing.assert_allclose(receiver.get_command_ages_output_port().Eval(context), [0.05, 0.15])


def test_stream_stats_counts_lost_late_and_stop_messages():
    arrival = np.array([0, 8, 16, 40, 48, 49]) * 1000  # us; a 24 ms gap
    utime = arrival - 500
    seq = np.array([0, 1, 2, 5, 6, -1])  # 3 and 4 lost; the last is a stop
    rows = np.column_stack([arrival, utime, seq, utime - 1500])
    stats = stream_stats(rows, interval=0.008)
    assert (stats["received"], stats["stops"], stats["lost"], stats["late"]) == (5, 1, 2, 1)
    assert stats["max_gap_ms"] == 24.0
    assert stats["transport_ms"]["median"] == 0.5
    assert stats["pose_to_arrival_ms"]["median"] == 2.0


def test_command_latency_skips_ticks_without_a_pose():
    stamps = np.array([[1000, 0], [11000, 1000], [21000, 3000]])
    latency = command_latency(stamps)
    assert latency["commands"] == 2 and latency["median"] == 14.0 and latency["max"] == 18.0


def test_hardware_section_defaults_and_errors_name_the_field():
    s = load_scenario("paper_bspline_3")
    assert robot_pose_channels(s) == ["PUSH_ROBOT_0_POSE", "PUSH_ROBOT_1_POSE", "PUSH_ROBOT_2_POSE"]
    assert command_channels(s)[2] == "PUSH_ROBOT_2_COMMAND"
    bad = {
        "hardware.rate": {"rate": 0.0},
        "hardware.max_pose_age": {"max_pose_age": 0.01},
        "hardware.robot_pose_channels": {"robot_pose_channels": ["A", "B"]},
        "hardware.startup_timeout": {"startup_timeout": -1.0},
    }
    for field, values in bad.items():
        with pytest.raises(ConfigError, match=field.replace(".", r"\.")):
            replace(s, hardware=values)
    with pytest.raises(ConfigError, match="own name"):
        replace(s, hardware={"command_channels": ["PUSH_OBJECT_POSE", "B", "C"]})
    with pytest.raises(ConfigError, match=r"hardware\.rate"):
        load_scenario(data=TASK + "hardware: {rate: 2.0}\n")
    with pytest.raises(ConfigError, match=r"hardware\.max_age"):
        load_scenario(data=TASK + "hardware: {max_age: 2.0}\n")


def test_cli_refuses_bad_hardware_options(capsys):
    from drake_push.cli import main

    assert (
        main(["run", "small_diagonal_2", "--hardware", "--contacts", "paper", "--rate", "3"]) == 2
    )
    assert "--rate" in capsys.readouterr().err
    code = main(["fake-hardware", "small_diagonal_2", "--contacts", "paper", "--duration", "-1"])
    assert code == 2 and "--duration" in capsys.readouterr().err


def test_run_without_poses_names_the_silent_channels(tmp_path, capsys):
    from drake_push.cli import main
    from drake_push.scenario import dump_scenario

    s = replace(load_scenario("small_diagonal_2"), hardware={"startup_timeout": 0.2})
    path = tmp_path / "silent.yaml"
    path.write_text(dump_scenario(s))
    args = ["run", str(path), "--hardware", "--contacts", "paper", "--lcm-url", "memq://"]
    assert main([*args, "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "no valid pose on PUSH_OBJECT_POSE, PUSH_ROBOT_0_POSE, PUSH_ROBOT_1_POSE" in err
    assert not (tmp_path / "out").exists()


def test_stamped_slope_is_exact_on_a_straight_line_at_uneven_stamps():
    stamps = np.array([0.0, 0.007, 0.0165, 0.024])
    positions = np.array([0.1, -0.2]) + np.outer(stamps, [0.05, 0.02])
    np.testing.assert_allclose(stamped_slope(stamps, positions), [0.05, 0.02], atol=1e-12)
    np.testing.assert_array_equal(stamped_slope(stamps[:1], positions[:1]), [0.0, 0.0])


def test_velocity_estimator_uses_the_stamps_not_the_ticks():
    # frames taken every 8 ms, arriving unevenly: two on one tick (the first never seen),
    # none on the next; at half speed 8 ms of wall time is 4 ms of the scenario's time
    estimator = StampedVelocityEstimator(1, period=PERIOD, rate=0.5, window=3)
    context = estimator.CreateDefaultContext()
    v = np.array([0.04, -0.01])  # [m/s] in the scenario's time
    for k in (0, 1, 3, 4, 4, 6):  # frame numbers as they are there on each tick
        t_wall = 0.008 * k
        x, y = v * t_wall * 0.5
        msg = pose_message([x, y, 0.0], utime=1_000_000 + round(t_wall * 1e6), seq=k)
        estimator.get_message_input_port(0).FixValue(context, AbstractValue.Make(msg))
        _update(estimator, context)
    np.testing.assert_allclose(estimator.get_velocities_output_port().Eval(context), v, atol=1e-9)


def test_run_refuses_a_pose_stream_at_another_rate():
    from pydrake.lcm import DrakeLcm

    from drake_push.errors import SimulationError
    from drake_push.hardware.run import RATE_CHECK_FRAMES, HardwareRun

    s = load_scenario("small_diagonal_2")
    lcm = DrakeLcm("memq://")
    run = HardwareRun(s, s.paper_theta, lcm=lcm, clock=WallClock(0.5))
    channel = s.hardware.object_channel

    def frames(interval):  # stamps every ``interval`` wall seconds
        for k in range(RATE_CHECK_FRAMES):
            utime = 1_000_000 + round(k * interval * 1e6)
            lcm.Publish(channel, pose_message([0, 0, 0], utime=utime, seq=k).encode())
            lcm.HandleSubscriptions(0)

    frames(s.controller.period / 0.5)  # what a fake hardware at rate 0.5 sends
    run.check_pose_rate()
    run.wire.records[channel].clear()
    frames(s.controller.period)  # a fake hardware at rate 1
    with pytest.raises(SimulationError, match="same --rate"):
        run.check_pose_rate()
