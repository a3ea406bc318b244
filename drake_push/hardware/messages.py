"""The hardware interface's LCM messages (``lcmtypes/*.lcm``; the Python classes are
``lcm-gen``'s, in :mod:`drake_push.hardware.drake_push_lcm`) and their conversions.

- ``pose2d_t``: one tracked body's planar pose ``[x, y, theta]`` (W; m, m, rad) with
  the time it was measured (``utime``, us since the Unix epoch), a frame number ``seq``
  and ``valid`` (false: the tracker lost the body);
- ``wheel_command_t``: a differential robot's wheel speeds ``[left, right]`` [rad/s];
- ``velocity_command_t``: a holonomic robot's velocity ``[vx, vy]`` (W) [m/s];

both commands carry their send time ``utime`` and ``pose_utime``, the stamp of the
newest object pose they were computed from.
"""

from __future__ import annotations

import math

import numpy as np

from drake_push.hardware.drake_push_lcm import pose2d_t, velocity_command_t, wheel_command_t

__all__ = [
    "command_message",
    "command_type",
    "command_values",
    "pose2d_t",
    "pose_message",
    "pose_values",
    "velocity_command_t",
    "wheel_command_t",
]


def command_type(drive: str):
    """The command message class of ``robots.drive``: ``wheel_command_t`` for
    ``differential``, ``velocity_command_t`` for ``holonomic``."""
    if drive == "differential":
        return wheel_command_t
    if drive == "holonomic":
        return velocity_command_t
    raise ValueError(f"drive must be holonomic or differential, got {drive!r}")


def pose_message(pose, *, utime: int, seq: int) -> pose2d_t:
    """A ``pose2d_t`` of ``pose = [x, y, theta]``; not finite = ``valid`` false (the
    pose fields then 0)."""
    pose = np.asarray(pose, dtype=float).reshape(3)
    msg = pose2d_t()
    msg.utime, msg.seq = int(utime), int(seq)
    msg.valid = bool(np.all(np.isfinite(pose)))
    if msg.valid:
        msg.x, msg.y, msg.theta = (float(v) for v in pose)
    return msg


def pose_values(msg: pose2d_t) -> np.ndarray:
    """``[x, y, theta]`` of a pose message; NaN when it is not ``valid``."""
    if not msg.valid:
        return np.full(3, np.nan)
    return np.array([msg.x, msg.y, msg.theta])


def command_message(drive: str, values, *, utime: int, seq: int, pose_utime: int):
    """One robot's command message of ``values`` (2,): wheel speeds ``[left, right]``
    [rad/s] (differential) or ``[vx, vy]`` [m/s] (holonomic). A non-finite value is
    refused (``ValueError``): a command on the wire is always a number."""
    a, b = (float(v) for v in np.asarray(values, dtype=float).reshape(2))
    if not (math.isfinite(a) and math.isfinite(b)):
        raise ValueError(f"a command must be finite, got {[a, b]}")
    msg = command_type(drive)()
    msg.utime, msg.seq, msg.pose_utime = int(utime), int(seq), int(pose_utime)
    if drive == "differential":
        msg.left, msg.right = a, b
    else:
        msg.vx, msg.vy = a, b
    return msg


def command_values(msg) -> np.ndarray:
    """The two values of a command message (:func:`command_message`)."""
    if isinstance(msg, wheel_command_t):
        return np.array([msg.left, msg.right])
    return np.array([msg.vx, msg.vy])
