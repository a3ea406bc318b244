"""Floor friction of the sliding object: ellipsoidal limit surface (paper eq. 11).

With ``gamma = sqrt(J_o / m)`` (the radius of gyration), a body twist
``v_B = [v_x, v_y, omega]`` (B frame, [m/s, m/s, rad/s]) is resisted by the wrench

    f_mu(v_B) = mu_f m g [v_x, v_y, gamma^2 omega] / sqrt(v_x^2 + v_y^2 + (gamma omega)^2 + v_eps^2)

([N, N, N m]). The paper writes it without ``v_eps``; the small regulariser makes zero
twist give zero wrench instead of NaN (SPEC section 3).

The paper never defines the mobility matrix ``H`` of its quasi-static model (eq. 3).
Following SPEC section 3 we linearise the limit surface at the task's reference speed:

    H = (v_ref / (mu_f m g)) diag(1, 1, 1 / gamma^2)

so that a pure push of ``mu_f m g`` moves the object at ``v_ref`` and a pure torque
``mu_f m g gamma`` spins it at ``v_ref / gamma``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

GRAVITY = 9.81  # [m/s^2]


@dataclass(frozen=True)
class LimitSurface:
    """Ellipsoidal limit surface of an object of mass ``mass`` and inertia ``inertia``."""

    mass: float  # [kg]
    inertia: float  # about the vertical axis through the CoM [kg m^2]
    mu_floor: float  # object-floor friction coefficient [-]
    v_eps: float = 1e-3  # speed regulariser [m/s]

    def __post_init__(self):
        for name, value in (("mass", self.mass), ("inertia", self.inertia)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"limit surface {name} must be > 0, got {value}")
        if not (np.isfinite(self.mu_floor) and self.mu_floor >= 0):
            raise ValueError(f"limit surface mu_floor must be >= 0, got {self.mu_floor}")
        if not (np.isfinite(self.v_eps) and self.v_eps >= 0):
            raise ValueError(f"limit surface v_eps must be >= 0 m/s, got {self.v_eps}")

    @property
    def gamma(self) -> float:
        """Radius of gyration ``sqrt(J_o / m)`` [m]."""
        return float(np.sqrt(self.inertia / self.mass))

    @property
    def max_friction_force(self) -> float:
        """``mu_f m g`` [N]: the friction force of a pure translation."""
        return self.mu_floor * self.mass * GRAVITY

    def wrench(self, V_B: np.ndarray) -> np.ndarray:
        """``f_mu(V_B)`` for body twists ``V_B`` (last axis ``[v_x, v_y, omega]``)."""
        V_B = np.asarray(V_B, dtype=float)
        g2 = self.gamma**2
        scaled = V_B * np.array([1.0, 1.0, g2])
        norm = np.sqrt(V_B[..., 0] ** 2 + V_B[..., 1] ** 2 + g2 * V_B[..., 2] ** 2 + self.v_eps**2)
        return self.max_friction_force * scaled / norm[..., None]

    def mobility(self, v_ref: float) -> np.ndarray:
        """The 3 x 3 mobility matrix ``H`` linearised at ``v_ref`` [m/s]."""
        if not (np.isfinite(v_ref) and v_ref > 0):
            raise ValueError(f"reference speed v_ref must be > 0 m/s, got {v_ref}")
        return (v_ref / self.max_friction_force) * np.diag([1.0, 1.0, 1.0 / self.gamma**2])
