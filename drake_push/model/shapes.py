"""Planar convex shapes parametrised by the polar angle of the contact point.

Conventions (SPEC section 2): the object frame B sits at the centre of mass; a contact
angle ``theta`` is the polar angle, seen from the CoM in B, of the perimeter point
``p_BC(theta)``. At each contact point the contact frame C has its x axis along the
counter-clockwise tangent ``t`` and its z axis along the *inward* unit normal ``z``;
``R_BC = [t z]`` is a proper 2-D rotation. The outward normal is ``n = -z``; a disc
robot of radius ``r`` touching the object has its centre at ``p_BR = p_BC + r n``.

A shape only has to supply the perimeter point and its first two derivatives with
respect to ``theta`` (:meth:`Shape.perimeter`); the contact frame, the robot centre
and their derivatives follow generically in :class:`ContactGeometry`. All functions
are vectorised over arrays of angles.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np

# 90 degree counter-clockwise rotation: J @ t turns the CCW tangent into the inward normal.
_J = np.array([[0.0, -1.0], [1.0, 0.0]])


class Shape(abc.ABC):
    """A smooth, strictly convex planar shape star-shaped about its CoM."""

    @abc.abstractmethod
    def perimeter(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns ``(p, dp, ddp)``, each of shape ``theta.shape + (2,)``.

        ``p`` is the perimeter point at polar angle ``theta`` in B [m]; ``dp`` and ``ddp``
        its first and second derivatives with respect to ``theta`` [m/rad, m/rad^2].
        """

    @abc.abstractmethod
    def outline(self, num_points: int) -> np.ndarray:
        """Returns ``num_points`` x 2 perimeter points in B, counter-clockwise [m]."""

    @property
    @abc.abstractmethod
    def area(self) -> float:
        """Area enclosed by the perimeter [m^2]."""

    def contact(self, theta, robot_radius: float = 0.0) -> ContactGeometry:
        """Contact geometry at the given angle(s); see :class:`ContactGeometry`."""
        return ContactGeometry.of(self, np.asarray(theta, dtype=float), robot_radius)


@dataclass(frozen=True)
class Ellipse(Shape):
    """Ellipse ``x^2/a^2 + y^2/b^2 = 1`` in B (a along B-x).

    Polar form: ``rho(theta) = a b / sqrt(b^2 cos^2 theta + a^2 sin^2 theta)``.
    """

    a: float  # semi-axis along B-x [m]
    b: float  # semi-axis along B-y [m]

    def __post_init__(self):
        for name in ("a", "b"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"Ellipse semi-axis '{name}' must be > 0 m, got {value}")

    def radius(self, theta):
        """``(rho, drho, ddrho)``: the polar radius and its theta-derivatives."""
        theta = np.asarray(theta, dtype=float)
        a2, b2 = self.a**2, self.b**2
        c, s = np.cos(theta), np.sin(theta)
        d = b2 * c**2 + a2 * s**2
        dd = (a2 - b2) * np.sin(2 * theta)
        ddd = 2 * (a2 - b2) * np.cos(2 * theta)
        ab = self.a * self.b
        rho = ab / np.sqrt(d)
        drho = -0.5 * ab * d**-1.5 * dd
        ddrho = 0.75 * ab * d**-2.5 * dd**2 - 0.5 * ab * d**-1.5 * ddd
        return rho, drho, ddrho

    def perimeter(self, theta):
        theta = np.asarray(theta, dtype=float)
        rho, drho, ddrho = self.radius(theta)
        u = np.stack([np.cos(theta), np.sin(theta)], axis=-1)
        u_perp = np.stack([-np.sin(theta), np.cos(theta)], axis=-1)
        p = rho[..., None] * u
        dp = drho[..., None] * u + rho[..., None] * u_perp
        ddp = (ddrho - rho)[..., None] * u + 2 * drho[..., None] * u_perp
        return p, dp, ddp

    def outline(self, num_points):
        t = np.linspace(0.0, 2 * np.pi, num_points, endpoint=False)
        return np.stack([self.a * np.cos(t), self.b * np.sin(t)], axis=-1)

    @property
    def area(self):
        return float(np.pi * self.a * self.b)


@dataclass(frozen=True)
class ContactGeometry:
    """Contact frames (and their theta-derivatives) for an array of contact angles.

    Every field has shape ``theta.shape + (2,)`` or ``theta.shape + (2, 2)``:

    - ``p_BC``: contact point in B [m]; ``dp_BC``: its theta-derivative [m/rad];
    - ``t``, ``z``: unit tangent (CCW) and inward normal; ``dt``, ``dz`` derivatives;
    - ``R_BC = [t z]`` (columns) and ``dR_BC``;
    - ``p_BR``: centre of a touching robot of radius ``robot_radius``, ``p_BC - r z``;
      ``dp_BR`` its derivative.
    """

    theta: np.ndarray
    p_BC: np.ndarray
    dp_BC: np.ndarray
    t: np.ndarray
    z: np.ndarray
    dt: np.ndarray
    dz: np.ndarray
    p_BR: np.ndarray
    dp_BR: np.ndarray

    @staticmethod
    def of(shape: Shape, theta: np.ndarray, robot_radius: float) -> ContactGeometry:
        p, dp, ddp = shape.perimeter(theta)
        speed = np.linalg.norm(dp, axis=-1, keepdims=True)
        t = dp / speed
        # d(v/|v|) = (I - t t^T) v' / |v|
        dt = (ddp - t * np.sum(t * ddp, axis=-1, keepdims=True)) / speed
        z = t @ _J.T
        dz = dt @ _J.T
        return ContactGeometry(
            theta=theta,
            p_BC=p,
            dp_BC=dp,
            t=t,
            z=z,
            dt=dt,
            dz=dz,
            p_BR=p - robot_radius * z,
            dp_BR=dp - robot_radius * dz,
        )

    @property
    def R_BC(self) -> np.ndarray:
        return np.stack([self.t, self.z], axis=-1)

    @property
    def dR_BC(self) -> np.ndarray:
        return np.stack([self.dt, self.dz], axis=-1)

    @property
    def n(self) -> np.ndarray:
        """Outward unit normal."""
        return -self.z
