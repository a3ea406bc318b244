"""Command-line interface: ``drake-push optimize | simulate | run | fake-hardware |
campaign | reproduce | table``.

Exit codes: 0 success, 1 solver failure (message carries the solver status) or a
hardware run stopped (watchdog), 2 bad input (message names the field), 130
interrupted (Ctrl-C). Errors are printed without a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from drake_push.errors import ConfigError, SimulationError, SolverError

EXIT_OK, EXIT_SOLVER, EXIT_INPUT = 0, 1, 2
WARM_UP_NOTE = (
    "loading the controller's compiled kernels (the first run on a machine compiles "
    "them, up to a minute)"
)


def _fmt(values) -> str:
    return "[" + ", ".join(f"{x:.3f}" for x in values) + "]"


class _ArgumentParser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors are bad input too
        self.print_usage(sys.stderr)
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_INPUT)


def _load(args):
    from drake_push.scenario import load_scenario, replace

    scenario = load_scenario(args.scenario)
    overrides = {}
    if getattr(args, "solver", None):
        overrides["solver"] = args.solver
    if getattr(args, "starts", None) is not None:
        if args.starts < 1:
            raise ConfigError("--starts", f"must be >= 1, got {args.starts}")
        overrides["starts"] = args.starts
    if getattr(args, "knots", None) is not None:
        overrides["knots"] = args.knots
    scenario = replace(scenario, optimizer=overrides) if overrides else scenario
    from drake_push.feasibility import check_feasible

    for warning in check_feasible(scenario):
        print(f"warning: {warning}", file=sys.stderr)
    _report_recentring(scenario)
    return scenario


def _report_recentring(scenario) -> None:
    """Says (on stderr) by how much a polygon's vertices were moved to put B's origin at
    the footprint's centroid (``object.vertices`` re-centred, SPEC 2)."""
    from drake_push.model.shape_factory import make_shape

    shift = getattr(make_shape(scenario.object), "shift", None)
    if shift is not None and np.any(np.abs(shift) > 0):
        print(
            f"object.vertices re-centred on the footprint's centroid: the body origin is at "
            f"[{shift[0]:.6g}, {shift[1]:.6g}] m in the given vertices' frame",
            file=sys.stderr,
        )


def _cmd_optimize(args) -> int:
    from drake_push.planning.contact_optimizer import optimize_contacts

    scenario = _load(args)
    result = optimize_contacts(scenario)
    out = result.to_dict()
    out["scenario"] = scenario.name
    out["paper_theta"] = list(scenario.paper_theta) or None
    if args.json:
        print(json.dumps(out))
    else:
        _print_result(scenario, out)
    return EXIT_OK


def _print_result(scenario, out):
    print(f"scenario      {scenario.name}: {scenario.description}")
    print(
        f"solver        {out['solver']}  status {out['status']}  ({out['solve_time_s']:.2f} s, "
        f"{out['evaluations']} evaluations, {out['starts']} start(s))"
    )
    print(f"Theta*        {_fmt(out['theta'])} rad")
    if out["paper_theta"]:
        print(f"paper Theta*  {_fmt(out['paper_theta'])} rad")
    print(
        f"cost          {out['cost']:.4f}  (tracking {out['cost_tracking']:.4f}, "
        f"effort {out['cost_effort']:.4f}"
        + (f", slide {out['cost_slide']:.4f})" if out.get("cost_slide") else ")")
    )
    base = out["baseline"]
    if base["cost"] is not None:
        print(f"baseline      {_fmt(base['theta'])} rad  cost {base['cost']:.4f}")
    print(f"min robot-robot clearance {out['min_robot_clearance_m'] * 1000:.1f} mm")
    if out.get("authority") is not None:
        replanned = {
            None: "",
            True: ", planned again within narrowed friction cones (optimizer.authority_margin)",
            False: ", short of optimizer.authority_margin; the re-plan within narrowed cones "
            "was not kept",
        }[out["authority_replanned"]]
        print(f"wrench authority {out['authority']:.3f}{replanned}")
    if out["segments"] > 1:
        for k, row in enumerate(out["segment_theta"]):
            start = 0.0 if k == 0 else out["switch_times"][k - 1]
            print(f"segment {k}      from task time {start:.2f} s: Theta {_fmt(row)} rad")
        print(
            f"re-positioning between segments: task clock paused {out['pause_time_s']:.2f} s "
            f"in all, robots at least {out['reposition_clearance_m'] * 1000:.1f} mm apart; "
            f"travel cost {out['cost_travel']:.4f}"
        )


def resolve_contacts(scenario, contacts: str):
    """``optimal`` (runs the optimiser: Theta (n,), or a contact schedule's (K, n) when
    ``optimizer.segments`` is not 1), ``baseline``, ``paper`` or ``t1,t2,...`` [rad]."""
    from drake_push.planning.contact_optimizer import (
        baseline_theta,
        optimize_contacts,
        schedule_of,
    )

    if contacts == "optimal":
        return schedule_of(optimize_contacts(scenario, with_baseline=False))
    if contacts == "baseline":
        return baseline_theta(scenario)
    if contacts == "paper":
        if not scenario.paper_theta:
            raise ConfigError("--contacts", "this scenario has no paper_theta")
        return np.asarray(scenario.paper_theta)
    try:
        return np.array([float(v) for v in contacts.split(",")])
    except ValueError:
        raise ConfigError(
            "--contacts",
            f"must be optimal, baseline, paper or comma-separated angles, got '{contacts}'",
        ) from None


def parse_drop_robot(text: str | None) -> tuple[int, float] | None:
    """``"I:T"`` -> ``(I, T)`` (robot index, task time [s]); None stays None."""
    if text is None:
        return None
    try:
        robot, when = text.split(":")
        return int(robot), float(when)
    except ValueError:
        raise ConfigError(
            "--drop-robot", f"must be I:T, a robot index and a task time [s], got '{text}'"
        ) from None


def _cmd_simulate(args) -> int:
    from pathlib import Path

    from drake_push.diagram import check_theta
    from drake_push.planning.contact_optimizer import evaluate_plan
    from drake_push.planning.problem import switch_times
    from drake_push.simulate import check_drop_robot, simulate

    scenario = _load(args)
    drop_robot = check_drop_robot(scenario, parse_drop_robot(args.drop_robot))
    theta = check_theta(scenario, resolve_contacts(scenario, args.contacts))
    plan_rms = evaluate_plan(scenario, theta).rms_position_error()
    out = Path(args.out) if args.out else Path("results") / f"{scenario.name}_{args.contacts}"
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory")
    result = simulate(
        scenario,
        theta,
        progress=not args.quiet,
        out_dir=out,
        plan_rms_position_error=plan_rms,
        drop_robot=drop_robot,
        html=args.html,
    )
    m = result.metrics
    if m.get("robots_lost"):
        print(
            f"robot(s) {m['robots_lost']} lost at {_fmt(t for t in m['robot_lost_time_s'] if t)} s"
            + (
                f" ({m['detection_delay_s']:.3f} s after the failure)"
                if m.get("detection_delay_s") is not None
                else ""
            )
            + f"; re-plan {m['replan_wall_time_s']:.3f} s wall, Theta "
            f"{_fmt(m['replan_theta'])}; task clock paused {m['pause_time_s']:.2f} s"
        )
    elif drop_robot is not None:
        print(f"robot {drop_robot[0]} failed but was not detected as lost")
    if theta.ndim == 2:
        print(
            f"contact schedule: {len(theta)} segments, switches at task times "
            f"{_fmt(switch_times(scenario, len(theta)))} s, task clock paused "
            f"{m['pause_time_s']:.2f} s in all"
        )
    print(
        f"{scenario.name} Theta {np.round(theta, 4).tolist()}: RMS position error "
        f"{m['rms_position_error_m'] * 100:.2f} cm (the plan predicts {plan_rms * 100:.2f} cm), "
        f"max {m['max_position_error_m'] * 100:.2f} cm, "
        f"out of contact {np.round(m['out_of_contact_fraction'], 3).tolist()}, "
        f"real-time factor {m['real_time_factor']:.1f}"
    )
    print(f"wrote {', '.join(str(p) for p in result.files)}")
    return EXIT_OK


def _hardware_scenario(args):
    """The scenario with ``--lcm-url`` and ``--rate`` applied to its ``hardware``
    section, and the contacts of ``--contacts``."""
    from drake_push.diagram import check_theta
    from drake_push.scenario import replace

    scenario = _load(args)
    overrides = {}
    if args.lcm_url is not None:
        overrides["lcm_url"] = args.lcm_url
    if args.rate is not None:
        overrides["rate"] = args.rate
    if overrides:
        try:
            scenario = replace(scenario, hardware=overrides)
        except ConfigError as error:  # name the option, not only the field
            flag = "--rate" if "rate" in error.field else "--lcm-url"
            raise ConfigError(flag, str(error)) from None
    theta = check_theta(scenario, resolve_contacts(scenario, args.contacts))
    return scenario, theta


def _lcm(scenario):
    from pydrake.lcm import DrakeLcm

    url = scenario.hardware.lcm_url
    try:
        return DrakeLcm(url) if url else DrakeLcm()
    except RuntimeError as error:
        raise ConfigError(
            "hardware.lcm_url", f"LCM cannot open {url or 'its default'}: {error}"
        ) from None


def _cmd_run(args) -> int:
    if not args.hardware:
        return _cmd_simulate(args)
    from pathlib import Path

    from drake_push.hardware.clock import WallClock
    from drake_push.hardware.run import HardwareRun, HardwareStop, write_run_outputs

    scenario, theta = _hardware_scenario(args)
    out = Path(args.out) if args.out else Path("results") / f"{scenario.name}_hardware"
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} exists and is not a directory")
    lcm = _lcm(scenario)
    print(f"{scenario.name}: {WARM_UP_NOTE}", file=sys.stderr)
    run = HardwareRun(
        scenario, theta, lcm=lcm, clock=WallClock(scenario.hardware.rate), progress=not args.quiet
    )
    print(
        f"{scenario.name}: waiting for poses on {', '.join(run.station.pose_channels)} "
        f"({lcm.get_lcm_url()}), commands on {', '.join(run.station.command_channels)}",
        file=sys.stderr,
    )
    code, message = EXIT_OK, None
    try:
        run.run()
    except HardwareStop as error:
        code, message = EXIT_SOLVER, str(error)
    except KeyboardInterrupt:
        code, message = 130, "interrupted: every robot was sent zero commands"
    if run.time <= 0:  # never started: nothing to write
        print(f"error: {message}", file=sys.stderr)
        return code
    result = run.result()
    files = write_run_outputs(result, scenario, out)
    m = result.metrics
    latency = m["pose_to_command_latency_ms"]
    tracking = (
        f"RMS position error {m['rms_position_error_m'] * 100:.2f} cm, max "
        f"{m['max_position_error_m'] * 100:.2f} cm"
        if m["task_started"]
        else "the task never started"
    )

    def ms(x):
        return "-" if x is None else f"{x:.1f} ms"

    print(
        f"{scenario.name} on hardware, Theta {np.round(theta, 4).tolist()}: {tracking}; "
        f"pose-to-command latency median {ms(latency['median'])}, p99 {ms(latency['p99'])}; "
        f"{m['command_ticks_late']} late command ticks of {m['commands_sent']}; "
        f"{m['real_time_factor']:.2f} x real time (rate {m['rate']:g})"
    )
    print(f"wrote {', '.join(str(p) for p in files)}")
    if message:
        print(f"error: {message}", file=sys.stderr)
    return code


def _cmd_fake_hardware(args) -> int:
    from pathlib import Path

    from drake_push.hardware.clock import WallClock
    from drake_push.hardware.fake import FakeHardware, serve

    scenario, theta = _hardware_scenario(args)
    if args.duration is not None and not args.duration > 0:
        raise ConfigError("--duration", f"must be > 0 s, got {args.duration}")
    if args.idle_exit is not None and not args.idle_exit > 0:
        raise ConfigError("--idle-exit", f"must be > 0 s, got {args.idle_exit}")
    lcm = _lcm(scenario)
    clock = WallClock(scenario.hardware.rate)
    fake = FakeHardware(scenario, theta, lcm=lcm, clock=clock, seed=args.seed)
    print(
        f"fake hardware {scenario.name}: poses on {', '.join(fake.pose_channels)}, commands "
        f"on {', '.join(fake.command_channels)} ({lcm.get_lcm_url()}), "
        f"{scenario.hardware.rate:g} x real time; Ctrl-C to stop",
        file=sys.stderr,
    )
    code = EXIT_OK
    try:
        serve(
            fake,
            duration=args.duration,
            idle_exit=args.idle_exit,
            warn=lambda text: print(f"warning: {text}", file=sys.stderr),
        )
    except KeyboardInterrupt:
        code = 130
    summary = fake.summary()
    print(
        f"fake hardware: {summary['sim_time_s']:.2f} s simulated in {fake.elapsed:.2f} s "
        f"({summary['achieved_rate']:.3f} x real time, asked {summary['rate']:g}, worst lag "
        f"{fake.max_lag * 1000:.1f} ms, CPU {fake.cpu_time:.1f} s); commands received "
        + ", ".join(f"{c} {v['received']}" for c, v in summary["commands"].items()),
        file=sys.stderr,
    )
    if args.out:
        files = fake.write(Path(args.out), summary)
        print(f"wrote {', '.join(str(p) for p in files)}", file=sys.stderr)
    return code


def _cmd_reproduce(args) -> int:
    from pathlib import Path

    from drake_push.reproduce import run_all

    run_all(Path(args.out), animate=not args.no_animation, html=not args.no_html)
    print(f"wrote {Path(args.out) / 'report.md'}")
    return EXIT_OK


def _cmd_diagram(args) -> int:
    from drake_push.graphviz import write_scenario_graphviz
    from drake_push.scenario import load_scenario, scenario_names

    names = scenario_names() if args.scenario == "all" else [args.scenario]
    for name in names:
        for path in write_scenario_graphviz(load_scenario(name)):
            print(f"wrote {path}")
    return EXIT_OK


def _cmd_table(args) -> int:
    """Optimises every shipped scenario that has a ``paper_theta`` (both readings of the
    paper's object, SPEC 2) and prints Theta* beside the paper's."""
    from drake_push.model.shape_factory import describe_shape
    from drake_push.planning.contact_optimizer import compare_with_paper, optimize_contacts
    from drake_push.scenario import load_scenario, replace, scenario_names

    rows = []
    for name in scenario_names():
        scenario = load_scenario(name)
        if not scenario.paper_theta:
            continue
        if args.paper_program:  # eq. 6-9 as the paper states them
            scenario = replace(
                scenario,
                optimizer={"q_orientation": 1.0},
                controller={"preload": 0.0, "min_preload": 0.0},
            )
        result = optimize_contacts(scenario)
        comparison = compare_with_paper(scenario, result)
        rows.append(
            {
                "scenario": name,
                "semi_axes_m": [scenario.object.semi_axis_a, scenario.object.semi_axis_b],
                "shape": describe_shape(scenario.object),
                "theta": result.theta.tolist(),
                "paper_theta": comparison["paper_theta"],
                "theta_difference": comparison["theta_difference"],
                "mean_abs_theta_difference": comparison["mean_abs_theta_difference"],
                "cost": result.cost,
                "baseline_cost": result.baseline_cost,
                "paper_theta_cost": comparison["paper_theta_cost"],
                "clearance_mm": 1000 * comparison["clearance_m"],
                "paper_clearance_mm": 1000 * comparison["paper_clearance_m"],
                "solve_time_s": result.solve_time_s,
                "status": result.status,
            }
        )
        print(f"  {name}: done in {result.solve_time_s:.1f} s", file=sys.stderr)
    if args.json:
        print(json.dumps(rows))
        return EXIT_OK
    print(
        "| scenario | object [m] | Theta* (ours) | Theta* (paper) | ours - paper | "
        "mean \\|diff\\| | cost ours | cost at paper Theta* | cost baseline | "
        "clearance ours / paper [mm] | time [s] |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['scenario']} | {r['shape']} | "
            f"{_fmt(r['theta'])} | {_fmt(r['paper_theta'])} | {_fmt(r['theta_difference'])} | "
            f"{r['mean_abs_theta_difference']:.3f} | {r['cost']:.2f} | "
            f"{r['paper_theta_cost']:.2f} | {r['baseline_cost']:.2f} | "
            f"{r['clearance_mm']:.1f} / {r['paper_clearance_mm']:.1f} | {r['solve_time_s']:.1f} |"
        )
    return EXIT_OK


def _cmd_campaign(args) -> int:
    from pathlib import Path

    from drake_push.campaign.config import load_campaign
    from drake_push.campaign.runner import rewrite_report, run_campaign

    campaign = load_campaign(args.campaign)
    out = Path(args.out) if args.out else Path("results") / "campaigns" / campaign.name
    if args.report:
        s = rewrite_report(campaign, out)
        gap = s["plan_loop_gap"]
        print(
            f"{campaign.name}: report rewritten from {s['trials']} trials; "
            f"{len(gap['trials'])} of {gap['compared']} simulated trials with the loop "
            f"more than {gap['ratio_above']:g} x worse than the plan and over "
            f"{gap['rms_above_m'] * 100:g} cm"
        )
        print(f"wrote {out / 'summary.json'}, {out / 'report.md'}")
        return EXIT_OK
    try:
        s = run_campaign(
            campaign,
            out,
            trials=args.trials,
            workers=args.workers,
            address=args.address,
            resume=args.resume,
            quiet=args.quiet,
            engine=args.engine,
        )
    except KeyboardInterrupt:
        print(
            f"interrupted: the finished trials are in {out}; re-run with --resume to go on",
            file=sys.stderr,
        )
        return 130

    def pct(x):
        return "-" if x is None else f"{100 * x:.1f} %"

    failures = ", ".join(f"{k} {v}" for k, v in s["failures"].items() if v)
    gaps = [str(g["trial"]) for g in s["plan_loop_gap"]["trials"]]
    print(
        f"{campaign.name}: {s['succeeded']} of {s['run']} run trials succeeded "
        f"({pct(s['success_rate'])}; {s['refused']} refused), trackable "
        f"{s['trackable']} ({pct(s['trackable_share'])}), of which "
        f"{pct(s['trackable_success_rate'])} succeeded; failures: {failures or 'none'}; "
        f"plan-vs-loop gaps: {', '.join(gaps) or 'none'}; "
        f"{s['wall_time_s']:.0f} s on {s['engine']}"
    )
    print(f"wrote {out / 'trials.jsonl'}, {out / 'summary.json'}, {out / 'report.md'}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = _ArgumentParser(prog="drake-push", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_ArgumentParser)

    opt = sub.add_parser("optimize", help="compute the optimal contact angles Theta*")
    opt.add_argument("scenario", help="a name in diagrams/ or a path to a YAML file")
    opt.add_argument("--solver", help="snopt (default) or ipopt")
    opt.add_argument("--starts", type=int, help="number of initial Theta (best kept)")
    opt.add_argument("--knots", type=int, help="override optimizer.knots")
    opt.add_argument("--json", action="store_true", help="print one JSON object")
    opt.set_defaults(func=_cmd_optimize)

    sim = sub.add_parser("simulate", help="closed-loop simulation, headless")
    sim.add_argument("scenario", help="a name in diagrams/ or a path to a YAML file")
    sim.add_argument(
        "--contacts",
        default="optimal",
        help="optimal (default), baseline, paper, or comma-separated angles [rad]",
    )
    sim.add_argument(
        "--drop-robot",
        metavar="I:T",
        help="robot I's actuators die at task time T [s] (robot loss: detect, re-plan, go on)",
    )
    sim.add_argument("--out", help="output directory (default results/<scenario>_<contacts>)")
    sim.add_argument(
        "--html",
        action="store_true",
        help="also write replay.html, the run's 3D replay (Meshcat, a static page)",
    )
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=_cmd_simulate)

    hw_help = {
        "--lcm-url": "the LCM URL (default: hardware.lcm_url, else LCM's default)",
        "--rate": "the wall clock's pace in (0, 1], the same for run and fake-hardware "
        "(default: hardware.rate)",
    }
    run = sub.add_parser(
        "run", help="the controller against the hardware over LCM (--hardware), or simulated"
    )
    run.add_argument("scenario", help="a name in diagrams/ or a path to a YAML file")
    run.add_argument(
        "--hardware",
        action="store_true",
        help="drive the robots over LCM (poses in, commands out); without it: simulate",
    )
    run.add_argument(
        "--contacts",
        default="optimal",
        help="optimal (default), baseline, paper, or comma-separated angles [rad]",
    )
    run.add_argument("--lcm-url", help=hw_help["--lcm-url"])
    run.add_argument("--rate", type=float, help=hw_help["--rate"])
    run.add_argument("--out", help="output directory (default results/<scenario>_hardware)")
    run.add_argument("--quiet", action="store_true", help="no progress bar")
    run.set_defaults(func=_cmd_run, drop_robot=None, html=False)

    fake = sub.add_parser(
        "fake-hardware",
        help="the simulated plant as a separate process on the hardware's LCM channels",
    )
    fake.add_argument("scenario", help="a name in diagrams/ or a path to a YAML file")
    fake.add_argument(
        "--contacts",
        default="optimal",
        help="the contacts the controller uses (the robots start outside them): as for run",
    )
    fake.add_argument("--lcm-url", help=hw_help["--lcm-url"])
    fake.add_argument("--rate", type=float, help=hw_help["--rate"])
    fake.add_argument("--duration", type=float, help="stop after this much simulated time [s]")
    fake.add_argument(
        "--idle-exit",
        type=float,
        help="stop once no command has arrived for this many seconds (after the first)",
    )
    fake.add_argument("--seed", type=int, default=0, help="the pose noise's seed (default 0)")
    fake.add_argument("--out", help="write fake_log.npz and fake_summary.json here")
    fake.set_defaults(func=_cmd_fake_hardware)

    rep = sub.add_parser("reproduce", help="every paper experiment: figures, animations, report")
    rep.add_argument("--out", default="results", help="output directory (default results/)")
    rep.add_argument("--no-animation", action="store_true", help="skip the GIFs (faster)")
    rep.add_argument(
        "--no-html", action="store_true", help="skip the figure runs' replay.html pages"
    )
    rep.set_defaults(func=_cmd_reproduce)

    dia = sub.add_parser("diagram", help="write diagrams/<scenario>.dot (and .svg with dot)")
    dia.add_argument("scenario", help="a scenario name in diagrams/, or all")
    dia.set_defaults(func=_cmd_diagram)

    camp = sub.add_parser(
        "campaign", help="many trials: random tasks or model mismatch (Ray, local or cluster)"
    )
    camp.add_argument("campaign", help="a name in diagrams/campaigns/ or a path to a YAML file")
    camp.add_argument("--trials", type=int, help="number of trials (default: the file's)")
    camp.add_argument("--workers", type=int, help="trials in flight (default: the machine's cores)")
    camp.add_argument("--address", help="join this Ray cluster (e.g. HEAD:6379) instead")
    camp.add_argument("--out", help="output directory (default results/campaigns/<name>)")
    camp.add_argument("--resume", action="store_true", help="continue the campaign in --out")
    camp.add_argument("--quiet", action="store_true", help="no progress bar")
    camp.add_argument(
        "--report",
        action="store_true",
        help="rewrite summary.json, report.md and the plots from the trials in --out; run nothing",
    )
    camp.add_argument(
        "--engine", default="ray", choices=("ray", "inprocess"), help="ray (default) or inprocess"
    )
    camp.set_defaults(func=_cmd_campaign)

    table = sub.add_parser(
        "table", help="Theta* of every scenario with a paper_theta beside the paper's"
    )
    table.add_argument("--json", action="store_true")
    table.add_argument(
        "--paper-program",
        action="store_true",
        help="the paper's eq. 6-9: orientation weight 1, Lambda >= 0 (no preload)",
    )
    table.set_defaults(func=_cmd_table)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ConfigError as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_INPUT
    except (SolverError, SimulationError) as error:
        print(f"error: {error}", file=sys.stderr)
        return EXIT_SOLVER


if __name__ == "__main__":
    sys.exit(main())
