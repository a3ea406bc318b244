"""The whole path on one machine: ``drake-push fake-hardware`` and ``drake-push run
--hardware`` as two processes on the loopback's UDP multicast (``ttl=0``: nothing leaves
the machine), against the wall clock. Skipped, with the reason, where multicast on the
loopback does not work (e.g. no multicast route)."""

import json
import os
import signal
import subprocess
import sys
import time
import uuid

import numpy as np
import pytest

from drake_push.hardware.messages import velocity_command_t
from drake_push.scenario import dump_scenario, load_scenario, replace

from .conftest import default_sigint

pytestmark = pytest.mark.slow

URL = "udpm://239.255.76.67:7667?ttl=0"


def _multicast_reason() -> str | None:
    """Why LCM multicast on this machine cannot be used, or None if it can."""
    try:
        import lcm
    except ImportError:
        return "the lcm package is not installed"
    channel = f"E2E_PROBE_{uuid.uuid4().hex[:8]}"
    got = []
    try:
        lc = lcm.LCM(URL)
        lc.subscribe(channel, lambda c, data: got.append(data))
        deadline = time.monotonic() + 2.0
        while not got and time.monotonic() < deadline:
            lc.publish(channel, b"probe")
            lc.handle_timeout(100)
    except Exception as error:  # LCM raises plain exceptions on a bad network setup
        return f"LCM cannot use {URL}: {error}"
    return None if got else f"no message came back on {URL} within 2 s (multicast on loopback)"


@pytest.fixture(scope="module")
def multicast():
    reason = _multicast_reason()
    if reason:
        pytest.skip(reason)


def _scenario(tmp_path):
    """small_diagonal_2 on a 0.25 m path in 10 s, on channels of its own (another run on
    this machine's multicast group does not cross it), at half speed and with a lenient
    watchdog: the test is of the path, and a machine busy with other jobs must not fail
    it (real time at rate 1 and the watchdog's stop are measured in docs/hardware.md)."""
    tag = uuid.uuid4().hex[:8].upper()
    s = load_scenario("small_diagonal_2")
    s = replace(
        s,
        name="e2e",
        task={"duration": 10.0, "points": [[0.0, 0.0], [0.0, 0.15], [0.1, 0.25]]},
        hardware={
            "object_channel": f"E2E_{tag}_OBJECT",
            "robot_pose_channels": [f"E2E_{tag}_ROBOT_{i}" for i in range(2)],
            "command_channels": [f"E2E_{tag}_COMMAND_{i}" for i in range(2)],
            "rate": 0.5,
            "max_pose_age": 0.5,
        },
    )
    path = tmp_path / "e2e.yaml"
    path.write_text(dump_scenario(s))
    return s, path


def _cli(*args, **kwargs):
    cmd = [sys.executable, "-m", "drake_push.cli", *map(str, args), "--contacts", "paper"]
    cmd += ["--lcm-url", URL]
    return subprocess.Popen(
        cmd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=default_sigint,
        **kwargs,
    )


def _finish(process, timeout):
    try:
        out, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        out, err = process.communicate()
    return process.returncode, out, err


def test_two_processes_run_the_task_over_loopback_multicast(multicast, tmp_path):
    _, path = _scenario(tmp_path)
    fake = _cli("fake-hardware", path, "--idle-exit", 2, "--out", tmp_path / "fake")
    try:
        run = _cli("run", path, "--hardware", "--quiet", "--out", tmp_path / "run")
        code, _out, err = _finish(run, 300)
        assert code == 0, err
    finally:
        fake_code, _, fake_err = _finish(fake, 60)
    assert fake_code == 0, fake_err
    m = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert m["watchdog"] is None and np.isfinite(m["task_start_time_s"])
    assert m["rms_position_error_m"] < 0.05  # 1.5-1.7 cm measured; memq and simulate 1.56
    assert m["pose_to_command_latency_ms"]["median"] > 0
    summary = json.loads((tmp_path / "fake" / "fake_summary.json").read_text())
    for channel, stats in summary["commands"].items():
        assert stats["received"] >= 0.9 * m["commands_sent"], channel
        assert stats["stops"] >= 1  # the run's zero commands at its end
    for channel, stats in m["pose_streams"].items():
        assert stats["received"] > 0.9 * m["commands_sent"], channel
    assert (tmp_path / "run" / "animation.gif").is_file()


def test_sigint_leaves_zero_commands_on_the_wire(multicast, tmp_path):
    import lcm

    scenario, path = _scenario(tmp_path)
    channels = scenario.hardware.command_channels
    last, moving = {}, []
    lc = lcm.LCM(URL)
    for channel in channels:

        def handle(c, data):
            last[c] = velocity_command_t.decode(data)
            moving.append(max(abs(last[c].vx), abs(last[c].vy)) > 0.01)

        lc.subscribe(channel, handle).set_queue_capacity(10_000)
    fake = _cli("fake-hardware", path, "--idle-exit", 2)
    run = None
    try:
        run = _cli("run", path, "--hardware", "--quiet", "--out", tmp_path / "run")
        deadline = time.monotonic() + 240
        while not any(moving) and time.monotonic() < deadline and run.poll() is None:
            lc.handle_timeout(100)
        assert any(moving), "the robots were never commanded to move"
        run.send_signal(signal.SIGINT)  # what Ctrl-C sends
        code, _out, err = _finish(run, 60)
        assert code == 130, err
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            lc.handle_timeout(50)
    finally:
        if run is not None and run.poll() is None:
            run.kill()
        fake.send_signal(signal.SIGINT)
        _finish(fake, 60)
    assert set(last) == set(channels)
    for channel in channels:
        assert (last[channel].vx, last[channel].vy, last[channel].seq) == (0.0, 0.0, -1), channel
    assert os.path.isdir(tmp_path / "run")  # what it saw until the Ctrl-C is written
