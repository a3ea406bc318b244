"""Planar convex shapes behind one interface: contact frames by a contact angle.

Conventions (SPEC section 2): the object frame B sits at the centroid of the footprint
(the centre of mass of the uniform object); a contact angle ``theta`` [rad] names one
place round the object. At each contact the contact frame C has its x axis along the
counter-clockwise tangent ``t`` and its z axis along the *inward* unit normal ``z``;
``R_BC = [t z]`` is a proper 2-D rotation. The outward normal is ``n = -z``; a disc
robot of radius ``r`` touching the object has its centre at ``p_BR = p_BC + r n``.

**The contact angle.** Every shape maps ``theta`` to a contact through
:meth:`Shape.contact` ``(theta, robot_radius)``, which returns the contact point, frame
and robot centre together with their derivatives with respect to ``theta``
(:class:`ContactGeometry`). What ``theta`` measures is the shape's choice, with three
properties every caller relies on: it is unique (one contact per angle in [0, 2 pi)),
continuous, and increasing counter-clockwise round the object, so that robots numbered
in decreasing angle stand clockwise round it.

- :class:`Ellipse` (smooth, strictly convex): ``theta`` is the polar angle, seen from
  the centre, of the *contact point* ``p_BC`` (the paper's, SPEC 2). Such a shape only
  supplies the perimeter point and its first two derivatives (:meth:`SmoothShape.perimeter`);
  the frame and the robot centre follow generically (:meth:`ContactGeometry.of`).
- :class:`~drake_push.model.polygon.Polygon` (rectangles and convex polygons, sharp or
  rounded corners): the contact point's polar angle stands still while a robot rolls
  round a sharp corner, so it cannot be the parameter. ``theta`` is instead the polar
  angle of the *robot centre* ``p_BR``, which lies on the offset curve (the object grown
  by the robot's disc, convex, C1 and containing the centroid): unique and continuous,
  but a function of ``r`` (hence ``contact`` takes ``robot_radius``).

Through a sharp corner ``p_BC`` stays at the vertex (``dp_BC = 0``) while the frame
turns; across an edge/arc junction ``p_BR``, ``t`` and ``z`` are continuous and their
derivatives jump (the curvature does). All functions are vectorised over arrays of
angles.

:meth:`Shape.contact` remembers its last ``CONTACT_MEMO`` answers of up to
``CONTACT_MEMO_ANGLES`` angles (by the angles' bytes and the radius) and hands the same
:class:`ContactGeometry` back; its arrays are read-only (every answer's, kept or not):
the closed loop's systems ask for the same places several times per control tick (the
robot law and the allocator, for places that roll), and on 3-4 angles the geometry is
all numpy dispatch.
"""

from __future__ import annotations

import abc
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from drake_push.jit import kernel

# 90 degree counter-clockwise rotation: J @ t turns the CCW tangent into the inward normal.
_J = np.array([[0.0, -1.0], [1.0, 0.0]])
CONTACT_MEMO = 8  # the contact geometries a shape remembers (module docstring) ...
CONTACT_MEMO_ANGLES = 16  # ... each of at most this many angles (a team's places)


class Shape(abc.ABC):
    """A convex planar footprint whose centroid is the origin of B."""

    def contact(self, theta, robot_radius: float = 0.0) -> ContactGeometry:
        """Contact geometry at the contact angle(s) ``theta`` [rad] for a robot of radius
        ``robot_radius`` [m]; see the module docstring and :class:`ContactGeometry`.
        Remembered (module docstring): the arrays are shared, hence read-only."""
        theta = np.array(theta, dtype=float)  # a copy: the memo keeps it
        memo = self.__dict__.get("_contact_memo")
        if memo is None:  # frozen dataclasses: set past their __setattr__
            memo = OrderedDict()
            object.__setattr__(self, "_contact_memo", memo)
        kept = theta.size <= CONTACT_MEMO_ANGLES  # not sampled outlines, plans' knots
        key = (theta.shape, theta.tobytes(), float(robot_radius)) if kept else None
        if kept and key in memo:
            memo.move_to_end(key)
            return memo[key]
        geo = self._contact(theta, float(robot_radius))
        for value in vars(geo).values():
            value.setflags(write=False)
        if kept:
            memo[key] = geo
            if len(memo) > CONTACT_MEMO:
                memo.popitem(last=False)
        return geo

    @abc.abstractmethod
    def _contact(self, theta: np.ndarray, robot_radius: float) -> ContactGeometry:
        """:meth:`contact`, computed (``theta`` a float array the result may keep)."""

    def _nearest(self, theta, q, robot_radius: float, limit: float) -> np.ndarray:
        """:func:`nearest_places` (float arrays): through :meth:`contact`, unless a shape
        has a faster way to the same steps."""
        return nearest_places_reference(self, theta, q, robot_radius, limit)

    @abc.abstractmethod
    def outline(self, num_points: int) -> np.ndarray:
        """About ``num_points`` x 2 boundary points in B, counter-clockwise [m] (polygons
        return every corner, hence at least one point per side)."""

    @property
    @abc.abstractmethod
    def area(self) -> float:
        """Area of the footprint [m^2]."""

    @property
    @abc.abstractmethod
    def polar_moment(self) -> float:
        """``int |x|^2 dA`` over the footprint about the centroid [m^4]."""

    @abc.abstractmethod
    def radial(self, phi) -> np.ndarray:
        """Distance [m] from the centroid to the boundary along the polar angle(s) ``phi``."""

    def radial_breakpoints(self) -> np.ndarray:
        """Polar angles [rad] at which :meth:`radial` is not smooth (corners and
        edge/arc junctions); empty for a smooth shape."""
        return np.zeros(0)

    @property
    @abc.abstractmethod
    def max_radius(self) -> float:
        """Largest distance of the boundary from the centroid [m]."""

    @property
    @abc.abstractmethod
    def min_radius(self) -> float:
        """Smallest distance of the boundary from the centroid [m]."""

    def lamina_inertia(self, mass: float) -> float:
        """Moment of inertia [kg m^2] about the vertical axis through the centroid of a
        uniform lamina (or prism) of ``mass`` [kg] with this footprint."""
        return float(mass * self.polar_moment / self.area)


class SmoothShape(Shape):
    """A smooth, strictly convex shape parametrised by the polar angle of its contact
    point: it supplies :meth:`perimeter`, the rest follows in :meth:`ContactGeometry.of`."""

    @abc.abstractmethod
    def perimeter(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Returns ``(p, dp, ddp)``, each of shape ``theta.shape + (2,)``.

        ``p`` is the perimeter point at polar angle ``theta`` in B [m]; ``dp`` and ``ddp``
        its first and second derivatives with respect to ``theta`` [m/rad, m/rad^2].
        """

    def _contact(self, theta, robot_radius):
        """Contact geometry at the polar angle(s) ``theta`` of the contact point."""
        return ContactGeometry.of(self, theta, robot_radius)


@dataclass(frozen=True)
class Ellipse(SmoothShape):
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

    def _contact(self, theta, robot_radius):
        """Contact geometry at the polar angle(s) ``theta`` of the contact point: the
        compiled :func:`ellipse_frames`, the same numbers as the generic
        :meth:`ContactGeometry.of` (the tests hold them to 1e-12)."""
        f = ellipse_frames(np.ravel(theta), self.a, self.b, float(robot_radius))
        f = f.reshape((8, *theta.shape, 2))
        return ContactGeometry(theta, *f)

    def _nearest(self, theta, q, robot_radius, limit):
        """:func:`nearest_places` compiled (:func:`ellipse_nearest_kernel`, the same steps)."""
        if theta.ndim != 1:
            return super()._nearest(theta, q, robot_radius, limit)
        return ellipse_nearest_kernel(theta, q, self.a, self.b, float(robot_radius), limit)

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

    @property
    def polar_moment(self):
        return float(np.pi * self.a * self.b * (self.a**2 + self.b**2) / 4.0)

    def radial(self, phi):
        return self.radius(phi)[0]

    @property
    def max_radius(self):
        return max(self.a, self.b)

    @property
    def min_radius(self):
        return min(self.a, self.b)

    def rim(self, sectors: int) -> np.ndarray:
        """The mesh's rim: ``sectors`` x 2 points at the parameter angles ``2 pi j /
        sectors`` [m] (:mod:`drake_push.sim.mesh`)."""
        phi = 2.0 * np.pi * np.arange(sectors) / sectors
        return np.column_stack([self.a * np.cos(phi), self.b * np.sin(phi)])


@kernel
def ellipse_frames(theta, a, b, r):
    """:meth:`ContactGeometry.of` for the ellipse of semi-axes ``a``, ``b`` [m] at the
    polar angles ``theta`` (k,) [rad] and a robot of radius ``r`` [m], in one compiled
    pass (:mod:`drake_push.jit`): ``(8, k, 2)``, the fields ``p_BC, dp_BC, t, z, dt, dz,
    p_BR, dp_BR`` in that order (:meth:`Ellipse.radius`, :meth:`Ellipse.perimeter`)."""
    out = np.empty((8, theta.shape[0], 2))
    a2, b2, ab = a * a, b * b, a * b
    for i in range(theta.shape[0]):
        c, s = np.cos(theta[i]), np.sin(theta[i])
        d = b2 * c**2 + a2 * s**2
        dd = (a2 - b2) * np.sin(2 * theta[i])
        ddd = 2 * (a2 - b2) * np.cos(2 * theta[i])
        rho = ab / np.sqrt(d)
        drho = -0.5 * ab * d**-1.5 * dd
        ddrho = 0.75 * ab * d**-2.5 * dd**2 - 0.5 * ab * d**-1.5 * ddd
        px, py = rho * c, rho * s
        dpx, dpy = drho * c + rho * -s, drho * s + rho * c
        ddpx, ddpy = (ddrho - rho) * c + 2 * drho * -s, (ddrho - rho) * s + 2 * drho * c
        speed = np.sqrt(dpx * dpx + dpy * dpy)
        tx, ty = dpx / speed, dpy / speed
        along = tx * ddpx + ty * ddpy
        dtx, dty = (ddpx - tx * along) / speed, (ddpy - ty * along) / speed
        out[0, i, 0], out[0, i, 1] = px, py
        out[1, i, 0], out[1, i, 1] = dpx, dpy
        out[2, i, 0], out[2, i, 1] = tx, ty
        out[3, i, 0], out[3, i, 1] = -ty, tx  # z = J t
        out[4, i, 0], out[4, i, 1] = dtx, dty
        out[5, i, 0], out[5, i, 1] = -dty, dtx
        out[6, i, 0], out[6, i, 1] = px + r * ty, py - r * tx  # p_BC - r z
        out[7, i, 0], out[7, i, 1] = dpx + r * dty, dpy - r * dtx
    return out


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
    def of(shape: SmoothShape, theta: np.ndarray, robot_radius: float) -> ContactGeometry:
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

    @property
    def turn_rate(self) -> np.ndarray:
        """``d psi / d theta`` [rad/rad], ``psi`` the normal's direction: ``z . dt``."""
        return np.sum(self.z * self.dt, axis=-1)

    @property
    def curvature(self) -> np.ndarray:
        """Curvature of the object's boundary at the contact [1/m]: ``turn_rate /
        |dp_BC|``; ``inf`` at a sharp corner (the contact stands still as the frame turns),
        0 along a straight edge."""
        speed = np.linalg.norm(self.dp_BC, axis=-1)
        rate = self.turn_rate
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(speed > 0, rate / np.where(speed > 0, speed, 1.0), np.inf)

    @property
    def centre_curvature(self) -> np.ndarray:
        """Curvature of the robot centre's curve (the offset curve) [1/m]:
        ``turn_rate / |dp_BR|``, finite for every shape (at most ``1 / r``)."""
        return self.turn_rate / np.linalg.norm(self.dp_BR, axis=-1)


def nearest_places(shape: Shape, theta, q_B, robot_radius: float, limit: float) -> np.ndarray:
    """Contact angles (n,) [rad] of the points of the robot centres' curve (``p_BR``,
    the boundary offset by ``robot_radius``) nearest the points ``q_B`` (n, 2) (B) [m],
    each searched near its ``theta`` and at most ``limit`` [m] of arc length from it.

    Three Gauss-Newton steps on ``|p_BR(a) - q|^2``, each ``da = (q - p_BR) . dp_BR /
    |dp_BR|^2``: exact to far below a millimetre within a few centimetres of ``theta``
    on a smooth curve, and at a polygon's rounded corner (its offset curve is a circle
    of radius ``robot_radius`` there). The arc length is measured as ``|a - theta|``
    times ``|dp_BR|`` at ``theta``."""
    theta = np.asarray(theta, dtype=float)
    q = np.asarray(q_B, dtype=float)
    return shape._nearest(theta, q, robot_radius, limit)  # an ellipse's is compiled


def nearest_places_reference(shape: Shape, theta, q_B, robot_radius: float, limit: float):
    """:func:`nearest_places` through :meth:`Shape.contact` (any shape; the tests'
    reference for :func:`ellipse_nearest_kernel`)."""
    theta = np.asarray(theta, dtype=float)
    q = np.asarray(q_B, dtype=float)
    speed0 = np.linalg.norm(shape.contact(theta, robot_radius).dp_BR, axis=-1)
    reach = limit / np.maximum(speed0, 1e-9)
    a = theta.copy()
    for _ in range(3):
        g = shape.contact(a, robot_radius)
        dp = g.dp_BR
        step = np.sum((q - g.p_BR) * dp, axis=-1) / np.maximum(np.sum(dp * dp, axis=-1), 1e-12)
        a = np.clip(a + step, theta - reach, theta + reach)
    return a


@kernel
def ellipse_nearest_kernel(theta, q, a, b, r, limit):
    """:func:`nearest_places` on an :class:`Ellipse` of semi-axes ``a``, ``b`` [m], compiled:
    the same three Gauss-Newton steps on :func:`ellipse_frames` (the tests hold it to the
    generic path to 1e-12)."""
    n = theta.shape[0]
    f = ellipse_frames(theta, a, b, r)
    reach = np.empty(n)
    for i in range(n):
        reach[i] = limit / max(np.sqrt(f[7, i, 0] ** 2 + f[7, i, 1] ** 2), 1e-9)
    angles = theta.copy()
    for _ in range(3):
        f = ellipse_frames(angles, a, b, r)
        for i in range(n):
            dx, dy = f[7, i, 0], f[7, i, 1]
            step = ((q[i, 0] - f[6, i, 0]) * dx + (q[i, 1] - f[6, i, 1]) * dy) / max(
                dx * dx + dy * dy, 1e-12
            )
            angles[i] = min(max(angles[i] + step, theta[i] - reach[i]), theta[i] + reach[i])
    return angles
