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
values at the ends, so robots whose angles are ordered at both ends (eq. 8) never cross,
and a robot stays between the ends of its own move (within its free arc:
:func:`drake_push.planning.replan.free_arcs`). Stage durations make the robot with the longest
way move at ``speed`` on average: ``standoff / speed`` out and in, ``max_i L_i / speed``
around, with ``L_i`` the length of robot ``i``'s arc of the offset curve (the angle moves
at a constant rate, so the speed along the curve varies by a few per cent).
"""

from __future__ import annotations

from dataclasses import dataclass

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

    @property
    def durations(self) -> tuple[float, float, float]:
        """Out, around and in [s]."""
        s = np.linspace(0.0, 1.0, ARC_POINTS)
        angles = self.start[:, None] + s[None, :] * (self.end - self.start)[:, None]
        curve = self._centres(angles.ravel(), self.standoff).reshape(len(self.start), -1, 2)
        arc = np.sum(np.linalg.norm(np.diff(curve, axis=1), axis=2), axis=1)
        edge = self.standoff / self.speed
        return edge, float(arc.max(initial=0.0)) / self.speed, edge

    @property
    def duration(self) -> float:
        """The whole move [s]."""
        return float(sum(self.durations))

    def _centres(self, angles: np.ndarray, offset) -> np.ndarray:
        geo = self.shape.contact(angles, self.radius)
        return geo.p_BR + np.reshape(offset, (-1, 1)) * geo.n

    def targets(self, t: float) -> np.ndarray:
        """The robot centres (B) [m], (n, 2), ``t`` [s] into the move (held at the ends)."""
        out, around, _ = self.durations
        if t < out:
            angles, offset = self.start, self.standoff * max(t, 0.0) / out
        elif t < out + around:
            sigma = (t - out) / around if around > 0 else 1.0
            angles, offset = self.start + sigma * (self.end - self.start), self.standoff
        else:
            rest = min(max(self.duration - t, 0.0) / out, 1.0)
            angles, offset = self.end, self.standoff * rest
        return self._centres(np.asarray(angles, dtype=float), np.full(len(self.start), offset))

    def velocities(self, t: float, dt: float = 1e-3) -> np.ndarray:
        """d targets / dt (B) [m/s], (n, 2), a central difference (zero after the end)."""
        return (self.targets(t + dt) - self.targets(t - dt)) / (2 * dt)
