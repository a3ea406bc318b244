"""Re-positioning paths: robots move around the resting object to new contacts (SPEC 12).

Robot ``i`` goes from contact angle ``a_i`` to ``b_i`` in three stages, all robots
together, in the object frame B:

1. *out*: along the outward normal at ``a_i`` from its contact to ``standoff`` beyond it;
2. *around*: along the offset curve ``p_BR(theta) + standoff n(theta)``, the angle moving
   from ``a_i`` to ``b_i`` at one rate for all robots (the fraction ``sigma`` of the
   stage is shared: ``theta_i = a_i + sigma (b_i - a_i)``);
3. *in*: along the normal at ``b_i`` to its contact.

Outside the contact curve the robots never touch the object. Sharing ``sigma`` keeps
the cyclic order: every angular gap ``theta_i - theta_j`` moves linearly between its
values at the ends, so robots whose angles are ordered at both ends (eq. 8) never pass
each other, and a robot stays between the ends of its own move (within its free arc:
:func:`drake_push.planning.replan.free_arcs`). The *distance* between two robots is not
linear in the angles, though (an ellipse's arc per radian varies): two robots moving
the same way can come closer mid-way than at either end. When the synchronous move,
sampled, would bring two robots within ``2 r`` of each other, the robots move one after
the other instead (:attr:`sequential`): those moving counter-clockwise first, the
foremost first, then those moving clockwise, the foremost first, each while the others
wait at their ends. A robot then passes only robots that are at their ends, which the
order keeps ahead of or behind its whole way. :attr:`clearance` is the smallest
robot-robot clearance of the move used (sampled).

Stage durations make the robot with the longest
way move at ``speed`` on average: ``standoff / speed`` out and in, ``max_i L_i / speed``
around, with ``L_i`` the length of robot ``i``'s arc of the offset curve (the angle moves
at a constant rate, so the speed along the curve varies by a few per cent); one after
the other, each robot's own ``L_i / speed``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from drake_push.model.shapes import Shape

ARC_POINTS = 64  # samples of each robot's arc, to measure its length [-]


@dataclass(frozen=True)
class RepositioningPath:
    """The three-stage paths of robots from angles ``start`` to ``end`` (n,) [rad]."""

    shape: Shape
    radius: float  # the robots' [m]
    start: np.ndarray  # a_i [rad]
    end: np.ndarray  # b_i [rad]
    standoff: float  # [m], > 0
    speed: float  # mean speed of the robot with the longest way [m/s], > 0
    sequential: bool = field(init=False)  # one robot after the other (see above)
    clearance: float = field(init=False)  # smallest robot-robot clearance on the way [m]
    _order: tuple = field(init=False, repr=False)  # sequential: the robots in turn
    _arcs: np.ndarray = field(init=False, repr=False)  # each robot's way round [m], (n,)

    def __post_init__(self):
        object.__setattr__(self, "start", np.asarray(self.start, dtype=float))
        object.__setattr__(self, "end", np.asarray(self.end, dtype=float))
        object.__setattr__(self, "_order", ())
        object.__setattr__(self, "_arcs", self._arc_lengths())
        object.__setattr__(self, "sequential", False)
        object.__setattr__(self, "clearance", self._sampled_clearance())
        if self.clearance < 0:
            step = self.end - self.start
            moving = np.flatnonzero(np.abs(step) > 1e-12)
            ccw = sorted((i for i in moving if step[i] > 0), key=lambda i: -self.start[i])
            cw = sorted((i for i in moving if step[i] < 0), key=lambda i: self.start[i])
            object.__setattr__(self, "_order", tuple(ccw + cw))
            object.__setattr__(self, "sequential", True)
            object.__setattr__(self, "clearance", self._sampled_clearance())

    def _arc_lengths(self) -> np.ndarray:
        """Each robot's way round at the standoff [m], (n,)."""
        s = np.linspace(0.0, 1.0, ARC_POINTS)
        angles = self.start[:, None] + s[None, :] * (self.end - self.start)[:, None]
        curve = self._centres(angles.ravel(), self.standoff).reshape(len(self.start), -1, 2)
        return np.sum(np.linalg.norm(np.diff(curve, axis=1), axis=2), axis=1)

    @property
    def durations(self) -> tuple[float, float, float]:
        """Out, around and in [s] of the synchronous move."""
        edge = self.standoff / self.speed
        return edge, float(self._arcs.max(initial=0.0)) / self.speed, edge

    @property
    def duration(self) -> float:
        """The whole move [s]."""
        if self.sequential:
            edge = self.standoff / self.speed
            return float(sum(2 * edge + self._arcs[i] / self.speed for i in self._order))
        return float(sum(self.durations))

    def stage_times(self) -> np.ndarray:
        """When each robot's stages begin and end [s], (n, 4): ``[out, around, in, end]``
        (the synchronous move: the same for every robot; one after the other: each its own
        slot, NaN for a robot that does not move)."""
        n = len(self.start)
        if not self.sequential:
            out, around, _ = self.durations
            return np.tile([0.0, out, out + around, self.duration], (n, 1))
        times = np.full((n, 4), np.nan)
        edge, begin = self.standoff / self.speed, 0.0
        for i in self._order:
            around = self._arcs[i] / self.speed
            times[i] = [begin, begin + edge, begin + edge + around, begin + 2 * edge + around]
            begin = times[i, 3]
        return times

    def _sampled_clearance(self, samples: int = 200) -> float:
        n = len(self.start)
        if n < 2:
            return float("inf")
        closest = np.inf
        for t in np.linspace(0.0, self.duration, samples):
            c = self.targets(t)
            d = np.linalg.norm(c[:, None] - c[None], axis=2)
            d[np.diag_indices(n)] = np.inf
            closest = min(closest, float(d.min()))
        return closest - 2 * self.radius

    def _centres(self, angles: np.ndarray, offset) -> np.ndarray:
        geo = self.shape.contact(angles, self.radius)
        return geo.p_BR + np.reshape(offset, (-1, 1)) * geo.n

    def targets(self, t: float) -> np.ndarray:
        """The robot centres (B) [m], (n, 2), ``t`` [s] into the move (held at the ends)."""
        return self._centres(*self.angles_and_offsets(t))

    def angles_and_offsets(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Each robot's contact angle [rad] and distance out along its normal [m], (n,)
        each, ``t`` [s] into the move."""
        if self.sequential:
            return self._sequential(t)
        out, around, _ = self.durations
        if t < out:
            angles, offset = self.start, self.standoff * max(t, 0.0) / out
        elif t < out + around:
            sigma = (t - out) / around if around > 0 else 1.0
            angles, offset = self.start + sigma * (self.end - self.start), self.standoff
        else:
            rest = min(max(self.duration - t, 0.0) / out, 1.0)
            angles, offset = self.end, self.standoff * rest
        return np.asarray(angles, dtype=float), np.full(len(self.start), offset)

    def _sequential(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        angles, offsets = self.start.copy(), np.zeros(len(self.start))
        edge = self.standoff / self.speed
        begin = 0.0
        for i in self._order:
            around = self._arcs[i] / self.speed
            local = t - begin
            if local >= 2 * edge + around:  # done: at its end
                angles[i] = self.end[i]
            elif local >= 0.0:  # moving
                if local < edge:
                    offsets[i] = self.standoff * local / edge
                elif local < edge + around:
                    sigma = (local - edge) / around if around > 0 else 1.0
                    angles[i] = self.start[i] + sigma * (self.end[i] - self.start[i])
                    offsets[i] = self.standoff
                else:
                    angles[i] = self.end[i]
                    offsets[i] = self.standoff * (2 * edge + around - local) / edge
            begin += 2 * edge + around
        return angles, offsets

    def velocities(self, t: float, dt: float = 1e-3) -> np.ndarray:
        """d targets / dt (B) [m/s], (n, 2), a central difference (zero after the end)."""
        return (self.targets(t + dt) - self.targets(t - dt)) / (2 * dt)


def present_angles(
    shape: Shape, radius: float, theta, p_B, *, span: float = 0.5, samples: int = 2001
) -> np.ndarray:
    """The contact angles (n,) [rad] within ``span`` [rad] of ``theta`` (n,) whose robot
    places ``p_BR`` are nearest the robot centres ``p_B`` (n, 2) (B) [m]: where the robots
    are along the object (a grid of ``samples`` angles, 0.5 mrad apart by default). A
    differential team's places roll with its robots (``controller.differential_places``,
    default ``rolling``), or follow its shared slide along the object (``shared``, up to
    3 cm, :func:`~drake_push.systems.law_kernels.shared_slide`) or each its robot
    (``follow``, up to 6 cm), so a move or a re-plan starts from these, not from the
    angles planned. NaN angles stay NaN."""
    theta = np.asarray(theta, dtype=float)
    p_B = np.reshape(np.asarray(p_B, dtype=float), (-1, 2))
    out = theta.copy()
    grid = np.linspace(-span, span, samples)
    for i in np.flatnonzero(np.isfinite(theta)):
        angles = theta[i] + grid
        d = np.linalg.norm(shape.contact(angles, radius).p_BR - p_B[i], axis=1)
        out[i] = angles[np.argmin(d)]
    return out
