"""The controller against the hardware: ``drake-push run SCENARIO --hardware``.

:class:`HardwareRun` builds :func:`~drake_push.diagram.build_diagram`'s controller on a
:class:`~drake_push.hardware.station.HardwareStation`, waits until every pose stream
delivers, checks that the object is at the task's start, and runs the phases of
``simulate`` (approach, push, re-position: the supervisor's) with a ``Simulator`` paced
at ``hardware.rate`` x real time, until the task's end plus a settling second. It
stops every robot (zero commands, published straight on every command channel) on
every way out: the end, the watchdog (:class:`HardwareStop`), Ctrl-C and any exception.
The logs, metrics and plots are ``simulate``'s
(:func:`~drake_push.simulate.compute_metrics`,
:func:`~drake_push.simulate.write_outputs`) of what the run saw (the tracker's poses as
the "true" pose; no contact forces), with the hardware's figures beside them
(:func:`hardware_metrics`).

In one process (tests) a :class:`~drake_push.hardware.fake.FakeHardware` on the same
``memq://`` LCM can be given as ``companion``: both simulators then advance in lock
step, tick by tick, on the simulator's clock (:class:`~drake_push.hardware.clock.ContextClock`),
the controller first: causal, the controller at time t knows the poses stamped before t
(a frame published at the end of the fake's step to t is taken in on the next tick), so
a pose's command goes out three ticks after it. The other order (the fake first) lets
the controller take in, at t, the frame of t + period, and tracked worse
(paper_bspline_3: 0.39 cm RMS against simulate's 0.22; this order 0.21).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from pydrake.systems.analysis import Simulator

from drake_push.diagram import PushingDiagram, build_diagram, check_theta
from drake_push.errors import SimulationError
from drake_push.hardware.interrupts import held_interrupts
from drake_push.hardware.messages import command_message, pose2d_t, pose_values
from drake_push.hardware.station import HardwareStation
from drake_push.hardware.warm_up import warm_up
from drake_push.hardware.watchdog import STATUS
from drake_push.hardware.wire import WireMonitor, stream_stats
from drake_push.model.dynamics import wrap_angle
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import Scenario
from drake_push.simulate import (
    SimulationResult,
    compute_metrics,
    loss_metrics,
    plan_error,
    reference_plan,
    run_end,
    write_outputs,
)
from drake_push.systems.sensor_faults import pose_fault_ticks

RATE_CHECK_FRAMES = 20  # object frames whose stamps are checked before the run starts
RATE_TOLERANCE = 0.25  # their interval may be this far (relative) off the configured one
PER_TICK_LOGS = ("command_stamps", "sent_commands")  # logged every tick, at "command_time"
STOP_REPEATS = 3  # zero commands are sent this many times on every channel (UDP may drop one)
# metrics that need the contact forces, which the hardware does not measure
FORCE_METRICS = (
    "contact_force_mean_N",
    "contact_force_max_N",
    "contact_force_spread_N",
    "rms_achieved_wrench_residual",
    "out_of_contact_fraction",
    "max_robot_penetration_m",
)


class HardwareStop(SimulationError):
    """The watchdog stopped the robots: a pose stream went stale."""


class HardwareRun:
    """The controller diagram on the hardware station, its simulator and the stop.

    Args:
        scenario: the validated scenario.
        theta: contact angles [rad] (n,), or a contact schedule's (K, n).
        lcm: the ``DrakeLcm`` to talk on.
        clock: :class:`~drake_push.hardware.clock.WallClock` (hardware, fake hardware
            in another process) or ``ContextClock`` (with ``companion``).
        companion: optional ``FakeHardware`` on the same ``lcm``, stepped in lock step.
        progress: print a progress bar on stderr.
    """

    def __init__(self, scenario: Scenario, theta, *, lcm, clock, companion=None, progress=False):
        self.scenario, self.lcm, self.clock = scenario, lcm, clock
        self.companion, self.progress = companion, progress
        self.theta = check_theta(scenario, theta)
        # on the wall clock, the compiled kernels are loaded before anything subscribes
        # (a frame that arrives meanwhile would wait in a queue of 30 and go stale)
        self.warm_up_s = 0.0 if companion is not None else warm_up(scenario, self.theta)
        task, plan = reference_plan(scenario, self.theta)
        self.station = HardwareStation(scenario, lcm, clock)
        self.built: PushingDiagram = build_diagram(
            scenario, self.theta, task=task, plan_rms=plan_error(plan), station=self.station
        )
        self.simulator = Simulator(self.built.diagram)
        self.context = self.simulator.get_mutable_context()
        now = None if companion is None else (lambda: clock.now_utime(companion.context))
        self.wire = WireMonitor(lcm, dict.fromkeys(self.station.pose_channels, pose2d_t), now)
        self.wall_time = 0.0  # in advance_to
        self.elapsed = 0.0  # wall seconds since the simulator started
        self.max_lag = 0.0  # the simulator's worst lag behind the wall clock [s of scenario]
        self.cpu_time = 0.0  # the process's CPU seconds while the simulator ran
        self.lags = []  # (t, lag) after every chunk, against the wall clock
        self.stopped_at = None  # why the run ended early, if it did

    @property
    def time(self) -> float:
        return self.context.get_time()

    def task_start_time(self) -> float:
        supervisor = self.built.systems["phase_supervisor"]
        return float(
            supervisor.get_task_start_time_output_port().Eval(
                supervisor.GetMyContextFromRoot(self.context)
            )[0]
        )

    def wait_for_poses(self) -> np.ndarray:
        """Handles LCM until every pose channel has delivered a valid pose (within
        ``hardware.startup_timeout`` wall seconds; with a companion, its first poses);
        returns the object's. Frames still queued for the diagram's subscribers are
        handled before it returns, so the first tick sees the newest poses, not a
        backlog (LCM queues 30 per subscription and drops what comes after). Raises
        ``SimulationError`` naming the silent channels."""
        if self.companion is not None:
            self.companion.initialize()  # publishes its first poses
        deadline = time.monotonic() + self.scenario.hardware.startup_timeout
        channels = self.station.pose_channels
        while True:
            self.lcm.HandleSubscriptions(10)
            silent = [c for c in channels if not self.wire.seen(c)]
            if not silent and self.companion is not None:
                return pose_values(self.wire.latest[channels[0]])
            if not silent and len(self.wire.records[channels[0]]) >= RATE_CHECK_FRAMES:
                self.check_pose_rate()
                while self.lcm.HandleSubscriptions(0) > 0:  # the backlog, oldest first
                    pass
                return pose_values(self.wire.latest[channels[0]])
            if time.monotonic() > deadline or self.companion is not None:
                raise SimulationError(
                    f"no valid pose on {', '.join(silent)} within "
                    f"hardware.startup_timeout = {self.scenario.hardware.startup_timeout} s "
                    f"(LCM URL {self.lcm.get_lcm_url()}): is the motion-capture bridge "
                    "(or drake-push fake-hardware) running on the same channels?"
                )

    def check_pose_rate(self) -> None:
        """Refuses an object pose stream whose frame interval (from its stamps, in the
        scenario's time at ``hardware.rate``) is off the configured one (``controller``:
        every period, or ``pose_rate``) by more than ``RATE_TOLERANCE``: a fake hardware
        at another ``--rate``, or a tracker at another frame rate than ``pose_rate``
        (the estimator's gains assume it)."""
        c = self.scenario.controller
        utimes = self.wire.array(self.station.pose_channels[0])[:, 1]
        seen = float(np.median(np.diff(utimes))) * 1e-6 * self.clock.rate
        expected = pose_fault_ticks(c)[0] * c.period
        if abs(seen / expected - 1.0) > RATE_TOLERANCE:
            raise SimulationError(
                f"the object's poses come every {seen * 1000:.2f} ms of the scenario's time "
                f"(at hardware.rate {self.clock.rate:g}), the scenario expects every "
                f"{expected * 1000:.2f} ms (controller.pose_rate {c.pose_rate:g} Hz, 0 = one "
                f"per {c.period:g} s tick): give the fake hardware the same --rate, or set "
                "controller.pose_rate to the tracker's frame rate"
            )

    def check_start(self, pose) -> None:
        """Refuses to start with the object away from the task's start pose
        (``hardware.start_tolerance``, ``start_orientation_tolerance``)."""
        h = self.scenario.hardware
        start = self.built.task.pose_at(0.0)
        off = float(np.linalg.norm(np.asarray(pose[:2]) - start[:2]))
        turn = abs(float(wrap_angle(pose[2] - start[2])))
        if off > h.start_tolerance or turn > h.start_orientation_tolerance:
            raise SimulationError(
                f"the object is at [{pose[0]:.3f}, {pose[1]:.3f}, {pose[2]:.3f}], "
                f"{off * 100:.1f} cm and {turn:.3f} rad from the task's start "
                f"[{start[0]:.3f}, {start[1]:.3f}, {start[2]:.3f}] (hardware.start_tolerance "
                f"{h.start_tolerance} m, start_orientation_tolerance "
                f"{h.start_orientation_tolerance} rad): put it there first"
            )

    def stop_robots(self) -> None:
        """Zero commands on every command channel, now, ``STOP_REPEATS`` times."""
        drive = self.scenario.robots.drive
        for _ in range(STOP_REPEATS):
            for channel in self.station.command_channels:
                utime = self.clock.now_utime(self.context)
                msg = command_message(drive, [0.0, 0.0], utime=utime, seq=-1, pose_utime=0)
                self.lcm.Publish(channel, msg.encode())

    def watchdog_status(self) -> np.ndarray:
        watchdog = self.station.watchdog
        return watchdog.get_status_output_port().Eval(watchdog.GetMyContextFromRoot(self.context))

    def advance_to(self, t: float) -> None:
        start = time.perf_counter()
        with held_interrupts():  # Ctrl-C raised after the step, not inside a callback
            if self.companion is None:
                self.simulator.AdvanceTo(t)
            else:  # lock step, tick by tick, the controller first (module docstring)
                period = self.scenario.controller.period
                while self.time < t - 1e-12:
                    tick = min(t, (np.floor(self.time / period + 1e-9) + 1) * period)
                    self.simulator.AdvanceTo(tick)
                    self.companion.advance_to(tick)
        self.wall_time += time.perf_counter() - start

    def run(
        self,
        *,
        max_approach_time: float = 30.0,
        settle_time: float = 1.0,
        chunk: float = 0.05,
        on_chunk=None,
    ) -> None:
        """Waits for the poses, checks the start, runs the approach and the task (plus
        ``settle_time``) and stops the robots, whatever happens. ``on_chunk(run)`` is
        called every ``chunk`` seconds (tests inject a Ctrl-C there). Raises
        :class:`HardwareStop` when the watchdog trips, ``SimulationError`` when the
        robots do not reach their contacts within ``max_approach_time`` [s]."""
        bar = None
        try:
            self.check_start(self.wait_for_poses())
            rate = self.clock.rate if self.companion is None else 0.0
            self.simulator.set_target_realtime_rate(rate)
            self.simulator.Initialize()
            T = self.built.task.duration
            if self.progress:
                from tqdm import tqdm

                bar = tqdm(total=round(T, 1), unit="task s", desc="approach", leave=True)
            started, cpu = time.perf_counter(), time.process_time()
            while True:
                start = self.task_start_time()
                end = run_end(start, self.time, T, max_approach_time, settle_time)
                if self.time >= end - 1e-9:
                    break
                self.advance_to(min(self.time + chunk, end))
                self.elapsed = time.perf_counter() - started
                self.cpu_time = time.process_time() - cpu
                if self.companion is None:
                    lag = self.elapsed * self.clock.rate - self.time
                    self.lags.append((self.time, lag))
                    self.max_lag = max(self.max_lag, lag)
                status = self.watchdog_status()
                if status[0] > 0:
                    self.stopped_at = dict(zip(STATUS, status.tolist(), strict=True))
                    channel = self.station.pose_channels[int(status[2])]
                    raise HardwareStop(
                        f"watchdog: the newest pose on {channel} was {status[3]:.3f} s old "
                        f"(hardware.max_pose_age {self.scenario.hardware.max_pose_age} s) at "
                        f"t = {status[1]:.2f} s: every robot was stopped"
                    )
                if on_chunk is not None:
                    on_chunk(self)
                if bar is not None and np.isfinite(start):
                    bar.set_description("task")
                    bar.n = round(min(max(self.time - start, 0.0), T), 1)
                    bar.refresh()
        finally:
            self.stop_robots()
            self.wire.close()
            if bar is not None:
                bar.close()

    def logs(self) -> dict[str, np.ndarray]:
        out = {}
        for name, logger in {**self.built.loggers, **self.station.loggers}.items():
            log = logger.FindLog(self.context)
            key = "command_time" if name in PER_TICK_LOGS else "time"
            out[name] = log.data().T.copy()
            out[key] = log.sample_times().copy()
        return out

    def result(self) -> SimulationResult:
        """``simulate``'s metrics of what the run saw, with :func:`hardware_metrics`;
        a run stopped before the task started has the hardware's figures only, and
        ``task_started`` false."""
        logs = self.logs()
        start = self.task_start_time()
        metrics = {"scenario": self.scenario.name, "theta": self.theta.tolist()}
        metrics["task_started"] = bool(np.isfinite(start))
        if metrics["task_started"]:
            duration = self.built.task.duration
            metrics |= compute_metrics(self.scenario, self.theta, logs, start, duration)
            if "contact_events" in logs:  # loss detection or a contact schedule
                metrics.update(loss_metrics(self.scenario, logs, None))
        metrics.update(hardware_metrics(self, logs))
        return SimulationResult(metrics, logs, start, self.theta)


def command_latency(stamps: np.ndarray) -> dict:
    """The controller's latency from a pose's stamp to the command it caused, from the
    ``command_stamps`` log ``[utime, pose_utime]`` per tick (ticks with a pose): count,
    median, p99 and max [ms] (on the clock's time: wall milliseconds on hardware)."""
    stamps = np.asarray(stamps, dtype=float).reshape(-1, 2)
    have = stamps[:, 1] > 0
    latency = (stamps[have, 0] - stamps[have, 1]) / 1000.0
    if len(latency) == 0:
        return {"commands": 0, "median": None, "p99": None, "max": None}
    return {
        "commands": len(latency),
        "median": float(np.median(latency)),
        "p99": float(np.percentile(latency, 99)),
        "max": float(np.max(latency)),
    }


def hardware_metrics(run: HardwareRun, logs: dict) -> dict:
    """The hardware run's own figures beside ``simulate``'s: the force metrics set to
    None (not measured), the latency (:func:`command_latency`), every pose stream as it
    arrived (:func:`~drake_push.hardware.wire.stream_stats`), the commands' sending
    (late ticks: more than 1.5 periods after the previous), the watchdog, the clock."""
    scenario = run.scenario
    c, rate = scenario.controller, run.clock.rate
    period_wall = c.period / rate
    out = dict.fromkeys(FORCE_METRICS)
    out["contact_forces_measured"] = False
    out["true_pose_source"] = "the pose stream (what the tracker saw)"
    out["pose_to_command_latency_ms"] = command_latency(logs["command_stamps"])
    sent = np.asarray(logs["command_stamps"][:, 0], dtype=float)
    gaps = np.diff(sent) / 1000.0
    out["commands_sent"] = len(sent)
    out["command_ticks_late"] = int(np.sum(gaps > 1.5 * period_wall * 1000.0))
    out["command_max_gap_ms"] = float(gaps.max()) if len(gaps) else None
    every, _ = pose_fault_ticks(c)  # the poses' expected interval, in control ticks
    out["pose_streams"] = {
        channel: stream_stats(run.wire.array(channel), interval=every * period_wall)
        | {"invalid": run.wire.invalid[channel]}
        for channel in run.station.pose_channels
    }
    # the estimator's rejected measurements: here the ticks on which no new object frame
    # had arrived (or it was invalid) when one was due
    rejected = logs["rejected_measurements"]
    out["ticks_without_fresh_object_pose"] = int(rejected[-1, 0]) if len(rejected) else 0
    out["watchdog"] = run.stopped_at
    out["lcm_url"] = run.lcm.get_lcm_url()
    out["rate"] = rate
    out["sim_time_s"] = run.time
    out["wall_time_s"] = run.elapsed
    out["warm_up_s"] = run.warm_up_s  # before the clock started: not in wall_time_s
    out["real_time_factor"] = run.time / max(run.elapsed, 1e-9)
    out["max_lag_s"] = run.max_lag
    if run.lags:
        t, lag = np.array(run.lags).T
        out["max_lag_at_s"] = float(t[np.argmax(lag)])
        out["lag_p99_s"] = float(np.percentile(lag, 99))
    out["cpu_time_s"] = run.cpu_time  # the controller process's CPU while it ran
    return out


def write_run_outputs(result: SimulationResult, scenario: Scenario, out_dir: Path, *, animate=True):
    """``simulate``'s files (metrics.json, log.npz, plots) and the animation; for a run
    that never started its task, metrics.json and log.npz only."""
    shape = make_shape(scenario.object)
    if not result.metrics["task_started"]:
        out_dir = Path(out_dir)
        out_dir.mkdir(parents=True, exist_ok=True)
        (out_dir / "metrics.json").write_text(json.dumps(result.metrics, indent=2) + "\n")
        np.savez_compressed(out_dir / "log.npz", **result.logs)
        return [out_dir / "metrics.json", out_dir / "log.npz"]
    files = write_outputs(result, Path(out_dir), shape)
    if animate and len(result.logs["time"]) > 1:
        from drake_push.animation import animate_run

        files += animate_run(result, shape, scenario.robots.radius, Path(out_dir) / "animation.gif")
    return files
