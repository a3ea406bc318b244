"""Robot-robot clearance around the object (SPEC section 4, paper eq. 8).

Robots are numbered in decreasing contact angle (clockwise); robot i and i+1 are
adjacent, and so are robot n and robot 1 (n > 2).
"""

from __future__ import annotations

import numpy as np

from drake_push.model.shapes import Shape


def adjacent_pairs(n: int) -> list[tuple[int, int]]:
    """Index pairs of adjacent robots, including the wrap-around pair when n > 2."""
    if n < 2:
        return []
    pairs = [(i, i + 1) for i in range(n - 1)]
    if n > 2:
        pairs.append((n - 1, 0))
    return pairs


def angular_gaps(theta: np.ndarray) -> np.ndarray:
    """Cyclic gaps ``theta_i - theta_{i+1}`` and ``theta_n + 2 pi - theta_1`` (eq. 8)."""
    theta = np.asarray(theta, dtype=float)
    return np.append(theta[:-1] - theta[1:], theta[-1] + 2 * np.pi - theta[0])


def gap_matrix(n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(D, Thetabar)`` with ``D Theta + Thetabar = angular_gaps(Theta)``."""
    D = np.zeros((n, n))
    for i in range(n - 1):
        D[i, i], D[i, i + 1] = 1.0, -1.0
    D[n - 1, n - 1] += 1.0
    D[n - 1, 0] -= 1.0
    thetabar = np.zeros(n)
    thetabar[n - 1] = 2 * np.pi
    return D, thetabar


def robot_centres(shape: Shape, theta, radius: float) -> np.ndarray:
    """Centres (in B) of robots touching the object at ``theta`` [m]."""
    return shape.contact(theta, radius).p_BR


def pairwise_clearances(shape: Shape, theta, radius: float) -> np.ndarray:
    """``|c_i - c_j| - 2 r`` for every pair i < j (flattened upper triangle) [m]."""
    c = robot_centres(shape, theta, radius)
    i, j = np.triu_indices(len(c), k=1)
    return np.linalg.norm(c[i] - c[j], axis=1) - 2 * radius


def min_robot_clearance(shape: Shape, theta, radius: float) -> float:
    """Smallest robot-robot clearance over all pairs [m] (inf for one robot)."""
    d = pairwise_clearances(shape, theta, radius)
    return float(d.min()) if d.size else float("inf")


def adjacent_distances_and_jacobian(shape: Shape, theta, radius: float):
    """Centre distances of adjacent pairs and their Jacobian w.r.t. Theta."""
    theta = np.asarray(theta, dtype=float)
    geo = shape.contact(theta, radius)
    pairs = adjacent_pairs(len(theta))
    d = np.empty(len(pairs))
    J = np.zeros((len(pairs), len(theta)))
    for row, (i, j) in enumerate(pairs):
        diff = geo.p_BR[i] - geo.p_BR[j]
        d[row] = np.linalg.norm(diff)
        u = diff / max(d[row], 1e-12)  # coincident centres: any unit direction will do
        J[row, i] += u @ geo.dp_BR[i]
        J[row, j] -= u @ geo.dp_BR[j]
    return d, J


def safe_angular_gap(shape: Shape, radius: float, margin: float = 0.0, samples: int = 720) -> float:
    """Smallest ``eps`` for which every pair of robots ``eps`` apart anywhere on the
    perimeter is at least ``2 r + margin`` apart (centre to centre) [rad].

    This is the conservative angular constraint the paper's eq. 8 implies on a shape
    whose perimeter speed varies: it is set by the flattest part of the perimeter.
    """
    need = 2 * radius + margin
    theta = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    c0 = robot_centres(shape, theta, radius)
    lo = np.zeros(samples)
    hi = np.full(samples, np.pi)
    c_pi = robot_centres(shape, theta - np.pi, radius)
    if np.any(np.linalg.norm(c0 - c_pi, axis=1) < need):
        return float("inf")  # two robots cannot even sit on opposite sides
    for _ in range(50):  # bisection on the gap, per starting angle
        mid = 0.5 * (lo + hi)
        ok = np.linalg.norm(c0 - robot_centres(shape, theta - mid, radius), axis=1) >= need
        hi = np.where(ok, mid, hi)
        lo = np.where(ok, lo, mid)
    return float(hi.max())


def centre_curve_perimeter(shape: Shape, radius: float, samples: int = 2000) -> float:
    """Length of the closed curve traced by a touching robot's centre [m]."""
    theta = np.linspace(0.0, 2 * np.pi, samples + 1)
    c = robot_centres(shape, theta, radius)
    return float(np.sum(np.linalg.norm(np.diff(c, axis=0), axis=1)))


def robots_that_fit(shape: Shape, radius: float, spacing: float, samples: int = 360) -> int:
    """How many robots of ``radius`` fit round ``shape`` with every two adjacent centres
    at least ``spacing`` apart (``2 r + margin``) [-]: from each of 64 starts on the
    robots' centre curve (``samples`` points), the greedy walk that puts each next robot
    at the first point ``spacing`` (straight, not along the curve) from the last, and
    counts the last one only if it is ``spacing`` from the first; the most over the
    starts. On a convex curve the distance from a point grows along the curve up to the
    farthest point, so the walk is as tight as the sampling; the spacing is lowered by the
    longest step between samples, so the count errs towards more robots (a refusal is
    never a sampling artefact): on circles of radius up to 0.3 m it finds the closed
    form ``floor(pi / asin(spacing / 2R))`` or one more (tests). The
    arc-length count (perimeter / spacing) over-counts where the curve is tight: three 5 cm
    robots round a 1 mm object have 0.32 m of arc for 0.31 m of spacing but 0.088 m
    chords."""
    theta = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    c = robot_centres(shape, theta, radius)
    spacing = spacing - np.max(np.linalg.norm(c - np.roll(c, 1, axis=0), axis=1))
    ahead = (np.arange(samples)[:, None] + np.arange(1, samples)[None, :]) % samples
    far = np.linalg.norm(c[ahead] - c[:, None, :], axis=2) >= spacing  # (S, S - 1)
    step = np.where(far.any(axis=1), np.argmax(far, axis=1) + 1, samples)  # to the next
    best = 0
    for start in range(0, samples, max(1, samples // 64)):
        placed, travelled, i = [start], 0, start
        while True:
            travelled += step[i]
            if travelled >= samples:
                break
            i = (i + step[i]) % samples
            placed.append(i)
        while len(placed) > 1 and np.linalg.norm(c[placed[-1]] - c[placed[0]]) < spacing:
            placed.pop()
        best = max(best, len(placed))
    return best
