"""Convex polygons (rectangles included), with sharp or rounded corners.

Geometry, in the body frame B (lengths in m, angles in rad):

- The footprint is given by its vertices ``v_0 .. v_{E-1}``, convex and counter-clockwise,
  and a corner radius ``rc >= 0``. With ``rc > 0`` the footprint is the polygon shrunk
  by ``rc`` (the *core* ``P'``, vertices ``q_i``) grown again by a disc of radius ``rc``:
  its sides lie on the given sides and its corners are arcs of radius ``rc`` inside the
  given outline. ``rc = 0`` is the sharp polygon (``P' = P``).
- B's origin is the footprint's area centroid: the given vertices are re-centred on it,
  and :attr:`Polygon.shift` is the centroid in the frame the vertices were given in.
- A disc robot of radius ``r`` touching the object has its centre on the offset curve
  ``P' + disc(rho)``, ``rho = rc + r``: for each core edge ``i`` (``q_i -> q_{i+1}``,
  outward unit normal ``n_i``, support ``h_i = n_i . q_i``) a straight piece on the line
  ``n_i . x = h_i + rho``, and at each core vertex an arc of radius ``rho`` about ``q_i``
  from normal ``n_{i-1}`` to ``n_i``. The curve is convex, C1 and contains the centroid.

**Contact angle** ``theta``: the polar angle of the robot centre ``p_BR`` about the
centroid (module :mod:`drake_push.model.shapes`). Per angle the piece hit by the ray
``s u``, ``u = [cos theta, sin theta]``, is found from the pieces' end angles; then in
closed form:

- edge ``i``: ``s = (h_i + rho) / (n_i . u)``, ``ds/dtheta = -s (n_i . u') / (n_i . u)``,
  the normal constant;
- arc ``i``: ``s = u . q_i + sqrt((u . q_i)^2 - |q_i|^2 + rho^2)`` (the far root),
  ``n = (s u - q_i) / rho``, ``ds/dtheta = -s (n . u') / (n . u)``, and the normal turns
  at ``dpsi/dtheta = t . dp_BR / rho``.

with ``u' = [-sin theta, cos theta]``, ``dp_BR = s' u + s u'``, ``t = J n`` (``J`` the
+90 degree rotation), ``dn = psi' t``, ``p_BC = p_BR - r n``, ``dp_BC = dp_BR - r dn``
(on a corner's arc ``q_i + rc n`` and ``rc dn``: exactly the vertex, standing still,
when the corner is sharp).
"""

from __future__ import annotations

import numpy as np

from drake_push.model.shapes import ContactGeometry, Shape

_J = np.array([[0.0, -1.0], [1.0, 0.0]])
_TOL = 1e-9  # relative tolerance of the degeneracy checks [-]


class ShapeError(ValueError):
    """A bad outline; ``field`` names the offending parameter (``vertices``, ``size``,
    ``corner_radius``) and the message its allowed range."""

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _check_vertices(v: np.ndarray) -> None:
    """Raises :class:`ShapeError` unless ``v`` is a convex, counter-clockwise, simple,
    non-degenerate polygon (no repeated or collinear vertices)."""
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3:
        raise ShapeError("vertices", f"must be at least 3 [x, y] points in m, got {v.tolist()}")
    if not np.all(np.isfinite(v)):
        raise ShapeError("vertices", f"must be finite [x, y] points in m, got {v.tolist()}")
    edges = np.roll(v, -1, axis=0) - v
    length = np.linalg.norm(edges, axis=1)
    scale = float(np.max(np.linalg.norm(v - v.mean(axis=0), axis=1)))
    if scale <= 0 or np.any(length <= _TOL * scale):
        i = int(np.argmin(length))
        raise ShapeError("vertices", f"vertices {i} and {(i + 1) % len(v)} coincide (degenerate)")
    area = 0.5 * float(np.sum(_cross(v, np.roll(v, -1, axis=0))))
    if abs(area) <= _TOL * scale**2:
        raise ShapeError("vertices", "must enclose a positive area (degenerate outline)")
    if area < 0:
        raise ShapeError("vertices", "must be counter-clockwise (these are clockwise)")
    turn = _cross(edges, np.roll(edges, -1, axis=0)) / (length * np.roll(length, -1))
    if np.any(turn <= _TOL):
        i = int(np.argmin(turn)) + 1
        kind = "collinear with its neighbours" if turn.min() > -_TOL else "a reflex corner"
        raise ShapeError("vertices", f"must be strictly convex: vertex {i % len(v)} is {kind}")
    exterior = np.arctan2(
        turn, np.sum(edges * np.roll(edges, -1, axis=0), axis=1) / (length * np.roll(length, -1))
    )
    if abs(float(np.sum(exterior)) - 2 * np.pi) > 1e-6:
        raise ShapeError("vertices", "must be a simple polygon (this outline intersects itself)")


def max_corner_radius(vertices) -> float:
    """The largest corner radius [m] whose core keeps every side: ``min_i L_i /
    (tan(beta_i / 2) + tan(beta_{i+1} / 2))``, ``beta_i`` the exterior angle at vertex i
    (the core's side i has length ``L_i - rc (tan(beta_i/2) + tan(beta_{i+1}/2))``)."""
    v = np.asarray(vertices, dtype=float)
    edges = np.roll(v, -1, axis=0) - v
    length = np.linalg.norm(edges, axis=1)
    d = edges / length[:, None]
    prev = np.roll(d, 1, axis=0)
    beta = np.arctan2(_cross(prev, d), np.sum(prev * d, axis=1))  # exterior angle at vertex i
    half = np.tan(0.5 * beta)
    return float(np.min(length / (half + np.roll(half, -1))))


def _core(v: np.ndarray, rc: float) -> np.ndarray:
    """Vertices of the polygon shrunk by ``rc``: each vertex moves inward along its
    bisector by ``rc (n_{i-1} + n_i) / (1 + n_{i-1} . n_i)``."""
    if rc == 0:
        return v.copy()
    n = _outward_normals(v)
    n_prev = np.roll(n, 1, axis=0)
    bis = (n_prev + n) / (1.0 + np.sum(n_prev * n, axis=1))[:, None]
    return v - rc * bis


def _outward_normals(q: np.ndarray) -> np.ndarray:
    """Unit outward normals of the counter-clockwise polygon ``q``'s edges ``q_i -> q_{i+1}``
    (the edge direction turned by -90 degrees)."""
    edges = np.roll(q, -1, axis=0) - q
    d = edges / np.linalg.norm(edges, axis=1)[:, None]
    return np.column_stack([d[:, 1], -d[:, 0]])


def _polygon_moments(q: np.ndarray) -> tuple[float, np.ndarray, float]:
    """Area [m^2], first moment ``int x dA`` [m^3] and ``int |x|^2 dA`` [m^4] (about the
    origin) of the counter-clockwise polygon ``q``, by the shoelace formulas."""
    a, b = q, np.roll(q, -1, axis=0)
    c = _cross(a, b)
    area = 0.5 * float(np.sum(c))
    first = np.sum(c[:, None] * (a + b), axis=0) / 6.0
    second = float(
        np.sum(
            c
            * (
                a[:, 0] ** 2
                + a[:, 0] * b[:, 0]
                + b[:, 0] ** 2
                + a[:, 1] ** 2
                + a[:, 1] * b[:, 1]
                + b[:, 1] ** 2
            )
        )
        / 12.0
    )
    return area, first, second


def _footprint_moments(q: np.ndarray, rc: float) -> tuple[float, np.ndarray, float]:
    """Area, first moment and ``int |x|^2 dA`` (about the origin) of the core ``q`` grown
    by ``rc``, exactly: the core, one rectangle per side (width ``rc``) and one circular
    sector per corner (radius ``rc``, the corner's exterior angle)."""
    area, first, second = _polygon_moments(q)
    if rc == 0:
        return area, first, second
    n = _outward_normals(q)
    q1 = np.roll(q, -1, axis=0)
    for i in range(len(q)):
        rect = np.array([q[i], q[i] + rc * n[i], q1[i] + rc * n[i], q1[i]])  # CCW
        a_i, f_i, s_i = _polygon_moments(rect)
        area, first, second = area + a_i, first + f_i, second + s_i
    n_prev = np.roll(n, 1, axis=0)
    for i in range(len(q)):
        start = np.arctan2(n_prev[i, 1], n_prev[i, 0])
        span = float(np.mod(np.arctan2(n[i, 1], n[i, 0]) - start, 2 * np.pi))
        a_i = 0.5 * span * rc**2
        mid = start + 0.5 * span
        # sector centroid at 2 rc sin(span/2) / (3 span/2) from its apex, on the bisector
        d = 4.0 * rc * np.sin(0.5 * span) / (3.0 * span)
        centroid = q[i] + d * np.array([np.cos(mid), np.sin(mid)])
        # int |x - q|^2 dA = span rc^4 / 4 about the apex; parallel axes via the centroid
        about_apex = 0.25 * span * rc**4
        about_centroid = about_apex - a_i * d**2
        area += a_i
        first = first + a_i * centroid
        second += about_centroid + a_i * float(centroid @ centroid)
    return area, first, second


class Polygon(Shape):
    """A convex polygon with corners rounded by ``corner_radius`` (module docstring).

    Args:
        vertices: E x 2 corners [m], convex, counter-clockwise, in any frame; re-centred
            on the footprint's centroid (:attr:`vertices` are in B, :attr:`shift` is the
            centroid in the given frame).
        corner_radius: ``rc`` [m], in ``[0, max_corner_radius(vertices))``.

    Raises:
        ShapeError: naming ``vertices`` or ``corner_radius`` and the allowed range.
    """

    def __init__(self, vertices, corner_radius: float = 0.0):
        v = np.asarray(vertices, dtype=float)
        _check_vertices(v)
        rc = float(corner_radius)
        limit = max_corner_radius(v)
        if not (np.isfinite(rc) and rc >= 0 and rc < limit * (1 - 1e-6)):
            raise ShapeError(
                "corner_radius", f"must be in [0, {limit:.6g}) m for these vertices, got {rc}"
            )
        area, first, _ = _footprint_moments(_core(v, rc), rc)
        self.shift = first / area  # the footprint's centroid in the given frame [m]
        self.vertices = v - self.shift  # in B [m]
        self.corner_radius = rc
        self.core = _core(self.vertices, rc)  # P' in B [m]
        self._normals = _outward_normals(self.core)  # n_i of core edge i
        self._support = np.sum(self._normals * self.core, axis=1)  # h_i [m]
        self._area, _, self._second = _footprint_moments(self.core, rc)
        self._pieces_memo: dict[float, tuple[np.ndarray, float]] = {}

    def __repr__(self) -> str:
        return f"Polygon(vertices={self.vertices.tolist()}, corner_radius={self.corner_radius})"

    # --- pieces of the offset curve ------------------------------------------------------

    def _pieces(self, rho: float) -> tuple[np.ndarray, float]:
        """Start angles of the 2E pieces of the offset curve of radius ``rho`` (arc 0,
        edge 0, arc 1, ...), unwrapped increasing from the first, and that first angle."""
        if rho not in self._pieces_memo:
            q, n = self.core, self._normals
            n_prev = np.roll(n, 1, axis=0)
            starts = np.empty((2 * len(q), 2))
            starts[0::2] = q + rho * n_prev  # arc i starts at normal n_{i-1}
            starts[1::2] = q + rho * n  # edge i starts at normal n_i
            angles = np.unwrap(np.arctan2(starts[:, 1], starts[:, 0]))
            if angles[-1] < angles[0]:  # unwrap keeps the direction: CCW must increase
                raise AssertionError("offset curve angles must increase counter-clockwise")
            self._pieces_memo[rho] = (angles - angles[0], float(angles[0]))
        return self._pieces_memo[rho]

    def _hit(self, theta: np.ndarray, rho: float):
        """The ray at ``theta`` against the offset curve of radius ``rho``: returns
        ``(s, s', n, psi', piece)`` (distance [m], its derivative [m/rad], outward
        normal, the normal's turn rate [rad/rad], the piece hit: ``2 i`` corner i's arc,
        ``2 i + 1`` edge i), each flattened."""
        rel, first = self._pieces(rho)
        th = np.ravel(theta)
        piece = np.searchsorted(rel, np.mod(th - first, 2 * np.pi), side="right") - 1
        piece = np.clip(piece, 0, len(rel) - 1)
        index, is_arc = piece // 2, piece % 2 == 0
        u = np.column_stack([np.cos(th), np.sin(th)])
        du = np.column_stack([-np.sin(th), np.cos(th)])
        # edges
        n = self._normals[index].copy()
        nu = np.sum(n * u, axis=1)
        s = (self._support[index] + rho) / np.where(is_arc, 1.0, nu)
        # arcs (the far root of |s u - q| = rho); with rho = 0 an arc is the corner itself
        if np.any(is_arc):
            q = self.core[index[is_arc]]
            uq = np.sum(u[is_arc] * q, axis=1)
            disc = np.maximum(uq**2 - np.sum(q * q, axis=1) + rho**2, 0.0)
            s_arc = uq + np.sqrt(disc)
            s[is_arc] = s_arc
            if rho > 0:
                n[is_arc] = (s_arc[:, None] * u[is_arc] - q) / rho
            nu = np.sum(n * u, axis=1)
        ds = -s * np.sum(n * du, axis=1) / nu
        dp = ds[:, None] * u + s[:, None] * du
        t = n @ _J.T
        rate = np.where(is_arc, np.sum(t * dp, axis=1) / max(rho, 1e-300), 0.0)
        return s, ds, n, rate, piece

    # --- the Shape interface -------------------------------------------------------------

    def _contact(self, theta, robot_radius):
        """Contact geometry at the polar angle(s) ``theta`` of the robot centre [rad]
        (module docstring); needs ``robot_radius + corner_radius > 0`` [m]."""
        r = float(robot_radius)
        rho = r + self.corner_radius
        if not rho > 0:
            raise ValueError(
                "a sharp polygon's contact angle needs robot_radius > 0 (the robot centre's "
                f"polar angle), got {robot_radius}"
            )
        theta = np.asarray(theta, dtype=float)
        s, ds, n, rate, piece = self._hit(theta, rho)
        corner = np.where(piece % 2 == 0, piece // 2, -1)
        th = np.ravel(theta)
        u = np.column_stack([np.cos(th), np.sin(th)])
        du = np.column_stack([-np.sin(th), np.cos(th)])
        p_BR = s[:, None] * u
        dp_BR = ds[:, None] * u + s[:, None] * du
        t = n @ _J.T
        dn = rate[:, None] * t
        dt = dn @ _J.T
        # on a corner's arc the contact is q + rc n exactly (the vertex itself when sharp)
        on_arc = corner[:, None] >= 0
        rc = self.corner_radius
        p_BC = np.where(on_arc, self.core[np.maximum(corner, 0)] + rc * n, p_BR - r * n)
        dp_BC = np.where(on_arc, rc * dn, dp_BR)
        shape2 = (*theta.shape, 2)
        return ContactGeometry(
            theta=theta,
            p_BC=p_BC.reshape(shape2),
            dp_BC=dp_BC.reshape(shape2),
            t=t.reshape(shape2),
            z=(-n).reshape(shape2),
            dt=dt.reshape(shape2),
            dz=(-dn).reshape(shape2),
            p_BR=p_BR.reshape(shape2),
            dp_BR=dp_BR.reshape(shape2),
        )

    def corner_distance(self, theta, robot_radius: float) -> tuple[np.ndarray, np.ndarray]:
        """Signed distance [m] of the robot centre at ``theta`` from the nearest corner,
        along the robots' offset curve, and its theta-derivative [m/rad]: on a side, the
        distance to the nearer end of its straight piece (positive); on a corner's arc,
        minus the arc length to the nearer end (a robot there touches the corner).

        Contacts at a corner are fragile: its normal follows the robot's place (sharp: the
        vertex pushes the robot round it), so the optimiser keeps every contact on a side
        at least ``optimizer.corner_margin`` from its ends
        (:class:`~drake_push.planning.contact_optimizer.ContactOptimizer`)."""
        rho = float(robot_radius) + self.corner_radius
        theta = np.asarray(theta, dtype=float)
        s, ds, n, rate, piece = self._hit(theta, rho)
        th = np.ravel(theta)
        u = np.column_stack([np.cos(th), np.sin(th)])
        du = np.column_stack([-np.sin(th), np.cos(th)])
        p, dp = s[:, None] * u, ds[:, None] * u + s[:, None] * du
        i = piece // 2
        on_arc = piece % 2 == 0
        # sides: the straight piece from q_i + rho n_i to q_{i+1} + rho n_i
        q, q1 = self.core[i], np.roll(self.core, -1, axis=0)[i]
        side = q1 - q
        length = np.linalg.norm(side, axis=1)
        d = side / length[:, None]
        along = np.sum((p - q - rho * self._normals[i]) * d, axis=1)
        d_along = np.sum(dp * d, axis=1)
        first = along <= 0.5 * length
        side_dist = np.where(first, along, length - along)
        side_rate = np.where(first, d_along, -d_along)
        # corner arcs, from the normal of side i-1 to that of side i
        n_prev = np.roll(self._normals, 1, axis=0)[i]
        start = np.arctan2(n_prev[:, 1], n_prev[:, 0])
        span = np.mod(np.arctan2(self._normals[i, 1], self._normals[i, 0]) - start, 2 * np.pi)
        angle = np.mod(np.arctan2(n[:, 1], n[:, 0]) - start, 2 * np.pi)
        angle = np.where(angle > span + 0.5 * (2 * np.pi - span), angle - 2 * np.pi, angle)
        near_start = angle <= 0.5 * span
        arc_dist = -rho * np.where(near_start, angle, span - angle)
        arc_rate = -rho * np.where(near_start, rate, -rate)
        value = np.where(on_arc, arc_dist, side_dist).reshape(theta.shape)
        return value, np.where(on_arc, arc_rate, side_rate).reshape(theta.shape)

    def radial(self, phi) -> np.ndarray:
        phi = np.asarray(phi, dtype=float)
        return self._hit(phi, self.corner_radius)[0].reshape(phi.shape)

    def radial_breakpoints(self) -> np.ndarray:
        rel, first = self._pieces(self.corner_radius)
        return np.mod(rel + first, 2 * np.pi)

    def outline(self, num_points: int) -> np.ndarray:
        """Boundary points, counter-clockwise from the start of corner 0's arc: every piece
        start (each corner, and each arc's ends when rounded) plus points spread by
        length; ``max(num_points, pieces)`` in all [m]."""
        q, n, rc = self.core, self._normals, self.corner_radius
        n_prev = np.roll(n, 1, axis=0)
        q1 = np.roll(q, -1, axis=0)
        start = np.arctan2(n_prev[:, 1], n_prev[:, 0])
        span = np.mod(np.arctan2(n[:, 1], n[:, 0]) - start, 2 * np.pi)
        arc_len = rc * span
        edge_len = np.linalg.norm(q1 - q, axis=1)
        lengths = np.column_stack([arc_len, edge_len]).ravel()
        real = lengths > 0
        count = np.where(real, 1, 0)
        extra = max(int(num_points) - int(count.sum()), 0)
        if extra:
            share = extra * lengths / lengths.sum()
            add = np.floor(share).astype(int)
            rest = extra - int(add.sum())
            add[np.argsort(share - add)[::-1][:rest]] += 1
            count = count + np.where(real, add, 0)
        points = []
        for i in range(len(q)):
            k_arc, k_edge = count[2 * i], count[2 * i + 1]
            if k_arc:
                a = start[i] + span[i] * np.arange(k_arc) / k_arc
                points.append(q[i] + rc * np.column_stack([np.cos(a), np.sin(a)]))
            f = np.arange(k_edge)[:, None] / k_edge
            points.append(q[i] + rc * n[i] + f * (q1[i] - q[i]))
        return np.concatenate(points)

    def rim(self, sectors: int) -> np.ndarray:
        """The mesh's rim (:mod:`drake_push.sim.mesh`): :meth:`outline` ``(sectors)``."""
        return self.outline(sectors)

    @property
    def area(self) -> float:
        return float(self._area)

    @property
    def polar_moment(self) -> float:
        return float(self._second)

    @property
    def max_radius(self) -> float:
        return float(np.max(np.linalg.norm(self.core, axis=1)) + self.corner_radius)

    @property
    def min_radius(self) -> float:
        return float(np.min(self._support) + self.corner_radius)


def rectangle(length: float, width: float, corner_radius: float = 0.0) -> Polygon:
    """A ``length`` x ``width`` rectangle [m] along B-x and B-y, centred on B."""
    for value in (length, width):
        if not (np.isfinite(value) and value > 0):
            raise ShapeError("size", f"must be [length, width] > 0 m, got {[length, width]}")
    hl, hw = 0.5 * length, 0.5 * width
    vertices = [[hl, -hw], [hl, hw], [-hl, hw], [-hl, -hw]]
    limit = 0.5 * min(length, width)
    rc = float(corner_radius)
    if not (np.isfinite(rc) and 0 <= rc < limit * (1 - 1e-6)):
        raise ShapeError(
            "corner_radius", f"must be in [0, {limit:g}) m (half the smaller side), got {rc}"
        )
    return Polygon(vertices, rc)
