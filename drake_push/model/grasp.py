"""Grasp matrix ``G(Theta)`` (paper eq. 2, SPEC section 3).

For contact i with point ``p_BC_i`` and frame ``R_BC_i = [t_i z_i]`` (both in B),

    G_i = [ R_BC_i ; p_BC_i x R_BC_i ]        (3 x 2),   p x v = p_x v_y - p_y v_x,

and ``G = [G_1 .. G_n]`` (3 x 2n) maps the stacked contact forces ``F_c`` (each
``[f_t, f_n]`` in its own contact frame C_i) to the body wrench ``w_B = [f_x, f_y, tau_z]``
in B [N, N, N m].
"""

from __future__ import annotations

import numpy as np

from drake_push.jit import kernel
from drake_push.model.shapes import ContactGeometry


def _cross(p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Planar cross product ``p x v`` along the last axis."""
    return p[..., 0] * v[..., 1] - p[..., 1] * v[..., 0]


def grasp_blocks(contacts: ContactGeometry) -> np.ndarray:
    """Per-contact blocks ``G_i``, shape ``theta.shape + (3, 2)``."""
    R = contacts.R_BC  # (..., 2, 2), columns t, z
    torque = _cross(contacts.p_BC[..., None, :], np.swapaxes(R, -1, -2))  # (..., 2)
    return np.concatenate([R, torque[..., None, :]], axis=-2)


def grasp_block_derivatives(contacts: ContactGeometry) -> np.ndarray:
    """``dG_i / dtheta_i``, shape ``theta.shape + (3, 2)``."""
    R = contacts.R_BC
    dR = contacts.dR_BC
    p = contacts.p_BC[..., None, :]
    dp = contacts.dp_BC[..., None, :]
    dtorque = _cross(dp, np.swapaxes(R, -1, -2)) + _cross(p, np.swapaxes(dR, -1, -2))
    return np.concatenate([dR, dtorque[..., None, :]], axis=-2)


def grasp_matrix(contacts: ContactGeometry) -> np.ndarray:
    """The 3 x 2n grasp matrix ``G`` for a 1-D array of n contacts: the blocks of
    :func:`grasp_blocks` side by side (:func:`grasp_columns`, compiled)."""
    if np.ndim(contacts.theta) != 1:
        raise ValueError("grasp_matrix expects a 1-D array of contact angles")
    return grasp_columns(contacts.p_BC, contacts.t, contacts.z)


@kernel
def grasp_columns(p, t, z):
    """``G = [G_1 .. G_n]`` (3 x 2n) from the contact points ``p`` and the frames' columns
    ``t``, ``z`` (n, 2 each, B), in one compiled pass (:mod:`drake_push.jit`)."""
    G = np.empty((3, 2 * p.shape[0]))
    for i in range(p.shape[0]):
        G[0, 2 * i], G[1, 2 * i] = t[i, 0], t[i, 1]
        G[0, 2 * i + 1], G[1, 2 * i + 1] = z[i, 0], z[i, 1]
        G[2, 2 * i] = p[i, 0] * t[i, 1] - p[i, 1] * t[i, 0]
        G[2, 2 * i + 1] = p[i, 0] * z[i, 1] - p[i, 1] * z[i, 0]
    return G


def friction_turns_it(contacts: ContactGeometry, mu: float) -> bool:
    """Whether the grasp's torque comes from friction: no contact's normal force turns
    the object more than its friction can at the cone's edge,

        |p_i x z_i| < mu |p_i x t_i|   for every contact i,

    the normal and tangential entries of ``G``'s moment row (:func:`grasp_matrix`). Such a
    grasp (both normals of the paper's 2-robot plans pass near the centre) makes its
    torque only by spending friction that could push; the allocator's motion weight is for
    it (:func:`drake_push.diagram.weighs_motion`)."""
    moment = grasp_matrix(contacts)[2]
    return bool(np.all(np.abs(moment[1::2]) < mu * np.abs(moment[0::2])))
