"""A campaign's ``summary.json``, ``report.md`` and plots, from its trial records."""

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_push.campaign.config import CampaignConfig
from drake_push.campaign.trial import FAILURE_MODES
from drake_push.model.shape_factory import make_shape
from drake_push.scenario import ObjectConfig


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
    if any("shape" in (r.get("drawn") or {}) for r in records):  # generator.shapes
        summary["by_shape"] = _by_shape(ran)
    return summary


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
) -> dict:
    """Writes ``summary.json``, ``report.md`` and the plots; returns the summary."""
    ran_now = set(ran_now)
    summary = summarise(
        campaign, records, wall_time_s=wall_time_s, workers=workers, engine=engine, ran_now=ran_now
    )
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    figures = [
        f
        for f in (_plot_errors(records, campaign, out), _plot_parameters(records, campaign, out))
        if f
    ]
    figures += _plot_failure_paths(records, out)
    (out / "report.md").write_text(_markdown(summary, records, campaign, figures))
    return summary
