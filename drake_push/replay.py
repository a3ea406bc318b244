"""A run's 3D replay as one self-contained web page (``replay.html``), with Drake's Meshcat.

The replay is built *after* the run, from the logs the run already records
(:class:`~drake_push.simulate.SimulationResult`): the simulation itself never touches
Meshcat. :func:`write_replay` starts a local :class:`~pydrake.geometry.Meshcat` (no
browser needed), sets the static scene, records one animation frame every ``1 / fps``
seconds of simulated time and writes ``Meshcat.StaticHtml()``: a page that plays the run
in any browser, offline, with Meshcat's own animation controls (play, pause, time).

The scene, under ``/drake_push`` (W, z up, the floor at z = 0):

- ``floor``: a thin grey slab under the region the run reaches;
- ``desired_path``: the desired trajectory of the object's centre over the task (blue);
- ``object``: the object's outline (``shape.outline``) extruded to its height, posed
  from the logged true pose ``x_o = [x, y, theta]``;
- ``robots/robot_<i>``: a cylinder per robot (the plant's robot height, centred at the
  object's mid-height), posed from ``robot_positions``; differential robots also turn
  with ``robot_headings`` and carry a white bar from the centre to the bumper;
  ``robots/robot_<i>/moving`` (a dark cap) is shown while the team moves to its
  contacts instead of pushing (approach, re-positioning: ``phase`` is not push);
- ``moves/robot_<i>/move_<k>``: the path robot i drove during each such move (dark grey);
- ``forces/robot_<i>``: the force robot i applies on the object (``achieved_forces``) as
  an arrow from its rim along the force, ``FORCE_SCALE`` metres per newton, drawn above
  the object; hidden while the robot presses with less than ``CONTACT_THRESHOLD_N`` or
  the team is not pushing.

Size and speed, measured on this machine (2 shared cores, pydrake 1.51.1, median of 5,
``benchmarks/bench_replay.py``): paper_bspline_3's full run (47.8 s simulated, three
robots, 1530 log samples) gives a 3.4 MB page written in 0.24 s at the default 16 frames
per second (4.4 MB, 0.36 s at 32); Meshcat's viewer (three.js) is 2.2 MB of every page,
and the frames cost about 25 kB per second of run. ``drake-push simulate paper_bspline_3
--html`` takes 18.7 s in all.
"""

from __future__ import annotations

import logging
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatCone, Rgba
from pydrake.math import RigidTransform, RotationMatrix

from drake_push.errors import ConfigError
from drake_push.model.shapes import Shape
from drake_push.sim.plant import ROBOT_HEIGHT_FRACTION
from drake_push.simulate import CONTACT_THRESHOLD_N, SimulationResult
from drake_push.systems.supervisor import PHASE_PUSH

DEFAULT_FPS = 16.0  # animation frames per second of simulated time [1/s]
FORCE_SCALE = 0.1  # arrow length per newton of contact force [m/N]
ROOT = "/drake_push"  # the replay's subtree in the Meshcat scene
OUTLINE_POINTS = 96  # points on the object's outline (the prism's sides)
_HEAD_LENGTH = 0.03  # the force arrows' heads [m]

_OBJECT_RGBA = Rgba(0.72, 0.72, 0.75, 1.0)
_FLOOR_RGBA = Rgba(0.93, 0.93, 0.9, 1.0)
_PATH_RGBA = Rgba(0.1, 0.3, 0.9, 1.0)
_MOVE_RGBA = Rgba(0.25, 0.25, 0.25, 1.0)
_FORCE_RGBA = Rgba(0.85, 0.1, 0.1, 1.0)
# matplotlib's tab10, as the plots colour the robots
_ROBOT_RGBA = [
    Rgba(0.12, 0.47, 0.71, 1.0),
    Rgba(1.0, 0.5, 0.05, 1.0),
    Rgba(0.17, 0.63, 0.17, 1.0),
    Rgba(0.84, 0.15, 0.16, 1.0),
    Rgba(0.58, 0.4, 0.74, 1.0),
    Rgba(0.55, 0.34, 0.29, 1.0),
]


def object_path() -> str:
    """The object's path in the Meshcat scene."""
    return f"{ROOT}/object"


def robot_path(i: int) -> str:
    """Robot i's path in the Meshcat scene."""
    return f"{ROOT}/robots/robot_{i}"


def force_path(i: int) -> str:
    """The path of robot i's contact-force arrow in the Meshcat scene."""
    return f"{ROOT}/forces/robot_{i}"


def prism_mesh(outline: np.ndarray, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed triangle mesh of ``outline`` ((m, 2), counter-clockwise, star-shaped about
    the origin of B [m]) extruded from z = 0 to ``height`` [m]: ``(vertices (3, 2m + 2),
    faces (3, 4m))``, outward-facing counter-clockwise triangles."""
    m = len(outline)
    ring = np.arange(m)
    nxt = (ring + 1) % m
    bottom = np.column_stack([outline, np.zeros(m)])
    top = np.column_stack([outline, np.full(m, height)])
    centres = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, height]])
    vertices = np.vstack([bottom, top, centres]).T
    c_bottom, c_top = 2 * m, 2 * m + 1
    sides_low = np.column_stack([ring, nxt, m + nxt])
    sides_high = np.column_stack([ring, m + nxt, m + ring])
    cap_top = np.column_stack([np.full(m, c_top), m + ring, m + nxt])
    cap_bottom = np.column_stack([np.full(m, c_bottom), nxt, ring])
    faces = np.vstack([sides_low, sides_high, cap_top, cap_bottom]).T.astype(np.int32)
    return np.asfortranarray(vertices), np.asfortranarray(faces)


def ribbon(xy: np.ndarray, width: float, z: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat strip ``width`` [m] wide along the planar polyline ``xy`` ((k, 2) [m]) at
    height ``z`` [m]: ``(vertices (3, 2k), faces (3, 2(k - 1)))`` (a WebGL line is one
    pixel wide whatever its width, a strip is seen from any distance)."""
    xy = np.asarray(xy, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(xy, axis=0), axis=1) > 1e-6])
    xy = xy[keep]
    if len(xy) < 2:  # a point: a tiny square
        xy = np.vstack([xy[0], xy[0] + np.array([width, 0.0])])
    tangent = np.gradient(xy, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    side = 0.5 * width * np.column_stack([-tangent[:, 1], tangent[:, 0]])
    k = len(xy)
    left, right = xy + side, xy - side
    vertices = np.column_stack([np.vstack([left, right]), np.full(2 * k, z)]).T
    i = np.arange(k - 1)
    faces = np.vstack(
        [np.column_stack([k + i, k + i + 1, i + 1]), np.column_stack([k + i, i + 1, i])]
    ).T
    return np.asfortranarray(vertices), np.asfortranarray(faces.astype(np.int32))


def frame_indices(t: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """``(times, indices)``: the animation's frame times ``k / fps`` [s] over the logged
    times ``t`` [s], and for each the index of the last log sample at or before it."""
    times = np.arange(0.0, t[-1] + 1e-9, 1.0 / fps)
    indices = np.clip(np.searchsorted(t, times + 1e-9, side="right") - 1, 0, len(t) - 1)
    return times, indices


def write_replay(
    result: SimulationResult,
    shape: Shape,
    path,
    *,
    robot_radius: float,
    object_height: float,
    fps: float = DEFAULT_FPS,
) -> Path:
    """Writes the run's replay as a static Meshcat page; returns its path.

    Args:
        result: a finished run (its ``logs``: ``time``, ``true_pose``, ``desired_pose``,
            ``robot_positions``, ``achieved_forces``, ``phase``, ``task_start_time``, and
            ``robot_headings`` for differential robots).
        shape: the object's outline in B.
        path: the page to write (``replay.html``); its folder is created.
        robot_radius: the robots' radius [m].
        object_height: the object's height [m].
        fps: animation frames per second of simulated time [1/s]; the page grows with it.

    Returns:
        ``path``.
    """
    if not (np.isfinite(fps) and fps > 0):
        raise ValueError(f"fps must be positive, got {fps}")
    run = _Run.of(result)
    outline = shape.outline(OUTLINE_POINTS)
    try:
        with _quiet_drake():
            meshcat = Meshcat()  # a local server, on the first free port from 7000
    except RuntimeError as error:
        raise ConfigError(
            "--html", f"Meshcat could not start its local server ({error}); run without --html"
        ) from error
    meshcat.Delete()
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    _set_static_scene(meshcat, run, outline, robot_radius)
    _set_bodies(meshcat, run, outline, robot_radius, object_height)
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    _record(meshcat, run, fps, robot_radius, object_height)
    meshcat.StopRecording()
    meshcat.PublishRecording()

    # the camera: from -y and above, on the region the object sweeps
    reach = float(np.max(np.linalg.norm(outline, axis=1)))
    lo, hi = run.poses[:, :2].min(axis=0) - reach, run.poses[:, :2].max(axis=0) + reach
    view = np.array([*(lo + hi) / 2, 0.0])
    meshcat.SetCameraPose(view + np.array([0.0, -0.6, 0.75]) * max(hi - lo), view)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(meshcat.StaticHtml())
    return path


@dataclass(frozen=True)
class _Run:
    """The logged signals a replay shows, shaped per robot."""

    t: np.ndarray  # sample times (k,) [s]
    poses: np.ndarray  # the object's true pose [x, y, theta] (k, 3) [m, m, rad]
    desired: np.ndarray  # desired pose (k, 3), over the task window only (w, 3)
    robots: np.ndarray  # robot centres (k, n, 2) [m]
    headings: np.ndarray | None  # differential robots' headings (k, n) [rad]
    forces: np.ndarray  # force each robot applies on the object, in W (k, n, 2) [N]
    pushing: np.ndarray  # the team pushes (phase is push), (k,) bool

    @staticmethod
    def of(result: SimulationResult) -> _Run:
        logs = result.logs
        t = logs["time"]
        n = np.shape(result.theta)[-1]  # (n,), or a contact schedule's (K, n)
        return _Run(
            t=t,
            poses=logs["true_pose"],
            desired=logs["desired_pose"][_task_window(result)],
            robots=logs["robot_positions"].reshape(len(t), n, 2),
            headings=logs.get("robot_headings"),
            forces=logs["achieved_forces"].reshape(len(t), n, 2),
            pushing=logs["phase"][:, 0] == PHASE_PUSH,
        )

    @property
    def n(self) -> int:
        return self.robots.shape[1]


def _set_static_scene(meshcat: Meshcat, run: _Run, outline, robot_radius: float) -> None:
    """The floor under the region the run reaches, the desired path and the robots'
    moves to their contacts (every run of samples that are not pushing)."""
    reach = float(np.max(np.linalg.norm(outline, axis=1)))
    poses = run.poses[:, :2]
    every = np.vstack([poses - reach, poses + reach, run.robots.reshape(-1, 2)])
    margin = robot_radius + 0.1
    lo, hi = every.min(axis=0) - margin, every.max(axis=0) + margin
    centre, size = (lo + hi) / 2, hi - lo
    meshcat.SetObject(f"{ROOT}/floor", Box(size[0], size[1], 0.01), _FLOOR_RGBA)
    meshcat.SetTransform(f"{ROOT}/floor", RigidTransform([*centre, -0.005]))
    path = ribbon(run.desired[:, :2], 0.012, 0.001)
    meshcat.SetTriangleMesh(f"{ROOT}/desired_path", *path, _PATH_RGBA)
    for k, (a, b) in enumerate(_runs(~run.pushing)):
        for i in range(run.n):
            move = ribbon(run.robots[a : b + 1, i], 0.008, 0.002)
            meshcat.SetTriangleMesh(f"{ROOT}/moves/robot_{i}/move_{k}", *move, _MOVE_RGBA)


def _set_bodies(
    meshcat: Meshcat, run: _Run, outline, robot_radius: float, object_height: float
) -> None:
    """The object's prism, each robot's cylinder, cap and heading bar, the force arrows."""
    meshcat.SetTriangleMesh(object_path(), *prism_mesh(outline, object_height), _OBJECT_RGBA)
    robot_height = ROBOT_HEIGHT_FRACTION * object_height
    top = object_height / 2 + robot_height / 2  # the robots' top face [m]
    for i in range(run.n):
        body = robot_path(i)
        rgba = _ROBOT_RGBA[i % len(_ROBOT_RGBA)]
        meshcat.SetObject(f"{body}/body", Cylinder(robot_radius, robot_height), rgba)
        meshcat.SetTransform(f"{body}/body", RigidTransform([0.0, 0.0, object_height / 2]))
        meshcat.SetObject(f"{body}/moving", Cylinder(0.6 * robot_radius, 0.004), _MOVE_RGBA)
        meshcat.SetTransform(f"{body}/moving", RigidTransform([0.0, 0.0, top + 0.002]))
        if run.headings is not None:
            bar = Box(robot_radius, 0.25 * robot_radius, 0.003)
            meshcat.SetObject(f"{body}/heading", bar, Rgba(1.0, 1.0, 1.0, 1.0))
            meshcat.SetTransform(f"{body}/heading", RigidTransform([robot_radius / 2, 0.0, top]))
        arrow = force_path(i)
        # shaft: a unit-length cylinder along the arrow's z, scaled by the force per frame
        meshcat.SetObject(f"{arrow}/shaft", Cylinder(0.006, 1.0), _FORCE_RGBA)
        meshcat.SetTransform(f"{arrow}/shaft", RigidTransform([0.0, 0.0, 0.5]))
        meshcat.SetObject(f"{arrow}_head", MeshcatCone(_HEAD_LENGTH, 0.015, 0.015), _FORCE_RGBA)


def _record(
    meshcat: Meshcat, run: _Run, fps: float, robot_radius: float, object_height: float
) -> None:
    """One animation frame every ``1 / fps`` s of simulated time: the object's and the
    robots' poses, the arrows' poses and lengths while shown; visibility keyframes
    only where it changes."""
    times, indices = frame_indices(run.t, fps)
    shown = np.zeros((run.n, 2), dtype=bool)  # per robot: arrow visible, moving cap visible
    above = object_height + 0.01  # the arrows' height, clear of the object's top [m]
    for frame, (when, j) in enumerate(zip(times, indices, strict=True)):
        x, y, theta = run.poses[j]
        X_WB = RigidTransform(RotationMatrix.MakeZRotation(theta), [x, y, 0.0])
        meshcat.SetTransform(object_path(), X_WB, when)
        for i in range(run.n):
            yaw = run.headings[j, i] if run.headings is not None else 0.0
            X_WR = RigidTransform(RotationMatrix.MakeZRotation(yaw), [*run.robots[j, i], 0.0])
            meshcat.SetTransform(robot_path(i), X_WR, when)
            f = run.forces[j, i]
            magnitude = float(np.linalg.norm(f))
            visible = bool(run.pushing[j] and magnitude >= CONTACT_THRESHOLD_N)
            moving = not bool(run.pushing[j])
            if frame == 0 or visible != shown[i, 0]:
                meshcat.SetProperty(force_path(i), "visible", visible, when)
                meshcat.SetProperty(f"{force_path(i)}_head", "visible", visible, when)
            if frame == 0 or moving != shown[i, 1]:
                meshcat.SetProperty(f"{robot_path(i)}/moving", "visible", moving, when)
            shown[i] = visible, moving
            if visible:
                _set_arrow(meshcat, i, run.robots[j, i], f, robot_radius, above, when)


def _set_arrow(meshcat, i, p_WR, f_W, robot_radius: float, z: float, when: float) -> None:
    """Robot i's arrow at ``when`` [s]: from its rim (centre ``p_WR`` [m]) along the force
    ``f_W`` [N], ``FORCE_SCALE`` m/N long, at height ``z`` [m]."""
    magnitude = float(np.linalg.norm(f_W))
    u = f_W / magnitude
    # the arrow's z along the force: tilt z onto x, then turn about W-z to the force
    R = RotationMatrix.MakeZRotation(np.arctan2(u[1], u[0])) @ RotationMatrix.MakeYRotation(
        np.pi / 2
    )
    start = np.array([*(p_WR + robot_radius * u), z])
    length = FORCE_SCALE * magnitude
    meshcat.SetTransform(force_path(i), RigidTransform(R, start), when)
    meshcat.SetProperty(force_path(i), "scale", [1.0, 1.0, length], when)
    # the cone's point is at its origin, its base along +z: turned to point along f_W
    tip = start + np.array([*((length + _HEAD_LENGTH) * u), 0.0])
    X_WH = RigidTransform(R @ RotationMatrix.MakeXRotation(np.pi), tip)
    meshcat.SetTransform(f"{force_path(i)}_head", X_WH, when)


def _task_window(result: SimulationResult) -> np.ndarray:
    """The samples from the first task start to the task's end (boolean mask)."""
    t = result.logs["time"]
    starts = result.logs["task_start_time"][:, 0]
    first = starts[np.isfinite(starts)]
    if not len(first):
        return np.ones(len(t), dtype=bool)
    duration = result.metrics.get("task_duration_s", np.inf)
    return (t >= first[0]) & (t <= result.task_start_time + duration + 1e-9)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` sample index of every run of consecutive True in ``mask``."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1) - 1, strict=True))


@contextmanager
def _quiet_drake():
    """Drake's logger at WARNING for the block (Meshcat announces its local server)."""
    logger = logging.getLogger("drake")
    level = logger.level
    logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)
