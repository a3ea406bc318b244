"""The 3D replay page (``replay.html``): written from a run's logs by ``simulate --html``,
its scene and animation decoded from the page, and loaded in a real headless browser."""

import base64
import re
import shutil
from types import SimpleNamespace

import msgpack
import numpy as np
import pytest

from drake_push.cli import main
from drake_push.model.shapes import Ellipse
from drake_push.replay import (
    DEFAULT_FPS,
    FORCE_SCALE,
    force_path,
    frame_indices,
    object_path,
    prism_mesh,
    ribbon,
    robot_path,
    write_replay,
)
from drake_push.systems.supervisor import PHASE_APPROACH, PHASE_PUSH, PHASE_REPOSITION

MAX_PAGE_BYTES = 15e6  # the bound for a 40 s run (the issue's) [bytes]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

TINY = """
name: tiny_replay
object: {semi_axis_a: 0.2, semi_axis_b: 0.12, mass: 0.3, inertia: 0.004}
robots: {count: 3}
task: {kind: bspline, duration: 3.0, points: [[0, 0], [0, 0.05], [0, 0.1], [0, 0.15]]}
plant: {time_step: 0.0078125, mesh_rings: 2}
"""


def page_commands(html: str) -> list[dict]:
    """The Meshcat commands a static page replays: its base64 msgpack blobs, decoded."""
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html)
    return [msgpack.unpackb(base64.b64decode(b), raw=False, strict_map_key=False) for b in blobs]


def scene_objects(commands) -> set[str]:
    return {c["path"] for c in commands if c["type"] == "set_object"}


def animation_tracks(commands) -> dict[str, dict[str, list]]:
    """path -> track name (``.position``, ``.visible``, ...) -> keyframes."""
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {
        clip["path"]: {track["name"]: track["keys"] for track in clip["clip"]["tracks"]}
        for clip in animation["animations"]
    }


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    """``drake-push simulate tiny.yaml --contacts baseline --html``: a 3-robot run of a
    3 s task (about 10 s simulated), its output folder and logs."""
    folder = tmp_path_factory.mktemp("replay")
    scenario = folder / "tiny.yaml"
    scenario.write_text(TINY)
    out = folder / "run"
    args = ["simulate", str(scenario), "--contacts", "baseline", "--html", "--quiet"]
    assert main([*args, "--out", str(out)]) == 0
    logs = dict(np.load(out / "log.npz"))
    return SimpleNamespace(out=out, page=out / "replay.html", logs=logs, n=3)


@pytest.mark.slow
def test_simulate_html_writes_the_page_with_the_recorded_run(cli_run):
    page = cli_run.page
    assert page.is_file() and page.stat().st_size < MAX_PAGE_BYTES
    commands = page_commands(page.read_text())
    objects = scene_objects(commands)
    assert object_path() in objects
    for i in range(cli_run.n):
        assert f"{robot_path(i)}/body" in objects
        assert f"{force_path(i)}/shaft" in objects
    assert "/drake_push/desired_path" in objects
    assert "/drake_push/moves/robot_0/move_0" in objects  # the approach

    # the object's and the robots' recorded paths are the logged ones, frame by frame
    tracks = animation_tracks(commands)
    t = cli_run.logs["time"]
    times, indices = frame_indices(t, DEFAULT_FPS)
    position = tracks[object_path()][".position"]
    assert len(position) == len(times)
    for key in position[:: max(1, len(position) // 10)]:
        j = indices[key["time"]]
        assert np.allclose(key["value"][:2], cli_run.logs["true_pose"][j, :2], atol=1e-9)
        quaternion = tracks[object_path()][".quaternion"][key["time"]]["value"]
        assert np.isclose(
            2 * np.arctan2(quaternion[2], quaternion[3]), cli_run.logs["true_pose"][j, 2]
        )
    robots = cli_run.logs["robot_positions"].reshape(len(t), cli_run.n, 2)
    for i in range(cli_run.n):
        keys = tracks[robot_path(i)][".position"]
        assert len(keys) == len(times)
        last = keys[-1]
        assert np.allclose(last["value"][:2], robots[indices[last["time"]], i], atol=1e-9)
        # the robots moved: the approach and the push are in the animation, not one pose
        assert np.linalg.norm(np.subtract(keys[-1]["value"], keys[0]["value"])) > 0.1


@pytest.mark.slow
def test_force_arrows_follow_the_achieved_forces_and_hide_out_of_contact(cli_run):
    tracks = animation_tracks(page_commands(cli_run.page.read_text()))
    t = cli_run.logs["time"]
    _, indices = frame_indices(t, DEFAULT_FPS)
    forces = cli_run.logs["achieved_forces"].reshape(len(t), cli_run.n, 2)
    pushing = cli_run.logs["phase"][:, 0] == PHASE_PUSH
    for i in range(cli_run.n):
        arrow = tracks[force_path(i)]
        visible = arrow[".visible"]
        assert visible[0] == {"time": 0, "value": False}  # approaching: no force shown
        assert any(key["value"] for key in visible)  # and then pushing
        for key in arrow[".scale"]:
            j = indices[key["time"]]
            assert pushing[j]
            assert np.isclose(key["value"][2], FORCE_SCALE * np.linalg.norm(forces[j, i]))


@pytest.mark.slow
def test_simulate_html_refuses_an_out_that_is_a_file(tmp_path, capsys):
    scenario = tmp_path / "tiny.yaml"
    scenario.write_text(TINY)
    out = tmp_path / "not_a_folder"
    out.write_text("")
    assert (
        main(["simulate", str(scenario), "--contacts", "baseline", "--html", "--out", str(out)])
        == 2
    )
    err = capsys.readouterr().err
    assert "--out" in err and "Traceback" not in err


def _synthetic_run(duration: float, n: int, *, differential: bool, period=1 / 32):
    """A run's logs without a simulation: the object drives along a circle, the robots
    ride along; approach for the first 2 s, a re-positioning from 40 % to 45 % of the
    run, robot 0 out of contact from 60 % to 70 %."""
    t = np.arange(0.0, duration + 1e-9, period)
    s = t / duration
    pose = np.column_stack([np.cos(2 * s) - 1, np.sin(2 * s), 0.3 * s])
    robots = np.hstack([pose[:, :2] + [0.3 * np.cos(a), 0.3 * np.sin(a)] for a in range(n)])
    phase = np.full(len(t), float(PHASE_PUSH))
    phase[t < 2.0] = PHASE_APPROACH
    phase[(s > 0.4) & (s < 0.45)] = PHASE_REPOSITION
    forces = np.tile([0.5, -0.3], (len(t), n))
    forces[(s > 0.6) & (s < 0.7), :2] = 0.0
    logs = {
        "time": t,
        "true_pose": pose,
        "desired_pose": pose,
        "robot_positions": robots,
        "achieved_forces": forces,
        "phase": phase[:, None],
        "task_start_time": np.where(t >= 2.0, 2.0, np.inf)[:, None],
    }
    if differential:
        logs["robot_headings"] = np.column_stack([s + i for i in range(n)])
    return SimpleNamespace(
        logs=logs,
        theta=np.zeros(n),
        metrics={"task_duration_s": duration - 2.0},
        task_start_time=2.0,
    )


def _write(run, path):
    return write_replay(run, Ellipse(0.5, 0.2), path, robot_radius=0.05, object_height=0.05)


def test_a_60_s_run_of_four_differential_robots_fits_the_size_bound(tmp_path):
    """Larger than any paper run (40-60 s simulated, 2-3 robots) and with every track."""
    page = _write(_synthetic_run(60.0, 4, differential=True), tmp_path / "replay.html")
    assert page.stat().st_size < MAX_PAGE_BYTES
    tracks = animation_tracks(page_commands(page.read_text()))
    assert len(tracks[object_path()][".position"]) == 60 * DEFAULT_FPS + 1


def test_differential_robots_turn_and_carry_a_heading_bar(tmp_path):
    run = _synthetic_run(6.0, 2, differential=True)
    commands = page_commands(_write(run, tmp_path / "replay.html").read_text())
    assert f"{robot_path(1)}/heading" in scene_objects(commands)
    keys = animation_tracks(commands)[robot_path(1)][".quaternion"]
    _, indices = frame_indices(run.logs["time"], DEFAULT_FPS)
    for key in keys:
        q = key["value"]
        want = run.logs["robot_headings"][indices[key["time"]], 1]
        assert np.isclose(np.cos(want / 2), q[3]) and np.isclose(np.sin(want / 2), q[2])
    holonomic = _write(_synthetic_run(6.0, 2, differential=False), tmp_path / "h.html")
    assert f"{robot_path(1)}/heading" not in scene_objects(page_commands(holonomic.read_text()))


def test_arrows_hide_while_not_pushing_and_the_moves_are_drawn(tmp_path):
    run = _synthetic_run(20.0, 2, differential=False)
    commands = page_commands(_write(run, tmp_path / "replay.html").read_text())
    tracks = animation_tracks(commands)
    # visibility keyframes only where it changes: approach, push, re-position, push,
    # robot 0 out of contact, push
    frames = lambda seconds: round(seconds * DEFAULT_FPS)  # noqa: E731
    shown0 = [(k["time"], k["value"]) for k in tracks[force_path(0)][".visible"]]
    assert [v for _, v in shown0] == [False, True, False, True, False, True]
    assert abs(shown0[1][0] - frames(2.0)) <= 1 and abs(shown0[4][0] - frames(12.0)) <= 1
    shown1 = [v["value"] for v in tracks[force_path(1)][".visible"]]
    assert shown1 == [False, True, False, True]
    moving = [k["value"] for k in tracks[f"{robot_path(0)}/moving"][".visible"]]
    assert moving == [True, False, True, False]
    objects = scene_objects(commands)
    assert {
        "/drake_push/moves/robot_1/move_0",
        "/drake_push/moves/robot_1/move_1",
    } <= objects
    assert "/drake_push/moves/robot_1/move_2" not in objects


def test_prism_mesh_is_closed_with_outward_faces():
    """Every edge is shared by two triangles, traversed once each way, and the
    divergence theorem gives the prism's volume (polygon area x height) > 0."""
    outline = Ellipse(0.5, 0.2).outline(64)
    vertices, faces = prism_mesh(outline, 0.05)
    edges = {}
    for a, b, c in faces.T:
        for e in ((a, b), (b, c), (c, a)):
            edges[e] = edges.get(e, 0) + 1
    assert all(count == 1 and edges.get((b, a)) == 1 for (a, b), count in edges.items())
    p = vertices.T[faces.T]  # (faces, 3 corners, xyz)
    volume = np.sum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))) / 6
    x, y = outline.T
    area = 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)
    assert np.isclose(volume, area * 0.05)


def test_ribbon_is_a_strip_of_the_given_width_along_the_path():
    xy = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    vertices, faces = ribbon(np.vstack([xy, xy[-1:]]), 0.02, 0.001)  # a repeated point too
    assert vertices.shape == (3, 22) and faces.shape == (3, 20)
    assert np.allclose(sorted(set(np.round(vertices[1], 9))), [-0.01, 0.01])
    assert np.allclose(vertices[2], 0.001)
    still = ribbon(np.zeros((5, 2)), 0.02, 0.0)[0]  # a robot that did not move
    assert still.shape == (3, 4)


def test_frame_indices_take_the_last_sample_at_or_before_each_frame():
    t = np.arange(0.0, 2.0 + 1e-9, 1 / 32)
    times, indices = frame_indices(t, 10.0)
    assert np.allclose(times, np.arange(0.0, 2.01, 0.1))
    assert np.all(t[indices] <= times + 1e-9) and np.all(times - t[indices] < 1 / 32)


def test_bad_fps_is_refused(tmp_path):
    with pytest.raises(ValueError, match="fps"):
        write_replay(
            _synthetic_run(3.0, 2, differential=False),
            Ellipse(0.5, 0.2),
            tmp_path / "r.html",
            robot_radius=0.05,
            object_height=0.05,
            fps=0.0,
        )


@pytest.mark.slow
def test_the_page_loads_in_headless_chromium_with_the_object_and_the_robots(cli_run, tmp_path):
    """Debian's chromium, driven by playwright: the viewer builds the scene from the page,
    the object's mesh and each robot's cylinder are in it, and the animation, paused
    mid-run, puts the object and the robots where the logs have them."""
    if CHROMIUM is None:
        pytest.skip("no chromium on this machine (Debian: apt-get install chromium)")
    sync_api = pytest.importorskip(
        "playwright.sync_api", reason="playwright is not installed (pip install -e '.[test]')"
    )
    t = cli_run.logs["time"]
    times, indices = frame_indices(t, DEFAULT_FPS)
    frame = len(times) * 3 // 4
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, args=["--no-sandbox", "--disable-dev-shm-usage"]
        )
        try:
            tab = browser.new_page(viewport={"width": 800, "height": 600})
            errors = []
            tab.on("pageerror", lambda error: errors.append(str(error)))
            tab.goto(cli_run.page.resolve().as_uri())
            tab.wait_for_function(
                "typeof viewer !== 'undefined' && viewer.animator.duration > 0", timeout=30_000
            )
            scene = tab.evaluate(
                """([frameTime, n]) => {
                  viewer.animator.pause();
                  viewer.animator.seek(frameTime);
                  const find = (path) => viewer.scene_tree.find(path.split('/').slice(1));
                  const meshes = (node) => {
                    let count = 0;
                    node.object.traverse((o) => { if (o.isMesh) count += 1; });
                    return count;
                  };
                  const object = find('/drake_push/object');
                  const robots = [];
                  for (let i = 0; i < n; i++) {
                    const robot = find(`/drake_push/robots/robot_${i}`);
                    robots.push({meshes: meshes(robot), position: robot.object.position.toArray()});
                  }
                  return {
                    duration: viewer.animator.duration,
                    object: {meshes: meshes(object), position: object.object.position.toArray()},
                    robots: robots,
                    canvas: document.querySelector('canvas') !== null,
                  };
                }""",
                [float(times[frame]), cli_run.n],
            )
            tab.wait_for_timeout(300)
            shot = tmp_path / "replay.png"
            tab.screenshot(path=str(shot))
        finally:
            browser.close()
    print(
        f"chromium loaded {cli_run.page.name}: {scene['duration']:.2f} s animation, object "
        f"at {np.round(scene['object']['position'], 3).tolist()}, "
        f"{len(scene['robots'])} robots"
    )
    assert not errors, errors
    assert scene["canvas"]
    assert np.isclose(scene["duration"], times[-1], atol=1 / DEFAULT_FPS)
    j = indices[frame]
    assert scene["object"]["meshes"] == 1
    assert np.allclose(scene["object"]["position"][:2], cli_run.logs["true_pose"][j, :2], atol=1e-4)
    robots = cli_run.logs["robot_positions"].reshape(len(t), cli_run.n, 2)
    for i, robot in enumerate(scene["robots"]):
        assert robot["meshes"] >= 2  # the body and its cap
        assert np.allclose(robot["position"][:2], robots[j, i], atol=1e-4)
    from PIL import Image

    with Image.open(shot) as image:
        pixels = np.asarray(image.convert("RGB"), dtype=float)
    assert pixels.std(axis=(0, 1)).max() > 10  # a drawn scene, not a blank page


@pytest.mark.parametrize("flags,html", [([], True), (["--no-html"], False)])
def test_reproduce_writes_the_figure_replays_unless_no_html(monkeypatch, tmp_path, flags, html):
    import drake_push.reproduce

    calls = []
    monkeypatch.setattr(drake_push.reproduce, "run_all", lambda out, **kw: calls.append(kw))
    assert main(["reproduce", "--out", str(tmp_path), *flags]) == 0
    assert calls == [{"animate": True, "html": html}]
