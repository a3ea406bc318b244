"""The headless animation writes a GIF and an MP4 (imageio-ffmpeg's ffmpeg binary)."""

from types import SimpleNamespace

import numpy as np
from PIL import Image

from drake_push.animation import animate_run
from drake_push.model.shapes import Ellipse


def _run(headings: bool):
    t = np.linspace(0.0, 2.0, 9)
    pose = np.column_stack([0.1 * t, 0.05 * t, 0.1 * t])
    logs = {
        "time": t,
        "true_pose": pose,
        "desired_pose": pose,
        "robot_positions": np.column_stack(
            [pose[:, 0] - 0.3, pose[:, 1], pose[:, 0] + 0.3, pose[:, 1]]
        ),
    }
    if headings:
        logs["robot_headings"] = np.column_stack([0.0 * t, np.pi + 0.0 * t])
    return SimpleNamespace(
        logs=logs, theta=np.array([np.pi, 0.0]), metrics={"scenario": "test"}, task_start_time=0.0
    )


def test_animation_writes_a_gif_and_an_mp4(tmp_path):
    written = animate_run(_run(True), Ellipse(0.25, 0.1), 0.05, tmp_path / "a.gif", frames=5)
    gif, mp4 = written
    assert gif.suffix == ".gif" and mp4.suffix == ".mp4"
    with Image.open(gif) as image:
        assert image.n_frames == 5
    head = mp4.read_bytes()[:12]
    assert head[4:8] == b"ftyp"  # an ISO media (MP4) file


def test_differential_runs_draw_the_headings(tmp_path):
    plain = animate_run(_run(False), Ellipse(0.25, 0.1), 0.05, tmp_path / "p.gif", frames=2)[0]
    heads = animate_run(_run(True), Ellipse(0.25, 0.1), 0.05, tmp_path / "h.gif", frames=2)[0]
    with Image.open(plain) as a, Image.open(heads) as b:
        assert np.any(np.asarray(a.convert("RGB")) != np.asarray(b.convert("RGB")))


def test_a_box_is_drawn_as_a_box(tmp_path):
    """The outline drawn is the shape's: a box's frames differ from an ellipse's of the
    same extent."""
    from drake_push.model.polygon import rectangle

    box = animate_run(_run(False), rectangle(0.5, 0.2), 0.05, tmp_path / "b.gif", frames=2)[0]
    oval = animate_run(_run(False), Ellipse(0.25, 0.1), 0.05, tmp_path / "e.gif", frames=2)[0]
    with Image.open(box) as a, Image.open(oval) as b:
        assert np.any(np.asarray(a.convert("RGB")) != np.asarray(b.convert("RGB")))
