"""Matplotlib figures of one run (headless, Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from drake_push.model.dynamics import rotation
from drake_push.model.shapes import Shape


def _outline(pose, shape, num=60):
    pts = shape.outline(num) @ rotation(pose[2]).T + pose[:2]
    return np.vstack([pts, pts[:1]])


def plot_run(result, out_dir: Path, shape: Shape | None = None) -> list[Path]:
    """Writes path.png, error.png, forces.png and residual.png; returns their paths."""
    logs, m = result.logs, result.metrics
    t = logs["time"] - result.task_start_time
    n = np.shape(result.theta)[-1]  # (n,), or a contact schedule's (K, n)
    files = []

    fig, ax = plt.subplots(figsize=(6, 6))
    ax.plot(logs["desired_pose"][:, 0], logs["desired_pose"][:, 1], "k--", label="desired")
    ax.plot(logs["true_pose"][:, 0], logs["true_pose"][:, 1], "r-", label="object (actual)")
    if shape is not None:
        idx = np.linspace(0, len(t) - 1, 8).astype(int)
        for k in idx:
            ax.plot(*_outline(logs["true_pose"][k], shape).T, color="0.6", lw=0.8)
    P = logs["robot_positions"].reshape(len(t), n, 2)
    for i in range(n):
        ax.plot(P[:, i, 0], P[:, i, 1], lw=0.6, alpha=0.7, label=f"robot {i + 1}")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{m['scenario']}: RMS error {m['rms_position_error_m'] * 100:.2f} cm")
    ax.legend(fontsize=8)
    files.append(out_dir / "path.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)

    task = (t >= 0) & (t <= m["task_duration_s"])
    e = np.linalg.norm(logs["desired_pose"][:, :2] - logs["true_pose"][:, :2], axis=1)
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t[task], e[task] * 100)
    ax.set_xlabel("task time [s]")
    ax.set_ylabel("|e_p| [cm]")
    ax.grid(alpha=0.3)
    files.append(out_dir / "error.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3))
    F = np.linalg.norm(logs["achieved_forces"].reshape(len(t), n, 2), axis=2)
    C = np.linalg.norm(logs["commanded_forces"].reshape(len(t), n, 2), axis=2)
    for i in range(n):
        line = ax.plot(t[task], F[task, i], label=f"|f_c{i + 1}| achieved")[0]
        ax.plot(t[task], C[task, i], "--", color=line.get_color(), lw=0.8, label="commanded")
    ax.set_xlabel("task time [s]")
    ax.set_ylabel("contact force [N]")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    files.append(out_dir / "forces.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t[task], np.linalg.norm(logs["wrench_residual"][task], axis=1))
    ax.set_xlabel("task time [s]")
    ax.set_ylabel("|F_od - G F_c|")
    ax.grid(alpha=0.3)
    files.append(out_dir / "residual.png")
    fig.savefig(files[-1], dpi=110, bbox_inches="tight")
    plt.close(fig)
    return files
