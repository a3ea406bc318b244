"""Runs every experiment of the paper (SPEC section 7) and writes figures and a report.

``drake-push reproduce --out results`` (``make demo``) writes, per run, a folder with
``metrics.json``, ``log.npz``, plots and an animation (and for each run of one of the
paper's figures its 3D replay, ``replay.html``), then the paper's figures
(``fig6.png`` ... ``fig11.png``) and ``report.md`` with every run's metrics, Theta*
beside the paper's values and the paper's claims checked against the numbers.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_push.animation import animate_run
from drake_push.model.shape_factory import describe_shape, make_shape
from drake_push.planning.contact_optimizer import (
    baseline_theta,
    compare_with_paper,
    evaluate_plan,
    optimize_contacts,
    schedule_of,
)
from drake_push.scenario import Scenario, load_scenario, replace
from drake_push.simulate import PushingSimulation, write_outputs, write_run_replay

# Fig. 11 stand-in (diagrams/real_ellipse_diagonal_2.yaml), also run with the pose noise of
# a motion-capture system.
REAL_NOISE = {"pose_noise_position": 0.001, "pose_noise_orientation": 0.01}
# The paper's object read as full axes (semi-axes 0.25 x 0.10 m, SPEC 2): optimised for the
# Theta* table beside the semi-axes reading of the paper_* scenarios.
SMALL_SCENARIOS = ("small_bspline_3", "small_bspline_2", "small_polynomial_3", "small_diagonal_2")
# contact schedules beside fixed contacts: scenario -> segments (README "Contact
# schedules and robot loss": both tasks are already trackable with fixed contacts)
SCHEDULES = {"figure_eight_3": 4, "hairpin_3": 2}
# the paper's four tasks, each with its figure
PAPER_TASKS = (
    ("paper_bspline_3", "Fig. 6, 8"),
    ("paper_bspline_2", "Fig. 7"),
    ("paper_polynomial_3", "Fig. 9"),
    ("paper_diagonal_2", "Fig. 10"),
)
# the paper's own orientation weight (eq. 6, q_theta = 1 against q_p = 1e4; `drake-push
# table --paper-program`): its plans turn the object towards the motion, as the paper's
# figures show ("orientation is sacrificed"); each task is also run with it (*_turning),
# the loop tracking the plan's orientation. The default weight holds the orientation.
PAPER_Q_ORIENTATION = 1.0
# beyond the paper: boxes and polygons (diagrams/box_bspline_3.yaml, ...), one figure
SHAPES = (
    ("box_bspline_3", "Fig. 6 path"),
    ("hexagon_arc_3", "-"),
    ("real_box_diagonal_2", "Fig. 11 task"),
)


@dataclass
class Run:
    key: str
    scenario: Scenario
    contacts: str  # optimal | baseline
    figure: str
    theta: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)
    result: object = None
    drop_robot: tuple[int, float] | None = None  # robot loss (issue 9)


def _experiments() -> list[Run]:
    runs = []
    for name, figure in PAPER_TASKS:
        scenario = load_scenario(name)
        runs.append(Run(f"{name}_optimal", scenario, "optimal", figure))
        runs.append(Run(f"{name}_baseline", scenario, "baseline", figure))
        # the paper's robots: e-puck differential drive at the same Theta* (issue 10)
        # (its own plan: it holds the orientation or turns it, planning/no_slip.py)
        differential = replace(
            scenario, name=f"{name}_differential", robots={"drive": "differential"}
        )
        runs.append(Run(f"{name}_differential", differential, "optimal", figure))
    for name, figure in PAPER_TASKS:  # the paper's orientation weight: plans that turn
        turning = replace(
            load_scenario(name),
            name=f"{name}_turning",
            optimizer={"q_orientation": PAPER_Q_ORIENTATION},
        )
        runs.append(Run(f"{name}_turning", turning, "optimal", figure))
    real = load_scenario("real_ellipse_diagonal_2")
    runs.append(Run("real_ellipse_noise_free", real, "optimal", "Fig. 11"))
    runs.append(
        Run("real_ellipse_noisy", replace(real, controller=REAL_NOISE), "optimal", "Fig. 11")
    )
    # beyond the paper (issue 9): a robot lost mid-task, and contact schedules against
    # fixed contacts (SCHEDULES segments each, equal durations)
    runs.append(
        Run(
            "paper_bspline_3_drop_robot_0",
            load_scenario("paper_bspline_3"),
            "optimal",
            "-",
            drop_robot=(0, 20.0),
        )
    )
    for name, figure in SHAPES:  # boxes and polygons
        runs.append(Run(name, load_scenario(name), "optimal", figure))
    for name, segments in SCHEDULES.items():
        scenario = load_scenario(name)
        runs.append(Run(f"{name}_fixed", scenario, "optimal", "-"))
        scheduled = replace(
            scenario, name=f"{name}_schedule_{segments}", optimizer={"segments": segments}
        )
        runs.append(Run(f"{name}_schedule_{segments}", scheduled, "optimal", "-"))
    return runs


def _say(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def run_all(out: Path, *, animate: bool = True, html: bool = True) -> dict:
    """Runs every experiment; returns the report data (also written to ``out``). With
    ``animate`` every run gets ``animation.gif`` and ``.mp4``; with ``html`` every run
    of one of the paper's figures also gets its 3D replay ``replay.html``."""
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    runs = _experiments()
    optima: dict[str, tuple[Scenario, object]] = {}  # scenario name -> (scenario, result)

    def optimise(s: Scenario):
        if s.name not in optima:
            optima[s.name] = (s, optimize_contacts(s))
            _say(
                f"[{time.perf_counter() - start:6.1f} s] optimised {s.name}: Theta* "
                f"{np.round(optima[s.name][1].theta, 3).tolist()}"
            )
        return optima[s.name][1]

    for run in runs:
        if run.contacts == "optimal":
            run.theta = schedule_of(optimise(run.scenario))  # (n,), or a schedule's (K, n)
        else:
            run.theta = baseline_theta(run.scenario)
    for name in SMALL_SCENARIOS:  # the half-size reading of the object: Theta* table only
        optimise(load_scenario(name))
    for i, run in enumerate(runs, 1):
        sim = PushingSimulation(run.scenario, run.theta, drop_robot=run.drop_robot)
        sim.run()
        run.result = sim.result()
        run.metrics = run.result.metrics
        plan = evaluate_plan(run.scenario, run.theta)  # what the model predicts
        run.metrics["plan_rms_position_error_m"] = plan.rms_position_error()
        folder = out / run.key
        shape = make_shape(run.scenario.object)
        write_outputs(run.result, folder, shape)
        if animate:
            animate_run(run.result, shape, run.scenario.robots.radius, folder / "animation.gif")
        if html and run.figure != "-":
            write_run_replay(run.result, run.scenario, folder)
        _say(
            f"[{time.perf_counter() - start:6.1f} s] {i}/{len(runs)} {run.key}: RMS "
            f"{run.metrics['rms_position_error_m'] * 100:.2f} cm"
        )
    by_key = {run.key: run for run in runs}
    figures = _figures(by_key, out)
    report = _report(runs, optima, by_key, figures)
    (out / "report.md").write_text(report)
    (out / "runs.json").write_text(json.dumps({r.key: r.metrics for r in runs}, indent=1))
    _say(f"[{time.perf_counter() - start:6.1f} s] wrote {out / 'report.md'}")
    return {"runs": {r.key: r.metrics for r in runs}}


def _plan_rms(run) -> float:
    """The plan's predicted RMS position error of a finished run [m]."""
    return run.metrics["plan_rms_position_error_m"]


def _task_window(result):
    t = result.logs["time"] - result.task_start_time
    return t, (t >= 0) & (t <= result.metrics["task_duration_s"])


def _figures(runs: dict, out: Path) -> list[str]:
    names = []
    # Fig. 6: optimal vs baseline, b-spline, 3 robots
    opt, base = runs["paper_bspline_3_optimal"].result, runs["paper_bspline_3_baseline"].result
    fig, axes = plt.subplots(2, 2, figsize=(11, 9))
    for ax, res, label in ((axes[0, 0], opt, "optimal"), (axes[0, 1], base, "baseline")):
        ax.plot(
            res.logs["desired_pose"][:, 0], res.logs["desired_pose"][:, 1], "k--", label="desired"
        )
        ax.plot(res.logs["true_pose"][:, 0], res.logs["true_pose"][:, 1], "r-", label="executed")
        ax.set_aspect("equal")
        ax.set_title(f"{label} Theta = {np.round(res.theta, 3).tolist()}")
        ax.legend()
    for res, style, label in ((opt, "-", "optimal"), (base, "--", "baseline")):
        t, w = _task_window(res)
        e = np.linalg.norm(res.logs["desired_pose"][:, :2] - res.logs["true_pose"][:, :2], axis=1)
        axes[1, 0].plot(t[w], e[w] * 100, style, label=label)
        F = np.linalg.norm(res.logs["achieved_forces"].reshape(len(t), -1, 2), axis=2)
        for i in range(F.shape[1]):
            axes[1, 1].plot(t[w], F[w, i], style, color=f"C{i}", label=f"|f_c{i + 1}| {label}")
    axes[1, 0].set(xlabel="task time [s]", ylabel="|e_p| [cm]")
    axes[1, 1].set(xlabel="task time [s]", ylabel="contact force [N]")
    axes[1, 0].legend()
    axes[1, 1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "fig6.png", dpi=100)
    plt.close(fig)
    names.append("fig6.png")

    # Fig. 8: wrench residual
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for res, style, label in ((opt, "-", "optimal"), (base, "--", "baseline")):
        t, w = _task_window(res)
        ax.plot(t[w], np.linalg.norm(res.logs["wrench_residual"][w], axis=1), style, label=label)
    ax.set(xlabel="task time [s]", ylabel="|F_od - G F_c|", title="paper_bspline_3")
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "fig8.png", dpi=100)
    plt.close(fig)
    names.append("fig8.png")

    # Fig. 7, 9, 10, 11: paths
    for fig_name, keys in (
        ("fig7.png", ["paper_bspline_2_optimal"]),
        ("fig9.png", ["paper_polynomial_3_optimal"]),
        ("fig10.png", ["paper_diagonal_2_optimal"]),
        ("fig11.png", ["real_ellipse_noise_free", "real_ellipse_noisy"]),
    ):
        fig, axes = plt.subplots(1, len(keys), figsize=(5.5 * len(keys), 5.5), squeeze=False)
        for ax, key in zip(axes[0], keys, strict=True):
            res = runs[key].result
            ax.plot(
                res.logs["desired_pose"][:, 0],
                res.logs["desired_pose"][:, 1],
                "b--",
                label="desired",
            )
            ax.plot(
                res.logs["true_pose"][:, 0],
                res.logs["true_pose"][:, 1],
                color="orange",
                label="object",
            )
            ax.set_aspect("equal")
            ax.set_title(f"{key}: RMS {res.metrics['rms_position_error_m'] * 100:.1f} cm")
            ax.legend()
        fig.tight_layout()
        fig.savefig(out / fig_name, dpi=100)
        plt.close(fig)
        names.append(fig_name)
    names.append(_shapes_figure(runs, out))
    names.append(_turning_figure(runs, out))
    return names


def turning_summary(result, plan_rms: float) -> dict:
    """What a run with the paper's orientation weight shows (its reference's orientation is
    the plan's): the plan's and the loop's most-turned heading over the task [rad] (the
    sample furthest from 0), the loop's RMS orientation error against the plan [rad],
    its position RMS and maximum [m], the least-touching robot's out-of-contact share and
    whether the run meets SPEC 9 (:func:`~drake_push.campaign.trial.judge`). The plan's
    heading is read from the reference, so the run must track the plan's orientation
    (``controller.orientation_reference: plan``, the default)."""
    from drake_push.campaign.config import CampaignConfig
    from drake_push.campaign.trial import judge

    _, w = _task_window(result)
    plan = result.logs["desired_pose"][w, 2]
    loop = result.logs["true_pose"][w, 2]
    m = result.metrics
    success, _, violations = judge(m, plan_rms, CampaignConfig())
    return {
        "plan_turn_rad": float(plan[np.argmax(np.abs(plan))]),
        "loop_turn_rad": float(loop[np.argmax(np.abs(loop))]),
        "rms_orientation_error_vs_plan_rad": m["rms_orientation_error_vs_reference_rad"],
        "rms_position_error_m": m["rms_position_error_m"],
        "max_position_error_m": m["max_position_error_m"],
        "worst_out_of_contact": float(np.max(m["out_of_contact_fraction"])),
        "success": success,
        "violations": violations,
    }


def _turning_figure(runs: dict, out: Path) -> str:
    """turning.png: each paper task's orientation over the task with the paper's weight,
    the plan's (the loop's reference) against the loop's."""
    fig, axes = plt.subplots(1, len(PAPER_TASKS), figsize=(4.2 * len(PAPER_TASKS), 3.6))
    for ax, (name, _) in zip(np.atleast_1d(axes), PAPER_TASKS, strict=True):
        res = runs[f"{name}_turning"].result
        t, w = _task_window(res)
        ax.plot(t[w], res.logs["desired_pose"][w, 2], "k--", label="plan")
        ax.plot(t[w], res.logs["true_pose"][w, 2], "r-", label="loop")
        ax.set(xlabel="task time [s]", ylabel="orientation [rad]", title=name)
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "turning.png", dpi=100)
    plt.close(fig)
    return "turning.png"


def _shapes_figure(runs: dict, out: Path) -> str:
    """shapes.png: the box and polygon runs, each object's outline drawn every few seconds."""
    fig, axes = plt.subplots(1, len(SHAPES), figsize=(5.5 * len(SHAPES), 5.5), squeeze=False)
    for ax, (key, _) in zip(axes[0], SHAPES, strict=True):
        run = runs[key]
        res, outline = run.result, make_shape(run.scenario.object).outline(80)
        outline = np.vstack([outline, outline[:1]])
        pose = res.logs["true_pose"]
        ax.plot(
            res.logs["desired_pose"][:, 0], res.logs["desired_pose"][:, 1], "b--", label="desired"
        )
        ax.plot(pose[:, 0], pose[:, 1], color="orange", label="object")
        for k in np.linspace(0, len(pose) - 1, 6).astype(int):
            c, s = np.cos(pose[k, 2]), np.sin(pose[k, 2])
            pts = outline @ np.array([[c, s], [-s, c]]) + pose[k, :2]
            ax.plot(pts[:, 0], pts[:, 1], color="0.5", lw=0.7)
        ax.set_aspect("equal")
        ax.set_title(f"{key}: RMS {res.metrics['rms_position_error_m'] * 100:.2f} cm")
        ax.legend()
    fig.tight_layout()
    fig.savefig(out / "shapes.png", dpi=100)
    plt.close(fig)
    return "shapes.png"


def _fmt(v):
    """``[a, b, c]``; a schedule's rows joined by ``;``."""
    if len(v) and np.ndim(v[0]) > 0:
        return "; ".join(_fmt(row) for row in v)
    return "[" + ", ".join(f"{x:.3f}" for x in v) + "]"


def _claims(runs: dict) -> list[tuple[str, str, bool]]:
    o, b = runs["paper_bspline_3_optimal"], runs["paper_bspline_3_baseline"]

    def second_half_std(run):
        res = run.result
        t, w = _task_window(res)
        e = np.linalg.norm(res.logs["desired_pose"][:, :2] - res.logs["true_pose"][:, :2], axis=1)
        half = w & (t > res.metrics["task_duration_s"] / 2)
        return float(np.sqrt(np.mean(e[half] ** 2))), float(np.std(e[w]))

    (o_half, o_std), (b_half, b_std) = second_half_std(o), second_half_std(b)

    def imbalance(run):
        f = np.asarray(run.metrics["contact_force_mean_N"])
        return float(f.std() / f.mean())

    two = runs["paper_bspline_2_optimal"].metrics
    # with the paper's orientation weight: the plan's and the loop's most-turned heading
    turning = [
        turning_summary(runs[f"{name}_turning"].result, _plan_rms(runs[f"{name}_turning"]))
        for name, _ in PAPER_TASKS
    ]
    met = sum(t["success"] for t in turning)
    o_m, b_m = o.metrics, b.metrics
    return [
        (
            "Optimal contacts track with lower error than the baseline (b-spline, 3 robots)",
            f"RMS {o_m['rms_position_error_m'] * 100:.2f} cm vs "
            f"{b_m['rms_position_error_m'] * 100:.2f} cm",
            o_m["rms_position_error_m"] < b_m["rms_position_error_m"],
        ),
        (
            "... and less varying error",
            f"std of \\|e_p\\| {o_std * 100:.2f} cm vs {b_std * 100:.2f} cm",
            o_std < b_std,
        ),
        (
            "... especially once the path turns (second half)",
            f"RMS over the second half {o_half * 100:.2f} cm vs {b_half * 100:.2f} cm",
            o_half < b_half,
        ),
        (
            "Contact forces are spread more evenly across robots (optimal)",
            f"std/mean of the robots' mean force {imbalance(o):.2f} vs {imbalance(b):.2f} "
            "(baseline)",
            imbalance(o) < imbalance(b),
        ),
        (
            "The residual \\|F_od - G F_c\\| is smaller / falls faster with optimal contacts",
            f"RMS {o_m['rms_wrench_residual']:.3f} vs {b_m['rms_wrench_residual']:.3f}",
            o_m["rms_wrench_residual"] < b_m["rms_wrench_residual"],
        ),
        (
            "With 2 robots both push along the whole path (b-spline, Fig. 7)",
            f"out-of-contact fractions {_fmt(two['out_of_contact_fraction'])}, RMS "
            f"{two['rms_position_error_m'] * 100:.1f} cm",
            max(two["out_of_contact_fraction"]) < 0.05 and two["rms_position_error_m"] < 0.05,
        ),
        (
            "Orientation tracking is sacrificed: the object turns towards the motion direction",
            f"with the paper's weight (q_theta = {PAPER_Q_ORIENTATION:g}) the plans turn the "
            f"object to {_fmt([t['plan_turn_rad'] for t in turning])} rad and the loop to "
            f"{_fmt([t['loop_turn_rad'] for t in turning])} (b-spline 3, b-spline 2, "
            "polynomial, diagonal; clockwise = towards +x), SPEC 9 met by "
            f"{met} of {len(turning)}; the default weight holds it (b-spline 3: RMS "
            f"orientation error {o_m['rms_orientation_error_rad']:.3f} rad)",
            all(t["loop_turn_rad"] < -0.2 for t in turning),
        ),
    ]


def _report(runs: list[Run], optima: dict, by_key: dict, figures: list[str]) -> str:
    lines = [
        "# drake_push: reproduction of the paper's experiments",
        "",
        "Generated by `drake-push reproduce`. Every number below was measured in this run.",
        "",
        "## Theta* beside the paper's",
        "",
        'Both readings of the paper\'s "principal axes 0.5 m and 0.2 m" (SPEC 2): semi-axes '
        "0.5 x 0.2 m (paper_*, real_ellipse: 0.255 x 0.175 m) and full axes, i.e. semi-axes "
        "0.25 x 0.10 m (small_*). `ours - paper` is per angle, wrapped; the clearance of the "
        "paper's Theta* is the smallest robot-robot gap it leaves on that object (negative: "
        "the robots overlap).",
        "",
        "| scenario | object [m] | Theta* (ours) [rad] | Theta* (paper) [rad] | ours - paper "
        "[rad] | mean \\|diff\\| [rad] | cost ours | cost at the paper's Theta* | cost baseline | "
        "robot clearance ours / paper [mm] | solve [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name, (s, res) in optima.items():
        if not s.paper_theta:  # beyond the paper: no Theta* to compare with
            continue
        c = compare_with_paper(s, res)
        paper_cost = f"{c['paper_theta_cost']:.2f}"
        if not c["paper_theta_cost_converged"]:
            paper_cost += " (upper bound)"
        base = f"{res.baseline_cost:.2f}" if res.baseline_cost is not None else "-"
        if res.baseline_converged is False:
            base += " (upper bound)"
        lines.append(
            f"| {name} | {describe_shape(s.object)} | "
            f"{_fmt(res.theta)} | {_fmt(c['paper_theta'])} | {_fmt(c['theta_difference'])} | "
            f"{c['mean_abs_theta_difference']:.3f} | {res.cost:.2f} | "
            f"{paper_cost} | {base} | {c['clearance_m'] * 1000:.1f} / "
            f"{c['paper_clearance_m'] * 1000:.1f} | "
            f"{res.solve_time_s:.2f} |"
        )
    lines += [
        "",
        "## Closed-loop runs",
        "",
        "| run | figure | Theta [rad] | plan RMS [cm] | RMS pos. [cm] | max pos. [cm] | final "
        "[cm] | RMS orient. [rad] | mean force per robot [N] | RMS residual | out of contact | "
        "min clearance [mm] | alloc. failures | real-time factor |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        m = r.metrics
        lines.append(
            f"| {r.key} | {r.figure} | {_fmt(m['theta'])} | "
            f"{m['plan_rms_position_error_m'] * 100:.2f} | "
            f"{m['rms_position_error_m'] * 100:.2f} | "
            f"{m['max_position_error_m'] * 100:.2f} | {m['final_position_error_m'] * 100:.2f} | "
            f"{m['rms_orientation_error_rad']:.3f} | {_fmt(m['contact_force_mean_N'])} | "
            f"{m['rms_wrench_residual']:.3f} | {_fmt(m['out_of_contact_fraction'])} | "
            f"{m['min_robot_clearance_m'] * 1000:.1f} | {m['allocator_failures']} | "
            f"{m['real_time_factor']:.1f} |"
        )
    lines += [
        "",
        "## Beyond the paper: contact schedules and robot loss",
        "",
        "Fixed contacts against a contact schedule of K equal segments (the task clock "
        "pauses while the robots re-position around the resting object), and "
        "paper_bspline_3 with robot 0's actuators dead from task time 20 s (found lost "
        "when it moves less than a quarter of its command for 0.25 s; the others re-plan "
        "over the rest of the task and go on). RMS and max are over the whole task.",
        "",
        "| run | segments | RMS pos. [cm] | max pos. [cm] | out of contact | min clearance "
        "[mm] | switches | pause [s] | robots lost | detection delay [s] | re-plan wall [s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in runs:
        m = r.metrics
        if not (r.key.endswith("_fixed") or "_schedule_" in r.key or r.drop_robot):
            continue
        delay = m.get("detection_delay_s")
        lines.append(
            f"| {r.key} | {np.atleast_2d(r.theta).shape[0]} | "
            f"{m['rms_position_error_m'] * 100:.2f} | {m['max_position_error_m'] * 100:.2f} | "
            f"{_fmt(m['out_of_contact_fraction'])} | {m['min_robot_clearance_m'] * 1000:.1f} | "
            f"{m.get('segment_switches', 0)} | {m.get('pause_time_s', 0.0):.2f} | "
            f"{m.get('robots_lost', [])} | {'-' if delay is None else f'{delay:.3f}'} | "
            f"{m.get('replan_wall_time_s', 0.0):.3f} |"
        )
    lines += [
        "",
        "## The paper's orientation weight: plans that turn the object",
        "",
        f"Each paper task planned with the paper's orientation weight (q_theta = "
        f"{PAPER_Q_ORIENTATION:g}, `drake-push table --paper-program`), the loop tracking "
        "the plan's orientation (`turning.png`). The most-turned heading is the sample "
        "furthest from 0 over the task; SPEC 9: RMS < 2 cm, max < 5 cm, every robot in "
        "contact >= 95 %, no overlap, no allocator failure. (The closed-loop table's RMS "
        "orientation error is against the task's held orientation, which these plans "
        "give up.)",
        "",
        "| run | Theta [rad] | plan turns to [rad] | loop turns to [rad] | RMS orient. vs "
        "plan [rad] | RMS pos. [cm] | max pos. [cm] | worst robot out | SPEC 9 |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, _ in PAPER_TASKS:
        r = by_key[f"{name}_turning"]
        t = turning_summary(r.result, _plan_rms(r))
        verdict = "meets" if t["success"] else "fails: " + ", ".join(t["violations"])
        lines.append(
            f"| {r.key} | {_fmt(r.metrics['theta'])} | {t['plan_turn_rad']:+.2f} | "
            f"{t['loop_turn_rad']:+.2f} | {t['rms_orientation_error_vs_plan_rad']:.3f} | "
            f"{t['rms_position_error_m'] * 100:.2f} | {t['max_position_error_m'] * 100:.2f} | "
            f"{t['worst_out_of_contact'] * 100:.1f} % | {verdict} |"
        )
    lines += [
        "",
        "## The paper's claims, checked",
        "",
        "| claim | measured | holds? |",
        "|---|---|---|",
    ]
    for claim, measured, holds in _claims(by_key):
        lines.append(f"| {claim} | {measured} | {'holds' if holds else 'does not hold'} |")
    lines += ["", "## Figures", ""] + [f"- ![{f}]({f})" for f in figures]
    lines += [
        "",
        "Each run's folder has `metrics.json`, `log.npz`, `path.png`, `error.png`, "
        "`forces.png`, `residual.png`, `animation.gif` and `animation.mp4`. The "
        "`*_differential` runs use the paper's e-puck differential-drive robots "
        "(`robots.drive: differential`, feedback linearisation), each with its own plan "
        "(a no-slip team holds the object's orientation unless that would move a contact "
        "past the holdable angle while the path turns; then it turns the object with its "
        "path: `drake_push/planning/no_slip.py`) and the same "
        "controller.",
        "",
    ]
    return "\n".join(lines)
