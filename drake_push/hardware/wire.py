"""What arrived on the wire: every message on a set of channels, when it arrived, and
the figures of a stream (lost, late, latency).

Drake's ``DrakeLcm`` keeps one message per subscription between two
``HandleSubscriptions`` calls (the newest: what an ``LcmSubscriberSystem`` wants), so a
monitor on it would miss the messages that two arrivals within one simulator step
replace. On a network URL :class:`WireMonitor` therefore listens on its own ``lcm.LCM``
(the ``lcm`` package) with a deep queue, in a thread of its own, and stamps each
message when it is read; on ``memq://`` (one process: tests) it subscribes on the
given ``DrakeLcm``, whose lock-step loop hands over every message.
"""

from __future__ import annotations

import threading
import time

import numpy as np

QUEUE_CAPACITY = 100_000  # messages the monitor's subscriptions may hold unhandled


class WireMonitor:
    """Records ``(arrival [us], utime, seq, pose_utime)`` of every message on
    ``channels`` (name -> lcm-gen class); ``pose_utime`` is 0 for messages without one.
    ``now_utime()`` gives the arrival stamp (default: the wall clock). Call
    :meth:`close` when done (it stops the listening thread)."""

    def __init__(self, lcm, channels: dict, now_utime=None):
        self._now = now_utime or (lambda: round(time.time() * 1e6))
        self.records: dict[str, list[tuple[int, int, int, int]]] = {name: [] for name in channels}
        self.invalid: dict[str, int] = dict.fromkeys(channels, 0)
        self.latest: dict[str, object] = dict.fromkeys(channels)
        self._lock = threading.Lock()
        self._thread, self._running = None, False
        url = lcm.get_lcm_url()
        if url.startswith("memq"):
            for name, lcm_type in channels.items():
                lcm.Subscribe(name, lambda data, name=name, t=lcm_type: self._handle(name, t, data))
            return
        import lcm as lcm_module

        self._lcm = lcm_module.LCM(url)
        for name, lcm_type in channels.items():
            subscription = self._lcm.subscribe(
                name, lambda channel, data, t=lcm_type: self._handle(channel, t, data)
            )
            subscription.set_queue_capacity(QUEUE_CAPACITY)
        self._running = True
        self._thread = threading.Thread(target=self._listen, name="wire_monitor", daemon=True)
        self._thread.start()

    def _listen(self) -> None:
        while self._running:
            self._lcm.handle_timeout(50)

    def close(self) -> None:
        """Stops listening (network URLs); the records stay."""
        self._running = False
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def _handle(self, name: str, lcm_type, data: bytes) -> None:
        arrival = self._now()
        msg = lcm_type.decode(data)
        with self._lock:
            self.latest[name] = msg
            if getattr(msg, "valid", True) is False:
                self.invalid[name] += 1
            pose_utime = getattr(msg, "pose_utime", 0)
            self.records[name].append((arrival, msg.utime, msg.seq, pose_utime))

    def seen(self, name: str, *, valid: bool = True) -> bool:
        """Whether a message (``valid``: a valid one, for poses) has arrived on ``name``."""
        msg = self.latest[name]
        return msg is not None and (not valid or getattr(msg, "valid", True))

    def array(self, name: str) -> np.ndarray:
        """``(messages, 4)``: arrival, utime, seq, pose_utime (int64)."""
        with self._lock:
            rows = list(self.records[name])
        return np.array(rows, dtype=np.int64).reshape(-1, 4)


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

    Rows with ``seq`` < 0 (the run's stop messages) are counted as ``stops`` only.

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
    stops = records[:, 2] < 0
    records = records[~stops]
    out = {"received": len(records), "stops": int(np.sum(stops))}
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
