"""The hardware's LCM messages: round trips, conversions, and the committed lcm-gen output."""

import filecmp
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from drake_push.hardware.messages import (
    command_message,
    command_type,
    command_values,
    pose2d_t,
    pose_message,
    pose_values,
    velocity_command_t,
    wheel_command_t,
)

HARDWARE = Path(__file__).resolve().parent.parent / "drake_push" / "hardware"


def test_pose_round_trip_through_bytes():
    msg = pose_message([0.25, -1.5, 3.0], utime=1_700_000_000_123_456, seq=42)
    back = pose2d_t.decode(msg.encode())
    assert (back.utime, back.seq, back.valid) == (1_700_000_000_123_456, 42, True)
    np.testing.assert_array_equal(pose_values(back), [0.25, -1.5, 3.0])


def test_a_lost_pose_is_invalid_and_reads_as_nan():
    back = pose2d_t.decode(pose_message([np.nan, 0.0, 0.0], utime=5, seq=1).encode())
    assert back.valid is False
    assert np.all(np.isnan(pose_values(back)))


@pytest.mark.parametrize(
    ("drive", "cls", "fields"),
    [
        ("differential", wheel_command_t, ("left", "right")),
        ("holonomic", velocity_command_t, ("vx", "vy")),
    ],
)
def test_command_round_trip_per_drive(drive, cls, fields):
    msg = command_message(drive, [0.125, -2.5], utime=10, seq=7, pose_utime=3)
    assert isinstance(msg, cls) and command_type(drive) is cls
    back = cls.decode(msg.encode())
    assert (back.utime, back.seq, back.pose_utime) == (10, 7, 3)
    assert [getattr(back, f) for f in fields] == [0.125, -2.5]
    np.testing.assert_array_equal(command_values(back), [0.125, -2.5])


def test_a_command_is_always_a_number():
    with pytest.raises(ValueError, match="finite"):
        command_message("holonomic", [np.nan, 0.0], utime=1, seq=0, pose_utime=0)
    with pytest.raises(ValueError, match="drive"):
        command_type("tracked")


def test_a_message_of_another_type_is_refused():
    data = command_message("holonomic", [1.0, 2.0], utime=1, seq=0, pose_utime=0).encode()
    with pytest.raises(ValueError):
        wheel_command_t.decode(data)  # the fingerprints differ


def test_committed_python_is_what_lcm_gen_makes(tmp_path):
    lcm_gen = Path(sys.executable).parent / "lcm-gen"
    if not lcm_gen.is_file():
        lcm_gen = shutil.which("lcm-gen")
    if lcm_gen is None:
        pytest.skip("lcm-gen (the lcm wheel) is not installed")
    sources = sorted((HARDWARE / "lcmtypes").glob("*.lcm"))
    assert len(sources) == 3
    subprocess.run([str(lcm_gen), "-p", "--ppath", str(tmp_path), *map(str, sources)], check=True)
    made = tmp_path / "drake_push_lcm"
    committed = HARDWARE / "drake_push_lcm"
    names = sorted(p.name for p in made.glob("*.py"))
    assert names == sorted(p.name for p in committed.glob("*.py"))
    _, mismatch, errors = filecmp.cmpfiles(made, committed, names, shallow=False)
    assert not mismatch and not errors, (
        f"{mismatch or errors} differ from lcm-gen's output: regenerate them "
        "(drake_push/hardware/lcmtypes/README.md)"
    )
