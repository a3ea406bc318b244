"""Headless animation of a run: a GIF (Pillow) and an MP4 (the ffmpeg binary that the
``imageio-ffmpeg`` wheel ships, so no system ffmpeg is needed).

Frames are drawn from the logged poses with the simulation's own geometry: the
object's outline (``Shape.outline``) and the robots' discs, as a planar (top-down) view,
like Drake's ``PlanarSceneGraphVisualizer`` but without a SceneGraph query per frame.
Differential robots (logs with ``robot_headings``) get a line from the centre to the
bumper along their heading.
"""

from __future__ import annotations

from pathlib import Path

import imageio_ffmpeg
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.patches import Circle, Polygon

from drake_push.model.dynamics import rotation
from drake_push.model.shapes import Shape


def animate_run(
    result, shape: Shape, robot_radius: float, path: Path, *, frames: int = 100, fps: int = 10
) -> list[Path]:
    """Writes ``path`` (.gif) and the same as .mp4; returns both paths."""
    logs = result.logs
    t = logs["time"]
    n = np.shape(result.theta)[-1]  # (n,), or a contact schedule's (K, n)
    idx = np.linspace(0, len(t) - 1, min(frames, len(t))).astype(int)
    poses, desired = logs["true_pose"], logs["desired_pose"]
    robots = logs["robot_positions"].reshape(len(t), n, 2)
    outline = shape.outline(80)

    fig, ax = plt.subplots(figsize=(5, 5))
    every = np.vstack([poses[:, :2], desired[:, :2], robots.reshape(-1, 2)])
    lo, hi = every.min(axis=0) - 0.35, every.max(axis=0) + 0.35
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.plot(desired[:, 0], desired[:, 1], "k--", lw=1)
    (trace,) = ax.plot([], [], "r-", lw=1.5)
    body = Polygon(outline, closed=True, fc="0.75", ec="0.3")
    ax.add_patch(body)
    discs = [
        ax.add_patch(Circle((0, 0), robot_radius, fc="tab:blue", ec="k", alpha=0.8))
        for _ in range(n)
    ]
    headings = logs.get("robot_headings")
    noses = [ax.plot([], [], "w-", lw=2)[0] for _ in range(n)] if headings is not None else []
    title = ax.set_title("")

    def draw(k):
        i = idx[k]
        body.set_xy(outline @ rotation(poses[i, 2]).T + poses[i, :2])
        for j, disc in enumerate(discs):
            disc.center = robots[i, j]
        for j, nose in enumerate(noses):
            tip = robots[i, j] + robot_radius * np.array(
                [np.cos(headings[i, j]), np.sin(headings[i, j])]
            )
            nose.set_data([robots[i, j, 0], tip[0]], [robots[i, j, 1], tip[1]])
        trace.set_data(poses[: i + 1, 0], poses[: i + 1, 1])
        title.set_text(f"{result.metrics['scenario']}  t = {t[i] - result.task_start_time:5.1f} s")
        return [body, trace, title, *discs, *noses]

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    path = Path(path).with_suffix(".gif")
    anim.save(path, writer=PillowWriter(fps=fps))
    mp4 = path.with_suffix(".mp4")
    with matplotlib.rc_context({"animation.ffmpeg_path": imageio_ffmpeg.get_ffmpeg_exe()}):
        anim.save(mp4, writer=FFMpegWriter(fps=fps))
    plt.close(fig)
    return [path, mp4]
