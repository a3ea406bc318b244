"""Quasi-static pushing model (paper eq. 3 and its discretisation, eq. 7).

State ``x_o = [p_x, p_y, theta_o]`` (world frame W, [m, m, rad]). Under the quasi-static
assumption the body twist is proportional to the body wrench, ``V_B = H w_B`` with
``w_B = G(Theta) Fhat Lambda`` (see :mod:`grasp`, :mod:`friction_cone`,
:mod:`limit_surface`), and

    xdot_o = Rbar(theta_o) V_B,      Rbar = blockdiag(R(theta_o), 1).

Explicit Euler with step ``dt`` gives eq. 7:

    x_o(k+1) = x_o(k) + dt Rbar(theta_o(k)) V_B(k).

Because the heading update does not depend on the position, the whole rollout is two
cumulative sums (:func:`rollout`), vectorised over time.
"""

from __future__ import annotations

import numpy as np


def rotation(theta) -> np.ndarray:
    """2-D rotation matrices ``R(theta)``, shape ``theta.shape + (2, 2)``."""
    theta = np.asarray(theta, dtype=float)
    c, s = np.cos(theta), np.sin(theta)
    if theta.ndim == 0:  # fast path: per-tick controller code rotates one angle
        return np.array([[c, -s], [s, c]])
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def body_to_world(theta_o, V_B: np.ndarray) -> np.ndarray:
    """``Rbar(theta_o) V_B``: a body-frame twist (or wrench) expressed in W."""
    V_B = np.asarray(V_B, dtype=float)
    if V_B.ndim == 1 and np.ndim(theta_o) == 0:  # fast path for per-tick controller code
        c, s = np.cos(theta_o), np.sin(theta_o)
        return np.array([c * V_B[0] - s * V_B[1], s * V_B[0] + c * V_B[1], V_B[2]])
    out = np.empty(np.broadcast_shapes((*np.shape(theta_o), 3), V_B.shape))
    out[..., :2] = np.einsum("...ij,...j->...i", rotation(theta_o), V_B[..., :2])
    out[..., 2] = V_B[..., 2]
    return out


def world_to_body(theta_o, V_W: np.ndarray) -> np.ndarray:
    """``Rbar(theta_o)^T V_W``: a world-frame twist (or wrench) expressed in B."""
    return body_to_world(-np.asarray(theta_o, dtype=float), V_W)


def step(x_o: np.ndarray, V_B: np.ndarray, dt: float) -> np.ndarray:
    """One explicit-Euler step of eq. 7."""
    x_o = np.asarray(x_o, dtype=float)
    return x_o + dt * body_to_world(x_o[..., 2], V_B)


def rollout(x0: np.ndarray, V_B: np.ndarray, dt: float) -> np.ndarray:
    """Poses ``x_o(0..N)`` (N+1 x 3) from ``x0`` under body twists ``V_B`` (N x 3)."""
    x0 = np.asarray(x0, dtype=float)
    V_B = np.asarray(V_B, dtype=float)
    N = V_B.shape[0]
    X = np.empty((N + 1, 3))
    X[0] = x0
    X[1:, 2] = x0[2] + dt * np.cumsum(V_B[:, 2])
    V_W = body_to_world(X[:-1, 2], V_B)
    X[1:, :2] = x0[:2] + dt * np.cumsum(V_W[:, :2], axis=0)
    return X


def wrap_angle(angle):
    """Wraps angles to (-pi, pi]."""
    angle = np.asarray(angle, dtype=float)
    wrapped = np.mod(angle + np.pi, 2 * np.pi) - np.pi
    return np.where(wrapped == -np.pi, np.pi, wrapped)
