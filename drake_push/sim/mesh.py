"""Triangle-mesh OBJ of the pushed object, a prism over its footprint (SPEC section 6).

Drake has no elliptic-cylinder primitive (nor a rounded-polygon one). The object is
therefore a rigid hydroelastic ``Mesh`` read from an OBJ file generated here. On a
compliant floor, Drake's discrete hydroelastic model places one force point (the face
centroid) per contact-surface face, so the bottom face must be triangulated finely and
evenly for the resulting pressure patch to reproduce the uniform-pressure limit surface:
the bottom face is a centre vertex plus ``rings`` concentric, uniformly scaled copies of
the rim ellipse, each sampled at ``sectors`` polar angles, joined into triangles. The
top face is a plain fan. A polygon's prism is built the same way over its outline (every
corner on the rim, the rest spread by length:
:meth:`~drake_push.model.polygon.Polygon.rim`); :func:`object_mesh_path` serves either.

Geometry, in the body frame B (origin at the centre of mass, x along the semi-axis
``a``, z up): ``x^2/a^2 + y^2/b^2 <= 1``, ``-height/2 <= z <= +height/2``. Lengths in m.
The mesh is closed and consistently wound with outward normals (counter-clockwise seen
from outside), as Drake expects.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

CACHE_DIR_NAME = "drake_push_meshes"


def elliptic_prism_mesh(
    a: float, b: float, height: float, rings: int, sectors: int = 48
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V x 3, in B [m]) and triangles (F x 3, 0-based, outward winding) of the
    elliptic prism: :func:`prism_mesh` of the rim ``(a cos phi_j, b sin phi_j)``,
    ``phi_j = 2 pi j / sectors``."""
    if not (a > 0 and b > 0 and height > 0):
        raise ValueError(f"a, b and height must be > 0 m, got {a}, {b}, {height}")
    if int(sectors) != sectors or sectors < 3:
        raise ValueError(f"sectors must be an integer >= 3, got {sectors}")
    phi = 2.0 * np.pi * np.arange(int(sectors)) / int(sectors)
    rim = np.column_stack([a * np.cos(phi), b * np.sin(phi)])
    return prism_mesh(rim, height, rings)


def prism_mesh(rim: np.ndarray, height: float, rings: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V x 3, in B [m]) and triangles (F x 3, 0-based, outward winding) of the
    prism over the convex outline ``rim`` (S x 2 points in B, counter-clockwise, star-shaped
    about B's origin) [m].

    Layout: bottom centre, then the bottom rings k = 1..rings (ring k the rim scaled by
    k / rings about the origin, S vertices each), then the top centre and the top rim. The
    bottom face has ``S (2 rings - 1)`` triangles, the side ``2 S`` and the top ``S``.
    """
    rim = np.asarray(rim, dtype=float)
    if not height > 0:
        raise ValueError(f"height must be > 0 m, got {height}")
    if int(rings) != rings or rings < 1:
        raise ValueError(f"rings must be an integer >= 1, got {rings}")
    if rim.ndim != 2 or rim.shape[1] != 2 or len(rim) < 3:
        raise ValueError(f"the rim must be at least 3 [x, y] points, got shape {rim.shape}")
    rings, sectors = int(rings), len(rim)
    z0, z1 = -0.5 * height, 0.5 * height

    vertices = [[0.0, 0.0, z0]]
    for k in range(1, rings + 1):
        ring = rim * (k / rings)
        vertices.extend([x, y, z0] for x, y in ring)
    top_centre = len(vertices)
    vertices.append([0.0, 0.0, z1])
    vertices.extend([x, y, z1] for x, y in rim)
    vertices = np.asarray(vertices, dtype=float)

    def bottom(k: int, j: int) -> int:  # vertex j of bottom ring k (1-based ring)
        return 1 + (k - 1) * sectors + j % sectors

    def top(j: int) -> int:
        return top_centre + 1 + j % sectors

    faces = []
    # Bottom face, normal -z: clockwise seen from above.
    for j in range(sectors):
        faces.append([0, bottom(1, j + 1), bottom(1, j)])
    for k in range(1, rings):
        for j in range(sectors):
            i0, i1 = bottom(k, j), bottom(k, j + 1)
            o0, o1 = bottom(k + 1, j), bottom(k + 1, j + 1)
            faces.append([i0, o1, o0])
            faces.append([i0, i1, o1])
    # Side, outward normals.
    for j in range(sectors):
        b0, b1 = bottom(rings, j), bottom(rings, j + 1)
        t0, t1 = top(j), top(j + 1)
        faces.append([b0, b1, t1])
        faces.append([b0, t1, t0])
    # Top face, normal +z: counter-clockwise seen from above.
    for j in range(sectors):
        faces.append([top_centre, top(j), top(j + 1)])
    return vertices, np.asarray(faces, dtype=int)


def _write_obj(path: Path, vertices, faces, header: list[str]) -> Path:
    lines = [f"# {line}" for line in header]
    lines += [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices]
    lines += [f"f {i + 1} {j + 1} {k + 1}" for i, j, k in faces]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Write then rename, so that concurrent processes never read a partial file.
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.stem, suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return path


def object_mesh_path(shape, height: float, rings: int, sectors: int = 48) -> Path:
    """Path of a cached OBJ of the prism over ``shape``'s footprint (any
    :class:`~drake_push.model.shapes.Shape` with a ``rim(sectors)``: an ellipse's
    :func:`elliptic_prism_mesh`, a polygon's outline with every corner), ``height`` [m],
    ``rings`` deep; generated on first use, keyed by the rim's exact coordinates."""
    rim = np.asarray(shape.rim(int(sectors)), dtype=float)
    key = hashlib.sha1(rim.tobytes() + repr((height, int(rings))).encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / CACHE_DIR_NAME / f"prism_{key}.obj"
    if not path.is_file():
        vertices, faces = prism_mesh(rim, height, rings)
        _write_obj(path, vertices, faces, [f"prism over {shape!r}", f"height={height!r}"])
    return path


def footprint_cells(shape, rings: int, sectors: int) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (N x 2, in B [m]) and areas (N, [m^2]) of a partition of ``shape``'s
    footprint: the ellipse's exact polar partition (:func:`bottom_face_cells`), or for a
    polygon the cells of the bottom face of :func:`prism_mesh` (``rings`` scaled copies of
    the ``sectors``-point rim, joined into quadrilaterals and the centre's triangles)."""
    from drake_push.model.shapes import Ellipse

    if isinstance(shape, Ellipse):
        return bottom_face_cells(shape.a, shape.b, rings, sectors)
    rim = np.asarray(shape.rim(int(sectors)), dtype=float)
    nxt = np.roll(rim, -1, axis=0)
    centroids, areas = [], []
    for k in range(1, int(rings) + 1):
        inner, outer = (k - 1) / rings, k / rings
        quads = np.stack([inner * rim, outer * rim, outer * nxt, inner * nxt], axis=1)
        a, b = quads, np.roll(quads, -1, axis=1)
        cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
        area = 0.5 * cross.sum(axis=1)
        centroid = np.sum(cross[..., None] * (a + b), axis=1) / (6.0 * area[:, None])
        centroids.append(centroid)
        areas.append(area)
    return np.concatenate(centroids), np.concatenate(areas)


def write_elliptic_prism_obj(
    path: str | os.PathLike, a: float, b: float, height: float, rings: int, sectors: int = 48
) -> Path:
    """Writes the elliptic prism of :func:`elliptic_prism_mesh` as an OBJ file.

    ``a`` and ``b`` are the semi-axes along B-x and B-y [m], ``height`` the prism height [m]
    (z from -height/2 to +height/2 about the centre of mass), ``rings`` and ``sectors``
    the bottom-face resolution. Returns the path written.
    """
    vertices, faces = elliptic_prism_mesh(a, b, height, rings, sectors)
    header = [
        f"elliptic prism a={a!r} b={b!r} height={height!r} rings={rings} sectors={sectors}",
        "body frame at the centre of mass, metres",
    ]
    return _write_obj(Path(path), vertices, faces, header)


def elliptic_prism_mesh_path(
    a: float, b: float, height: float, rings: int, sectors: int = 48
) -> Path:
    """Path of a cached OBJ of the elliptic prism, generated on first use.

    The cache lives in ``<tempfile.gettempdir()>/drake_push_meshes/`` and is keyed by the
    exact parameter values (so different shapes never share a file).
    """
    name = f"elliptic_prism_a{a!r}_b{b!r}_h{height!r}_r{int(rings)}_s{int(sectors)}.obj"
    path = Path(tempfile.gettempdir()) / CACHE_DIR_NAME / name
    if not path.is_file():
        write_elliptic_prism_obj(path, a, b, height, rings, sectors)
    return path


def bottom_face_cells(
    a: float, b: float, rings: int, sectors: int
) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (N x 2, in B [m]) and areas (N, [m^2]) of a polar partition of the ellipse.

    The ellipse ``x^2/a^2 + y^2/b^2 <= 1`` is cut into ``rings`` annuli (ring k between the
    ellipses scaled by ``(k-1)/rings`` and ``k/rings``) times ``sectors`` equal angular
    sectors of the parameter angle. Cells are exact (curved) ellipse pieces: their areas
    sum to ``pi a b`` and their centroids are the images, under ``(s, phi) -> (a s cos phi,
    b s sin phi)``, of the annular-sector centroids of the unit disc (a linear map
    preserves centroids). Used to place area-weighted point contacts under the object.
    """
    if int(rings) != rings or rings < 1 or int(sectors) != sectors or sectors < 1:
        raise ValueError(f"rings and sectors must be integers >= 1, got {rings}, {sectors}")
    rings, sectors = int(rings), int(sectors)
    s0 = np.arange(rings) / rings
    s1 = (np.arange(rings) + 1) / rings
    dphi = 2.0 * np.pi / sectors
    phi = (np.arange(sectors) + 0.5) * dphi
    # Unit-disc annular sector: area dphi (s1^2 - s0^2) / 2, centroid radius below.
    area = 0.5 * dphi * (s1**2 - s0**2) * a * b
    radius = (2.0 / 3.0) * (s1**3 - s0**3) / (s1**2 - s0**2) * np.sin(dphi / 2) / (dphi / 2)
    ss, pp = np.meshgrid(radius, phi, indexing="ij")
    centroids = np.column_stack([(a * ss * np.cos(pp)).ravel(), (b * ss * np.sin(pp)).ravel()])
    areas = np.repeat(area, sectors)
    return centroids, areas
