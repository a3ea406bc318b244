"""Re-positioning differential-drive robots: turn, move, turn (SPEC 11 and 12).

A no-slip robot moves only along its heading, so it cannot follow a
:class:`~drake_push.planning.repositioning.RepositioningPath` (out along the contact
normal, around the offset curve, in along the new normal) as it is: each stage needs a
heading of its own, and each corner between two stages a turn on the spot. This plan
puts those turns into the path's timing,

    turn, out, turn, around, turn, in,

each robot's headings being along its motion, forwards or backwards:

- *out*: along the normal at its contact, the way that is the smaller turn from the
  heading it has (a robot pushing faces the object: it turns to face it square on and
  backs off);
- *around*: along the offset curve, which is parallel to the boundary, so the heading is
  the contact tangent ``t(theta)`` (or ``-t``, moving clockwise) at the robot's angle,
  turning at ``omega = (d psi / d theta) theta'`` (``psi`` the tangent's direction); a
  robot whose angle does not change keeps its out heading;
- *in*: forwards along the inward normal at the new contact: it faces its contact, as
  it does when the task starts (:func:`drake_push.simulate.initial_headings`).

Turns are on the spot at ``turn_rate``, the shorter way round. At each corner the path's
clock stands still for the longest turn of the robots turning there (every robot on a
synchronous path; on a path whose robots move one after the other, the moving one), so
the centres pass the path's places in the same order and at the same fractions of each
stage: the path's clearance and cyclic order hold, because turning on the spot moves no
centre and a robot's bumper is a ring about its axle. What is left, turning from facing
the contact to the pushing heading there (which depends on the task's velocity at the
time the clock resumes), is the approach's last step, done by the robot controller.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from drake_push.model.dynamics import wrap_angle
from drake_push.planning.repositioning import RepositioningPath

PEAK_SAMPLES = 200  # samples of a path's speed, to find its peak [-]


def within_speed(path: RepositioningPath, max_speed: float) -> RepositioningPath:
    """``path``, or the same path slower so that no robot's centre goes faster than
    ``max_speed`` [m/s] (sampled). The path's angles move at a constant rate, so a robot
    going round the flat sides of an ellipse's offset curve goes up to twice the mean
    speed (157 mm/s for 80 mm/s on paper_bspline_3): past the robots' top speed the
    reference runs away from a no-slip robot, which cannot make up a lag sideways."""
    times = np.linspace(0.0, path.duration, PEAK_SAMPLES)
    peak = max(float(np.linalg.norm(path.velocities(t), axis=1).max()) for t in times)
    if peak <= max_speed:
        return path
    return RepositioningPath(
        path.shape, path.radius, path.start, path.end, path.standoff, path.speed * max_speed / peak
    )


class UnicycleReference(NamedTuple):
    """Where each robot should be at one time of a unicycle re-positioning (B)."""

    p: np.ndarray  # robot centres (B) [m], (n, 2)
    phi: np.ndarray  # headings (B) [rad], (n,)
    v: np.ndarray  # forward speeds along the heading [m/s], (n,)
    omega: np.ndarray  # turn rates [rad/s], (n,)
    done: np.ndarray  # the robot's move is over: it is at its new place, facing it (n,)


def _heading(vector) -> np.ndarray:
    vector = np.asarray(vector, dtype=float)
    return np.arctan2(vector[..., 1], vector[..., 0])


def _nearer(phi, option) -> np.ndarray:
    """``option`` or ``option + pi``, whichever is the smaller turn from ``phi``."""
    flip = np.abs(wrap_angle(option - phi)) > np.pi / 2
    return wrap_angle(option + np.where(flip, np.pi, 0.0))


@dataclass(frozen=True)
class UnicycleRepositioning:
    """The turn-move-turn plan of differential robots along ``path``, from headings
    ``headings`` (n,) (B) [rad], turning on the spot at ``turn_rate`` [rad/s] (> 0). A
    robot whose heading is NaN (a lost one, which gets no command) is not waited for: its
    turns count as 0 and its reference heading is NaN."""

    path: RepositioningPath
    headings: np.ndarray  # each robot's heading when the move starts (B) [rad]
    turn_rate: float  # [rad/s]
    stages: np.ndarray = field(init=False)  # RepositioningPath.stage_times() [s], (n, 4)
    turns: np.ndarray = field(init=False)  # each robot's turn at its 3 corners [rad], (n, 3)
    _out: np.ndarray = field(init=False, repr=False)  # heading out (B) [rad], (n,)
    _around: np.ndarray = field(init=False, repr=False)  # heading around: +-t or 0 (n,)
    _in: np.ndarray = field(init=False, repr=False)  # heading in (B) [rad], (n,)
    _before: np.ndarray = field(init=False, repr=False)  # headings before each corner (n, 3)
    # the corners in path time: (path time [s], robots turning there, corner 0-2)
    _corners: tuple = field(init=False, repr=False)
    _pauses: np.ndarray = field(init=False, repr=False)  # each corner's turn time [s]

    def __post_init__(self):
        if not self.turn_rate > 0:
            raise ValueError(f"turn_rate must be > 0, got {self.turn_rate}")
        path = self.path
        phi0 = np.asarray(self.headings, dtype=float)
        object.__setattr__(self, "headings", phi0)
        start, end = (
            path.shape.contact(path.start, path.radius),
            path.shape.contact(path.end, path.radius),
        )
        step = path.end - path.start
        heading_out = _nearer(phi0, _heading(start.n))
        # around: forwards along the way the angle moves (+t counter-clockwise)
        around = np.where(np.abs(step) > 1e-12, np.sign(step), 0.0)
        heading_in = _heading(-end.n)  # facing the new contact
        first = np.where(around != 0, _heading(around[:, None] * start.t), heading_out)
        last = np.where(around != 0, _heading(around[:, None] * end.t), heading_out)
        turns = wrap_angle(
            np.stack([heading_out - phi0, first - heading_out, heading_in - last], axis=1)
        )
        turns = np.where(np.isfinite(phi0)[:, None], turns, 0.0)  # NaN: a robot not moved
        stages = path.stage_times()
        corners = []
        if path.sequential:
            for i in np.argsort(stages[:, 0]):
                if np.isfinite(stages[i, 0]):
                    corners += [(stages[i, k], (int(i),), k) for k in range(3)]
        else:
            everyone = tuple(range(len(phi0)))
            corners = [(stages[0, k], everyone, k) for k in range(3)]
        pauses = np.array(
            [np.abs(turns[list(robots), k]).max() / self.turn_rate for _, robots, k in corners]
        )
        object.__setattr__(self, "stages", stages)
        object.__setattr__(self, "turns", turns)
        object.__setattr__(self, "_out", heading_out)
        object.__setattr__(self, "_around", around)
        object.__setattr__(self, "_in", heading_in)
        object.__setattr__(self, "_before", np.stack([phi0, heading_out, last], axis=1))
        object.__setattr__(self, "_corners", tuple(corners))
        object.__setattr__(self, "_pauses", pauses)

    @property
    def duration(self) -> float:
        """The whole move [s]: the path's and every corner's turn."""
        return self.path.duration + float(self._pauses.sum())

    @property
    def turn_time(self) -> float:
        """The time spent turning on the spot at the corners [s]."""
        return float(self._pauses.sum())

    def path_time(self, t: float) -> tuple[float, int | None]:
        """The path's time at ``t`` [s] into the move, and the corner being turned at
        then (None between corners)."""
        elapsed = 0.0  # turn time before t
        for k, (tau, _, _) in enumerate(self._corners):
            begin = tau + elapsed  # the corner's turn starts then
            if t < begin:
                break
            if t < begin + self._pauses[k]:
                return float(tau), k
            elapsed += self._pauses[k]
        return float(min(max(t - elapsed, 0.0), self.path.duration)), None

    def angles_and_offsets(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's contact angle [rad] and distance out along its normal [m] ``t`` [s]
        into the move (:meth:`RepositioningPath.angles_and_offsets`)."""
        return self.path.angles_and_offsets(self.path_time(t)[0])

    def reference(self, t: float) -> UnicycleReference:
        """Each robot's centre, heading, forward speed and turn rate (B) ``t`` [s] into
        the move (held at the end)."""
        tau, corner = self.path_time(t)
        n = len(self.headings)
        p = self.path.targets(tau)
        phi, v, omega = np.empty(n), np.zeros(n), np.zeros(n)
        s0, s1, s2, s3 = self.stages.T
        with np.errstate(invalid="ignore"):  # NaN stages: robots that do not move
            stage = np.where(
                np.isnan(s0),
                3,
                np.select([tau < s0, tau < s1, tau < s2, tau < s3 - 1e-9], [-1, 0, 1, 2], 3),
            )
        phi[stage == -1] = self.headings[stage == -1]
        phi[stage == 0] = self._out[stage == 0]
        phi[stage >= 2] = self._in[stage >= 2]
        around = np.flatnonzero(stage == 1)
        if len(around):
            angles, _ = self.path.angles_and_offsets(tau)
            geo = self.path.shape.contact(angles[around], self.path.radius)
            k = self._around[around]
            phi[around] = np.where(k != 0, _heading(k[:, None] * geo.t), self._out[around])
            rate = (self.path.end - self.path.start)[around] / (s2 - s1)[around]
            omega[around] = geo.turn_rate * rate
        moving = (stage >= 0) & (stage <= 2)
        h = np.stack([np.cos(phi), np.sin(phi)], axis=1)
        v[moving] = np.sum(h * self.path.velocities(tau), axis=1)[moving]
        done = stage == 3
        if corner is not None:  # turning on the spot: from the heading before the corner
            _, robots, k = self._corners[corner]
            begin = self._corner_start(corner)
            for i in robots:
                turn = self.turns[i, k]
                turned = min(self.turn_rate * (t - begin), abs(turn))
                phi[i] = self._before[i, k] + np.sign(turn) * turned
                v[i] = 0.0
                omega[i] = np.sign(turn) * self.turn_rate if turned < abs(turn) else 0.0
                done[i] = False
        return UnicycleReference(p, wrap_angle(phi), v, omega, done)

    def _corner_start(self, corner: int) -> float:
        return float(self._corners[corner][0] + self._pauses[:corner].sum())
