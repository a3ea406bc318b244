"""What arrived on the wire: every message on a set of channels, when it was handled,
and the figures of a stream (lost, late, latency).

:class:`WireMonitor` subscribes beside the diagram's ``LcmSubscriberSystem`` s on the
same ``DrakeLcm`` (LCM hands every message to every subscriber of its channel), so it
sees each message when the diagram's ``LcmInterfaceSystem`` (or the run's startup
wait) handles it, also those that a newer one replaces before the next control tick.
"""

from __future__ import annotations

import time

import numpy as np


class WireMonitor:
    """Records ``(arrival [us], utime, seq, pose_utime)`` of every message on
    ``channels`` (name -> lcm-gen class); ``pose_utime`` is 0 for messages without one.
    ``now_utime()`` gives the arrival stamp (default: the wall clock)."""

    def __init__(self, lcm, channels: dict, now_utime=None):
        self._now = now_utime or (lambda: round(time.time() * 1e6))
        self.records: dict[str, list[tuple[int, int, int, int]]] = {name: [] for name in channels}
        self.invalid: dict[str, int] = dict.fromkeys(channels, 0)
        self.latest: dict[str, object] = dict.fromkeys(channels)
        for name, lcm_type in channels.items():
            lcm.Subscribe(name, lambda data, name=name, t=lcm_type: self._handle(name, t, data))

    def _handle(self, name: str, lcm_type, data: bytes) -> None:
        msg = lcm_type.decode(data)
        self.latest[name] = msg
        if getattr(msg, "valid", True) is False:
            self.invalid[name] += 1
        pose_utime = getattr(msg, "pose_utime", 0)
        self.records[name].append((self._now(), msg.utime, msg.seq, pose_utime))

    def seen(self, name: str, *, valid: bool = True) -> bool:
        """Whether a message (``valid``: a valid one, for poses) has arrived on ``name``."""
        msg = self.latest[name]
        return msg is not None and (not valid or getattr(msg, "valid", True))

    def array(self, name: str) -> np.ndarray:
        """``(messages, 4)``: arrival, utime, seq, pose_utime (int64)."""
        return np.array(self.records[name], dtype=np.int64).reshape(-1, 4)


def _quantiles_ms(x_us) -> dict:
    x = np.asarray(x_us, dtype=float) / 1000.0
    if len(x) == 0:
        return {"median": None, "p99": None, "max": None}
    return {
        "median": float(np.median(x)),
        "p99": float(np.percentile(x, 99)),
        "max": float(np.max(x)),
    }


def stream_stats(records: np.ndarray, *, interval: float, late_factor: float = 1.5) -> dict:
    """Figures of one stream from :meth:`WireMonitor.array` rows, ``interval`` [s, wall]
    the sender's period:

    - ``received``; ``lost``: frames missing from the ``seq`` numbers between the first
      and the last received (a lost message, or one the sender skipped);
      ``out_of_order``: arrivals whose ``seq`` is not above the previous one's;
    - ``late``: gaps between consecutive arrivals longer than ``late_factor`` x
      ``interval``, and ``max_gap_ms``, the longest;
    - ``transport_ms``: arrival - utime (median, p99, max) [ms];
    - ``pose_to_arrival_ms``: arrival - pose_utime for commands (their pose's stamp to
      the robot) [ms].
    """
    records = np.asarray(records, dtype=np.int64).reshape(-1, 4)
    out = {"received": len(records)}
    if len(records) == 0:
        return out | {"lost": 0, "out_of_order": 0, "late": 0, "max_gap_ms": None}
    arrival, utime, seq, pose_utime = records.T
    steps = np.diff(seq)
    gaps = np.diff(arrival) / 1000.0
    out["lost"] = int(np.sum(np.clip(steps - 1, 0, None)))
    out["out_of_order"] = int(np.sum(steps <= 0))
    out["late"] = int(np.sum(gaps > late_factor * interval * 1000.0))
    out["max_gap_ms"] = float(gaps.max()) if len(gaps) else None
    out["transport_ms"] = _quantiles_ms(arrival - utime)
    with_pose = pose_utime > 0
    if np.any(with_pose):
        out["pose_to_arrival_ms"] = _quantiles_ms((arrival - pose_utime)[with_pose])
    return out
