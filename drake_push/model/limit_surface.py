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
    gamma_override: float | None = None  # gamma [m] instead of sqrt(J / m), e.g. the footprint's

    def __post_init__(self):
        for name, value in (("mass", self.mass), ("inertia", self.inertia)):
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"limit surface {name} must be > 0, got {value}")
        if not (np.isfinite(self.mu_floor) and self.mu_floor >= 0):
            raise ValueError(f"limit surface mu_floor must be >= 0, got {self.mu_floor}")
        if not (np.isfinite(self.v_eps) and self.v_eps >= 0):
            raise ValueError(f"limit surface v_eps must be >= 0 m/s, got {self.v_eps}")
        if self.gamma_override is not None and not (
            np.isfinite(self.gamma_override) and self.gamma_override > 0
        ):
            raise ValueError(f"limit surface gamma must be > 0 m, got {self.gamma_override}")

    @property
    def gamma(self) -> float:
        """``gamma`` [m]: the radius of gyration ``sqrt(J_o / m)`` (the paper's), unless
        ``gamma_override`` gives another (e.g. :func:`footprint_radius`)."""
        if self.gamma_override is not None:
            return float(self.gamma_override)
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


def footprint_radius(a: float, b: float, samples: int = 4096) -> float:
    """Mean distance from the centre of a uniformly pressed elliptic footprint with
    semi-axes ``a``, ``b`` [m]: ``c = (1 / (3 pi a b)) int_0^{2 pi} rho(phi)^3 dphi``.

    A footprint spinning about its centre meets the friction torque ``mu_f m g c``, so
    ``c`` is the plant's ``gamma`` of eq. 11 for pure spin (SPEC section 3): 0.122 m for
    semi-axes 0.25 x 0.10 m, 0.244 m for 0.5 x 0.2 m.
    """
    phi = np.linspace(0.0, 2 * np.pi, samples, endpoint=False)
    rho = a * b / np.sqrt((b * np.cos(phi)) ** 2 + (a * np.sin(phi)) ** 2)
    return float(np.mean(rho**3) * 2 * np.pi / (3 * np.pi * a * b))


@dataclass(frozen=True)
class FootprintFriction:
    """Floor friction of a uniformly pressed footprint (SPEC 3), computed numerically."""

    max_force: float  # mu_f m g: the friction force of a pure translation [N]
    max_moment: float  # mu_f m g c: the friction moment of a pure spin about the centroid [N m]
    mean_radius: float  # c, the footprint's mean distance from the centroid: its gamma [m]


def footprint_mean_radius(shape, nodes: int = 24, pieces: int = 64) -> float:
    """Mean distance ``c`` [m] of a uniformly pressed footprint from its centroid, for any
    :class:`~drake_push.model.shapes.Shape`: ``c = (1 / (3 A)) int_0^{2 pi} rho(phi)^3
    dphi`` with ``rho`` the shape's radial function (:meth:`Shape.radial`), integrated by
    ``nodes``-point Gauss-Legendre on ``pieces`` equal arcs further split at the shape's
    corners and junctions (:meth:`Shape.radial_breakpoints`), where ``rho`` is smooth.
    For an ellipse it agrees with :func:`footprint_radius`."""
    cuts = np.concatenate(
        [np.linspace(0.0, 2 * np.pi, pieces + 1), np.mod(shape.radial_breakpoints(), 2 * np.pi)]
    )
    cuts = np.unique(cuts)
    x, w = np.polynomial.legendre.leggauss(nodes)
    lo, hi = cuts[:-1, None], cuts[1:, None]
    phi = 0.5 * (hi - lo) * x + 0.5 * (hi + lo)
    weights = 0.5 * (hi - lo) * w
    integral = float(np.sum(weights * shape.radial(phi) ** 3))
    return integral / (3.0 * shape.area)


def footprint_friction(shape, mass: float, mu_floor: float) -> FootprintFriction:
    """The uniform-pressure footprint's limit-surface extremes (SPEC 3) for an object of
    ``mass`` [kg] on a floor of friction ``mu_floor``: ``mu_f m g``, ``mu_f m g c`` and
    ``c`` (:func:`footprint_mean_radius`)."""
    c = footprint_mean_radius(shape)
    force = mu_floor * mass * GRAVITY
    return FootprintFriction(max_force=force, max_moment=force * c, mean_radius=c)
