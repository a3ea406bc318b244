"""A campaign's ``summary.json``, ``report.md`` and plots, from its trial records.

Besides SPEC section 9's success figures, every report checks the plan against the
loop: a trial whose closed-loop RMS position error is more than :data:`PLAN_GAP_RATIO`
times what the optimiser's own rollout predicted (``plan_rms_position_error_m``) *and*
more than :data:`PLAN_GAP_MIN_RMS` is listed (:func:`plan_loop_gaps`), and
``plan_vs_loop.png`` plots achieved against predicted RMS for every simulated trial, so
that a plan the model calls easy but the loop cannot execute is seen at once.
"""

import json
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_push.campaign.config import CampaignConfig
from drake_push.campaign.trial import FAILURE_MODES
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import ObjectConfig

PLAN_GAP_RATIO = 3.0  # a loop RMS more than this times the plan's ... [-]
PLAN_GAP_MIN_RMS = 0.01  # ... and more than this is a plan-vs-loop gap [m]
PLOT_FLOOR_RMS = 1e-5  # RMS values below this are drawn at it on the log axes [m]
# the summary's figures of the run itself (not of the records)
RUN_FIGURES = (
    "wall_time_s",
    "trials_run_now",
    "simulated_time_s",
    "throughput_sim_s_per_wall_s",
    "workers",
    "engine",
)


def summarise(
    campaign: CampaignConfig,
    records: list[dict],
    *,
    wall_time_s: float,
    workers: int,
    engine: str,
    ran_now: set[int],
) -> dict:
    """The summary of SPEC section 9 over ``records``; throughput over ``ran_now``."""
    ran = [r for r in records if r["failure"] != "refused"]
    succeeded = sum(bool(r["success"]) for r in ran)
    trackable = [r for r in ran if r.get("trackable")]
    failures = {mode: 0 for mode in FAILURE_MODES}
    for r in records:
        if r["failure"] is not None:
            failures[r["failure"]] += 1
    simulated = sum(
        (r.get("metrics") or {}).get("sim_time_s", 0.0) for r in records if r["trial"] in ran_now
    )
    summary = {
        "campaign": campaign.name,
        "trials": len(records),
        "refused": failures["refused"],
        "run": len(ran),
        "succeeded": succeeded,
        "success_rate": succeeded / len(ran) if ran else None,
        "trackable": len(trackable),
        "trackable_share": len(trackable) / len(ran) if ran else None,
        "trackable_succeeded": sum(bool(r["success"]) for r in trackable),
        "trackable_success_rate": (
            sum(bool(r["success"]) for r in trackable) / len(trackable) if trackable else None
        ),
        "failures": failures,
        "wall_time_s": wall_time_s,
        "trials_run_now": len(ran_now),
        "simulated_time_s": simulated,
        "throughput_sim_s_per_wall_s": simulated / wall_time_s if wall_time_s > 0 else None,
        "workers": workers,
        "engine": engine,
        "success_criteria": {
            "rms_position_error_below_m": campaign.success.max_rms_position_error,
            "max_position_error_below_m": campaign.success.max_position_error,
            "min_contact_fraction": campaign.success.min_contact_fraction,
            "trackable_plan_rms_m": campaign.success.trackable_plan_rms,
        },
    }
    compared = _compared(records)
    summary["plan_loop_gap"] = {
        "ratio_above": PLAN_GAP_RATIO,
        "rms_above_m": PLAN_GAP_MIN_RMS,
        "compared": len(compared),
        "trials": plan_loop_gaps(records),
    }
    if any("shape" in (r.get("drawn") or {}) for r in records):  # generator.shapes
        summary["by_shape"] = _by_shape(ran)
    summary["by_allocator"] = _by_allocator(ran)
    summary["authority_margin"] = _authority_margin(ran)
    return summary


def _authority_margin(ran: list[dict]) -> dict:
    """The trials whose plan the authority margin re-planned (``plan_authority_replanned``:
    True kept, False tried and not kept), with their success; records without the field
    count as not re-planned."""
    out = {}
    for kind, replanned in (("kept", True), ("not_kept", False)):
        rows = [r for r in ran if r.get("plan_authority_replanned") is replanned]
        out[kind] = {
            "trials": [r["trial"] for r in rows],
            "succeeded": sum(bool(r["success"]) for r in rows),
        }
    return out


def _by_allocator(ran: list[dict]) -> dict:
    """The trials by the allocation QP that ran (``metrics.allocator_weighs_motion``:
    ``motion`` where ``controller.allocator_weight`` weighed the residual by the object's
    motion, ``wrench`` the paper's QP); records without the metric are left out."""
    out = {}
    for kind, weighed in (("motion", True), ("wrench", False)):
        rows = [
            r for r in ran if (r.get("metrics") or {}).get("allocator_weighs_motion") is weighed
        ]
        rms = [r["metrics"]["rms_position_error_m"] for r in rows]
        succeeded = sum(bool(r["success"]) for r in rows)
        out[kind] = {
            "run": len(rows),
            "succeeded": succeeded,
            "success_rate": succeeded / len(rows) if rows else None,
            "rms_median_m": float(np.median(rms)) if rms else None,
        }
    return out


def _compared(records: list[dict]) -> list[dict]:
    """The records with both a plan's predicted and a loop's achieved RMS."""
    return [
        r for r in records if r.get("metrics") and r.get("plan_rms_position_error_m") is not None
    ]


def plan_loop_gaps(records: list[dict]) -> list[dict]:
    """The trials the loop executed much worse than their plan predicted: achieved RMS
    position error ``> PLAN_GAP_RATIO x`` the plan's rollout RMS and ``> PLAN_GAP_MIN_RMS``
    (both strict: a trial on either boundary is not listed), in trial order. Each entry:
    ``trial``, ``plan_rms_m``, ``loop_rms_m``, ``ratio`` (None for a plan of 0 RMS),
    ``max_position_error_m``, ``worst_out_of_contact``, ``success``, ``failure`` and the
    ``drawn`` parameters."""
    gaps = []
    for r in _compared(records):
        plan = float(r["plan_rms_position_error_m"])
        m = r["metrics"]
        loop = float(m["rms_position_error_m"])
        gap = loop > PLAN_GAP_RATIO * plan and loop > PLAN_GAP_MIN_RMS
        if math.isfinite(loop) and not gap:  # a non-finite loop RMS is always listed
            continue
        out = m.get("out_of_contact_fraction") or []
        gaps.append(
            {
                "trial": r["trial"],
                "plan_rms_m": plan,
                "loop_rms_m": loop,
                "ratio": loop / plan if plan > 0 else None,
                "max_position_error_m": m.get("max_position_error_m"),
                "worst_out_of_contact": max(out) if out else None,
                "success": bool(r["success"]),
                "failure": r["failure"],
                "drawn": r.get("drawn") or {},
            }
        )
    return gaps


def _by_shape(ran: list[dict]) -> dict:
    """Per drawn outline: trials run, succeeded, success rate, median and 90th-percentile
    RMS position error [m] of those simulated."""
    table = {}
    for kind in sorted({(r.get("drawn") or {}).get("shape", "ellipse") for r in ran}):
        mine = [r for r in ran if (r.get("drawn") or {}).get("shape", "ellipse") == kind]
        rms = [r["metrics"]["rms_position_error_m"] for r in mine if r.get("metrics")]
        ok = sum(bool(r["success"]) for r in mine)
        table[kind] = {
            "run": len(mine),
            "succeeded": ok,
            "success_rate": ok / len(mine),
            "rms_median_m": float(np.median(rms)) if rms else None,
            "rms_p90_m": float(np.percentile(rms, 90)) if rms else None,
        }
    return table


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _numeric_drawn(records: list[dict]) -> list[str]:
    keys = []
    for r in records:
        for key, value in (r.get("drawn") or {}).items():
            if isinstance(value, (int, float)) and not isinstance(value, bool) and key not in keys:
                keys.append(key)
    return keys


def _plot_errors(records, campaign, out: Path) -> str | None:
    rms = [r["metrics"]["rms_position_error_m"] for r in records if r.get("metrics")]
    if not rms:
        return None
    fig, ax = plt.subplots(figsize=(7, 4))
    values = np.maximum(np.asarray(rms) * 100, 1e-2)
    bins = np.logspace(np.log10(values.min()) - 0.05, np.log10(values.max()) + 0.05, 30)
    ax.hist(values, bins=bins, color="C0")
    ax.axvline(campaign.success.max_rms_position_error * 100, color="r", ls="--", label="bound")
    ax.set(xscale="log", xlabel="RMS position error [cm]", ylabel="trials", title=campaign.name)
    ax.legend()
    fig.tight_layout()
    fig.savefig(out / "error_distribution.png", dpi=100)
    plt.close(fig)
    return "error_distribution.png"


def _plot_parameters(records, campaign, out: Path) -> str | None:
    ran = [r for r in records if r.get("metrics")]
    keys = _numeric_drawn(ran)
    if not keys:
        return None
    cols = min(4, len(keys))
    rows = int(np.ceil(len(keys) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3.2 * rows), squeeze=False)
    for ax, key in zip(axes.ravel(), keys, strict=False):
        for ok, colour, label in ((True, "C2", "success"), (False, "C3", "failure")):
            sel = [r for r in ran if bool(r["success"]) == ok and key in r["drawn"]]
            ax.scatter(
                [r["drawn"][key] for r in sel],
                [r["metrics"]["rms_position_error_m"] * 100 for r in sel],
                s=12,
                color=colour,
                label=label,
            )
        ax.axhline(campaign.success.max_rms_position_error * 100, color="k", ls=":", lw=0.8)
        ax.set(xlabel=key, ylabel="RMS [cm]", yscale="log")
    axes.ravel()[0].legend(fontsize=7)
    for ax in axes.ravel()[len(keys) :]:
        ax.axis("off")
    fig.tight_layout()
    fig.savefig(out / "success_vs_parameters.png", dpi=90)
    plt.close(fig)
    return "success_vs_parameters.png"


def _plot_plan_vs_loop(records, campaign, out: Path) -> str | None:
    """``plan_vs_loop.png``: achieved against predicted RMS position error per trial
    (log-log), the line ``loop = PLAN_GAP_RATIO x plan`` and the ``PLAN_GAP_MIN_RMS``
    line, whose upper-left corner holds the listed gaps; successes and failures marked."""
    compared = _compared(records)
    if not compared:
        return None
    floor = PLOT_FLOOR_RMS * 100
    fig, ax = plt.subplots(figsize=(5.5, 5))
    for ok, colour, marker, label in (
        (True, "C2", "o", "success"),
        (False, "C3", "x", "failure"),
    ):
        sel = [
            r
            for r in compared
            if bool(r["success"]) == ok and math.isfinite(r["metrics"]["rms_position_error_m"])
        ]
        if not sel:
            continue
        ax.scatter(
            [max(r["plan_rms_position_error_m"] * 100, floor) for r in sel],
            [max(r["metrics"]["rms_position_error_m"] * 100, floor) for r in sel],
            s=14,
            color=colour,
            marker=marker,
            label=f"{label} ({len(sel)})",
        )
    gaps = plan_loop_gaps(records)
    for g in [g for g in gaps if math.isfinite(g["loop_rms_m"])][:30]:
        ax.annotate(
            str(g["trial"]),
            (max(g["plan_rms_m"] * 100, floor), g["loop_rms_m"] * 100),
            fontsize=6,
            xytext=(3, 2),
            textcoords="offset points",
        )
    values = [
        max(v, floor)
        for r in compared
        for v in (r["plan_rms_position_error_m"] * 100, r["metrics"]["rms_position_error_m"] * 100)
        if np.isfinite(v)
    ]
    lo = min([*values, PLAN_GAP_MIN_RMS * 100]) / 2
    hi = max([*values, PLAN_GAP_MIN_RMS * 100]) * 2
    x = np.array([lo, hi])
    corner = max(PLAN_GAP_MIN_RMS * 100 / PLAN_GAP_RATIO, lo)  # where the two bounds meet
    ax.fill_between(
        [lo, corner, hi / PLAN_GAP_RATIO],
        [PLAN_GAP_MIN_RMS * 100, PLAN_GAP_MIN_RMS * 100, hi],
        hi,
        color="C3",
        alpha=0.07,
        lw=0,
    )
    ax.plot(x, x, color="0.6", lw=0.8, ls=":", label="loop = plan")
    ax.plot(
        x, PLAN_GAP_RATIO * x, color="k", lw=0.8, ls="--", label=f"loop = {PLAN_GAP_RATIO:g} x plan"
    )
    ax.axhline(
        PLAN_GAP_MIN_RMS * 100, color="C1", lw=0.8, ls="--", label=f"{PLAN_GAP_MIN_RMS * 100:g} cm"
    )
    ax.axvline(
        campaign.success.trackable_plan_rms * 100, color="0.4", lw=0.6, ls="-.", label="trackable"
    )
    ax.set(
        xscale="log",
        yscale="log",
        xlim=(lo, hi),
        ylim=(lo, hi),
        xlabel="plan's predicted RMS position error [cm]",
        ylabel="achieved RMS position error [cm]",
        title=f"{campaign.name}: plan against loop ({len(gaps)} gap(s))",
    )
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    fig.savefig(out / "plan_vs_loop.png", dpi=100)
    plt.close(fig)
    return "plan_vs_loop.png"


def _format_drawn(drawn: dict) -> str:
    """The drawn parameters, numbers to 3 significant digits."""
    parts = []
    for key, value in drawn.items():
        if isinstance(value, float):
            value = f"{value:.3g}"
        elif isinstance(value, list):
            value = (
                "[" + ", ".join(f"{v:.3g}" if isinstance(v, float) else str(v) for v in value) + "]"
            )
        parts.append(f"{key} {value}")
    return ", ".join(parts) or "-"


PAPER_QP = "the paper's QP"


def _allocator_lines(summary: dict) -> list[str]:
    """The line on which allocation QP ran (nothing for records without the metric)."""
    rows = summary.get("by_allocator") or {}
    if not any(row["run"] for row in rows.values()):
        return []

    def part(kind: str, label: str) -> str:
        row = rows[kind]
        if not row["run"]:
            return f"{label}: none"
        return (
            f"{label}: {row['run']} trial{'s' if row['run'] != 1 else ''}, "
            f"{row['succeeded']} succeeded "
            f"({_pct(row['success_rate'])}), RMS median {row['rms_median_m'] * 100:.2f} cm"
        )

    return [
        "The allocation QP (`controller.allocator_weight`; `auto` weighs the residual by "
        "the object's motion where friction turns the grasp and the plan holds the "
        f"orientation): {part('motion', 'motion-weighted')}; "
        f"{part('wrench', PAPER_QP)}.",
        "",
    ]


def _authority_lines(summary: dict) -> list[str]:
    """The line on the plans the authority margin re-planned (nothing where none was)."""
    rows = summary.get("authority_margin") or {}
    kept, tried = rows.get("kept"), rows.get("not_kept")
    if not kept or not (kept["trials"] or tried["trials"]):
        return []

    def part(row: dict, label: str) -> str:
        trials = ", ".join(str(t) for t in row["trials"][:20])
        more = " ..." if len(row["trials"]) > 20 else ""
        if not row["trials"]:
            return f"{label} 0"
        plural = "s" if len(row["trials"]) > 1 else ""
        return (
            f"{label} {len(row['trials'])} ({row['succeeded']} succeeded; "
            f"trial{plural} {trials}{more})"
        )

    return [
        "Plans with less wrench authority than `optimizer.authority_margin`, planned again "
        f"within narrowed friction cones: {part(kept, 'the re-plan kept')}; "
        f"{part(tried, 'the first plan kept')}.",
        "",
    ]


def _gap_lines(summary: dict) -> list[str]:
    gap = summary["plan_loop_gap"]
    rule = f"loop RMS > {gap['ratio_above']:g} x the plan's and > {gap['rms_above_m'] * 100:g} cm"
    lines = ["## Plan against loop", ""]
    if not gap["compared"]:
        return [*lines, "No trial has both a plan and a simulated run to compare.", ""]
    if not gap["trials"]:
        text = f"None of the {gap['compared']} simulated trials has {rule} (`plan_vs_loop.png`)."
        return [*lines, text, ""]
    lines += [
        f"{len(gap['trials'])} of the {gap['compared']} simulated trials have {rule}: the "
        "optimiser's rollout called these plans easier than the loop found them "
        "(`plan_vs_loop.png`).",
        "",
        "| trial | plan RMS [cm] | loop RMS [cm] | ratio | max [cm] | worst out of contact | "
        "failure | parameters |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for g in gap["trials"]:
        ratio = "-" if g["ratio"] is None else f"{g['ratio']:.1f}"
        peak = (
            "-" if g["max_position_error_m"] is None else f"{g['max_position_error_m'] * 100:.2f}"
        )
        worst = "-" if g["worst_out_of_contact"] is None else f"{g['worst_out_of_contact']:.3f}"
        lines.append(
            f"| {g['trial']} | {g['plan_rms_m'] * 100:.3f} | {g['loop_rms_m'] * 100:.2f} | "
            f"{ratio} | {peak} | {worst} | {g['failure'] or 'none (success)'} | "
            f"{_format_drawn(g['drawn'])} |"
        )
    return [*lines, ""]


def _plot_failure_paths(records, out: Path) -> list[str]:
    names = []
    for mode in FAILURE_MODES:
        example = next((r for r in records if r["failure"] == mode and r.get("path")), None)
        if example is None:
            continue
        path, s = example["path"], example["scenario"]
        desired, actual = np.asarray(path["desired"]), np.asarray(path["actual"])
        fig, ax = plt.subplots(figsize=(5.5, 5.5))
        ax.plot(desired[:, 0], desired[:, 1], "k--", label="desired")
        ax.plot(actual[:, 0], actual[:, 1], "C1-", label="object")
        outline = make_shape(ObjectConfig(**s["object"])).outline(60)
        ex, ey = np.append(outline[:, 0], outline[0, 0]), np.append(outline[:, 1], outline[0, 1])
        for k in np.linspace(0, len(actual) - 1, 5).astype(int):
            x, y, th = actual[k]
            c, sn = np.cos(th), np.sin(th)
            ax.plot(x + c * ex - sn * ey, y + sn * ex + c * ey, color="C1", lw=0.6)
        robots = np.asarray(path["robots"])
        n = robots.shape[1] // 2
        for i in range(n):
            ax.plot(robots[:, 2 * i], robots[:, 2 * i + 1], lw=0.6, color=f"C{4 + i}")
        m = example["metrics"]
        ax.set_title(
            f"{mode}: trial {example['trial']}, RMS {m['rms_position_error_m'] * 100:.1f} cm",
            fontsize=9,
        )
        ax.set_aspect("equal")
        ax.legend(fontsize=7)
        fig.tight_layout()
        name = f"failure_{mode}.png"
        fig.savefig(out / name, dpi=90)
        plt.close(fig)
        names.append(name)
    return names


def _markdown(summary: dict, records: list[dict], campaign: CampaignConfig, figures) -> str:
    s = summary
    lines = [
        f"# Campaign `{campaign.name}`",
        "",
        campaign.description.strip(),
        "",
        f"Base scenario `{campaign.base_scenario}`, {s['trials']} trials, seed {campaign.seed}; "
        f"engine {s['engine']}, {s['workers']} worker(s).",
        "",
        "| trials | refused | run | succeeded | success rate | trackable share | success of "
        "trackable | wall time (this run) | throughput [sim s / wall s] |",
        "|---|---|---|---|---|---|---|---|---|",
        f"| {s['trials']} | {s['refused']} | {s['run']} | {s['succeeded']} | "
        f"{_pct(s['success_rate'])} | {_pct(s['trackable_share'])} | "
        f"{_pct(s['trackable_success_rate'])} ({s['trackable_succeeded']} of {s['trackable']}) | "
        f"{s['wall_time_s']:.0f} s ({s['trials_run_now']} trials) | "
        f"{(s['throughput_sim_s_per_wall_s'] or 0):.2f} |",
        "",
        "Failures by mode (the first that applies; see `drake_push/campaign/trial.py`):",
        "",
        "| " + " | ".join(FAILURE_MODES) + " |",
        "|" + "---|" * len(FAILURE_MODES),
        "| " + " | ".join(str(s["failures"][m]) for m in FAILURE_MODES) + " |",
        "",
    ]
    ran = [r for r in records if r.get("metrics")]
    if ran:
        rms = np.array([r["metrics"]["rms_position_error_m"] for r in ran]) * 100
        lines += [
            f"RMS position error over the {len(ran)} simulated trials: median {np.median(rms):.2f} "
            f"cm, 90th percentile {np.percentile(rms, 90):.2f} cm, max {rms.max():.2f} cm.",
            "",
        ]
    if "by_shape" in s:
        lines += [
            "By outline:",
            "",
            "| shape | run | succeeded | success rate | RMS median / 90th pct. [cm] |",
            "|---|---|---|---|---|",
        ]
        for kind, row in s["by_shape"].items():
            rms = (
                f"{row['rms_median_m'] * 100:.2f} / {row['rms_p90_m'] * 100:.2f}"
                if row["rms_median_m"] is not None
                else "-"
            )
            lines.append(
                f"| {kind} | {row['run']} | {row['succeeded']} | {_pct(row['success_rate'])} | "
                f"{rms} |"
            )
        lines.append("")
    lines += _allocator_lines(s)
    lines += _authority_lines(s)
    lines += _gap_lines(s)
    errors = [r for r in records if r["failure"] in ("error", "refused")]
    if errors:
        lines += ["Errors and refusals:", ""]
        for r in errors[:20]:
            message = (r.get("error") or {}).get("message", "")
            lines.append(f"- trial {r['trial']} ({r['failure']}): {message.splitlines()[0][:200]}")
        lines.append("")
    lines += [f"![{f}]({f})" for f in figures]
    return "\n".join(lines) + "\n"


def write_report(
    campaign: CampaignConfig,
    out: Path,
    records: list[dict],
    *,
    wall_time_s: float,
    workers: int,
    engine: str,
    ran_now,
    keep: dict | None = None,
) -> dict:
    """Writes ``summary.json``, ``report.md`` and the plots; returns the summary.

    ``keep``: a previous summary whose run figures (wall time, trials run, simulated
    time, throughput, workers, engine) are kept, when the report is rewritten from the
    records without running anything (:func:`drake_push.campaign.runner.rewrite_report`).
    """
    ran_now = set(ran_now)
    summary = summarise(
        campaign, records, wall_time_s=wall_time_s, workers=workers, engine=engine, ran_now=ran_now
    )
    for key in RUN_FIGURES:
        if keep and key in keep:
            summary[key] = keep[key]
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    figures = [
        f
        for f in (
            _plot_errors(records, campaign, out),
            _plot_parameters(records, campaign, out),
            _plot_plan_vs_loop(records, campaign, out),
        )
        if f
    ]
    figures += _plot_failure_paths(records, out)
    (out / "report.md").write_text(_markdown(summary, records, campaign, figures))
    return summary
