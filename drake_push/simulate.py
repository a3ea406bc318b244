"""Headless closed-loop simulation, logs and the metrics of SPEC section 8."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.common import RandomGenerator
from pydrake.systems.analysis import Simulator

from drake_push.diagram import PushingDiagram, build_diagram, check_theta
from drake_push.errors import ConfigError, SimulationError
from drake_push.model.dynamics import rotation, wrap_angle
from drake_push.model.grasp import grasp_matrix
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import Scenario
from drake_push.sim.plant import set_initial_state
from drake_push.tasks import Task, make_task, reference_duration

CONTACT_THRESHOLD_N = 0.02  # a robot pressing with less than this is "out of contact" [N]


def start_positions(scenario: Scenario, theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Robots start ``approach_standoff`` out along the outward normal of their contact
    point (W) [m], (n, 2): their approach is a straight drive inwards."""
    shape = make_shape(scenario.object)
    geo = shape.contact(theta, scenario.robots.radius)
    R = rotation(pose[2])
    return pose[:2] + (geo.p_BR + scenario.controller.approach_standoff * geo.n) @ R.T


def initial_headings(scenario: Scenario, theta: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Differential robots start facing their contact point along the inward normal
    (W) [rad], (n,)."""
    shape = make_shape(scenario.object)
    inward = -shape.contact(theta, scenario.robots.radius).n @ rotation(pose[2]).T
    return np.arctan2(inward[:, 1], inward[:, 0])


def reference_task(scenario: Scenario, theta: np.ndarray) -> Task:
    """The closed loop's reference: the task's path, and for the orientation either the
    task's (``controller.orientation_reference: task``, the paper's setting) or the one
    the optimiser predicts for these contacts (``plan``). The paper observes that the
    object turns towards the motion direction; holding it at 0 instead makes the
    orientation loop fight the contacts."""
    return reference_plan(scenario, theta)[0]


def reference_plan(scenario: Scenario, theta: np.ndarray):
    """``(task, plan)``: :func:`reference_task`'s reference and the plan evaluated at
    ``theta`` for it (None with ``orientation_reference: task``, which needs none), so
    that the diagram's allocator weight (:func:`~drake_push.diagram.weighs_motion`) reads
    the same plan instead of evaluating it again."""
    task = make_task(scenario.task)
    if scenario.controller.orientation_reference == "task":
        return task, None
    from drake_push.planning.contact_optimizer import evaluate_plan
    from drake_push.planning.no_slip import plan_choice

    # fixed contacts, or a schedule's segments; a no-slip team's plan holds or turns
    planned, plan = plan_choice(scenario, theta)
    plan = plan or evaluate_plan(planned, theta)
    times = np.linspace(0.0, task.duration, len(plan.poses))
    return task.with_orientation(times, plan.poses[:, 2]), plan


def plan_error(plan) -> float | None:
    """The plan's predicted RMS position error [m], or None without a plan."""
    return None if plan is None else plan.rms_position_error()


def run_end(start: float, now: float, T: float, max_approach_time: float, settle: float):
    """When a run that started its task at ``start`` (``inf`` while approaching) ends: the
    task's duration ``T`` plus ``settle`` after the start, or ``inf`` while the robots
    approach; a :class:`SimulationError` once the approach has taken longer than
    ``max_approach_time`` (simulated time ``now``) [s]."""
    if not np.isfinite(start):
        if now > max_approach_time:
            raise SimulationError(
                f"the robots did not reach their contact points within {max_approach_time} s"
            )
        return np.inf
    return start + T + settle


@dataclass
class SimulationResult:
    metrics: dict
    logs: dict[str, np.ndarray]  # name -> (samples, dim); "time" -> (samples,)
    task_start_time: float
    theta: np.ndarray
    files: list[Path] = field(default_factory=list)


class PushingSimulation:
    """A built diagram with its simulator: ``advance_to``, then ``result``.

    Args:
        scenario: validated scenario.
        theta: contact angles [rad].
        progress: print a progress bar on stderr.
        pose_dropout: optional ``(t0, t1)`` of NaN pose measurements (fault injection).
        drop_robot: optional ``(i, tau)``: robot i's actuators die at task time tau.
        seed: seed of the measurement noise.
    """

    def __init__(
        self,
        scenario: Scenario,
        theta,
        *,
        progress: bool = False,
        pose_dropout: tuple[float, float] | None = None,
        seed: int = 0,
        drop_robot: tuple[int, float] | None = None,
    ):
        self.scenario = scenario
        self.drop_robot = check_drop_robot(scenario, drop_robot)
        self.theta = check_theta(scenario, theta)  # (n,), or (K, n) for a contact schedule
        task, plan = reference_plan(scenario, self.theta)
        self.built: PushingDiagram = build_diagram(
            scenario,
            self.theta,
            task=task,
            plan_rms=plan_error(plan),
            pose_dropout=pose_dropout,
            drop_robot=self.drop_robot,
        )
        first = self.built.theta  # the first segment's
        self.progress = progress
        diagram = self.built.diagram
        self.simulator = Simulator(diagram)
        self.context = self.simulator.get_mutable_context()
        diagram.SetRandomContext(self.context, RandomGenerator(seed))
        plant = self.built.plant
        self.plant_context = plant.GetMyMutableContextFromRoot(self.context)
        x0 = self.built.task.pose_at(0.0)
        set_initial_state(
            plant,
            self.plant_context,
            self.built.plant_handles,
            x0,
            start_positions(scenario, first, x0),
            initial_headings(scenario, first, x0),
        )
        estimator = self.built.systems["object_state_estimator"]
        estimator.set_initial_estimate(estimator.GetMyMutableContextFromRoot(self.context), x0)
        self.simulator.Initialize()
        self.wall_time = 0.0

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

    def advance_to(self, t: float) -> None:
        start = time.perf_counter()
        self.simulator.AdvanceTo(t)
        self.wall_time += time.perf_counter() - start

    def run(self, *, max_approach_time: float = 30.0, settle_time: float = 1.0) -> None:
        """Runs the approach, then the whole task (plus ``settle_time``)."""
        T = self.built.task.duration
        chunk = 0.5
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=round(T, 1), unit="task s", desc="approach", leave=True)
        try:
            while True:
                start = self.task_start_time()
                end = run_end(start, self.time, T, max_approach_time, settle_time)
                if self.time >= end - 1e-9:
                    break
                self.advance_to(min(self.time + chunk, end))
                if bar is not None and np.isfinite(start):
                    bar.set_description("task")
                    bar.n = round(min(max(self.time - start, 0.0), T), 1)
                    bar.set_postfix_str(f"x{self.time / max(self.wall_time, 1e-9):.1f} real time")
        finally:
            if bar is not None:
                bar.close()

    def logs(self) -> dict[str, np.ndarray]:
        out = {}
        for name, logger in self.built.loggers.items():
            log = logger.FindLog(self.context)
            out[name] = log.data().T.copy()
            out["time"] = log.sample_times().copy()
        return out

    def result(self) -> SimulationResult:
        logs = self.logs()
        metrics = compute_metrics(
            self.scenario, self.theta, logs, self.task_start_time(), self.built.task.duration
        )
        if "contact_events" in logs:
            failure = self.built.systems.get("actuator_failure")
            failed_at = (
                failure.failure_time(failure.GetMyContextFromRoot(self.context))
                if failure is not None
                else None
            )
            metrics.update(loss_metrics(self.scenario, logs, self.drop_robot, failed_at))
            replan = self.built.systems["phase_supervisor"].last_replan
            if replan is not None:
                metrics["replan_theta"] = replan.theta.tolist()
                metrics["replan_plan_rms_position_error_m"] = replan.plan.rms_position_error()
                metrics["replan_status"] = replan.status
        allocator = self.built.systems.get("contact_force_allocator")
        if allocator is not None:  # which QP allocated (controller.allocator_weight)
            metrics["allocator_weighs_motion"] = allocator.weighs_motion
        metrics["sim_time_s"] = self.time
        metrics["wall_time_s"] = self.wall_time
        metrics["real_time_factor"] = self.time / max(self.wall_time, 1e-9)
        metrics["plant_time_step_s"] = self.scenario.plant.time_step
        metrics["contact_model"] = self.scenario.plant.contact_model
        return SimulationResult(metrics, logs, self.task_start_time(), self.theta)


def check_drop_robot(scenario: Scenario, drop_robot) -> tuple[int, float] | None:
    """``(i, tau)`` checked against the scenario: a robot index in ``[0, n - 1]``, a
    task time in ``[0, T]``, loss detection on."""
    if drop_robot is None:
        return None
    i, tau = drop_robot
    n, T = scenario.robots.count, reference_duration(scenario.task)
    if not (isinstance(i, (int, np.integer)) and 0 <= i < n):
        raise ConfigError("--drop-robot", f"robot must be an integer in [0, {n - 1}], got {i}")
    if not (np.isfinite(tau) and 0.0 <= tau <= T):
        raise ConfigError("--drop-robot", f"time must be in [0, {T:g}] s of the task, got {tau}")
    if scenario.controller.loss_time <= 0:
        raise ConfigError(
            "--drop-robot", "needs controller.loss_time > 0 (the loss detection is off)"
        )
    if n < 2:
        raise ConfigError("--drop-robot", "needs at least 2 robots: one must be left")
    return int(i), float(tau)


def loss_metrics(scenario: Scenario, logs, drop_robot, failed_at=None) -> dict:
    """Robot-loss and schedule figures: which robots were found lost and when, the
    detection delay after the injected failure, re-plan wall time, the time the clock
    stood still and the segment switches made."""
    n = scenario.robots.count
    report = logs["contact_events"][-1]
    lost_at = report[:n]
    out = {
        "robots_lost": [int(i) for i in np.flatnonzero(np.isfinite(lost_at))],
        "robot_lost_time_s": [None if not np.isfinite(x) else float(x) for x in lost_at],
        "replan_wall_time_s": float(report[n]),
        "pause_time_s": float(report[n + 1]),
        "segment_switches": int(report[n + 2]),
    }
    if drop_robot is not None:
        i, tau = drop_robot
        failed = failed_at is not None and np.isfinite(failed_at)
        out["drop_robot"] = [i, tau]
        out["failure_time_s"] = float(failed_at) if failed else None  # simulated time
        found = failed and np.isfinite(lost_at[i])
        out["detection_delay_s"] = float(lost_at[i] - failed_at) if found else None
    return out


def compute_metrics(scenario: Scenario, theta, logs, start: float, duration: float) -> dict:
    """SPEC section 8 metrics over the task window ``[start, start + duration]``, against
    the logged reference (with ``task.ramp`` the time-scaled one, ``duration`` then
    ``task.duration + task.ramp``).

    With a robot lost or a contact schedule, the task clock stood still while robots
    re-positioned: the window then runs from the first start to ``start + duration``
    (``start`` the last, shifted by the pauses) and keeps the pushing samples (phase 1)
    only, and a lost robot counts as out of contact only until it was found lost. The
    robots' clearance counts over the whole window, pauses included (the approach and
    the time after the task's end are not part of the task: SPEC 9)."""
    t = logs["time"]
    n = scenario.robots.count
    starts = logs["task_start_time"][:, 0]
    first = starts[np.isfinite(starts)]
    begin = float(first[0]) if len(first) else start
    window = (t >= begin) & (t <= start + duration + 1e-9)
    during = window.copy()
    if "contact_events" in logs and logs["contact_events"][-1, n + 1] > 0:
        window &= logs["phase"][:, 0] == 1.0  # the clock stood still: pushing samples only
    if not np.any(window):
        raise SimulationError("the task never started: no samples in the task window")
    desired, actual = logs["desired_pose"][window], logs["true_pose"][window]
    e_p = np.linalg.norm(desired[:, :2] - actual[:, :2], axis=1)
    e_theta = wrap_angle(scenario.task.orientation - actual[:, 2])  # against the task's
    e_theta_ref = wrap_angle(desired[:, 2] - actual[:, 2])  # against the reference used
    forces = np.linalg.norm(logs["achieved_forces"][window].reshape(-1, n, 2), axis=2)
    commanded = np.linalg.norm(logs["commanded_forces"][window].reshape(-1, n, 2), axis=2)
    residual = np.linalg.norm(logs["wrench_residual"][window], axis=1)
    # achieved wrench residual: achieved forces into the contact frames, through G (of
    # the contacts in use at each sample, when they can change)
    shape = make_shape(scenario.object)
    f_W = logs["achieved_forces"][window].reshape(-1, n, 2)
    R_o = rotation(actual[:, 2])
    if "contact_angles" in logs:
        in_use = logs["contact_angles"][window]
    else:
        in_use = np.broadcast_to(np.asarray(theta, dtype=float), (len(f_W), n))
    in_use = np.where(np.isfinite(in_use), in_use, 0.0)  # a lost robot's force is 0 anyway
    achieved_residual = np.empty(len(f_W))
    rows, which = np.unique(in_use, axis=0, return_inverse=True)
    for k, row in enumerate(rows):
        at = np.ravel(which) == k
        geo = shape.contact(row, scenario.robots.radius)
        f_C = np.einsum("nji,tkj,tnk->tni", geo.R_BC, R_o[at], f_W[at])  # R_BC^T R_o^T f_W
        achieved_residual[at] = np.linalg.norm(
            logs["desired_body_wrench"][window][at]
            - f_C.reshape(len(f_C), -1) @ grasp_matrix(geo).T,
            axis=1,
        )
    # over the task (SPEC 9), re-positioning pauses included
    positions = logs["robot_positions"][during].reshape(-1, n, 2)
    clearance = np.inf
    for i in range(n):
        for j in range(i + 1, n):
            d = (
                np.linalg.norm(positions[:, i] - positions[:, j], axis=1)
                - 2 * scenario.robots.radius
            )
            clearance = min(clearance, float(d.min()))

    def rms(x) -> float:
        return float(np.sqrt(np.mean(np.square(x))))

    # out of contact: over the pushing samples, and for a lost robot until it was lost
    counted = np.ones_like(forces, dtype=bool)  # (the window keeps pushing samples)
    if "contact_events" in logs:
        lost_at = logs["contact_events"][-1, :n]
        counted &= ~(t[window][:, None] >= np.where(np.isfinite(lost_at), lost_at, np.inf))
    out_of_contact = np.sum((forces < CONTACT_THRESHOLD_N) & counted, axis=0) / np.maximum(
        np.sum(counted, axis=0), 1
    )

    return {
        "scenario": scenario.name,
        "theta": np.asarray(theta).tolist(),
        "task_start_time_s": float(begin),
        "task_duration_s": float(duration),
        "rms_position_error_m": rms(e_p),
        "max_position_error_m": float(e_p.max()),
        "final_position_error_m": float(e_p[-1]),
        "rms_orientation_error_rad": rms(e_theta),
        "max_orientation_error_rad": float(np.abs(e_theta).max()),
        "rms_orientation_error_vs_reference_rad": rms(e_theta_ref),
        "orientation_reference": scenario.controller.orientation_reference,
        "contact_force_mean_N": forces.mean(axis=0).tolist(),
        "contact_force_max_N": forces.max(axis=0).tolist(),
        "commanded_force_mean_N": commanded.mean(axis=0).tolist(),
        "contact_force_spread_N": float(np.mean(np.std(forces, axis=1))),
        "rms_wrench_residual": rms(residual),
        "rms_achieved_wrench_residual": rms(achieved_residual),
        "out_of_contact_fraction": out_of_contact.tolist(),
        "min_robot_clearance_m": clearance if np.isfinite(clearance) else None,
        "max_robot_penetration_m": float(np.max(logs["max_penetration"])),
        "allocator_failures": int(logs["allocator_failures"][-1, 0]),
        "rejected_measurements": int(logs["rejected_measurements"][-1, 0]),
    }


def simulate(
    scenario: Scenario,
    theta,
    *,
    progress: bool = False,
    out_dir=None,
    seed: int = 0,
    plan_rms_position_error: float | None = None,
    drop_robot: tuple[int, float] | None = None,
    html: bool = False,
) -> SimulationResult:
    """Simulates the closed loop at ``theta`` and, with ``out_dir``, writes
    ``metrics.json``, ``log.npz`` and the plots there, and with ``html`` also the run's
    3D replay ``replay.html`` (:mod:`drake_push.replay`, built from the logs after the
    run). ``plan_rms_position_error`` (the optimiser's own prediction at ``theta``, [m])
    is reported beside the achieved error."""
    if html and out_dir is None:
        raise ValueError("html=True needs an out_dir to write replay.html into")
    sim = PushingSimulation(scenario, theta, progress=progress, seed=seed, drop_robot=drop_robot)
    sim.run()
    result = sim.result()
    result.metrics["plan_rms_position_error_m"] = plan_rms_position_error
    if out_dir is not None:
        shape = make_shape(scenario.object)
        result.files = write_outputs(result, Path(out_dir), shape)
        if html:
            result.files.append(write_run_replay(result, scenario, Path(out_dir)))
    return result


def write_run_replay(result: SimulationResult, scenario: Scenario, out_dir: Path) -> Path:
    """Writes ``out_dir / "replay.html"``, the run's 3D replay (:mod:`drake_push.replay`)."""
    from drake_push.replay import write_replay

    return write_replay(
        result,
        make_shape(scenario.object),
        out_dir / "replay.html",
        robot_radius=scenario.robots.radius,
        object_height=scenario.object.height,
    )


def write_outputs(result: SimulationResult, out_dir: Path, shape=None) -> list[Path]:
    """Writes metrics.json, log.npz and the plots (object outlines when ``shape`` is given)."""
    from drake_push.plots import plot_run

    out_dir.mkdir(parents=True, exist_ok=True)
    metrics_path = out_dir / "metrics.json"
    metrics_path.write_text(json.dumps(result.metrics, indent=2) + "\n")
    log_path = out_dir / "log.npz"
    np.savez_compressed(log_path, **result.logs)
    return [metrics_path, log_path, *plot_run(result, out_dir, shape)]
